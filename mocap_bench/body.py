"""The articulated body model: shape from height, forward/inverse kinematics, projection.

The paper models the body as truncated cones (trunk, limbs, feet) plus a sphere head
(paper §1, Fig. 3), with sagittal joint rotations only.  Walking parallel to the image
plane, the camera sees the model orthographically in profile, so forward kinematics is a
chain of 2D rotations in image space:

* trunk upright: ``neck = pelvis + (0, -L_trunk)``, head above the neck -- or, for a
  walker who leans (``BodyShape.lean``, degrees, + forward in the walking direction),
  the trunk, neck and head turned about the pelvis by that angle, the arms hanging
  from the moved shoulders at their own absolute angles (the contract has no trunk
  angle: the lean moves points, never the ten angles);
* a segment at absolute angle ``a`` (from the downward vertical, positive ahead in the
  walking direction ``dir``, DESIGN.md §2) points along ``(dir * sin a, cos a)`` in image
  coordinates (y down);
* absolute angles from the joint angles: ``thigh = hip``, ``shank = hip - knee``,
  ``sole = ankle + shank + 90`` (the clinical ankle, DESIGN.md §2: the sole, heel -> toe,
  is perpendicular to the shank at ankle 0), ``upperarm = shoulder``,
  ``forearm = shoulder + elbow``;
* the anatomical foot: the ankle joint sits ``ankle_height`` above the sole and
  ``heel`` ahead of the heel's back, the toe tip on the sole line ``0.110 H`` ahead of the
  ankle, so the ankle -> toe line points :data:`FOOT_TILT_DEG` (19.5 deg) below the sole.

Segment lengths and radii are fixed fractions of the body height ``H`` taken from the
anthropometric table of Winter (2009), *Biomechanics and Motor Control of Human Movement*,
4th ed., Fig. 4.1 (segment lengths as fractions of height): hip-joint height 0.530 H,
knee 0.285 H, ankle 0.039 H, shoulder 0.818 H, chin 0.870 H, upper arm 0.186 H,
forearm 0.146 H, hand 0.108 H, foot length 0.152 H.  Radii (half the visible profile
width) are rounded from the same source's widths and Drillis & Contini (1966) depths.

Everything is vectorized over a leading axis of postures: (N, 12) in, (N, 17, 2) out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .pose import IDX, KP, KEYPOINT_NAMES

# Winter (2009) Fig. 4.1 and the choices documented above, as fractions of height.
_FRACTIONS = {
    "trunk": 0.840 - 0.530,     # pelvis (hip-joint centre) to neck (top of trunk)
    "shoulder_drop": 0.030,     # shoulder joint below the neck point
    "neck": 0.030,              # neck point to the bottom of the head sphere
    "head_radius": 0.065,       # chin 0.870 H, top of head 1.0 H
    "thigh": 0.530 - 0.285,
    "shank": 0.285 - 0.039,
    "foot": float(np.hypot(0.110, 0.039)),  # ankle joint centre to the toe tip
    "ankle_height": 0.039,      # ankle joint centre above the sole
    "heel": 0.152 - 0.110,      # back of the heel behind the ankle, along the sole
    "upper_arm": 0.186,
    "forearm": 0.146 + 0.5 * 0.108,  # the wrist keypoint sits at the middle of the hand
}

_RADII = {  # (proximal, distal) half widths seen in profile, fractions of height
    "trunk": (0.075, 0.080),
    "upper_arm": (0.032, 0.025),
    "forearm": (0.024, 0.017),
    "thigh": (0.055, 0.036),
    "shank": (0.036, 0.024),
    "foot": (0.026, 0.018),     # the shoe, heel to toe tip (body.foot_cone)
}

FOOT_TILT_DEG = float(np.degrees(np.arctan2(0.039, 0.110)))
"""How far the ankle -> toe line points below the sole (heel -> toe), degrees."""
_TILT_COS = float(np.cos(np.radians(FOOT_TILT_DEG)))
_TILT_SIN = float(np.sin(np.radians(FOOT_TILT_DEG)))
FOOT_REST_AXIS = (0.0, -_TILT_SIN, _TILT_COS)
"""Rest direction of the 3D foot, ankle -> toe, in the y-up z-forward avatar/BVH frame:
ahead and :data:`FOOT_TILT_DEG` down, so that at ankle 0 the sole is level."""


@dataclass(frozen=True)
class BodyShape:
    """Segment lengths and radii of one body, in pixels.

    Parameters
    ----------
    height : float
        Standing body height in pixels (sole to top of head).
    scales : dict
        Optional per-segment multipliers of the Winter proportions (1.0 = average body);
        the synthetic walker uses them to randomize proportions, the tracker keeps 1.0.
    """

    height: float
    trunk: float
    shoulder_drop: float
    neck: float
    head_radius: float
    thigh: float
    shank: float
    foot: float
    ankle_height: float
    heel: float
    upper_arm: float
    forearm: float
    radii: dict
    lean: float = 0.0

    # ``lean``: the trunk's angle from the upward vertical in degrees, + with the neck
    # ahead of the pelvis in the walking direction.  Real walkers are seldom upright
    # (the shipped clip's walker leans ~8 deg back by MediaPipe's shoulders and hips,
    # treadmill subjects a few degrees forward); with an upright model her shoulders
    # and head are off by sin(lean) of the trunk's length, and the arms and the body's
    # fit pay for it.  It moves the neck, head and shoulders (:func:`lean_shift`).

    @classmethod
    def from_height(cls, height: float, scales: dict | None = None, width: float = 1.0
                    ) -> "BodyShape":
        """Anthropometric body of the given height (Winter 2009), optionally rescaled:
        ``scales`` per segment, ``width`` on every radius (a wider or thinner build)."""
        if not np.isfinite(height) or height <= 0:
            raise ValueError(f"body height must be positive, got {height}")
        s = scales or {}
        lengths = {k: v * height * s.get(k, 1.0) for k, v in _FRACTIONS.items()}
        radii = {k: (r0 * height * width * s.get(k + "_r", 1.0),
                     r1 * height * width * s.get(k + "_r", 1.0))
                 for k, (r0, r1) in _RADII.items()}
        return cls(height=float(height), radii=radii, **lengths)

    def scaled(self, factor: float) -> "BodyShape":
        """The same body, every length multiplied by ``factor`` (e.g. a working scale)."""
        lengths = {k: getattr(self, k) * factor for k in _FRACTIONS}
        radii = {k: (a * factor, b * factor) for k, (a, b) in self.radii.items()}
        return replace(self, height=self.height * factor, radii=radii, **lengths)

    def leaning(self, lean: float) -> "BodyShape":
        """The same body with its trunk at ``lean`` degrees (see the field)."""
        return replace(self, lean=float(lean))

    @property
    def hip_height(self) -> float:
        """Height of the hip-joint centre above the sole when standing straight."""
        return self.thigh + self.shank + self.ankle_height


# Segments drawn for the model: name, proximal keypoint, distal keypoint, radius key.
SEGMENTS: tuple[tuple[str, str, str, str], ...] = (
    ("trunk", "pelvis", "neck", "trunk"),
    ("l_upper_arm", "l_shoulder", "l_elbow", "upper_arm"),
    ("l_forearm", "l_elbow", "l_wrist", "forearm"),
    ("r_upper_arm", "r_shoulder", "r_elbow", "upper_arm"),
    ("r_forearm", "r_elbow", "r_wrist", "forearm"),
    ("l_thigh", "l_hip", "l_knee", "thigh"),
    ("l_shank", "l_knee", "l_ankle", "shank"),
    ("l_foot", "l_ankle", "l_toe", "foot"),
    ("r_thigh", "r_hip", "r_knee", "thigh"),
    ("r_shank", "r_knee", "r_ankle", "shank"),
    ("r_foot", "r_ankle", "r_toe", "foot"),
)
SEGMENT_NAMES = tuple(s[0] for s in SEGMENTS)


def direction_vectors(abs_deg: np.ndarray, direction: int) -> np.ndarray:
    """Unit image vectors of segments at absolute angles (DESIGN.md §2).

    ``abs = atan2(dir * dx, dy)`` inverted: ``(dx, dy) = (dir * sin a, cos a)``.
    (...,) degrees in, (..., 2) out.
    """
    a = np.radians(abs_deg)
    return np.stack([direction * np.sin(a), np.cos(a)], axis=-1)


def absolute_angles(vec: np.ndarray, direction: int) -> np.ndarray:
    """Absolute segment angle in degrees of image vectors (..., 2): ``atan2(dir dx, dy)``."""
    return np.degrees(np.arctan2(direction * vec[..., 0], vec[..., 1]))


def wrap180(a: np.ndarray) -> np.ndarray:
    """Wrap angles in degrees to [-180, 180)."""
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def _fk_matrices() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The linear parts of the kinematics (DESIGN.md §2).

    ``MIX`` (10, 10): contract angles -> absolute segment angles, per side [upper arm,
    forearm, thigh, shank, foot] = [sh, sh + el, hip, hip - kn, an + hip - kn] (+90 deg
    on the sole, minus :data:`FOOT_TILT_DEG` for the ankle -> toe line: ``OFF``);
    ``CHAIN`` (10, 17): which segment vectors add up to each
    keypoint (elbow = shoulder + upper arm, ..., toe = hip + thigh + shank + foot).
    """
    mix = np.zeros((10, 10))
    off = np.zeros(10)
    chain = np.zeros((10, len(KEYPOINT_NAMES)))
    for k, side in enumerate("lr"):
        sh, el, hip, kn, an = (5 * k + j for j in range(5))
        ua, fa, th, shk, ft = (5 * k + j for j in range(5))
        mix[sh, ua] = 1
        mix[sh, fa] = mix[el, fa] = 1
        mix[hip, th] = 1
        mix[hip, shk], mix[kn, shk] = 1, -1
        mix[an, ft], mix[hip, ft], mix[kn, ft] = 1, 1, -1
        off[ft] = 90.0 - FOOT_TILT_DEG
        for kp, segs in ((f"{side}_elbow", (ua,)), (f"{side}_wrist", (ua, fa)),
                         (f"{side}_knee", (th,)), (f"{side}_ankle", (th, shk)),
                         (f"{side}_toe", (th, shk, ft))):
            chain[list(segs), KP[kp]] = 1
    return np.radians(mix), np.radians(off), chain


_MIX, _OFF, _CHAIN = _fk_matrices()
_ARM_KPS = [KP[f"{s}_{n}"] for s in "lr" for n in ("shoulder", "elbow", "wrist")]


def segment_angles(posture: np.ndarray, segments: list[int] | None = None) -> np.ndarray:
    """Absolute angles from the downward vertical (radians) of the segments each joint
    angle drives: (N, 12) postures -> (N, S).

    Segment ``i`` is the one angle ``i`` (contract order) turns -- upper arm, forearm,
    thigh, shank, foot per side -- so a limb's segments are its angles' indices
    (``[ANGLE_IDX[n] for n in LIMBS[limb]]``); ``None``: all ten.
    """
    q = np.atleast_2d(np.asarray(posture, dtype=float))[:, 2:]
    if segments is None:
        return q @ _MIX + _OFF
    return q @ _MIX[:, segments] + _OFF[segments]


_LENS: dict = {}


def _limb_lengths(shape: "BodyShape") -> np.ndarray:
    """(10,) segment lengths in angle order, both sides (cached per body: asked per call
    of :func:`forward_keypoints`)."""
    key = (shape.upper_arm, shape.forearm, shape.thigh, shape.shank, shape.foot)
    hit = _LENS.get(key)
    if hit is None:
        if len(_LENS) > 256:
            _LENS.clear()
        hit = _LENS[key] = np.tile(np.array(key, float), 2)
        hit.flags.writeable = False
    return hit


def forward_keypoints(posture: np.ndarray, shape: BodyShape, direction: int) -> np.ndarray:
    """The 17 keypoints of postures: (N, 12) -> (N, 17, 2) pixels.

    Parameters
    ----------
    posture : (N, 12) array
        ``x, y`` of the pelvis in pixels, then the ten angles in degrees (contract order).
    shape : BodyShape
        Segment lengths in pixels.
    direction : int
        +1 walking toward +x in the image, -1 toward -x.

    Linear algebra around one sin/cos: the absolute segment angles are a fixed linear
    mix of the joint angles, and every keypoint is the pelvis (or the shoulder) plus a
    fixed sum of segment vectors, so both sides of all N postures take two small
    matrix products.
    """
    p = np.atleast_2d(np.asarray(posture, dtype=float))
    ab = segment_angles(p)                                     # (N, 10) radians
    lens = _limb_lengths(shape)
    out = np.empty((len(p), len(KEYPOINT_NAMES), 2))
    out[..., 0] = p[:, :1] + (direction * np.sin(ab) * lens) @ _CHAIN
    out[..., 1] = p[:, 1:2] + (np.cos(ab) * lens) @ _CHAIN
    out[:, _ARM_KPS, 1] += shape.shoulder_drop - shape.trunk
    out[:, KP["neck"], 1] -= shape.trunk
    out[:, KP["head"], 1] -= shape.trunk + shape.neck + shape.head_radius
    if shape.lean:
        out = apply_lean(out, shape, shape.lean, direction)
    return out


def trunk_axis(lean: np.ndarray | float, direction: int) -> np.ndarray:
    """The trunk's unit axis, pelvis -> neck, in image pixels (y down) for a trunk at
    ``lean`` degrees (scalar or (N,)): ``(dir sin lean, -cos lean)``, (..., 2); upright
    ``(0, -1)``."""
    a = np.radians(np.asarray(lean, dtype=float))[..., None]
    return np.concatenate([direction * np.sin(a), -np.cos(a)], -1)


def lean_shift(shape: BodyShape, lean: np.ndarray | float, direction: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far a trunk at ``lean`` degrees (scalar or (N,)) moves the shoulders, the
    neck and the head from where an upright trunk puts them: three (..., 2) pixel
    offsets.  A point ``d`` above the pelvis on the trunk's axis goes from ``(0, -d)``
    to ``d`` times :func:`trunk_axis`."""
    u = trunk_axis(lean, direction) + np.array([0.0, 1.0])   # per unit of d
    d_sh = shape.trunk - shape.shoulder_drop
    d_hd = shape.trunk + shape.neck + shape.head_radius
    return d_sh * u, shape.trunk * u, d_hd * u


def apply_lean(kps: np.ndarray, shape: BodyShape, lean: np.ndarray | float, direction: int
               ) -> np.ndarray:
    """Keypoints (N, 17, 2) of an upright trunk moved to a trunk at ``lean`` degrees
    (scalar, or (N,) per frame as the renderer draws a trunk that pitches with the
    step): the arms' keypoints by the shoulders' shift, the neck and head by theirs."""
    out = np.array(kps, dtype=float, copy=True)
    sh, nk, hd = lean_shift(shape, lean, direction)
    # one lean for all: (2,) offsets broadcast as they are (the same sums, fewer calls)
    out[:, _ARM_KPS] += sh if sh.ndim == 1 else sh[:, None, :]
    out[:, KP["neck"]] += nk
    out[:, KP["head"]] += hd
    return out


def keypoints_to_posture(kps: np.ndarray, direction: int) -> np.ndarray:
    """Inverse kinematics: (N, 17, 2) keypoints -> (N, 12) postures (DESIGN.md §2).

    Only directions are used, so any body size works; ``(x, y)`` is the pelvis keypoint.
    """
    k = np.asarray(kps, dtype=float)
    if k.ndim == 2:
        k = k[None]
    out = np.empty((k.shape[0], 12))
    out[:, :2] = k[:, KP["pelvis"]]

    def seg(a: str, b: str) -> np.ndarray:
        return absolute_angles(k[:, KP[b]] - k[:, KP[a]], direction)

    for side in "lr":
        ua = seg(f"{side}_shoulder", f"{side}_elbow")
        fa = seg(f"{side}_elbow", f"{side}_wrist")
        th = seg(f"{side}_hip", f"{side}_knee")
        sh = seg(f"{side}_knee", f"{side}_ankle")
        ft = seg(f"{side}_ankle", f"{side}_toe")
        out[:, IDX[f"{side}_shoulder"]] = ua
        out[:, IDX[f"{side}_elbow"]] = wrap180(fa - ua)
        out[:, IDX[f"{side}_hip"]] = th
        out[:, IDX[f"{side}_knee"]] = wrap180(th - sh)
        out[:, IDX[f"{side}_ankle"]] = wrap180(ft + FOOT_TILT_DEG - sh - 90.0)
    return out


def sole_frame(ankle: np.ndarray, toe: np.ndarray, direction: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of a foot's sole, (..., 2) each: ``u`` heel -> toe and ``up`` its
    normal toward the ankle (image y down).

    The sole is the ankle -> toe line turned :data:`FOOT_TILT_DEG` up (DESIGN.md §2:
    the toe tip is on the sole, the ankle joint above it).
    """
    v = np.asarray(toe) - np.asarray(ankle)
    n = np.hypot(v[..., 0], v[..., 1])
    # the ankle -> toe direction turned by the tilt: direction_vectors(absolute_angles(v)
    # + FOOT_TILT_DEG) without the arctan2 and its inverse (the PEF asks this of every
    # particle's feet); a zero vector points straight down, as atan2(0, 0) = 0 does
    if np.all(n > 0):   # the usual case: no foot of zero length
        cx, cy = v[..., 0] / n, v[..., 1] / n
    else:
        safe = np.where(n > 0, n, 1.0)
        cx = np.where(n > 0, v[..., 0] / safe, 0.0)
        cy = np.where(n > 0, v[..., 1] / safe, 1.0)
    u = np.empty(v.shape, np.result_type(v, np.float32))
    u[..., 0] = cx * _TILT_COS + direction * cy * _TILT_SIN
    u[..., 1] = cy * _TILT_COS - direction * cx * _TILT_SIN
    up = np.empty_like(u)
    up[..., 0] = direction * u[..., 1]
    up[..., 1] = -direction * u[..., 0]
    return u, up


def sole_length(shape: BodyShape) -> float:
    """Heel to toe tip along the sole (0.152 H for the average body)."""
    return shape.heel + float(np.sqrt(max(shape.foot ** 2 - shape.ankle_height ** 2, 0.0)))


def foot_sole(kps: np.ndarray, shape: BodyShape, direction: int, side: str
              ) -> tuple[np.ndarray, np.ndarray]:
    """Heel and toe of one foot on its sole line, (N, 2) each, from keypoints (N, 17, 2):
    the points that touch the ground in stance (heel strike, foot flat, push-off)."""
    k = np.asarray(kps, dtype=float)
    ank, toe = k[..., KP[f"{side}_ankle"], :], k[..., KP[f"{side}_toe"], :]
    u, _ = sole_frame(ank, toe, direction)
    return toe - sole_length(shape) * u, toe


def foot_cone(ankle: np.ndarray, toe: np.ndarray, shape: BodyShape, direction: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Proximal and distal centres of the foot's cone, (..., 2) each.

    The model's foot is a shoe: a cone from the heel to the toe tip whose underside is
    the sole, so its centres sit the cone's radii above the heel and the toe.  It turns
    with the ankle like the ankle -> toe line but starts behind the ankle joint.
    """
    u, up = sole_frame(ankle, toe, direction)
    r0, r1 = shape.radii["foot"]
    return toe - sole_length(shape) * u + r0 * up, toe + r1 * up


_FOOT_SEGS = [i for i, s in enumerate(SEGMENTS) if s[3] == "foot"]
_IS_FOOT = np.isin(np.arange(len(SEGMENTS)), _FOOT_SEGS)
_SEG_P0 = np.array([KP[a] for _, a, _, _ in SEGMENTS])
_SEG_P1 = np.array([KP[b] for _, _, b, _ in SEGMENTS])


def cone_ends(kps: np.ndarray, shape: BodyShape, direction: int,
              segments: np.ndarray | list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Proximal and distal centres (..., S, 2) of the model's cones (``SEGMENTS`` order,
    or the listed indices): keypoint to keypoint, except the feet (:func:`foot_cone`)."""
    idx = np.arange(len(SEGMENTS)) if segments is None else np.asarray(segments, int)
    p0 = kps[..., _SEG_P0[idx], :].copy()
    p1 = kps[..., _SEG_P1[idx], :].copy()
    feet = np.flatnonzero(_IS_FOOT[idx])
    if len(feet):   # both feet at once
        a, b = foot_cone(p0[..., feet, :], p1[..., feet, :], shape, direction)
        p0[..., feet, :], p1[..., feet, :] = a, b
    return p0, p1


def near_side(direction: int) -> str:
    """Side facing the camera: walking toward +x the right side is near (DESIGN.md §2)."""
    return "r" if direction > 0 else "l"


def depth_order(direction: int) -> tuple[str, ...]:
    """Segment names from farthest to nearest, for painter's-algorithm drawing.

    Far arm, far leg, trunk (with head), near leg, near arm: the far limbs are hidden by
    the trunk and by the near limbs, as the paper's self-occlusion handling requires.
    """
    near = near_side(direction)
    far = "l" if near == "r" else "r"
    return (f"{far}_upper_arm", f"{far}_forearm", f"{far}_thigh", f"{far}_shank",
            f"{far}_foot", "trunk", "head", f"{near}_thigh", f"{near}_shank",
            f"{near}_foot", f"{near}_upper_arm", f"{near}_forearm")


@dataclass(frozen=True)
class Projection:
    """The model's outline in the image for N postures.

    quads : (N, S, 4, 2) corners of each truncated-cone segment (order of ``SEGMENTS``),
        counter-clockwise-consistent: proximal-left, distal-left, distal-right, proximal-right.
    ends : (N, S, 2, 2) proximal and distal centres; radii : (S, 2) proximal/distal radii.
    head_center : (N, 2); head_radius : float.
    """

    quads: np.ndarray
    ends: np.ndarray
    radii: np.ndarray
    head_center: np.ndarray
    head_radius: float


def project(posture: np.ndarray, shape: BodyShape, direction: int) -> Projection:
    """Project every segment of N postures to image quads and the head to a disc."""
    kps = forward_keypoints(posture, shape, direction)
    p0, p1 = cone_ends(kps, shape, direction)
    radii = np.array([shape.radii[r] for *_, r in SEGMENTS])
    axis = p1 - p0
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    u = axis / np.maximum(length, 1e-9)
    nrm = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    r0 = radii[None, :, 0, None]
    r1 = radii[None, :, 1, None]
    quads = np.stack([p0 + nrm * r0, p1 + nrm * r1, p1 - nrm * r1, p0 - nrm * r0], axis=2)
    return Projection(quads=quads, ends=np.stack([p0, p1], axis=2), radii=radii,
                      head_center=kps[:, KP["head"]], head_radius=shape.head_radius)
