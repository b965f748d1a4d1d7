#!/usr/bin/env python
"""Rebuild the default motion model ``assets/model_default.npz`` deterministically.

Training data (the rest of the shipped motion is held out for testing the tracker):

* ``treadmill_events.c3d@0:8``  -- the first 8 s (7 cycles) of the real treadmill walk
  (legs only); its last 4 s are held out;
* ``deepmimic/humanoid3d_walk.txt`` -- one walk cycle with arms.

``deepmimic/0walk_forward.txt`` is never used for training: it is the novel motion of the
demo and the tracker's held-out tests.

    python scripts/build_default_model.py [--plots DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.cli import main  # noqa: E402

TRAINING = ["treadmill_events.c3d@0:8", "deepmimic/humanoid3d_walk.txt"]
HELD_OUT = ["treadmill_events.c3d@8:", "deepmimic/0walk_forward.txt"]

if __name__ == "__main__":
    args = ["learn", *[str(ROOT / "assets" / t) for t in TRAINING],
            "--out", str(ROOT / "assets" / "model_default.npz")]
    if "--plots" in sys.argv:
        args += ["--plots", sys.argv[sys.argv.index("--plots") + 1]]
    raise SystemExit(main(args))
