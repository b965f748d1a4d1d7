"""Draw one synthetic person from its 17 keypoints: clothes, skin, shoes, hair.

The skeleton comes from the ground-truth keypoints (so that ``gt_joints2d.csv`` lies on
the drawn body); everything else -- limb thickness profiles, the chest and hips, the
shoes, hands, neck, face and hair -- belongs to this renderer alone.  The far limbs are
drawn first and darker, as in a real side view.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..body import sole_frame
from ..pose import KP
from .appearance import Appearance
from .raster import Canvas

# limb radii as fractions of body height (proximal, distal), not the tracker's table
_R = {
    "thigh": (0.062, 0.040), "shank": (0.040, 0.026), "upper_arm": (0.034, 0.027),
    "forearm": (0.027, 0.020), "shoe": 0.027, "hand": 0.024, "neck": 0.026,
    "pelvis": 0.085, "waist": 0.074, "chest": 0.088,
}
FOOT_RADIUS = _R["shoe"]
"""Shoe radius / body height: the shoe's axis is this far above the sole."""
SOLE_PER_FOOT = 0.152 / float(np.hypot(0.110, 0.039))
"""Heel-to-toe sole length per ankle-to-toe distance (Winter 2009: 0.152 H, 0.110 H
ahead of and 0.039 H above the sole)."""


def shoe_sole(kps: np.ndarray, side: str, direction: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Heel and toe on the sole line and the sole's upward normal, (..., 2) each.

    The sole is the ankle -> toe line turned up by the contract's foot tilt (DESIGN.md
    §2: the toe keypoint is on the sole, the ankle above it), as long as the foot
    drawn; the normal points from the sole toward the ankle.
    """
    k = np.asarray(kps, dtype=float)
    ank, toe = k[..., KP[f"{side}_ankle"], :], k[..., KP[f"{side}_toe"], :]
    u, up = sole_frame(ank, toe, direction)
    heel = toe - SOLE_PER_FOOT * np.linalg.norm(toe - ank, axis=-1, keepdims=True) * u
    return heel, toe, up


def draw_hat(cv: Canvas, head: np.ndarray, hr: float, direction: int, style: str,
             colour) -> None:
    """A hat on the head centred at ``head`` (head radius ``hr``, facing ``direction``).

    Heights in head radii above the head's centre (the hair's top is at ~1.2): a cap's
    crown 1.3 with a peak ahead; a beanie 1.5, its folded rim over the ears; a brimmed
    hat's crown 1.9 over a brim 1.6 to each side; a sun hat's crown 1.6 over a brim of
    2.1, drooping a little.  (``synth.looks.HAT_STYLES``.)
    """
    fwd = np.array([float(direction), 0.0])
    up = np.array([0.0, -1.0])
    c = np.asarray(head, float)
    col = np.asarray(colour, float)
    if style == "cap":
        cv.ellipse(c - fwd * 0.1 * hr + up * 0.15 * hr, 1.12 * hr, 1.12 * hr, col,
                   above=c[1] - 0.25 * hr)
        cv.capsule(c + fwd * 0.5 * hr + up * 0.3 * hr, c + fwd * 1.55 * hr + up * 0.22 * hr,
                   0.1 * hr, 0.08 * hr, _shade(col, 0.85), shade=0.2)
    elif style == "beanie":
        cv.ellipse(c - fwd * 0.1 * hr + up * 0.2 * hr, 1.15 * hr, 1.3 * hr, col,
                   above=c[1] - 0.3 * hr)
        cv.capsule(c - fwd * 1.1 * hr + up * 0.3 * hr, c + fwd * 0.9 * hr + up * 0.3 * hr,
                   0.16 * hr, 0.16 * hr, _shade(col, 0.9), shade=0.3)
    elif style == "brim":
        cv.ellipse(c + up * 1.15 * hr, 0.95 * hr, 0.75 * hr, col, above=c[1] - 0.6 * hr)
        cv.capsule(c - fwd * 0.95 * hr + up * 0.72 * hr, c + fwd * 0.95 * hr + up * 0.72 * hr,
                   0.12 * hr, 0.12 * hr, _shade(col, 0.5), shade=0.2)       # the band
        cv.capsule(c - fwd * 1.6 * hr + up * 0.62 * hr, c + fwd * 1.6 * hr + up * 0.62 * hr,
                   0.08 * hr, 0.08 * hr, col, shade=0.2)
    elif style == "sun":
        cv.ellipse(c + up * 0.95 * hr, 1.0 * hr, 0.65 * hr, col, above=c[1] - 0.55 * hr)
        for s in (-1.0, 1.0):
            cv.capsule(c + up * 0.58 * hr, c + s * fwd * 2.1 * hr + up * 0.42 * hr,
                       0.1 * hr, 0.07 * hr, col, shade=0.2)
    else:
        raise ValueError(f"unknown hat style {style!r}")


def draw_fold(cv: Canvas, p0: np.ndarray, p1: np.ndarray, r: float, t: float,
              angle: float, colour, width: float) -> None:
    """A crease across a limb from ``p0`` to ``p1`` (radius ``r`` there): a thin dark
    line through the point at ``t`` along it, at ``angle`` deg to its axis, ending
    inside its outline (a line at angle a leaves a cone of radius r at r / sin a from
    the axis point; it stops at 0.8 of that)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    v = p1 - p0
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        return
    u = v / n
    a = np.deg2rad(angle)
    d = np.array([u[0] * np.cos(a) - u[1] * np.sin(a), u[0] * np.sin(a) + u[1] * np.cos(a)])
    c = p0 + t * v
    half = 0.8 * max(r - width, 0.0) / max(abs(np.sin(a)), 0.5)
    cv.capsule(c - half * d, c + half * d, width, width, colour, shade=0.1)


def _shade(c, k: float) -> np.ndarray:
    return np.asarray(c, float) * k


def draw_person(kps: np.ndarray, height: float, direction: int, app: Appearance,
                frame_size: tuple[int, int], supersample: int = 3, far_shade: float = 0.75,
                bag: tuple | None = None, hat: tuple | None = None, folds: tuple = ()
                ) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Render a person; return RGB (h, w, 3) float, alpha (h, w), and the top-left corner.

    ``far_shade`` darkens the far arm and leg (1.0: as bright as the near ones);
    ``bag`` (RGB) hangs a shoulder bag at the near hip, in front of the trunk and legs
    and behind the near arm.  ``hat`` (style, RGB or None for the hair's colour): a hat
    on her head (:func:`draw_hat`).  ``folds``: creases across the trouser legs, each
    (segment, t, angle to the axis in deg, darkness) (:func:`draw_fold`).

    Only a crop around the person is rendered (at ``supersample`` times the resolution,
    then area-averaged), so the cost does not depend on the frame size.
    """
    H = height
    rs = app.radius_scale
    pad = (0.12 if hat is None else 0.17) * H   # a hat's crown and brim reach further
    lo = np.floor(np.nanmin(kps, axis=0) - pad).astype(int)
    hi = np.ceil(np.nanmax(kps, axis=0) + pad).astype(int)
    W, Hf = frame_size
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [W, Hf])
    if np.any(hi - lo < 2):
        return np.zeros((1, 1, 3)), np.zeros((1, 1)), (0, 0)
    w, h = (hi - lo)
    cv = Canvas(lo[0], lo[1], w * supersample, h * supersample, supersample)
    k = {n: kps[i] for n, i in KP.items()}
    near = "r" if direction > 0 else "l"
    far = "l" if near == "r" else "r"
    fwd = np.array([direction, 0.0])

    def leg(s: str, dark: float) -> None:
        trousers = _shade(app.trousers, dark)
        skin = _shade(app.skin, dark)
        cv.capsule(k[f"{s}_hip"], k[f"{s}_knee"], _R["thigh"][0] * H * rs,
                   _R["thigh"][1] * H * rs, trousers)
        cv.capsule(k[f"{s}_knee"], k[f"{s}_ankle"], _R["shank"][0] * H * rs,
                   _R["shank"][1] * H * rs, skin if app.shorts else trousers)
        for seg, t, ang, depth in folds:
            if seg == "shank" and app.shorts:
                continue
            a, b = (k[f"{s}_hip"], k[f"{s}_knee"]) if seg == "thigh" else \
                (k[f"{s}_knee"], k[f"{s}_ankle"])
            r0, r1 = _R[seg][0] * H * rs, _R[seg][1] * H * rs
            draw_fold(cv, a, b, r0 + t * (r1 - r0), t, ang, _shade(trousers, 1.0 - depth),
                      0.004 * H)
        if app.shorts:  # short trouser leg over the knee
            mid = k[f"{s}_hip"] + 0.8 * (k[f"{s}_knee"] - k[f"{s}_hip"])
            cv.capsule(k[f"{s}_hip"], mid, _R["thigh"][0] * H * rs * 1.05,
                       _R["thigh"][1] * H * rs * 1.15, trousers)
        heel, toe, up = shoe_sole(kps, s, direction)
        r = FOOT_RADIUS * H
        heel_c, toe_c = heel + up * r, toe + up * 0.7 * r   # the shoe's underside on the sole
        shoe = _shade(app.shoes, dark)
        cv.capsule(heel_c, toe_c, r, 0.7 * r, shoe, shade=0.3)
        cv.capsule(k[f"{s}_ankle"], heel_c + 0.35 * (toe_c - heel_c), r * 1.05, r, shoe,
                   shade=0.3)

    def arm(s: str, dark: float) -> None:
        shirt = _shade(app.shirt, dark)
        skin = _shade(app.skin, dark)
        sh, el, wr = k[f"{s}_shoulder"], k[f"{s}_elbow"], k[f"{s}_wrist"]
        cv.capsule(sh, el, _R["upper_arm"][0] * H * rs, _R["upper_arm"][1] * H * rs,
                   shirt if app.long_sleeves else skin)
        if not app.long_sleeves:
            mid = sh + 0.55 * (el - sh)
            cv.capsule(sh, mid, _R["upper_arm"][0] * H * rs * 1.15,
                       _R["upper_arm"][1] * H * rs * 1.2, shirt)
        cv.capsule(el, wr, _R["forearm"][0] * H * rs, _R["forearm"][1] * H * rs,
                   shirt if app.long_sleeves else skin)
        cv.disc(wr + 0.35 * (wr - el) / max(np.linalg.norm(wr - el), 1e-9) * _R["hand"] * H * 2,
                _R["hand"] * H, skin)

    def trunk_and_head() -> None:
        pel, neck, head = k["pelvis"], k["neck"], k["head"]
        up = neck - pel
        waist = pel + 0.45 * up
        chest = pel + 0.78 * up
        r = H * rs
        cv.capsule(pel, waist, _R["pelvis"] * r, _R["waist"] * r, app.trousers)
        cv.capsule(waist - 0.05 * up, chest, _R["waist"] * r, _R["chest"] * r, app.shirt)
        cv.capsule(chest, neck - 0.02 * up, _R["chest"] * r, _R["chest"] * r * 0.7, app.shirt)
        cv.capsule(neck - 0.03 * up, head, _R["neck"] * H, _R["neck"] * H, app.skin, shade=0.3)
        hr = np.linalg.norm(head - neck) * 0.62
        hair = np.asarray(app.hair, float)
        back = -fwd
        if app.hair_style == "long":
            cv.capsule(head + back * 0.35 * hr, neck + back * 0.5 * hr + 0.4 * up * 0,
                       0.75 * hr, 0.55 * hr, hair, shade=0.25)
        if app.hair_style == "bun":
            cv.disc(head + back * 0.95 * hr + np.array([0, -0.55 * hr]), 0.42 * hr, hair)
        big = 1.22 if app.hair_style == "curly" else 1.06
        cv.ellipse(head + back * 0.14 * hr + np.array([0, -0.12 * hr]), big * hr,
                   big * hr * 1.02, hair, shade=0.25)
        cv.ellipse(head + fwd * 0.10 * hr + np.array([0, 0.08 * hr]), 0.93 * hr, 1.0 * hr,
                   app.skin, shade=0.3)
        cv.disc(head + fwd * 0.95 * hr + np.array([0, 0.12 * hr]), 0.16 * hr, app.skin)  # nose
        cv.disc(head + fwd * 0.55 * hr + np.array([0, -0.1 * hr]), 0.09 * hr, (40, 30, 30))
        if hat is not None:
            draw_hat(cv, head, hr, direction, hat[0], hair if hat[1] is None else hat[1])

    arm(far, 0.96 * far_shade)
    leg(far, far_shade)
    trunk_and_head()
    leg(near, 1.0)
    if bag is not None:
        up = k["neck"] - k["pelvis"]
        top = k["pelvis"] + 0.05 * up - fwd * 0.02 * H
        cv.capsule(top, top + np.array([0.0, 0.07 * H]), 0.055 * H, 0.06 * H, bag, shade=0.2)
        cv.capsule(k[f"{near}_shoulder"], top, 0.006 * H, 0.006 * H, _shade(bag, 0.7), shade=0.1)
    arm(near, 1.0)
    rgb = cv2.resize(cv.rgb, (int(w), int(h)), interpolation=cv2.INTER_AREA)
    alpha = cv2.resize(cv.alpha, (int(w), int(h)), interpolation=cv2.INTER_AREA)
    # rgb is premultiplied by alpha (paint() composites "over" from black): frame = bg (1 - a) + rgb
    return rgb, alpha, (int(lo[0]), int(lo[1]))
