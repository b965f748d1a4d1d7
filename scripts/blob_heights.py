#!/usr/bin/env python
"""The followed walker's blob height per frame, as the tracker's set-up and follower see it.

    python scripts/blob_heights.py VIDEO [--first 40 --last 75]

Prints ``frame:height`` (video pixels; ``-`` where no walker is followed, ``*`` where
the follower flags something merged with her) for each frame of the range: what the
body height over the left/right decision (``Tracker._remeasure_height``) takes its
median of.  A shadow that joins her blob in some frames shows as a jump.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("video", type=Path)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--last", type=int, default=10**9)
    a = ap.parse_args()
    try:
        pipe = FramePipeline(str(a.video), None)
    except (OSError, ValueError, MocapError) as e:
        print(f"blob_heights: {e}", file=sys.stderr)
        return 2
    follower = pipe.new_follower(1)
    out = []
    for i, frame, fs in pipe.source.frames():
        if i > a.last:
            break
        o = pipe.observe(i, frame, follower, frame_scale=fs)   # every frame: the follower
        if i >= a.first:
            b = o.blob
            h = "-" if b is None else str(int(round(b.h / o.scale)))
            out.append(f"{i}:{h}{'*' if o.occluded else ''}")
    print(" ".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
