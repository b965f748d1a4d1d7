"""Sagittal joint angles from 3D joint positions: shared by the C3D, DeepMimic and BVH readers.

Each 3D source gives joint centres in a lab frame.  We project every segment vector onto
the sagittal plane spanned by the walking direction ``f`` and the vertical ``u`` and take
its absolute angle from the downward vertical, positive ahead:
``abs = atan2(v . f, -v . u)`` -- the 3D counterpart of DESIGN.md §2's image formula.
The ten joint angles then follow the contract's clinical definitions.
"""

from __future__ import annotations

import numpy as np

from ..pose import ANGLE_IDX


def segment_angle(p0: np.ndarray, p1: np.ndarray, fwd: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Absolute sagittal angle (degrees) of segments p0 -> p1, each (N, 3)."""
    v = p1 - p0
    return np.degrees(np.arctan2(np.sum(v * fwd, -1), -np.sum(v * up, -1)))


def sole_angle(v: np.ndarray, fwd: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Absolute angle of a foot long axis (heel -> toe) vector: 90 when level."""
    return np.degrees(np.arctan2(np.sum(v * fwd, -1), -np.sum(v * up, -1)))


def angles_from_joints(j: dict, fwd: np.ndarray, up: np.ndarray,
                       foot_axis: dict | None = None) -> np.ndarray:
    """The (N, 10) contract angles from 3D joint centres.

    Parameters
    ----------
    j : dict of (N, 3) arrays
        Keys ``{side}_{hip,knee,ankle,toe,shoulder,elbow,wrist}`` for side in ``l``, ``r``;
        missing arm keys leave the arm angles NaN.
    fwd, up : (3,) or (N, 3) unit vectors
        Walking direction (horizontal) and vertical.
    foot_axis : dict, optional
        ``{side: (N, 3)}`` long axis of each foot (heel -> toe); by default ankle -> toe.
    """
    n = next(iter(j.values())).shape[0]
    out = np.full((n, 10), np.nan)
    for s in "lr":
        if all(f"{s}_{k}" in j for k in ("hip", "knee", "ankle")):
            th = segment_angle(j[f"{s}_hip"], j[f"{s}_knee"], fwd, up)
            sh = segment_angle(j[f"{s}_knee"], j[f"{s}_ankle"], fwd, up)
            out[:, ANGLE_IDX[f"{s}_hip"]] = th
            out[:, ANGLE_IDX[f"{s}_knee"]] = th - sh
            if foot_axis is not None and s in foot_axis:
                ft = sole_angle(foot_axis[s], fwd, up)
            elif f"{s}_toe" in j:
                ft = segment_angle(j[f"{s}_ankle"], j[f"{s}_toe"], fwd, up)
            else:
                ft = None
            if ft is not None:
                out[:, ANGLE_IDX[f"{s}_ankle"]] = ft - sh - 90.0
        if all(f"{s}_{k}" in j for k in ("shoulder", "elbow", "wrist")):
            ua = segment_angle(j[f"{s}_shoulder"], j[f"{s}_elbow"], fwd, up)
            fa = segment_angle(j[f"{s}_elbow"], j[f"{s}_wrist"], fwd, up)
            out[:, ANGLE_IDX[f"{s}_shoulder"]] = ua
            out[:, ANGLE_IDX[f"{s}_elbow"]] = fa - ua
    return (out + 180.0) % 360.0 - 180.0


def horizontal_unit(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    """``v`` with its vertical component removed, normalized (last axis)."""
    h = v - np.sum(v * up, -1, keepdims=True) * up
    nrm = np.linalg.norm(h, axis=-1, keepdims=True)
    return h / np.maximum(nrm, 1e-12)
