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
import numpy as np  # noqa: E402

from mocap_bench.cli import main  # noqa: E402

TRAINING = ["treadmill_events.c3d@0:8", "deepmimic/humanoid3d_walk.txt"]
HELD_OUT = ["treadmill_events.c3d@8:", "deepmimic/0walk_forward.txt"]

REF_SEEDS = (101, 102, 103, 104)


def add_reference_cycle(model_path: Path) -> None:
    """Render the training motion with the synthetic walker (fixed seeds, both directions)
    and store the reference cycle V of normalized silhouettes in the model (paper §3.1)."""
    import tempfile

    from mocap_bench.motion.model import MotionModel
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.refcycle import reference_cycle_from_sequences

    with tempfile.TemporaryDirectory() as td:
        dirs = []
        for k, seed in enumerate(REF_SEEDS):
            motion = ROOT / "assets" / TRAINING[k % len(TRAINING)]
            d = Path(td) / f"ref{seed}"
            synthesize(str(motion), d, SynthSettings(seed=seed, direction="right" if k % 2 else "left"))
            dirs.append(d)
        V = reference_cycle_from_sequences(dirs)
    m = MotionModel.load(model_path)
    m.extras["ref_cycle"] = V
    m.extras["ref_cycle_source"] = np.array(
        f"synthetic walker, seeds {list(REF_SEEDS)}, motion {TRAINING}")
    m.save(model_path)
    print(f"reference cycle V {V.shape} from {len(dirs)} rendered training walks")


if __name__ == "__main__":
    out = ROOT / "assets" / "model_default.npz"
    args = ["learn", *[str(ROOT / "assets" / t) for t in TRAINING], "--out", str(out)]
    if "--plots" in sys.argv:
        args += ["--plots", sys.argv[sys.argv.index("--plots") + 1]]
    rc = main(args)
    if rc == 0:
        add_reference_cycle(out)
    raise SystemExit(rc)
