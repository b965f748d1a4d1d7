#!/usr/bin/env python
"""Users' videos as they come (issue 15): sizes, frame rates and changing light.

    python scripts/check_conditions.py [--only sizes fps light]

Renders held-out synthetic walks and tracks them; prints one line per case (legs and
arms MAE, coverage, swapped frames, frames/s):
- sizes: a 160x120 walk (seed 44); a 384x288 walk (seed 45) and its 3840x2880 copy;
- fps: one walk (seed 46) at 25, 60 and 120 fps; the C3D walk with an occluder walking
  left at 60 and 120 fps and humanoid3d_walk at 120 fps (seed 47);
- light: a 768x288 walk (seed 48) unchanged, 30 % darker and 30 % brighter within 1 s
  from 40 % of the walk on (a cloud, auto-exposure).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.evaluate import evaluate_files  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.tracking.run import track_video  # noqa: E402
from mocap_bench.video import iter_frames  # noqa: E402

A = ROOT / "assets"


def rewrite(src: Path, dst: Path, fn, size: tuple[int, int], fps: float) -> None:
    vw = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    for i, f in iter_frames(src):
        vw.write(fn(i, f))
    vw.release()


def report(name: str, video: Path, gt: Path, out: Path) -> None:
    t = time.perf_counter()
    try:
        s = track_video(video, out, progress=False, threads=2)
    except Exception as e:  # noqa: BLE001 - a case that fails is a result too
        print(f"{name:34s} failed: {e}")
        return
    dt = time.perf_counter() - t
    r = evaluate_files(gt, out / "posture.csv")
    print(f"{name:34s} legs {r.legs:5.2f}  arms {r.arms:5.2f}  coverage {100 * r.coverage:5.1f} %"
          f"  swapped {100 * r.swap_rate:4.1f} %  {s['frames'] / dt:5.1f} frames/s")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", nargs="+", default=["sizes", "fps", "light"],
                    choices=["sizes", "fps", "light"])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        d = Path(td)
        if "sizes" in a.only:
            synthesize(A / "deepmimic/0walk_forward.txt", d / "tiny", SynthSettings(seed=44, size=(160, 120)))
            report("160x120", d / "tiny/video.mp4", d / "tiny/gt_posture.csv", d / "t_tiny")
            synthesize(A / "deepmimic/0walk_forward.txt", d / "base", SynthSettings(seed=45))
            report("384x288", d / "base/video.mp4", d / "base/gt_posture.csv", d / "t_base")
            rewrite(d / "base/video.mp4", d / "uhd.mp4",
                    lambda i, f: cv2.resize(f, (3840, 2880), interpolation=cv2.INTER_CUBIC),
                    (3840, 2880), 25.0)
            report("the same, 3840x2880 copy", d / "uhd.mp4", d / "base/gt_posture.csv", d / "t_uhd")
        if "fps" in a.only:
            for fps in (25, 60, 120):
                synthesize(A / "deepmimic/0walk_forward.txt", d / f"f{fps}",
                           SynthSettings(seed=46, fps=float(fps)))
                report(f"0walk_forward {fps} fps", d / f"f{fps}/video.mp4",
                       d / f"f{fps}/gt_posture.csv", d / f"t_f{fps}")
            for fps, motion in ((60, "treadmill_events.c3d"), (120, "treadmill_events.c3d"),
                                (120, "deepmimic/humanoid3d_walk.txt")):
                n = f"o{fps}_{Path(motion).stem}"
                synthesize(A / motion, d / n, SynthSettings(seed=47, fps=float(fps),
                                                            direction="left", occluder=True))
                report(f"{Path(motion).stem} {fps} fps, occluder", d / f"{n}/video.mp4",
                       d / f"{n}/gt_posture.csv", d / f"t_{n}")
        if "light" in a.only:
            seq = d / "light"
            synthesize(A / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=48, size=(768, 288)))
            n = json.loads((seq / "meta.json").read_text())["frames"]
            report("768x288, light unchanged", seq / "video.mp4", seq / "gt_posture.csv", d / "t_l1")
            for gain in (0.7, 1.3):
                v = d / f"light{gain}.mp4"
                rewrite(seq / "video.mp4", v, lambda i, f, g=gain: np.clip(
                    f.astype(np.float32) * (1 + (g - 1) * np.clip((i - 0.4 * n) / 25.0, 0, 1)),
                    0, 255).astype(np.uint8), (768, 288), 25.0)
                report(f"768x288, light x{gain} in mid-walk", v, seq / "gt_posture.csv",
                       d / f"t_l{gain}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
