"""A pinhole camera for the synthetic walker: her near and far sides at their own depths.

Our renderer draws the walker orthographically -- both legs, both arms and the trunk in
one plane -- and the tracker's body model shares that assumption (paper §1: a side view,
sagittal rotations only).  A real camera, and any 3D renderer, sees the two sides at two
depths: walking parallel to the image plane at depth ``Z`` with her hip joints ``d``
either side of the mid-plane, each side's joints lie in a plane parallel to the image,
so each side is her orthographic drawing scaled by ``Z / (Z -+ d)`` about the camera's
principal point.  The near leg is drawn a little larger and lower, the far one smaller,
higher and shifted toward the image centre -- by up to ~3 % of her height near the
frame's edges with a 60 deg lens, as much as a short step's crossing.  Joint angles are
unchanged by it (a plane parallel to the image keeps its angles), so the ground truth's
angles stay the motion's; its 2D keypoints are the projected ones.

Everything here is a pure function of arrays; :func:`draw_camera` picks one camera per
seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pinhole import SIDE_OFFSET
from ..pose import KEYPOINT_NAMES

WALKER_HEIGHT_M = 1.7
"""The walker's standing height in metres: converts the camera's metric placement into
body heights (only ratios matter)."""


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking horizontally at a walker who crosses parallel to it.

    ``focal_px``: focal length in pixels; ``cx``: the principal point's column;
    ``horizon_y``: the image row of the camera's height (the principal point's row);
    ``depth_m``: her mid-plane's distance; ``height_m``: the camera above the ground.
    """

    focal_px: float
    cx: float
    horizon_y: float
    depth_m: float
    height_m: float
    hfov_deg: float


def draw_camera(seed: int, width: int, body_h_px: float, ground_y: float) -> Camera:
    """The camera of one synthetic walk: a horizontal field of view of 45-75 deg (a phone
    to a wide webcam) and a camera 0.7-1.6 m above the ground, from the seed alone (its
    own generator: the walk's other draws stay those of the same walk without it).  Her
    distance follows from her drawn height: ``body_h_px = f H / Z``."""
    rng = np.random.default_rng([int(seed), 7331])
    hfov = float(rng.uniform(45.0, 75.0))
    h_c = float(rng.uniform(0.7, 1.6))
    f = 0.5 * width / np.tan(np.radians(hfov) / 2)
    Z = f * WALKER_HEIGHT_M / body_h_px
    return Camera(float(f), 0.5 * width, float(ground_y - f * h_c / Z), float(Z), h_c, hfov)


def _side_depths() -> np.ndarray:
    """(17,) lateral offset of each keypoint from her mid-plane, in body heights, signed
    +1 for her left side (``KEYPOINT_NAMES`` order; head, neck and pelvis on it)."""
    out = np.zeros(len(KEYPOINT_NAMES))
    for i, name in enumerate(KEYPOINT_NAMES):
        side = name[:2]
        if side not in ("l_", "r_"):
            continue
        kind = "arm" if any(k in name for k in ("shoulder", "elbow", "wrist")) else "leg"
        out[i] = (1.0 if side == "l_" else -1.0) * SIDE_OFFSET[kind]
    return out


_SIDE = _side_depths()


def project(kps: np.ndarray, cam: Camera, direction: int) -> np.ndarray:
    """Orthographic keypoints (..., 17, 2) as the camera sees them.

    Walking toward +x (``direction`` +1) her right side faces the camera (DESIGN.md §2):
    a keypoint ``o`` body heights to her left lies ``direction * o * H`` metres farther.
    Each keypoint moves about the principal point by ``Z / (Z + dz)``.
    """
    k = np.asarray(kps, dtype=float)
    dz = direction * _SIDE * WALKER_HEIGHT_M               # (17,) metres, + = farther
    s = cam.depth_m / (cam.depth_m + dz)                    # (17,)
    c = np.array([cam.cx, cam.horizon_y])
    return c + (k - c) * s[:, None]
