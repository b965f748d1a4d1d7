"""C3D reader: sagittal joint angles derived from Plug-in-Gait lower-body markers.

We do not trust the file's own model outputs: joint centres are estimated from the raw
markers and the angles follow DESIGN.md §2 (``scripts/c3d_vs_pig.py`` compares them with
the file's Plug-in-Gait angles).

* Hip-joint centre: Harrington et al. (2007, J. Biomech. 40:595) regression in the pelvis
  frame from the ASIS and PSIS markers: ``x = -0.24 PD - 9.9``, ``y = -0.30 PW - 10.9``,
  ``z = +-(0.33 PW + 7.3)`` mm (PD pelvis depth, PW inter-ASIS width).
* Knee and ankle centres: the lateral KNE / ANK markers (the medial offset of a joint
  centre is perpendicular to the sagittal plane, so it does not change a sagittal angle).
* Foot long axis: HEE -> TOE.
* Walking direction: the mean horizontal PSIS -> ASIS direction (a treadmill has no
  progression); vertical: the lab axis along which C7 is highest above the toes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MocapError
from .sagittal import angles_from_joints, horizontal_unit
from .sequence import MotionSequence


def _read(path: Path):
    try:
        import ezc3d
    except ImportError as e:  # pragma: no cover - dependency declared in pyproject
        raise MocapError("reading C3D needs the 'ezc3d' package") from e
    if not path.is_file():
        raise MocapError(f"{path}: no such file")
    try:
        return ezc3d.c3d(str(path))
    except Exception as e:  # ezc3d raises bare RuntimeError/IOError on corrupt data
        raise MocapError(f"{path}: not a readable C3D file ({e})") from None


def _points(c) -> tuple[dict, float, float]:
    par = c["parameters"]["POINT"]
    labels = [str(s).strip() for s in par["LABELS"]["value"]]
    rate = float(np.ravel(par["RATE"]["value"])[0])
    units = str(np.ravel(par["UNITS"]["value"])[0]).strip().lower() if "UNITS" in par else "mm"
    scale = 1.0 if units == "mm" else 1000.0 if units == "m" else 10.0 if units == "cm" else 1.0
    pts = c["data"]["points"][:3].transpose(2, 1, 0)  # (frames, points, 3)
    d = {}
    for i, name in enumerate(labels):
        p = pts[:, i].astype(float)
        p[np.all(p == 0, axis=1)] = np.nan  # Vicon writes gaps as zeros
        d[name.split(":")[-1]] = p
    return d, rate, scale


def _fill_gaps(x: np.ndarray, name: str, max_gap: int) -> np.ndarray:
    """Linearly interpolate NaN gaps of up to ``max_gap`` frames; longer gaps are an error."""
    bad = np.isnan(x[:, 0])
    if not bad.any():
        return x
    if bad.all():
        raise MocapError(f"marker {name} has no valid samples")
    idx = np.flatnonzero(bad)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    longest = max(len(r) for r in runs)
    if longest > max_gap:
        raise MocapError(f"marker {name} has a gap of {longest} frames (more than {max_gap})")
    good = np.flatnonzero(~bad)
    return np.stack([np.interp(np.arange(len(x)), good, x[good, k]) for k in range(3)], 1)


def hip_joint_centres(m: dict) -> tuple[np.ndarray, np.ndarray]:
    """Left and right hip-joint centres (N, 3) by Harrington et al. (2007)."""
    lasi, rasi, lpsi, rpsi = m["LASI"], m["RASI"], m["LPSI"], m["RPSI"]
    asis_mid = 0.5 * (lasi + rasi)
    psis_mid = 0.5 * (lpsi + rpsi)
    y_axis = lasi - rasi
    pw = np.linalg.norm(y_axis, axis=1, keepdims=True)
    y_axis /= pw
    x_axis = asis_mid - psis_mid
    x_axis -= np.sum(x_axis * y_axis, 1, keepdims=True) * y_axis
    pd = np.linalg.norm(x_axis, axis=1, keepdims=True)
    x_axis /= pd
    z_axis = np.cross(x_axis, y_axis)
    out = []
    for sign in (+1.0, -1.0):  # left is +y in this pelvis frame
        off = (-0.24 * pd - 9.9) * x_axis + (-0.30 * pw - 10.9) * z_axis \
            + sign * (0.33 * pw + 7.3) * y_axis
        out.append(asis_mid + off)
    return out[0], out[1]


def read_c3d(path: str | Path, max_gap: int = 10) -> MotionSequence:
    """Read a Plug-in-Gait C3D walk into a MotionSequence (legs only; arms NaN)."""
    path = Path(path)
    c = _read(path)
    m, rate, scale = _points(c)
    need = ["LASI", "RASI", "LPSI", "RPSI", "LKNE", "LANK", "LHEE", "LTOE",
            "RKNE", "RANK", "RHEE", "RTOE"]
    missing = [k for k in need if k not in m]
    if missing:
        raise MocapError(f"{path}: not a Plug-in-Gait lower-body C3D (missing {', '.join(missing)})")
    m = {k: _fill_gaps(m[k], k, max_gap) * scale for k in need + ["C7"] if k in m}  # mm
    top = m.get("C7", 0.5 * (m["LASI"] + m["RASI"]))
    height_axis = np.nanmean(top - 0.5 * (m["LTOE"] + m["RTOE"]), axis=0)
    up = np.zeros(3)
    k = int(np.argmax(np.abs(height_axis)))
    up[k] = np.sign(height_axis[k])
    fwd = horizontal_unit(np.mean(0.5 * (m["LASI"] + m["RASI"] - m["LPSI"] - m["RPSI"]), 0), up)
    lh, rh = hip_joint_centres(m)
    joints = {"l_hip": lh, "r_hip": rh}
    for s, S in (("l", "L"), ("r", "R")):
        joints[f"{s}_knee"] = m[f"{S}KNE"]
        joints[f"{s}_ankle"] = m[f"{S}ANK"]
    foot = {"l": m["LTOE"] - m["LHEE"], "r": m["RTOE"] - m["RHEE"]}
    angles = angles_from_joints(joints, fwd, up, foot_axis=foot)
    # root: pelvis centre, expressed as x forward, y up, z right (metres)
    pel = 0.5 * (lh + rh) / 1000.0
    right = np.cross(fwd, up)
    root = np.stack([pel @ fwd, pel @ up, pel @ right], 1)
    return MotionSequence(angles, rate, f"{path.name} (C3D markers)", root=root,
                          events=read_c3d_events(c))


def read_c3d_events(c) -> dict:
    """Foot-strike and foot-off times (seconds) per side from the C3D EVENT group."""
    ev = c["parameters"].get("EVENT", {})
    if "LABELS" not in ev or "TIMES" not in ev:
        return {}
    labels = [str(s).strip().lower().replace(" ", "_") for s in ev["LABELS"]["value"]]
    ctx = [str(s).strip().lower() for s in ev["CONTEXTS"]["value"]]
    times = np.asarray(ev["TIMES"]["value"], dtype=float)
    t = times[1] + 60.0 * times[0]
    out: dict = {}
    for lab, side, tt in zip(labels, ctx, t):
        key = f"{side[:1]}_{lab}"
        out.setdefault(key, []).append(tt)
    # express in seconds from the first frame
    first = float(np.ravel(c["header"]["points"]["first_frame"])[0]) if "header" in c else 0.0
    rate = float(np.ravel(c["parameters"]["POINT"]["RATE"]["value"])[0])
    return {k: np.sort(np.asarray(v)) - first / rate for k, v in out.items()}


def read_pig_angles(path: str | Path) -> np.ndarray:
    """The file's own Plug-in-Gait sagittal angles, (N, 10) with arms NaN.

    PiG hip flexion is measured from the (tilted) pelvis, knee flexion between femur and
    tibia, ankle dorsiflexion between tibia and foot with a static-trial offset.
    """
    c = _read(Path(path))
    par = c["parameters"]["POINT"]
    labels = [str(s).strip().split(":")[-1] for s in par["LABELS"]["value"]]
    pts = c["data"]["points"][:3].transpose(2, 1, 0)
    out = np.full((pts.shape[0], 10), np.nan)
    from ..pose import ANGLE_IDX
    for s, S in (("l", "L"), ("r", "R")):
        for j, lab in (("hip", "HipAngles"), ("knee", "KneeAngles"), ("ankle", "AnkleAngles")):
            if S + lab in labels:
                out[:, ANGLE_IDX[f"{s}_{j}"]] = pts[:, labels.index(S + lab), 0]
    return out
