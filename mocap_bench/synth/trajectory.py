"""Where the synthetic walker's pelvis goes: feet on the ground, stance foot planted.

From the joint angles alone (a treadmill recording has no progression): with the
pelvis at the origin, the lowest point of either shoe is the stance contact; the pelvis
height keeps that point on the ground line, and the walking speed is the mean backward
speed of the stance contact relative to the pelvis, so the planted foot barely slides.
"""

from __future__ import annotations

import numpy as np

from ..body import BodyShape, forward_keypoints
from .person import shoe_sole


def contact_points(kps: np.ndarray, direction: int) -> np.ndarray:
    """The shoes' lowest points, heel and toe on the sole line, l then r: (N, 4, 2)."""
    pts = []
    for s in "lr":
        heel, toe, _ = shoe_sole(kps, s, direction)
        pts += [heel, toe]
    return np.stack(pts, 1)


def walk_trajectory(angles: np.ndarray, shape: BodyShape, fps: float
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Pelvis forward travel (N,) and height above ground (N,) in pixels, and speed px/s.

    Forward travel is in the walking direction; the caller maps it to image x.
    """
    n = len(angles)
    post = np.hstack([np.zeros((n, 2)), angles])
    kps = forward_keypoints(post, shape, +1)
    cp = contact_points(kps, +1)
    low = np.argmax(cp[:, :, 1], axis=1)
    height = cp[np.arange(n), low, 1]  # pelvis is this far above the ground (y down)
    stance_x = cp[np.arange(n), low, 0]
    v = np.diff(stance_x) * fps
    same = low[1:] == low[:-1]
    speed = float(-np.median(v[same])) if same.any() else 0.0
    speed = max(speed, 0.2 * shape.height)  # never walk backwards or stand still
    travel = speed * np.arange(n) / fps
    return travel, height, speed
