"""Names, indices, units and valid ranges of the 12-DoF posture (DESIGN.md §2).

The posture of the articulated model in one frame is ``P = (x, y, q1..q10)`` (paper §1):
``(x, y)`` the pelvis (hip-joint centre) in image pixels and ten sagittal joint angles in
degrees with clinical signs.  Everything in the package indexes postures through the
constants below so that the order is written down exactly once.
"""

from __future__ import annotations

import numpy as np

ANGLE_NAMES: tuple[str, ...] = (
    "l_shoulder", "l_elbow", "l_hip", "l_knee", "l_ankle",
    "r_shoulder", "r_elbow", "r_hip", "r_knee", "r_ankle",
)
"""The ten joint angles, in the contract order."""

POSTURE_NAMES: tuple[str, ...] = ("x", "y") + ANGLE_NAMES
"""The 12 posture parameters: pelvis position in pixels, then the angles in degrees."""

KEYPOINT_NAMES: tuple[str, ...] = (
    "head", "neck", "pelvis",
    "l_shoulder", "l_elbow", "l_wrist",
    "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_toe",
)
"""The 17 keypoints of ``joints2d.csv`` (head = centre of the head sphere, neck = top of trunk)."""

SKELETON_EDGES: tuple[tuple[str, str], ...] = (
    ("head", "neck"), ("neck", "pelvis"),
    ("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist"),
    ("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"),
    ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("l_ankle", "l_toe"),
    ("r_hip", "r_knee"), ("r_knee", "r_ankle"), ("r_ankle", "r_toe"),
)
"""Keypoint connections for drawing a 2D skeleton."""

IDX: dict[str, int] = {n: i for i, n in enumerate(POSTURE_NAMES)}
"""Column of each parameter in a (N, 12) posture array."""

ANGLE_IDX: dict[str, int] = {n: i for i, n in enumerate(ANGLE_NAMES)}
"""Column of each angle in a (N, 10) angle array."""

KP: dict[str, int] = {n: i for i, n in enumerate(KEYPOINT_NAMES)}
"""Row of each keypoint in a (N, 17, 2) keypoint array."""

LIMBS: dict[str, tuple[str, ...]] = {
    "l_arm": ("l_shoulder", "l_elbow"),
    "r_arm": ("r_shoulder", "r_elbow"),
    "l_leg": ("l_hip", "l_knee", "l_ankle"),
    "r_leg": ("r_hip", "r_knee", "r_ankle"),
}
"""The four limbs, each tracked by its own particle filter (paper §3), and their angles."""

# Generous anatomical ranges of sagittal walking-and-more motion, in degrees.  The learned
# motion model narrows them to data-driven intervals (paper §2.2); these are the hard limits
# that no posture may leave (e.g. a knee never hyper-extends past -10 degrees).
ANGLE_LIMITS: dict[str, tuple[float, float]] = {
    "shoulder": (-90.0, 120.0),
    "elbow": (-5.0, 150.0),
    "hip": (-45.0, 110.0),
    "knee": (-10.0, 140.0),
    "ankle": (-50.0, 40.0),
}


def angle_limits() -> np.ndarray:
    """Hard [min, max] limits of the ten angles, shape (10, 2), in contract order."""
    return np.array([ANGLE_LIMITS[n[2:]] for n in ANGLE_NAMES], dtype=float)


def side_of(name: str) -> str:
    """``'l'`` or ``'r'`` for a side-prefixed angle, keypoint or limb name."""
    return name[0]


def mirror_angles(angles: np.ndarray) -> np.ndarray:
    """Swap left and right angles: (..., 10) -> (..., 10).

    Used to turn one side's cycle into the other's (which lags by half a cycle) and by
    the evaluation's left/right swap test.
    """
    a = np.asarray(angles)
    return np.concatenate([a[..., 5:], a[..., :5]], axis=-1)
