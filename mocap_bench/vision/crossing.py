"""Which leg is in front, from the direction of the edges where the legs cross.

The two half-cycle hypotheses of a side view (left leg forward, right leg forward) draw
the same silhouette and differ in which of the two 2D legs is the near one.  Where the
legs overlap, the image's internal edges are the near leg's: its outline over the far
leg, its own shading and creases -- all running along the near leg's axis.  The far
leg's outline there is hidden.  So inside the overlap the gradients are normal to the
near leg's axis, not to the far leg's, wherever the two cross at an angle.

:func:`~mocap_bench.vision.pef.occluding_contour_cost` asks the same question by
position (an edge on the near leg's model outline, within two pixels); this asks it by
direction only, so that a model whose shank is a few percent shorter than hers, or
whose knee sits three pixels off, still reads the crossing right.  No assumption on
which leg is darker: the far leg may be as bright as the near one, the edge between
them only has to exist.

On the tuning walks with the far limbs' shade drawn per look
(``python scripts/eval_heldout.py --quick --seeds 221 222 223 227 228 229 --looks all``,
96 walks) the walks tracked mirrored went from 5.3 % of frames to 1.1 % with this cue in
the decision at weight 1 and 0.0 % at weight 2 (``TrackerSettings.lr_cross_weight``), legs
3.39 -> 2.60 -> 2.42 deg; on seeds 224-226 (48 walks) 6.9 -> 2.4 % (both weights).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from ..body import SEGMENT_NAMES, BodyShape, cone_ends, forward_keypoints, near_side
from .features import FrameFeatures
from .pef import LIMB_SEGMENTS, _raster, to_working

_LEGS = ("thigh", "shank")
_COVER = ("trunk", *LIMB_SEGMENTS["l_arm"], *LIMB_SEGMENTS["r_arm"])


def crossing_costs(feats: FrameFeatures, posture: np.ndarray, shape: BodyShape,
                   direction: int, pad: float = 2.0, erode: int = 2) -> np.ndarray:
    """(cost of the posture's depth order, cost of its mirror's, weight) for one frame.

    Over the pixels where a near and a far leg segment overlap (each cone ``pad``
    working pixels wider, so that both legs' outlines there fall inside), inside the
    silhouette eroded by ``erode`` pixels (its own boundary is an edge of both
    hypotheses) and off the trunk and arms: with ``g`` the image gradient and ``n`` a
    segment axis's unit normal, ``a = |g . n| / |g|`` is 1 for an edge along that
    segment.  The costs are ``sum w (1 - a_near)`` and ``sum w (1 - a_far)``, the weight
    ``w = min(4 |g|, 1)`` (``|g|`` in 255 per pixel: a step of ~64 grey levels counts
    fully, a faint one a little, flat pixels not at all) -- the occluding-contour cost's
    scale.  The mirror's costs are the same two, exchanged.
    """
    if feats.grad is None:
        return np.zeros(3)
    sw = shape.scaled(feats.scale)
    wide = replace(sw, radii={k: (a + pad, b + pad) for k, (a, b) in sw.radii.items()})
    kps = forward_keypoints(to_working(np.atleast_2d(posture), feats), sw, direction)[0]
    near = near_side(direction)
    far = "l" if near == "r" else "r"
    legs = [f"{s}_{k}" for s in (near, far) for k in _LEGS]
    bits = _raster(feats.shape, kps, wide, direction, legs + list(_COVER), bits=True)
    k = np.ones((2 * erode + 1, 2 * erode + 1), np.uint8)
    inner = cv2.erode((feats.sil > 0.5).astype(np.uint8), k) > 0
    inner &= (bits >> len(legs)) == 0
    p0, p1 = cone_ends(kps, sw, direction, [SEGMENT_NAMES.index(s) for s in legs])
    ax = p1 - p0
    ax = ax / np.maximum(np.linalg.norm(ax, axis=1, keepdims=True), 1e-9)
    nrm = np.stack([-ax[:, 1], ax[:, 0]], 1)
    g = feats.grad
    out = np.zeros(3)
    for i in range(len(_LEGS)):                      # a near segment ...
        for j in range(len(_LEGS), len(legs)):       # ... over a far one
            m = inner & ((bits >> i) & 1 > 0) & ((bits >> j) & 1 > 0)
            if not m.any():
                continue
            gx, gy = g[..., 0][m], g[..., 1][m]
            mag = np.hypot(gx, gy)
            w = np.minimum(4.0 * mag, 1.0)
            mag = np.maximum(mag, 1e-9)
            a_n = np.abs(gx * nrm[i, 0] + gy * nrm[i, 1]) / mag
            a_f = np.abs(gx * nrm[j, 0] + gy * nrm[j, 1]) / mag
            out += (float(np.sum(w * (1 - a_n))), float(np.sum(w * (1 - a_f))), float(w.sum()))
    return out


def crossing_log_ratio(costs: np.ndarray) -> float:
    """``log(cost_own / cost_mirror)`` of costs summed over frames (negative: the edges
    run along the posture's near leg); 0 without evidence."""
    own, mir, w = (float(v) for v in costs[:3])
    if w <= 0 or own <= 0 or mir <= 0:
        return 0.0
    return float(np.log(own / mir))
