"""The body through a pinhole camera: her near and far sides at their own depths.

The paper's body (and the contract's angles) lie in one sagittal plane; a camera sees
her two sides at two depths.  Walking parallel to the image at distance ``Z`` with her
hip joints ``d`` either side of her mid-plane, each side's joints lie in a plane parallel
to the image, so each side is the one-plane drawing scaled about the principal point
``c`` by ``Z / (Z -+ d)``: ``p' = c + k (p - c)``.  Angles in a plane parallel to the
image are unchanged, so the ten angles mean what they meant; only where the limbs are
drawn moves -- the near leg a little larger and lower, the far one smaller and toward
the image centre, by up to ~3 % of her height near the frame's edges with a 60 deg lens
(``synth --perspective`` draws it so; ``synth/perspective.py``).

One number describes it: ``delta = d_hip / Z``, the hip joint's lateral offset over her
distance (``0``: the one-plane body; ~0.025 for a walker half the frame's height through
a 60 deg lens; the shoulders sit :data:`ARM_RATIO` times as far out).  The tracker
measures it from the image (``Tracker._update_depth``); nothing about the camera is read
from a file.  The principal point is taken at the frame's centre, as for any camera whose
lens is not shifted.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .body import SEGMENTS
from .pose import KEYPOINT_NAMES

SIDE_OFFSET = {"leg": 0.053, "arm": 0.11}
"""Lateral offsets of each side's joints from her mid-plane, in body heights: hip joint
centres ~0.09 m and shoulder joints ~0.19 m either side for a 1.7 m adult (half the
inter-hip and biacromial distances); knees, ankles and toes follow the hips, elbows and
wrists the shoulders (arms hanging at the sides)."""

ARM_RATIO = SIDE_OFFSET["arm"] / SIDE_OFFSET["leg"]

_ARM_PARTS = ("shoulder", "elbow", "wrist", "upper_arm", "forearm")


def side_scale(delta: float, near: bool, kind: str) -> float:
    """``k = Z / (Z -+ d)`` of one side's leg or arm: ``1 / (1 - delta)`` for the near
    leg, ``1 / (1 + delta)`` for the far one, the arms' ``delta`` times
    :data:`ARM_RATIO`."""
    return 1.0 / (1.0 - (1.0 if near else -1.0) * (ARM_RATIO if kind == "arm" else 1.0) * delta)


@lru_cache(maxsize=32)
def _sides(names: tuple[str, ...], direction: int, arm_share: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Per named part (keypoints or model segments): +1 on her near side, -1 on the far
    one, 0 on her mid-plane (head, neck, pelvis, trunk), and how far out its side's
    joints sit in units of the hips' offset (the arms :data:`ARM_RATIO` times
    ``arm_share``), so that ``k = 1 / (1 - sign ratio delta)`` is :func:`side_scale`."""
    near = "r" if direction > 0 else "l"
    sign, ratio = np.zeros(len(names)), np.zeros(len(names))
    for i, name in enumerate(names):
        if name[:2] in ("l_", "r_"):
            sign[i] = 1.0 if name[0] == near else -1.0
            ratio[i] = ARM_RATIO * arm_share if name[2:] in _ARM_PARTS else 1.0
    sign.flags.writeable = ratio.flags.writeable = False
    return sign, ratio


def _scales(names: tuple[str, ...], delta, direction: int, arm_share: float) -> np.ndarray:
    """``k`` of every named part: (P,) for one ``delta``, (N, P) for one per posture."""
    sign, ratio = _sides(names, int(direction), float(arm_share))
    return 1.0 / (1.0 - sign * ratio * np.asarray(delta, float)[..., None])


def project_keypoints(kps: np.ndarray, delta: float, direction: int, centre: np.ndarray,
                      arm_share: float = 1.0) -> np.ndarray:
    """One-plane keypoints (..., 17, 2) as the lens draws them: each side's leg and arm
    keypoints scaled about ``centre`` by :func:`side_scale` (head, neck and pelvis, on
    her mid-plane, stay; the arms' ``delta`` times ``arm_share``).  ``delta == 0``: the
    keypoints unchanged."""
    out = np.array(kps, dtype=float, copy=True)
    if delta == 0.0:
        return out
    c = np.asarray(centre, float)
    k = _scales(KEYPOINT_NAMES, delta, direction, arm_share)
    moved = np.flatnonzero(k != 1.0)   # the parts on her mid-plane (or arms of share 0) stay
    out[..., moved, :] = c + k[moved, None] * (out[..., moved, :] - c)
    return out


@dataclass(frozen=True)
class Lens:
    """Her sides' depths as the PEF draws them: ``delta`` (see the module; a float, or
    one per posture of an evaluation, (N,)), the principal point ``centre`` in video
    pixels, and the arms' share of ``delta``."""

    delta: float | np.ndarray
    centre: tuple[float, float]
    arm_share: float = 1.0

    def is_flat(self) -> bool:
        """Whether it draws the one-plane body (``delta`` 0 everywhere)."""
        d = self.delta
        if isinstance(d, float):   # the tracker's own: asked on every PEF call
            return d == 0.0
        return bool(np.all(np.asarray(d) == 0.0))

    def segment_scales(self, direction: int) -> np.ndarray:
        """``k`` of every model segment (``SEGMENTS`` order; 1 for the trunk): (S,) for
        one ``delta``, (N, S) for one per posture."""
        return _scales(_SEGMENT_NAMES, self.delta, direction, self.arm_share)

    def keypoints(self, kps: np.ndarray, direction: int, centre=None) -> np.ndarray:
        """:func:`project_keypoints` through this lens (one ``delta``); ``centre``: its
        principal point in the keypoints' pixels, when they are not video pixels."""
        return project_keypoints(kps, float(self.delta), direction,
                                 self.centre if centre is None else centre, self.arm_share)


_SEGMENT_NAMES = tuple(name for name, *_rest in SEGMENTS)


def scale_points(x: np.ndarray, y: np.ndarray, k: np.ndarray, centre: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Sample points (N, S, K) of S segments scaled about ``centre`` by their
    segment's ``k`` (S,), or each posture's own (N, S): ``c + k (p - c)``."""
    kk = np.asarray(k, np.float32)[..., None]
    cx, cy = np.float32(centre[0]), np.float32(centre[1])
    return cx + kk * (x - cx), cy + kk * (y - cy)
