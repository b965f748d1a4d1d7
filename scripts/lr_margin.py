#!/usr/bin/env python
"""How clearly the image tells the left/right hypotheses apart.

    python scripts/lr_margin.py [--seeds 201 202 203 204 205 206] [--window 25]

Renders four motions (both held-out ones and both training ones) per seed at 384x288,
directions alternating, and compares the occluding-contour cost
(:func:`mocap_bench.vision.pef.occluding_contour_cost`) of a pose with that of its
mirror (same silhouette, the other leg and arm in front):

* at the true pose, over every ``--window``-frame window: the ratio mirror / truth
  (above 1: the image prefers the truth);
* at the tracked pose, over the first 30 tracked frames of ``mocap-bench track``: the
  ratio wrong / right, "right" being whichever of the pose and its mirror is nearer the
  truth.

Prints the fraction of windows and walks where the right one costs less, the worst
ratios and the 10th percentile; last line
``truth_correct=<F> truth_worst=<R> tracked_correct=<F> tracked_p10=<R>``.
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
from mocap_bench.body import BodyShape  # noqa: E402
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.pose import mirror_angles  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.synth.truth import true_shape  # noqa: E402
from mocap_bench.tracking.run import track_video  # noqa: E402
from mocap_bench.vision.pef import occluding_contour_cost  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402

MOTIONS = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d@8:",
           "deepmimic/humanoid3d_walk.txt", "treadmill_events.c3d@0:8"]


def _mirror(p: np.ndarray) -> np.ndarray:
    m = p.copy()
    m[2:] = mirror_angles(p[2:])
    return m


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[201, 202, 203, 204, 205, 206])
    ap.add_argument("--window", type=int, default=25)
    a = ap.parse_args()
    truth, tracked = [], []
    with tempfile.TemporaryDirectory() as td:
        for k, seed in enumerate(a.seeds):
            for j, motion in enumerate(MOTIONS):
                d = Path(td) / f"{seed}_{j}"
                synthesize(ROOT / "assets" / motion, d,
                           SynthSettings(seed=seed, direction="left" if (k + j) % 2 else "right"))
                est = Path(td) / f"{seed}_{j}_track"
                summ = track_video(d / "video.mp4", est, progress=False)
                meta = json.loads((d / "meta.json").read_text())
                gt = read_posture_csv(d / "gt_posture.csv").posture
                t = read_posture_csv(est / "posture.csv")
                shape_t, dr = true_shape(d), meta["direction"]
                shape_e = BodyShape.from_height(summ["body_height_px"], width=summ["body_width_scale"])
                first = next((i for i, s in enumerate(t.status) if s != "lost"), None)
                per_frame, acc, near = [], np.zeros(4), []
                for o in FramePipeline(d / "video.mp4").frames():
                    if o.feats is None:
                        continue
                    g = gt[o.index]
                    per_frame.append(occluding_contour_cost(o.feats, g, shape_t, dr)
                                     + occluding_contour_cost(o.feats, _mirror(g), shape_t, dr))
                    e = t.posture[o.index]
                    if first is not None and first <= o.index < first + 30 and np.isfinite(e).all():
                        acc += np.array(occluding_contour_cost(o.feats, e, shape_e, dr)
                                        + occluding_contour_cost(o.feats, _mirror(e), shape_e, dr))
                        near.append(np.abs(e[2:] - g[2:]).mean() < np.abs(_mirror(e)[2:] - g[2:]).mean())
                c = np.array(per_frame)
                for s in range(0, max(1, len(c) - a.window), 5):
                    w = c[s:s + a.window].sum(axis=0)
                    truth.append((w[2] / max(w[3], 1)) / max(w[0] / max(w[1], 1), 1e-9))
                if near and acc[1] > 0 and acc[3] > 0:
                    own, mir = acc[0] / acc[1], acc[2] / acc[3]
                    tracked.append(mir / own if np.mean(near) > 0.5 else own / mir)
    tr, tk = np.array(truth), np.array(tracked)
    print(f"at the true pose: {len(tr)} windows of {a.window} frames, the truth cheaper in "
          f"{np.mean(tr > 1):.3f}; worst ratios {np.round(np.sort(tr)[:3], 3).tolist()}, "
          f"10th percentile {np.percentile(tr, 10):.3f}")
    print(f"at the tracked pose: {len(tk)} walks, the right order cheaper in "
          f"{np.mean(tk > 1):.3f}; worst ratios {np.round(np.sort(tk)[:3], 3).tolist()}, "
          f"10th percentile {np.percentile(tk, 10):.3f}")
    print(f"truth_correct={np.mean(tr > 1):.3f} truth_worst={tr.min():.3f} "
          f"tracked_correct={np.mean(tk > 1):.3f} tracked_p10={np.percentile(tk, 10):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
