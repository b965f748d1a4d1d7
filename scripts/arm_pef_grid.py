#!/usr/bin/env python
"""The near arm's PEF where the tracker put it, at the true arm and over a grid.

    python scripts/arm_pef_grid.py SEQ_DIR FRAME [FRAME ...]

SEQ_DIR: a synthetic sequence folder (video.mp4, gt_posture.csv) with its track beside
it in ``SEQ_DIR_track`` (as ``eval_heldout.py --out`` writes them).  At each frame, with
the rest of the body at the tracked posture, prints eq. 8's error ``a E_b + (1 - a) E_r``
of the near arm at the tracked (shoulder, elbow), at the true ones, and the lowest over a
5-degree grid (shoulder -40..45, elbow 0..125): whether the image or the filter is what
keeps an arm off its pose.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mocap_bench.body import BodyShape, near_side  # noqa: E402
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.pose import ANGLE_IDX  # noqa: E402
from mocap_bench.vision.pef import frame_contexts, limb_errors  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seq", type=Path)
    ap.add_argument("frames", type=int, nargs="+")
    ap.add_argument("--true-body", action="store_true",
                    help="the rest of the body at the ground truth (position, angles, height)")
    ap.add_argument("--true-shape", action="store_true",
                    help="the renderer's body (height, segment scales) at the tracked posture")
    a = ap.parse_args()
    trk = Path(str(a.seq) + "_track")
    try:
        summ = json.loads((trk / "summary.json").read_text())
        est = read_posture_csv(trk / "posture.csv")
        gt = read_posture_csv(a.seq / "gt_posture.csv")
        # the renderer's body from meta.json, read before the video is opened
        meta = (json.loads((a.seq / "meta.json").read_text())
                if a.true_body or a.true_shape else None)
        pipe = FramePipeline(str(a.seq / "video.mp4"), None)
    except (OSError, ValueError, MocapError) as e:
        print(f"arm_pef_grid: {e}", file=sys.stderr)
        return 2
    shape = BodyShape.from_height(summ["body_height_px"], width=summ.get("body_width_scale", 1.0))
    d = summ["direction"]
    if meta is not None:
        shape = BodyShape.from_height(meta["nominal_height_px"],
                                      scales=meta["appearance"]["scales"])
    near = near_side(d)
    sh, el = (2 + ANGLE_IDX[f"{near}_{j}"] for j in ("shoulder", "elbow"))
    grid = [(s, e) for s in range(-40, 50, 5) for e in range(0, 130, 5)]
    follower = pipe.new_follower(1)
    want = set(a.frames)
    print("frame   tracked (sh, el)    E  |  true (sh, el)    E  |  grid best    E")
    for i, frame, fs in pipe.source.frames():
        o = pipe.observe(i, frame, follower, frame_scale=fs)   # every frame: the follower
        if i not in want or o.feats is None or not np.isfinite(est.xy[i]).all():
            continue
        post = np.r_[est.xy[i], est.angles[i]]
        if a.true_body:
            post = np.r_[gt.xy[i], gt.angles[i]]
        true = post.copy()
        true[[sh, el]] = gt.angles[i, [sh - 2, el - 2]]
        P = np.tile(post, (len(grid) + 2, 1))
        P[:len(grid), sh] = [g[0] for g in grid]
        P[:len(grid), el] = [g[1] for g in grid]
        P[-1] = true
        limb = f"{near}_arm"
        ctx = frame_contexts(o.feats, post, shape, d, (limb,))[limb]
        e_b, e_r = limb_errors(o.feats, ctx, P, shape, d)
        E = ctx.a * e_b + (1 - ctx.a) * e_r
        k = int(np.argmin(E[:len(grid)]))
        print(f"{i:5d}   ({post[sh]:5.1f}, {post[el]:5.1f}) {E[-2]:6.3f}  |  "
              f"({true[sh]:5.1f}, {true[el]:5.1f}) {E[-1]:6.3f}  |  {grid[k]} {E[k]:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
