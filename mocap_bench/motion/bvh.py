"""BVH reader: standard hierarchies, joints found by their common names.

Recognized naming styles (case-insensitive, namespace prefixes such as ``mixamorig:``
dropped): CMU (``LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, LeftArm, LeftForeArm,
LeftHand``), Mixamo (the same names with a namespace), LaFAN1 (``LeftUpLeg ... LeftToe``),
and Poser/DAZ-like (``lThigh, lShin, lFoot, lShldr, lForeArm, lHand``).  Forward
kinematics in the file's own channel order gives 3D joint centres; the vertical is the
axis along which the rest pose is tallest, the walking direction is the root's horizontal
travel (or, walking in place, the body's facing).  The ankle angle is measured relative
to the rest pose, whose foot (ankle -> toe joint) is taken as neutral.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import MocapError
from .sagittal import angles_from_joints, horizontal_unit, segment_angle
from .sequence import MotionSequence

ALIASES: dict[str, tuple[str, ...]] = {
    "hips": ("hips", "hip", "pelvis", "root"),
    "l_hip": ("leftupleg", "leftupperleg", "leftthigh", "lthigh", "lefthip", "l_hip"),
    "l_knee": ("leftleg", "leftlowerleg", "leftshin", "lshin", "leftknee", "l_knee"),
    "l_ankle": ("leftfoot", "leftankle", "lfoot", "l_ankle", "l_foot"),
    "l_toe": ("lefttoebase", "lefttoe", "lefttoes", "ltoe", "l_toe", "lefttoe_end"),
    "l_shoulder": ("leftarm", "leftupperarm", "lshldr", "l_shoulder"),
    "l_elbow": ("leftforearm", "leftlowerarm", "lforearm", "leftelbow", "l_elbow"),
    "l_wrist": ("lefthand", "leftwrist", "lhand", "l_wrist", "l_hand"),
}
for _k in list(ALIASES):
    if _k.startswith("l_"):
        ALIASES["r" + _k[1:]] = tuple(
            re.sub(r"^left", "right", a).replace("l_", "r_") if a.startswith(("left", "l_"))
            else "r" + a[1:] for a in ALIASES[_k])


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list = field(default_factory=list)
    end_site: np.ndarray | None = None


def _canonical(name: str) -> str:
    return name.split(":")[-1].split("|")[-1].strip().lower()


def _squash(name: str) -> str:
    return name.replace("_", "").replace("-", "").replace(" ", "").replace(".", "")


def _parse(text: str, path: Path) -> tuple[list[_Joint], np.ndarray, float]:
    tok = text.split()
    if not tok or tok[0].upper() != "HIERARCHY":
        raise MocapError(f"{path}: not a BVH file (no HIERARCHY header)")
    joints: list[_Joint] = []
    stack: list[int] = []
    i = 1
    pending_end = False
    try:
        while tok[i].upper() != "MOTION":
            t = tok[i].upper()
            if t in ("ROOT", "JOINT"):
                joints.append(_Joint(tok[i + 1], stack[-1] if stack else -1, np.zeros(3)))
                i += 2
            elif t == "END":
                pending_end = True
                i += 2
            elif t == "{":
                stack.append(-2 if pending_end else len(joints) - 1)
                i += 1
            elif t == "}":
                stack.pop()
                pending_end = False
                i += 1
            elif t == "OFFSET":
                off = np.array(tok[i + 1:i + 4], dtype=float)
                if stack and stack[-1] == -2:
                    joints[stack[-2]].end_site = off
                else:
                    joints[-1].offset = off
                i += 4
            elif t == "CHANNELS":
                n = int(tok[i + 1])
                joints[-1].channels = [c.lower() for c in tok[i + 2:i + 2 + n]]
                i += 2 + n
            else:
                raise MocapError(f"{path}: unexpected token '{tok[i]}' in the BVH hierarchy")
        if tok[i + 1].lower() != "frames:" or tok[i + 3].lower() != "frame":
            raise MocapError(f"{path}: malformed MOTION header")
        n_frames = int(tok[i + 2])
        frame_time = float(tok[i + 5])
        values = np.array(tok[i + 6:], dtype=float)
    except (IndexError, ValueError):
        raise MocapError(f"{path}: truncated or malformed BVH file") from None
    n_ch = sum(len(j.channels) for j in joints)
    if n_frames < 1 or n_ch == 0 or values.size != n_frames * n_ch:
        raise MocapError(f"{path}: BVH motion has {values.size} values, expected "
                         f"{n_frames} frames x {n_ch} channels")
    return joints, values.reshape(n_frames, n_ch), frame_time


def _forward(joints: list[_Joint], motion: np.ndarray) -> tuple[list[np.ndarray], list]:
    n = motion.shape[0]
    pos: list[np.ndarray] = []
    rot: list = []
    col = 0
    for j in joints:
        ch = j.channels
        vals = motion[:, col:col + len(ch)]
        col += len(ch)
        trans = np.tile(j.offset, (n, 1))
        rc = [(c[0], vals[:, k]) for k, c in enumerate(ch) if c.endswith("rotation")]
        for k, c in enumerate(ch):
            if c.endswith("position"):
                trans[:, "xyz".index(c[0])] = vals[:, k]
        if rc:
            local = Rotation.from_euler("".join(a.upper() for a, _ in rc),
                                        np.stack([v for _, v in rc], 1), degrees=True)
        else:
            local = Rotation.identity(n)
        if j.parent < 0:
            pos.append(trans)
            rot.append(local)
        else:
            pos.append(pos[j.parent] + rot[j.parent].apply(trans))
            rot.append(rot[j.parent] * local)
    return pos, rot


def read_bvh(path: str | Path) -> MotionSequence:
    """Read a BVH walk into a MotionSequence (angles per DESIGN.md §2)."""
    path = Path(path)
    if not path.is_file():
        raise MocapError(f"{path}: no such file")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise MocapError(f"{path}: not a text BVH file") from None
    joints, motion, frame_time = _parse(text, path)
    if frame_time <= 0:
        raise MocapError(f"{path}: frame time must be positive")
    if not np.all(np.isfinite(motion)):
        raise MocapError(f"{path}: motion contains NaN or infinite values")
    # matched without separators, so snake_case (IsaacGym/MuJoCo humanoids: left_thigh,
    # right_shin, left_upper_arm) and CamelCase (CMU: LeftUpLeg) names both resolve
    names = [_squash(_canonical(j.name)) for j in joints]
    found: dict[str, int] = {}
    for key, aliases in ALIASES.items():
        for a in aliases:
            if _squash(a) in names:
                found[key] = names.index(_squash(a))
                break
    legs = [f"{s}_{k}" for s in "lr" for k in ("hip", "knee", "ankle")]
    missing = [k for k in legs if k not in found]
    if missing:
        raise MocapError(f"{path}: no leg joints recognized for {', '.join(missing)} "
                         f"(joints: {', '.join(j.name for j in joints[:12])}...)")
    pos, rot = _forward(joints, motion)
    rest_pos, _ = _forward(joints, np.zeros((1, motion.shape[1])))

    def site(key: str, p: list) -> np.ndarray | None:
        if key in found:
            return p[found[key]]
        base = found.get(key.replace("toe", "ankle").replace("wrist", "elbow"))
        if base is not None and joints[base].end_site is not None:
            r = rot if p is pos else [Rotation.identity(1)] * len(joints)
            return p[base] + r[base].apply(joints[base].end_site)
        return None

    def collect(p: list) -> dict:
        d = {}
        for s in "lr":
            for k in ("hip", "knee", "ankle", "toe", "shoulder", "elbow", "wrist"):
                v = site(f"{s}_{k}", p)
                if v is not None:
                    d[f"{s}_{k}"] = v
        return d

    rest = collect(rest_pos)
    span = rest_pos[found.get("hips", 0)][0] - rest["l_ankle"][0]
    up = np.zeros(3)
    ax = int(np.argmax(np.abs(span)))
    up[ax] = np.sign(span[ax])
    j3 = collect(pos)
    root = pos[0]
    travel = root[-1] - root[0]
    leg = np.linalg.norm(rest["l_hip"][0] - rest["l_ankle"][0])
    if np.linalg.norm(travel - (travel @ up) * up) > 0.3 * leg:
        fwd = horizontal_unit(travel, up)
    else:  # facing: up x (right hip - left hip)
        fwd = horizontal_unit(np.cross(up, np.mean(j3["r_hip"] - j3["l_hip"], 0)), up)
    angles = angles_from_joints(j3, fwd, up)
    rest_fwd = horizontal_unit(np.cross(up, rest["r_hip"][0] - rest["l_hip"][0]), up)
    for s, col in (("l", 4), ("r", 9)):
        if f"{s}_toe" in rest:
            sh = segment_angle(rest[f"{s}_knee"], rest[f"{s}_ankle"], rest_fwd, up)
            ft = segment_angle(rest[f"{s}_ankle"], rest[f"{s}_toe"], rest_fwd, up)
            angles[:, col] -= float(ft[0] - sh[0] - 90.0)
    right = np.cross(fwd, up)
    scale = 1.0 / max(leg / 0.85, 1e-9)  # express the root in metres of a 0.85 m leg
    root_m = np.stack([root @ fwd, root @ up, root @ right], 1) * scale
    return MotionSequence(angles, 1.0 / frame_time, f"{path.name} (BVH)", root=root_m)
