"""DeepMimic motion-clip reader (JSON ``{"Loop": ..., "Frames": [[dt, root(3), quats...]]}``).

Frame layout of the humanoid3d character (44 numbers): dt, root position (3), then
quaternions (w, x, y, z) for root, chest, neck, right hip, right knee (1 angle),
right ankle, right shoulder, right elbow (1), left hip, left knee (1), left ankle,
left shoulder, left elbow (1).  The character is y-up, x-forward, z-right; 1-DoF joints
rotate about their local z.  Joint offsets are those of DeepMimic's
``data/characters/humanoid3d.txt``.  Forward kinematics gives 3D joint centres, which
:mod:`.sagittal` turns into the contract's angles; the foot long axis is the foot box's x.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import MocapError
from .sagittal import angles_from_joints, horizontal_unit
from .sequence import MotionSequence

# name: (parent, offset from parent joint in the parent frame, metres)
_SKELETON = {
    "chest": ("root", (0.0, 0.236151, 0.0)),
    "neck": ("chest", (0.0, 0.223894, 0.0)),
    "r_hip": ("root", (0.0, 0.0, 0.084887)),
    "r_knee": ("r_hip", (0.0, -0.421546, 0.0)),
    "r_ankle": ("r_knee", (0.0, -0.40987, 0.0)),
    "r_shoulder": ("chest", (-0.02405, 0.24350, 0.18311)),
    "r_elbow": ("r_shoulder", (0.0, -0.274788, 0.0)),
    "l_hip": ("root", (0.0, 0.0, -0.084887)),
    "l_knee": ("l_hip", (0.0, -0.421546, 0.0)),
    "l_ankle": ("l_knee", (0.0, -0.40987, 0.0)),
    "l_shoulder": ("chest", (-0.02405, 0.24350, -0.18311)),
    "l_elbow": ("l_shoulder", (0.0, -0.274788, 0.0)),
}
_WRIST = (0.0, -0.258947, 0.0)
_LAYOUT = [("root", 4), ("chest", 4), ("neck", 4), ("r_hip", 4), ("r_knee", 1),
           ("r_ankle", 4), ("r_shoulder", 4), ("r_elbow", 1), ("l_hip", 4), ("l_knee", 1),
           ("l_ankle", 4), ("l_shoulder", 4), ("l_elbow", 1)]
_N_VALUES = 4 + sum(n for _, n in _LAYOUT)


def _local_rotations(frames: np.ndarray) -> dict:
    rots = {}
    col = 4
    for name, n in _LAYOUT:
        v = frames[:, col:col + n]
        col += n
        if n == 4:
            q = v[:, [1, 2, 3, 0]]  # (w,x,y,z) -> scipy's (x,y,z,w)
            if np.any(np.linalg.norm(q, axis=1) < 1e-6):
                raise MocapError(f"joint {name} has a zero quaternion")
            rots[name] = Rotation.from_quat(q)
        else:
            rots[name] = Rotation.from_rotvec(np.c_[np.zeros((len(v), 2)), v[:, 0]])
    return rots


def read_deepmimic(path: str | Path) -> MotionSequence:
    """Read a DeepMimic humanoid3d clip (one looping walk cycle)."""
    path = Path(path)
    if not path.is_file():
        raise MocapError(f"{path}: no such file")
    try:
        doc = json.loads(path.read_text())
        frames = np.asarray(doc["Frames"], dtype=float)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, UnicodeDecodeError):
        raise MocapError(f"{path}: not a DeepMimic motion file (JSON with 'Frames')") from None
    if frames.ndim != 2 or frames.shape[1] != _N_VALUES:
        raise MocapError(f"{path}: expected {_N_VALUES} values per frame (humanoid3d), "
                         f"got {frames.shape[1] if frames.ndim == 2 else 'ragged rows'}")
    if not np.all(np.isfinite(frames)):
        raise MocapError(f"{path}: contains NaN or infinite values")
    dt = float(np.median(frames[:, 0]))
    if dt <= 0:
        raise MocapError(f"{path}: frame durations must be positive")
    rot = _local_rotations(frames)
    world_r = {"root": rot["root"]}
    world_p = {"root": frames[:, 1:4]}
    for name, (parent, off) in _SKELETON.items():
        world_p[name] = world_p[parent] + world_r[parent].apply(np.asarray(off))
        world_r[name] = world_r[parent] * rot[name]
    up = np.array([0.0, 1.0, 0.0])
    travel = world_p["root"][-1] - world_p["root"][0]
    if np.linalg.norm(travel - (travel @ up) * up) > 0.2:
        fwd = horizontal_unit(travel, up)
    else:  # in place: face the root's local +x
        fwd = horizontal_unit(world_r["root"].apply([1.0, 0.0, 0.0]).mean(0), up)
    joints = {k: world_p[k] for k in _SKELETON}
    for s in "lr":
        joints[f"{s}_wrist"] = world_p[f"{s}_elbow"] + world_r[f"{s}_elbow"].apply(np.asarray(_WRIST))
    foot = {s: world_r[f"{s}_ankle"].apply([1.0, 0.0, 0.0]) for s in "lr"}
    angles = angles_from_joints(joints, fwd, up, foot_axis=foot)
    right = np.cross(fwd, up)
    r = world_p["root"]
    root = np.stack([r @ fwd, r @ up, r @ right], 1)
    loop = str(doc.get("Loop", "")).lower() == "wrap"
    return MotionSequence(angles, 1.0 / dt, f"{path.name} (DeepMimic)", root=root, loop=loop)
