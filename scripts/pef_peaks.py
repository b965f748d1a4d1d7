#!/usr/bin/env python
"""Where each limb's PEF peaks, against the ground truth, over many synthetic frames.

    python scripts/pef_peaks.py [--seeds 3 4 5 6 7] [--every 3]

For sequences in both directions (0walk_forward, humanoid3d_walk, the C3D), every
``--every``-th frame: the PEF of each limb is searched on a 1-degree grid of +-8 degrees
per joint around the ground-truth pose (the rest of the body at the truth, the walker's
own proportions), and the argmax compared with the truth.  Printed per limb, for the
frames where at least half of the limb lies outside the other parts ("separable"): the
fraction of frames within 3 degrees per joint and for all joints, and within 2 px for
every keypoint of the limb.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.body import SEGMENT_NAMES, forward_keypoints  # noqa: E402
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.pose import KP  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.synth.truth import true_shape  # noqa: E402
from mocap_bench.vision.pef import LIMB_SEGMENTS, _raster, frame_contexts, log_pef, to_working  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402

COLS = {"l_leg": [4, 5, 6], "r_leg": [9, 10, 11], "l_arm": [2, 3], "r_arm": [7, 8]}
ENDS = {"l_leg": ["l_knee", "l_ankle", "l_toe"], "r_leg": ["r_knee", "r_ankle", "r_toe"],
        "l_arm": ["l_elbow", "l_wrist"], "r_arm": ["r_elbow", "r_wrist"]}
MOTIONS = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d", "deepmimic/humanoid3d_walk.txt"]


def separable(feats, base, shape, direction, limb) -> float:
    sw = shape.scaled(feats.scale)
    kp = forward_keypoints(to_working(base[None], feats), sw, direction)[0]
    own = _raster(feats.shape, kp, sw, list(LIMB_SEGMENTS[limb]))
    other = _raster(feats.shape, kp, sw, [s for s in list(SEGMENT_NAMES) + ["head"]
                                          if s not in LIMB_SEGMENTS[limb]])
    return float((own & (1 - other)).sum() / max(own.sum(), 1))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 4, 5, 6, 7])
    ap.add_argument("--every", type=int, default=3)
    a = ap.parse_args()
    rows = []
    g = np.arange(-8, 8.01, 1.0)
    with tempfile.TemporaryDirectory() as td:
        for k, seed in enumerate(a.seeds):
            d = Path(td) / str(seed)
            synthesize(ROOT / "assets" / MOTIONS[k % 3], d,
                       SynthSettings(seed=seed, direction="left" if k % 2 else "right"))
            meta = json.loads((d / "meta.json").read_text())
            gt = read_posture_csv(d / "gt_posture.csv").posture
            shape, dr = true_shape(d), meta["direction"]
            for o in FramePipeline(d / "video.mp4").frames():
                if o.feats is None or o.index % a.every:
                    continue
                base = gt[o.index]
                ctxs = frame_contexts(o.feats, base, shape, dr)
                for limb, cols in COLS.items():
                    offs = np.array(list(itertools.product(*[g] * len(cols))))
                    P = np.tile(base, (len(offs), 1))
                    P[:, cols] += offs
                    best = P[np.argmax(log_pef(o.feats, ctxs[limb], P, shape, dr))]
                    k1 = forward_keypoints(best[None], shape, dr)[0]
                    k0 = forward_keypoints(base[None], shape, dr)[0]
                    px = max(np.linalg.norm(k1[KP[e]] - k0[KP[e]]) for e in ENDS[limb])
                    rows.append((limb, separable(o.feats, base, shape, dr, limb), px,
                                 np.abs(best[cols] - base[cols])))
    for limb in COLS:
        allr = [x for x in rows if x[0] == limb]
        e2 = np.array([x[3] for x in allr])
        p2 = np.array([x[2] for x in allr])
        print(f"{limb}: all {len(allr)} frames: median max error {np.median(e2.max(1)):.1f} deg, "
              f"within 3 deg (all joints) {(e2 <= 3).all(1).mean():.2f}, "
              f"keypoints within 2 px {(p2 <= 2).mean():.2f}")
        r = [x for x in rows if x[0] == limb and x[1] >= 0.5]
        if not r:
            print("   no frame with >= 50 % of the limb separable")
            continue
        err = np.array([x[3] for x in r])
        px = np.array([x[2] for x in r])
        print(f"   {len(r)} separable frames: within 3 deg per joint "
              f"{np.round((err <= 3).mean(axis=0), 2).tolist()}, all joints {(err <= 3).all(1).mean():.2f}; "
              f"keypoints within 2 px {(px <= 2).mean():.2f}; median max error {np.median(err.max(1)):.1f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
