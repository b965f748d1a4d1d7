"""Drawing overlays on frames: a 2D skeleton from keypoints (for sheets and checks)."""

from __future__ import annotations

import cv2
import numpy as np

from .pose import KP, SKELETON_EDGES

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
