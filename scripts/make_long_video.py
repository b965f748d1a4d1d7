#!/usr/bin/env python
"""A long video for the memory check (issue 14): the shipped real clip, resized and
looped.

    python scripts/make_long_video.py OUT.mp4 [--minutes 10] [--size 1920x1080]
    /usr/bin/time -v mocap-bench track OUT.mp4 --out DIR     # "Maximum resident set size"

The clip restarts every 230 frames, so the walker reappears from behind the tree, not
from a side of the frame (after she has walked out, only a walker coming in from a side
is taken: only the first pass is tracked).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.io.atomic import atomic_path  # noqa: E402
from mocap_bench.synth.flags import frame_size  # noqa: E402
from mocap_bench.video import iter_frames, open_video  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--size", type=frame_size, default="1920x1080")
    a = ap.parse_args()
    w, h = a.size
    if a.minutes <= 0 or w < 16 or h < 16:
        ap.error("--minutes must be positive and --size at least 16x16")
    src = ROOT / "assets/sports2d_demo.mp4"
    _, info = open_video(src)
    frames = [cv2.resize(f, (w, h), interpolation=cv2.INTER_LINEAR) for _, f in iter_frames(src)]
    n = int(a.minutes * 60 * info.fps)
    try:
        with atomic_path(a.out) as tmp:  # no half-written video if stopped
            vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), info.fps, (w, h))
            if not vw.isOpened():
                raise OSError("cannot open a video writer")
            for i in range(n):
                vw.write(frames[i % len(frames)])
            vw.release()
    except OSError as e:
        print(f"error: {a.out}: cannot write a video there ({e.strerror or e})", file=sys.stderr)
        return 2
    print(f"wrote {a.out}: {n} frames of {w}x{h} at {info.fps:g} fps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
