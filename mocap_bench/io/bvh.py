"""BVH export of a sagittal walk: a standard CMU-style hierarchy, offsets from a BodyShape.

The skeleton is y-up and faces +z (the BVH convention of the CMU database), left = +x.
Sagittal joint rotations are about x; a positive x rotation swings a segment backward,
so the channels are ``-hip, +knee, -ankle, -shoulder, -elbow`` (degrees).  The rest
pose stands straight with level feet, which makes every contract angle 0 at rest.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..body import FOOT_REST_AXIS, BodyShape
from ..pose import ANGLE_IDX
from .atomic import write_text

STYLES = {
    "snake": dict(hips="pelvis", upleg="{side}_thigh", leg="{side}_shin", foot="{side}_foot",
                  toe="{side}_toe", spine="torso", neck="neck", head="head",
                  arm="{side}_upper_arm", forearm="{side}_lower_arm", hand="{side}_hand",
                  prefix=""),   # IsaacGym / MuJoCo humanoids
    "cmu": dict(hips="Hips", upleg="{S}UpLeg", leg="{S}Leg", foot="{S}Foot", toe="{S}ToeBase",
                spine="Spine", neck="Neck", head="Head", arm="{S}Arm", forearm="{S}ForeArm",
                hand="{S}Hand", prefix=""),
    "mixamo": dict(hips="Hips", upleg="{S}UpLeg", leg="{S}Leg", foot="{S}Foot",
                   toe="{S}ToeBase", spine="Spine", neck="Neck", head="Head", arm="{S}Arm",
                   forearm="{S}ForeArm", hand="{S}Hand", prefix="mixamorig:"),
    "lafan": dict(hips="Hips", upleg="{S}UpLeg", leg="{S}Leg", foot="{S}Foot", toe="{S}Toe",
                  spine="Spine", neck="Neck", head="Head", arm="{S}Arm", forearm="{S}ForeArm",
                  hand="{S}Hand", prefix=""),
    "poser": dict(hips="hip", upleg="{s}Thigh", leg="{s}Shin", foot="{s}Foot", toe="{s}Toe",
                  spine="abdomen", neck="neck", head="head", arm="{s}Shldr",
                  forearm="{s}ForeArm", hand="{s}Hand", prefix=""),
}

_SIGN = {"hip": -1.0, "knee": 1.0, "ankle": -1.0, "shoulder": -1.0, "elbow": -1.0}


def bvh_text(angles: np.ndarray, root: np.ndarray, fps: float, shape: BodyShape,
             style: str = "cmu", units: float = 100.0) -> str:
    """BVH text for (N, 10) angles and an (N, 3) root (forward, up, lateral) in metres.

    ``shape`` is in metres; ``units`` scales metres to the file's unit (100: centimetres).
    NaN angles (joints a source does not cover) are written as 0.
    """
    st = STYLES[style]
    pre = st["prefix"]
    u = units
    hw = 0.095 * shape.height  # half hip width (Winter 2009: hip width 0.191 H)
    sw = 0.13 * shape.height   # half shoulder width (0.259 H)
    lines: list[str] = ["HIERARCHY"]
    order: list[tuple[str, str | None]] = []  # (joint, angle key or None)

    def name(key: str, side: str = "") -> str:
        return pre + st[key].format(S="Left" if side == "l" else "Right",
                                    s=side if side else "",
                                    side="left" if side == "l" else "right")

    def open_joint(kind: str, nm: str, off, depth: int, angle: str | None, root_=False):
        ind = "  " * depth
        lines.append(f"{ind}{kind} {nm}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}  OFFSET {off[0] * u:.4f} {off[1] * u:.4f} {off[2] * u:.4f}")
        ch = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if root_ \
            else "3 Zrotation Xrotation Yrotation"
        lines.append(f"{ind}  CHANNELS {ch}")
        order.append((nm, angle))

    def end_site(off, depth: int):
        ind = "  " * depth
        lines.extend([f"{ind}End Site", f"{ind}{{",
                      f"{ind}  OFFSET {off[0] * u:.4f} {off[1] * u:.4f} {off[2] * u:.4f}",
                      f"{ind}}}"])

    def close(depth: int):
        lines.append("  " * depth + "}")

    open_joint("ROOT", name("hips"), (0, 0, 0), 0, None, root_=True)
    for s, sx in (("l", 1.0), ("r", -1.0)):
        open_joint("JOINT", name("upleg", s), (sx * hw, 0, 0), 1, f"{s}_hip")
        open_joint("JOINT", name("leg", s), (0, -shape.thigh, 0), 2, f"{s}_knee")
        open_joint("JOINT", name("foot", s), (0, -shape.shank, 0), 3, f"{s}_ankle")
        open_joint("JOINT", name("toe", s), tuple(shape.foot * np.array(FOOT_REST_AXIS)), 4, None)
        end_site((0, 0, 0.02 * shape.height), 5)
        for d in (4, 3, 2, 1):
            close(d)
    open_joint("JOINT", name("spine"), (0, 0.5 * shape.trunk, 0), 1, None)
    open_joint("JOINT", name("neck"), (0, 0.5 * shape.trunk, 0), 2, None)
    open_joint("JOINT", name("head"), (0, shape.neck + shape.head_radius, 0), 3, None)
    end_site((0, shape.head_radius, 0), 4)
    close(3)
    for s, sx in (("l", 1.0), ("r", -1.0)):
        open_joint("JOINT", name("arm", s), (sx * sw, -shape.shoulder_drop, 0), 3, f"{s}_shoulder")
        open_joint("JOINT", name("forearm", s), (0, -shape.upper_arm, 0), 4, f"{s}_elbow")
        open_joint("JOINT", name("hand", s), (0, -shape.forearm, 0), 5, None)
        end_site((0, -0.05 * shape.height, 0), 6)
        for d in (5, 4, 3):
            close(d)
    close(2)
    close(1)
    close(0)
    n = len(angles)
    a = np.nan_to_num(np.asarray(angles, dtype=float))
    cols = [root[:, 2] * u, root[:, 1] * u, root[:, 0] * u, np.zeros(n), np.zeros(n), np.zeros(n)]
    for _, key in order[1:]:
        x = np.zeros(n) if key is None else _SIGN[key[2:]] * a[:, ANGLE_IDX[key]]
        cols.extend([np.zeros(n), x, np.zeros(n)])
    data = np.stack(cols, 1)
    buf = io.StringIO()
    np.savetxt(buf, data, fmt="%.4f")
    lines += ["MOTION", f"Frames: {n}", f"Frame Time: {1.0 / fps:.6f}"]
    return "\n".join(lines) + "\n" + buf.getvalue()


def write_bvh(path: str | Path, angles: np.ndarray, root: np.ndarray, fps: float,
              shape: BodyShape, style: str = "cmu") -> None:
    """Write a BVH file atomically (see :func:`bvh_text`)."""
    write_text(path, bvh_text(angles, root, fps, shape, style))
