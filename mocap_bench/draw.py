"""Drawing overlays on frames: a 2D skeleton from keypoints (for sheets and checks)."""

from __future__ import annotations

import cv2
import numpy as np

from .pose import ANGLE_IDX, KP, LIMBS, SKELETON_EDGES

SIDE_COLOURS = {"l": (255, 160, 40), "r": (40, 80, 255), "c": (60, 220, 60)}  # BGR


def draw_skeleton(img: np.ndarray, kps: np.ndarray, thickness: int = 1,
                  colours: dict | None = None) -> np.ndarray:
    """Draw the 17-keypoint skeleton on a BGR image in place (left blue, right red)."""
    col = colours or SIDE_COLOURS
    for a, b in SKELETON_EDGES:
        pa, pb = kps[KP[a]], kps[KP[b]]
        if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))):
            continue
        side = a[0] if a[1] == "_" else "c"
        cv2.line(img, tuple(int(round(v)) for v in pa), tuple(int(round(v)) for v in pb),
                 col[side], thickness, cv2.LINE_AA)
    for n, i in KP.items():
        p = kps[i]
        if np.all(np.isfinite(p)):
            cv2.circle(img, (int(round(p[0])), int(round(p[1]))), thickness + 1,
                       col[n[0] if n[1] == "_" else "c"], -1, cv2.LINE_AA)
    return img


def contact_sheet(tiles: list[np.ndarray], cols: int, labels: list[str] | None = None
                  ) -> np.ndarray:
    """Tile equally sized BGR images in a grid, with an optional label on each."""
    h, w = tiles[0].shape[:2]
    rows = (len(tiles) + cols - 1) // cols
    sheet = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, cols)
        t = t.copy()
        if labels:
            cv2.putText(t, labels[k], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3)
            cv2.putText(t, labels[k], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = t
    return sheet


def segment_limb(segment: str) -> str | None:
    """The tracked limb a model segment belongs to (``l_shank`` -> ``l_leg``; trunk and
    head: None)."""
    if segment[1:2] != "_":
        return None
    return f"{segment[0]}_{'arm' if 'arm' in segment else 'leg'}"


def limb_confidence(sd: np.ndarray, sure: float = 3.0, unsure: float = 12.0,
                    floor: float = 0.25) -> dict[str, float]:
    """Opacity per limb from one frame's angle spreads (10,) in degrees (posture_sd.csv):
    1 when its joints' mean spread is ``sure`` or less, down to ``floor`` at ``unsure``
    or more (or unknown), linearly between -- a limb the particles disagree on is drawn
    faded."""
    out = {}
    for limb, names in LIMBS.items():
        m = float(np.mean([sd[ANGLE_IDX[n]] for n in names]))
        t = 1.0 if not np.isfinite(m) else np.clip((unsure - m) / (unsure - sure), 0.0, 1.0)
        out[limb] = float(floor + (1.0 - floor) * t) if np.isfinite(m) else floor
    return out


def draw_model(img: np.ndarray, posture: np.ndarray, shape, direction: int,
               alpha: dict[str, float] | None = None, thickness: int = 1,
               lens=None) -> np.ndarray:
    """Draw the body model's outline (its cones, the feet as shoes, the head) for one
    posture (12,) on a BGR image in place; each limb blended at its ``alpha``
    (:func:`limb_confidence`), left blue, right red, trunk and head green; ``lens``
    (:class:`~mocap_bench.pinhole.Lens`): each side's limbs as the tracker drew them."""
    from .body import SEGMENTS, project

    pr = project(np.asarray(posture, float)[None], shape, direction)
    quads = pr.quads[0]
    if lens is not None and not lens.is_flat():
        c = np.asarray(lens.centre, float)
        quads = c + lens.segment_scales(direction)[:, None, None] * (quads - c)
    alpha = alpha or {}
    for k, (name, *_rest) in enumerate(SEGMENTS):
        limb = segment_limb(name)
        side = name[0] if limb else "c"
        a = alpha.get(limb, 1.0) if limb else 1.0
        q = np.round(quads[k] * 16).astype(np.int32)
        if a >= 0.999:
            cv2.polylines(img, [q], True, SIDE_COLOURS[side], thickness, cv2.LINE_AA, shift=4)
            continue
        layer = img.copy()
        cv2.polylines(layer, [q], True, SIDE_COLOURS[side], thickness, cv2.LINE_AA, shift=4)
        cv2.addWeighted(layer, a, img, 1.0 - a, 0.0, dst=img)
    c = pr.head_center[0]
    cv2.circle(img, (int(round(c[0])), int(round(c[1]))), int(round(pr.head_radius)),
               SIDE_COLOURS["c"], thickness, cv2.LINE_AA)
    return img
