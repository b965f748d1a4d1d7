"""posture.csv and joints2d.csv (DESIGN.md §3): the contract tables.

``posture.csv``: ``frame,time_s,status,x,y,phase,<10 angles>,<10 angles>_vel``; unknown
values are empty fields.  ``joints2d.csv``: ``frame,<keypoint>_x,<keypoint>_y,...``.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MocapError
from ..pose import ANGLE_NAMES, KEYPOINT_NAMES
from .atomic import write_text

POSTURE_HEADER: tuple[str, ...] = (("frame", "time_s", "status", "x", "y", "phase")
                                   + ANGLE_NAMES + tuple(a + "_vel" for a in ANGLE_NAMES))
JOINTS_HEADER: tuple[str, ...] = ("frame",) + tuple(
    f"{k}_{c}" for k in KEYPOINT_NAMES for c in "xy")
STATUSES = ("init", "tracking", "lost", "gt")


@dataclass
class PostureTable:
    """The contents of a posture.csv: per frame, NaN where a value is unknown."""

    frame: np.ndarray      # (N,) int
    time_s: np.ndarray     # (N,)
    status: list           # N strings
    xy: np.ndarray         # (N, 2)
    phase: np.ndarray      # (N,)
    angles: np.ndarray     # (N, 10) degrees
    velocities: np.ndarray  # (N, 10) degrees / second

    @property
    def posture(self) -> np.ndarray:
        """(N, 12) postures ``(x, y, angles)``."""
        return np.hstack([self.xy, self.angles])

    @property
    def fps(self) -> float:
        dt = np.diff(self.time_s)
        dt = dt[np.isfinite(dt) & (dt > 0)]
        return float(1.0 / np.median(dt)) if dt.size else float("nan")


def _fmt(v: float, digits: int) -> str:
    # math.isfinite: np.isfinite's answer on a scalar at a tenth of its cost (every cell)
    return "" if not math.isfinite(v) else f"{v:.{digits}f}"


def write_posture_csv(path: str | Path, t: PostureTable) -> None:
    """Write a posture.csv atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(POSTURE_HEADER)
    for i in range(len(t.frame)):
        w.writerow([int(t.frame[i]), _fmt(t.time_s[i], 4), t.status[i],
                    _fmt(t.xy[i, 0], 2), _fmt(t.xy[i, 1], 2), _fmt(t.phase[i], 2)]
                   + [_fmt(v, 3) for v in t.angles[i]] + [_fmt(v, 2) for v in t.velocities[i]])
    write_text(path, buf.getvalue())


def _read_rows(path: Path, header: tuple[str, ...]) -> list[list[str]]:
    if not path.is_file():
        raise MocapError(f"{path}: no such file")
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except (UnicodeDecodeError, csv.Error):
        raise MocapError(f"{path}: not a CSV text file") from None
    if not rows or tuple(h.strip() for h in rows[0]) != header:
        raise MocapError(f"{path}: header does not match the contract ({header[0]},{header[1]},...)")
    body = [r for r in rows[1:] if r]
    if not body:
        raise MocapError(f"{path}: no rows")
    bad = [i + 2 for i, r in enumerate(body) if len(r) != len(header)]
    if bad:
        raise MocapError(f"{path}: line {bad[0]} has the wrong number of fields")
    return body


def _floats(rows: list[list[str]], cols: slice, path: Path) -> np.ndarray:
    try:
        return np.array([[float(v) if v.strip() else np.nan for v in r[cols]] for r in rows])
    except ValueError:
        raise MocapError(f"{path}: a value is not a number") from None


def _frames(col: np.ndarray, path: Path) -> np.ndarray:
    """A table's frame column as ints: every one present and whole (1e999 or 3.5 is no
    frame number)."""
    if not np.all(np.isfinite(col)) or np.any(col != np.round(col)):
        raise MocapError(f"{path}: frame numbers must be present and whole")
    return col.astype(int)


def read_posture_csv(path: str | Path) -> PostureTable:
    """Read a posture.csv (contract header required)."""
    path = Path(path)
    rows = _read_rows(path, POSTURE_HEADER)
    num = _floats(rows, slice(0, 2), path)
    vals = _floats(rows, slice(3, None), path)
    status = [r[2].strip() for r in rows]
    unknown = sorted(set(status) - set(STATUSES))
    if unknown:
        raise MocapError(f"{path}: unknown status '{unknown[0]}'")
    return PostureTable(_frames(num[:, 0], path), num[:, 1], status, vals[:, 0:2], vals[:, 2],
                        vals[:, 3:13], vals[:, 13:23])


def write_joints_csv(path: str | Path, frames: np.ndarray, kps: np.ndarray) -> None:
    """Write a joints2d.csv atomically: frames (N,), keypoints (N, 17, 2)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(JOINTS_HEADER)
    flat = kps.reshape(len(frames), -1)
    for f, row in zip(frames, flat):
        w.writerow([int(f)] + [_fmt(v, 2) for v in row])
    write_text(path, buf.getvalue())


def read_joints_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a joints2d.csv: frames (N,), keypoints (N, 17, 2) with NaN for unknown."""
    path = Path(path)
    rows = _read_rows(path, JOINTS_HEADER)
    v = _floats(rows, slice(0, None), path)
    return _frames(v[:, 0], path), v[:, 1:].reshape(len(rows), len(KEYPOINT_NAMES), 2)


def savgol_derivative(y: np.ndarray, window: int = 5) -> np.ndarray:
    """First derivative per sample of a Savitzky-Golay quadratic fit (odd ``window``).

    Inside, the least-squares slope over the window (a quadratic's slope at the centre
    equals the line's: ``sum(k y_k) / sum(k^2)``); in the first and last half windows,
    the slope of the quadratic fitted to the first or last ``window`` samples -- what
    ``scipy.signal.savgol_filter(y, window, 2, deriv=1)`` gives, without importing
    scipy.signal (0.4 s) at every track.
    """
    y = np.asarray(y, dtype=float)
    n, h = len(y), window // 2
    k = np.arange(-h, h + 1, dtype=float)
    out = np.empty(n)
    out[h:n - h] = np.convolve(y, k[::-1] / np.sum(k * k), mode="valid")
    t = np.arange(window, dtype=float)
    for seg, at, dst in ((y[:window], t[:h], slice(0, h)), (y[-window:], t[-h:], slice(n - h, n))):
        c2, c1, _ = np.polyfit(t, seg, 2)
        out[dst] = 2 * c2 * at + c1
    return out


def velocities(angles: np.ndarray, fps: float, window: int = 5,
               time_s: np.ndarray | None = None) -> np.ndarray:
    """Angular velocity (deg/s) as a smoothed central derivative.

    A Savitzky-Golay first derivative (quadratic, ``window`` frames) over runs of known
    values; frames next to a gap fall back to shorter differences, unknown stays NaN.
    With ``time_s`` (N,), the frames' own timestamps (a variable frame rate), the
    derivative per frame is divided by the same derivative of the time (the chain rule
    d angle / dt = (d angle / d frame) / (dt / d frame)) instead of multiplied by ``fps``;
    at a constant rate the two agree.
    """
    a = np.asarray(angles, dtype=float)
    t = None if time_s is None else np.asarray(time_s, dtype=float)
    out = np.full_like(a, np.nan)

    def d(v: np.ndarray) -> np.ndarray:
        return savgol_derivative(v, window) if len(v) >= window else np.gradient(v)

    for j in range(a.shape[1]):
        idx = np.flatnonzero(np.isfinite(a[:, j]))
        if idx.size < 2:
            continue
        for r in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            if len(r) < 2:
                continue
            if t is None:
                out[r, j] = d(a[r, j]) * fps
            else:
                # a clock that stands still: the fit's slope is 0 only to rounding
                # (1e-17 s, which NumPy 2.4.6's polyfit gives), so "moving" means a
                # millionth of a nominal frame interval or more
                dt = d(t[r])
                run = dt >= 1e-6 / fps
                out[r, j] = np.where(run, d(a[r, j]) / np.where(run, dt, 1.0), np.nan)
    return out


EVENTS_HEADER: tuple[str, ...] = ("frame", "time_s", "side", "event")
SD_HEADER: tuple[str, ...] = (("frame",) + tuple(a + "_sd" for a in ANGLE_NAMES)
                              + ("l_arm_ess", "r_arm_ess", "l_leg_ess", "r_leg_ess"))


def write_events_csv(path: str | Path, events, fps: float) -> None:
    """``gait_events.csv`` (DESIGN.md §3) from GaitEvent objects, atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EVENTS_HEADER)
    for e in events:
        w.writerow([int(e.frame), _fmt(e.seconds(fps), 4), e.side, e.event])
    write_text(path, buf.getvalue())


def read_events_csv(path: str | Path) -> list:
    """GaitEvent objects of a ``gait_events.csv`` (header checked)."""
    from ..motion.gait import GaitEvent

    p = Path(path)
    if p.is_file() and p.read_text().strip() == ",".join(EVENTS_HEADER):
        return []  # a walk too short for any event
    rows = _read_rows(p, EVENTS_HEADER)
    out = []
    for r in rows:
        if len(r) != 4 or r[2] not in ("l", "r") or r[3] not in ("foot_strike", "foot_off"):
            raise MocapError(f"{p}: bad row {r}")
        try:
            t = float(r[1])
            if not np.isfinite(t):
                raise ValueError
            out.append(GaitEvent(int(r[0]), r[2], r[3], t))
        except ValueError:
            raise MocapError(f"{p}: bad frame number or time {r[0]!r}, {r[1]!r}") from None
    return out


def write_sd_csv(path: str | Path, frames: np.ndarray, sd: np.ndarray, ess: np.ndarray) -> None:
    """``posture_sd.csv`` (DESIGN.md §3): (N, 10) angle spreads and (N, 4) limb ESS."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SD_HEADER)
    for i in range(len(frames)):
        w.writerow([int(frames[i])] + [_fmt(v, 3) for v in sd[i]] + [_fmt(v, 1) for v in ess[i]])
    write_text(path, buf.getvalue())


def read_sd_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a posture_sd.csv: frames (N,), angle spreads (N, 10), limb ESS (N, 4); NaN
    where a frame was not tracked."""
    path = Path(path)
    rows = _read_rows(path, SD_HEADER)
    v = _floats(rows, slice(0, None), path)
    return v[:, 0].astype(int), v[:, 1:11], v[:, 11:15]
