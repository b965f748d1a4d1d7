"""Gait events and gait phase from joint angles alone.

Foot strike is taken, after Zeni, Richards & Higginson (2008, Gait & Posture 27:710),
as the instant the foot is farthest ahead of the pelvis.  With the body model's segment
proportions the foot's forward offset from the pelvis is a pure function of the hip and
knee angles: ``thigh * sin(hip) + shank * sin(hip - knee)``; body size cancels.
"""

from __future__ import annotations

import numpy as np

from ..pose import ANGLE_IDX

ZENI_LAG = 0.027
"""Foot strike follows the ankle's most-forward instant by 2.7 % of the cycle: measured on
the shipped C3D against its own foot-strike events (30 ms at a 1.13 s stride, both sides;
``scripts/check_periods.py`` prints it)."""


def ankle_forward(angles: np.ndarray, side: str) -> np.ndarray:
    """Forward offset of the ankle from the hip, in leg lengths (Winter proportions)."""
    hip = np.radians(angles[:, ANGLE_IDX[f"{side}_hip"]])
    knee = np.radians(angles[:, ANGLE_IDX[f"{side}_knee"]])
    return 0.245 * np.sin(hip) + 0.246 * np.sin(hip - knee)


def find_peaks(f: np.ndarray, distance: int, prominence: float) -> np.ndarray:
    """Indices of local maxima of ``f`` (a plateau counts once, at its middle), the
    highest first kept when two are closer than ``distance``, then those at least
    ``prominence`` above the higher of their two bases -- the rules (and the order) of
    ``scipy.signal.find_peaks(f, distance=, prominence=)``, whose import costs 0.4 s.
    """
    f = np.asarray(f, dtype=float)
    n = len(f)
    peaks = []
    i = 1
    while i < n - 1:
        if f[i - 1] < f[i]:
            j = i
            while j + 1 < n - 1 and f[j + 1] == f[i]:
                j += 1
            if f[j + 1] < f[i]:
                peaks.append((i + j) // 2)
                i = j
        i += 1
    p = np.array(peaks, dtype=int)
    if len(p) > 1 and distance > 1:
        keep = np.ones(len(p), bool)
        for k in np.argsort(f[p])[::-1]:   # as scipy: ties go to the later peak
            if keep[k]:
                near = np.abs(p - p[k]) < distance
                near[k] = False
                keep &= ~near
        p = p[keep]
    out = []
    for q in p:
        left = f[:q][::-1]
        hi = np.flatnonzero(left > f[q])
        lmin = left[:hi[0]].min() if len(hi) else (left.min() if len(left) else f[q])
        right = f[q + 1:]
        hi = np.flatnonzero(right > f[q])
        rmin = right[:hi[0]].min() if len(hi) else (right.min() if len(right) else f[q])
        if f[q] - max(lmin, rmin) >= prominence:
            out.append(q)
    return np.array(out, dtype=int)


def refined_peaks(f: np.ndarray, distance: int) -> np.ndarray:
    """Local maxima of ``f`` at least ``distance`` samples apart and prominent (30 % of
    its range), at sub-sample positions by a parabola through each peak and its two
    neighbours.  Empty when ``f`` has a non-finite value."""
    if len(f) < 3 or not np.all(np.isfinite(f)):
        return np.array([])
    p = find_peaks(f, max(1, distance), 0.3 * (np.ptp(f) + 1e-12))
    p = p[(p > 0) & (p < len(f) - 1)]
    a, b, c = f[p - 1], f[p], f[p + 1]
    den = a - 2 * b + c
    ok = np.abs(den) > 1e-12
    return p + np.where(ok, 0.5 * (a - c) / np.where(ok, den, 1.0), 0.0)


def foot_strikes(angles: np.ndarray, fps: float, side: str = "l",
                 min_period_s: float = 0.6, lag: float = ZENI_LAG) -> np.ndarray:
    """Frame indices (float, sub-frame by parabolic fit) of foot strikes of one side.

    The ankle-most-forward instant plus ``lag`` cycles (:data:`ZENI_LAG`); pass
    ``lag=0`` for the raw Zeni instant.
    """
    out = refined_peaks(ankle_forward(angles, side), int(min_period_s * fps))
    period = np.median(np.diff(out)) if len(out) > 1 else 1.13 * fps
    return out + lag * period


def phase_from_strikes(n: int, strikes: np.ndarray, period_frames: float | None = None) -> np.ndarray:
    """Gait phase in [0, 100) per frame: 0 at each left foot strike, linear in between.

    Before the first and after the last strike the phase is extrapolated with the
    neighbouring cycle's period (or ``period_frames``).  NaN when no strike is known.
    """
    s = np.asarray(strikes, dtype=float)
    if s.size == 0:
        return np.full(n, np.nan)
    if s.size == 1:
        if period_frames is None:
            return np.full(n, np.nan)
        s = np.array([s[0], s[0] + period_frames])
    ext = np.concatenate([[s[0] - (s[1] - s[0]) * k for k in range(int(n / (s[1] - s[0])) + 2, 0, -1)],
                          s,
                          [s[-1] + (s[-1] - s[-2]) * k for k in range(1, int(n / (s[-1] - s[-2])) + 3)]])
    t = np.arange(n, dtype=float)
    k = np.searchsorted(ext, t, side="right") - 1
    return (100.0 * (t - ext[k]) / (ext[k + 1] - ext[k])) % 100.0
