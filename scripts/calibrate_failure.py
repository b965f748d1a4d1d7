#!/usr/bin/env python
"""Where the failure test's threshold ``fail_error`` belongs: the whole-body error of the
true pose against that of the pose moved off the walker.

    python scripts/calibrate_failure.py [--seeds 201 202 203]

Renders the held-out motions (0walk_forward, the C3D's last 4 s) for each seed at 384x288
and 768x576, both directions, with an occluder in a third of them (the tuning walks of
``eval_heldout.py``), and on every other frame evaluates the whole-body error
``a E_b + (1 - a) E_r`` (the failure test's, eq. 8) at the true pose (the walker's own
proportions) and at the true pose shifted sideways by 0.1, 0.15, 0.2 and 0.3 body
heights.  Prints the spread of each; last line
``true_max=<E> true_p95=<E> shift015_p5=<E> shift015_median=<E>``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.synth.truth import true_shape  # noqa: E402
from mocap_bench.vision.pef import PefParams, body_context, limb_errors  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402

MOTIONS = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d@8:"]
SHIFTS = (0.1, 0.15, 0.2, 0.3)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[201, 202, 203])
    a = ap.parse_args()
    p = PefParams()
    errs: dict = {"true": [], **{f: [] for f in SHIFTS}}
    with tempfile.TemporaryDirectory() as td:
        n = 0
        for seed in a.seeds:
            for motion in MOTIONS:
                for size in ((384, 288), (768, 576)):
                    d = Path(td) / f"s{n}"
                    synthesize(ROOT / "assets" / motion, d,
                               SynthSettings(seed=seed, size=size, occluder=(n % 3 == 2),
                                             direction="left" if n % 2 else "right"))
                    n += 1
                    meta = json.loads((d / "meta.json").read_text())
                    gt = read_posture_csv(d / "gt_posture.csv").posture
                    shape, dr = true_shape(d), meta["direction"]
                    for o in FramePipeline(d / "video.mp4").frames():
                        if o.feats is None or o.index % 2:
                            continue
                        ctx = body_context(o.feats, dr)

                        def err(q: np.ndarray) -> float:
                            eb, er = limb_errors(o.feats, ctx, q[None], shape, dr, p)
                            return float(p.a_body * eb[0] + (1 - p.a_body) * er[0])

                        g = gt[o.index]
                        errs["true"].append(err(g))
                        for f in SHIFTS:
                            for sign in (1, -1):
                                q = g.copy()
                                q[0] += sign * f * shape.height
                                errs[f].append(err(q))
    for k, v in errs.items():
        v = np.array(v)
        name = "true pose" if k == "true" else f"shifted {k:.2f} H"
        print(f"{name:16s} n={len(v):4d} min {v.min():.2f} p5 {np.percentile(v, 5):.2f} "
              f"median {np.median(v):.2f} p95 {np.percentile(v, 95):.2f} max {v.max():.2f}")
    t, s = np.array(errs["true"]), np.array(errs[0.15])
    print(f"true_max={t.max():.2f} true_p95={np.percentile(t, 95):.2f} "
          f"shift015_p5={np.percentile(s, 5):.2f} shift015_median={np.median(s):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
