#!/usr/bin/env python
"""Rebuild the default motion model ``assets/model_default.npz`` deterministically.

Training data (the rest of the shipped motion is held out for testing the tracker):

* ``treadmill_events.c3d@0:8``  -- the first 8 s (7 cycles) of the real treadmill walk
  (legs only); its last 4 s are held out;
* ``deepmimic/humanoid3d_walk.txt`` -- one walk cycle with arms;
* ``Schwartz2008.json`` -- the normative free-speed mean cycle of the legs (Schwartz,
  Rozumalski & Trost 2008), the population's walk beside one subject's.

The sources are balanced (``learn --balance``): each weighs the same, so the legs' mean is
that of the treadmill subject, the DeepMimic clip and the normative mean, and their
spread includes how much these differ.  Against the treadmill subject alone (7 of the 9
cycles before), the real clip's legs came 9.2 -> 7.7 deg from MediaPipe (four tracker
seeds; her far knee had the subject's 20 deg stance flexion), an unseen CMU subject's
rendered walks 6.9 -> 6.6 deg, and the held-out rest of the treadmill subject's own walk
(seeds 221-223) 2.1 -> 2.4 deg: a model of one subject fits that subject best.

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

TRAINING = ["treadmill_events.c3d@0:8", "deepmimic/humanoid3d_walk.txt", "Schwartz2008.json"]
RENDERED = TRAINING[:2]   # walks with a body to render for the reference cycle V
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
            motion = ROOT / "assets" / RENDERED[k % len(RENDERED)]
            d = Path(td) / f"ref{seed}"
            synthesize(str(motion), d, SynthSettings(seed=seed, direction="right" if k % 2 else "left"))
            dirs.append(d)
        V = reference_cycle_from_sequences(dirs)
    m = MotionModel.load(model_path)
    m.extras["ref_cycle"] = V
    m.extras["ref_cycle_source"] = np.array(
        f"synthetic walker, seeds {list(REF_SEEDS)}, motion {RENDERED}")
    m.save(model_path)
    print(f"reference cycle V {V.shape} from {len(dirs)} rendered training walks")


if __name__ == "__main__":
    out = ROOT / "assets" / "model_default.npz"
    args = ["learn", *[str(ROOT / "assets" / t) for t in TRAINING], "--balance", "--out", str(out)]
    if "--plots" in sys.argv:
        args += ["--plots", sys.argv[sys.argv.index("--plots") + 1]]
    rc = main(args)
    if rc == 0:
        add_reference_cycle(out)
    raise SystemExit(rc)
