"""The 3D cone avatar (paper §4.2): segment hierarchy, sizes and joint rotations in metres.

The tracked walk is sagittal, so the avatar lives in a y-up, z-forward frame (glTF's
and BVH's convention), left = +x; every joint rotates about x.  A positive x rotation
swings a segment backward, so the joint rotations are ``-hip, +knee, -ankle, -shoulder,
-elbow`` (degrees).  Pixels become metres through the body height: the avatar is
``AVATAR_HEIGHT`` metres tall, the tracked body ``body_height_px`` pixels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .body import BodyShape, foot_sole, forward_keypoints, sole_length
from .errors import MocapError
from .io.tables import PostureTable, read_posture_csv
from .pose import ANGLE_IDX

AVATAR_HEIGHT = 1.70  # metres

JOINT_SIGN = {"hip": -1.0, "knee": 1.0, "ankle": -1.0, "shoulder": -1.0, "elbow": -1.0}


@dataclass
class AvatarSegment:
    """One cone of the avatar: its joint node, parent, offset (m), length and radii (m)."""

    name: str
    parent: str | None
    offset: tuple[float, float, float]
    length: float
    r0: float
    r1: float
    angle: str | None        # the contract angle driving its joint, or None (fixed)
    axis: tuple[float, float, float] = (0.0, -1.0, 0.0)  # rest direction of the cone
    side: str = "c"
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the cone's base, from the joint


def avatar_segments(shape: BodyShape) -> list[AvatarSegment]:
    """The avatar's hierarchy from a BodyShape in metres (hip and shoulder widths after
    Winter 2009: 0.191 H and 0.259 H)."""
    H = shape.height
    hw, sw = 0.095 * H, 0.13 * H
    r = shape.radii
    # the foot is a shoe from the heel to the toe tip, its underside the sole (as the
    # tracker's model, body.foot_cone): at ankle 0 the sole is level, ankle_height below
    r0, r1 = r["foot"]
    heel_c = np.array([0.0, -shape.ankle_height + r0, -shape.heel])
    toe_c = np.array([0.0, -shape.ankle_height + r1, sole_length(shape) - shape.heel])
    foot_len = float(np.linalg.norm(toe_c - heel_c))
    foot_axis = tuple(float(v) for v in (toe_c - heel_c) / foot_len)
    foot_start = tuple(float(v) for v in heel_c)
    segs = [AvatarSegment("pelvis", None, (0, 0, 0), 0.0, 0, 0, None),
            AvatarSegment("trunk", "pelvis", (0, 0, 0), shape.trunk, *r["trunk"], None, (0, 1, 0)),
            AvatarSegment("head", "trunk", (0, shape.trunk + shape.neck + shape.head_radius, 0),
                          0.0, shape.head_radius, shape.head_radius, None, (0, 1, 0))]
    for s, x in (("l", 1.0), ("r", -1.0)):
        segs += [
            AvatarSegment(f"{s}_thigh", "pelvis", (x * hw, 0, 0), shape.thigh, *r["thigh"], f"{s}_hip", side=s),
            AvatarSegment(f"{s}_shank", f"{s}_thigh", (0, -shape.thigh, 0), shape.shank, *r["shank"], f"{s}_knee", side=s),
            AvatarSegment(f"{s}_foot", f"{s}_shank", (0, -shape.shank, 0), foot_len, *r["foot"],
                          f"{s}_ankle", foot_axis, side=s, start=foot_start),
            AvatarSegment(f"{s}_upper_arm", "trunk", (x * sw, shape.trunk - shape.shoulder_drop, 0),
                          shape.upper_arm, *r["upper_arm"], f"{s}_shoulder", side=s),
            AvatarSegment(f"{s}_forearm", f"{s}_upper_arm", (0, -shape.upper_arm, 0), shape.forearm,
                          *r["forearm"], f"{s}_elbow", side=s),
        ]
    return segs


@dataclass
class AvatarMotion:
    """Per-frame joint rotations (degrees about x) and root translation (m) of a walk."""

    times: np.ndarray          # (N,) seconds
    angles: np.ndarray         # (N, 10) degrees, gaps filled
    root: np.ndarray           # (N, 3) metres: x lateral (0), y up, z forward
    shape: BodyShape           # metres
    fps: float
    known: np.ndarray          # (N,) bool: frames with a tracked posture
    direction: int = 1         # the walking direction in the video


def _fill(a: np.ndarray) -> np.ndarray:
    """Hold the nearest known value over gaps (columns independently)."""
    a = a.copy()
    for j in range(a.shape[1]):
        ok = np.isfinite(a[:, j])
        if not ok.any():
            a[:, j] = 0.0
            continue
        idx = np.flatnonzero(ok)
        near = np.abs(np.arange(len(a))[:, None] - idx[None]).argmin(axis=1)
        a[:, j] = a[idx[near], j]
    return a


def motion_from_posture(path: str | Path, summary: str | Path | None = None) -> AvatarMotion:
    """Read posture.csv as avatar motion; body height, width scale and direction from
    ``summary`` (default: the summary.json beside it, when present)."""
    path = Path(path)
    if path.is_dir():
        path = path / "posture.csv"
    t: PostureTable = read_posture_csv(path)
    known = np.all(np.isfinite(t.angles), axis=1) & np.all(np.isfinite(t.xy), axis=1)
    if not known.any():
        raise MocapError(f"{path}: no frame with a complete posture")
    summ = Path(summary) if summary else path.parent / "summary.json"
    height_px, direction, width = None, None, 1.0
    if summ.is_file():
        try:
            s = json.loads(summ.read_text())
            height_px, direction = float(s.get("body_height_px", "nan")), int(s.get("direction", 0))
            width = float(s.get("body_width_scale", 1.0))
        except (ValueError, TypeError, json.JSONDecodeError):
            pass
    if not np.isfinite(width) or not 0.5 <= width <= 2.0:
        width = 1.0
    xy = t.xy[known]
    if not direction:
        direction = 1 if xy[-1, 0] >= xy[0, 0] else -1
    if not height_px or not np.isfinite(height_px):
        height_px = 3.0 * float(np.nanmedian(np.abs(np.diff(xy[:, 1]))) + 60.0)  # rough guess
    # the tracked body's width too (its cones as wide as the ones the tracker fitted)
    shape = BodyShape.from_height(AVATAR_HEIGHT, width=width)
    k = AVATAR_HEIGHT / height_px
    ang = _fill(np.where(known[:, None], t.angles, np.nan))
    p = _fill(np.where(known[:, None], t.xy, np.nan))
    x0 = p[0, 0]
    root = np.c_[np.zeros(len(p)), grounded_pelvis_height(ang, shape), direction * (p[:, 0] - x0) * k]
    fps = t.fps if np.isfinite(t.fps) else 25.0
    times = np.arange(len(t.frame)) / fps
    return AvatarMotion(times, ang, root, shape, fps, known, direction)


def grounded_pelvis_height(angles: np.ndarray, shape: BodyShape) -> np.ndarray:
    """(N,) height of the pelvis above the ground that puts the lowest sole point (heel
    or toe of either foot) on it, from the angles alone.

    The tracked pelvis height in pixels wanders by a few centimetres (the global search's
    grid, the silhouette's bottom row); in walking the pelvis rises and falls exactly as
    the legs below it and a foot on the floor dictate, so the avatar's stance foot stands
    on the ground instead of sinking into it or floating above it.
    """
    post = np.c_[np.zeros((len(angles), 2)), angles]
    k = forward_keypoints(post, shape, 1)                      # image axes, y down, metres
    low = np.max([foot_sole(k, shape, 1, s)[j][:, 1] for s in "lr" for j in (0, 1)], axis=0)
    return low


def joint_rotation_deg(m: AvatarMotion, seg: AvatarSegment) -> np.ndarray:
    """(N,) rotation about x of a segment's joint, degrees."""
    if seg.angle is None:
        return np.zeros(len(m.times))
    return JOINT_SIGN[seg.angle[2:]] * m.angles[:, ANGLE_IDX[seg.angle]]
