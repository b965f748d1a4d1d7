#!/usr/bin/env python
"""How the tracker does where it was not built: the real clip over several tracker seeds,
and an unseen subject's walk (CMU 07_01, never in the default model) rendered by synth.

    python scripts/generalization_check.py [--model M.npz] [--seeds 0 1 2 3]
        [--cmu-seeds 241 242 243] [--set KEY=VALUE ...] [--out DIR]

``--set`` changes TrackerSettings fields (``dynamics.g=0.85`` / ``pef.s2=...`` reach the
nested ones).  Prints one line: the real clip's legs MAE against MediaPipe per tracker
seed (``scripts/real_video_check.py``; a mirrored track shows as ~23 deg and in its
swapped-frame count), then the CMU walks' legs and arms MAE against their ground truth.
A single seed of the real clip is not a measurement: its L/R decision and its start
(she comes out from behind a tree) can go either way on a small change.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.evaluate import evaluate_files  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.tracking.run import track_video  # noqa: E402
from mocap_bench.tracking.tracker import TrackerSettings  # noqa: E402

CMU = ROOT.parent / "shared/data/cmu/cmu_07_01_walk.bvh"
LOOKS = {241: ("left", "colour"), 242: ("right", "colour"), 243: ("left", "gray"),
         244: ("right", "matched")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--cmu-seeds", type=int, nargs="*", default=[241, 242, 243])
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    try:
        st = TrackerSettings().with_changes(a.set)
    except ValueError as e:
        ap.error(f"--set {e}")
    out = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="general-"))
    legs, arms, swaps = [], [], []
    for seed in a.seeds:
        td = out / f"real_seed{seed}"
        track_video(ROOT / "assets/sports2d_demo.mp4", td, model=a.model, settings=st,
                    progress=False, seed=seed)
        last = subprocess.run([sys.executable, str(ROOT / "scripts/real_video_check.py"), str(td)],
                              capture_output=True, text=True, check=True).stdout.splitlines()[-1]
        f = last.split()
        legs.append(float(f[1]))
        arms.append(float(f[2]))
        swaps.append(int(f[3]))
    line = (f"real clip legs {np.mean(legs):.2f} ({' '.join(f'{x:.1f}' for x in legs)}) "
            f"arms {np.mean(arms):.2f} swapped frames {swaps}")
    if a.cmu_seeds and not CMU.is_file():
        print(f"{line} | CMU walk not found at {CMU}")
        return 0
    cm = []
    for seed in a.cmu_seeds:
        direction, look = LOOKS.get(seed, ("left" if seed % 2 else "right", "colour"))
        seq = out / f"cmu_{seed}"
        synthesize(CMU, seq, SynthSettings(seed=seed, direction=direction, look=look))
        td = out / f"cmu_{seed}_track"
        track_video(seq / "video.mp4", td, model=a.model, settings=st, progress=False)
        e = evaluate_files(seq / "gt_posture.csv", td / "posture.csv", seq / "gt_joints2d.csv",
                           td / "joints2d.csv")
        cm.append((e.legs, e.arms))
    if cm:
        c = np.array(cm)
        line += (f" | CMU 07_01 legs {c[:, 0].mean():.2f} ({' '.join(f'{x:.1f}' for x in c[:, 0])})"
                 f" arms {c[:, 1].mean():.2f}")
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
