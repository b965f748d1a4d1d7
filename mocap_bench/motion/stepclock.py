"""The walker's own step clock: how many steps she has taken by each instant, exactly.

A synthetic walk's true cadence is known where it was made, not in what it renders.
The rendered angles are the source motion resampled to the video's frame rate, and
strikes found again in them (Zeni on the true angles, at sub-frame instants) carry the
detector's error: on a 77-frame walk at 30 fps of the looped DeepMimic clip, the
left and right strides so found were 38.8 and 38.0 frames where the clip's cycles are
one length, and the cadence of the two strides in the tracked span sat 1.3 % from the
clip's own.  Against a 2 % bar that is most of the margin, so the truth's cadence is
taken where the motion was built:

* a looped one-cycle clip (:func:`~.variation.loop_cycles`) knows when each of its
  cycles begins (its events ``cycle_start``, seconds): two steps a cycle;
* a recording with annotated foot strikes of both feet (the C3D's ``l_foot_strike`` and
  ``r_foot_strike``, at its own 100 Hz) counts one step at each strike.

Between these knots the count is linear in time (a cycle's frames are spread evenly
over its duration in :func:`~.variation.loop_cycles`; a recording's steps are taken
so).  The cadence over a span is the steps taken in it over its length.  These are pure
functions on the knots.
"""

from __future__ import annotations

import numpy as np


def step_clock(events: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """Knots ``(time_s, steps)`` of a motion's step count, from its events (seconds):
    ``cycle_start`` (two steps a cycle), else both feet's strikes (one step each, in
    time order, which must alternate between the feet); None when neither is there
    (fewer than two knots, or strikes that do not alternate)."""
    cs = np.asarray(events.get("cycle_start", []), float)
    if cs.size >= 2:
        return cs, 2.0 * np.arange(cs.size, dtype=float)
    lt = np.asarray(events.get("l_foot_strike", []), float)
    rt = np.asarray(events.get("r_foot_strike", []), float)
    if not (lt.size and rt.size):
        return None
    t = np.concatenate([lt, rt])
    side = np.concatenate([np.zeros(lt.size), np.ones(rt.size)])
    k = np.argsort(t, kind="stable")
    t, side = t[k], side[k]
    if np.any(side[1:] == side[:-1]) or np.any(np.diff(t) <= 0):
        return None
    return t, np.arange(t.size, dtype=float)


def shifted(clock: tuple[np.ndarray, np.ndarray] | None, t0: float
            ) -> tuple[np.ndarray, np.ndarray] | None:
    """The clock with its time origin moved to ``t0`` (a walk cut from the motion at
    ``t0`` seconds)."""
    if clock is None:
        return None
    return clock[0] - t0, clock[1]


MIN_SPAN_S = 1.0
""":func:`cadence_over` needs at least this much of the span within the clock's knots."""


def cadence_over(clock: tuple[np.ndarray, np.ndarray], lo: float, hi: float) -> float | None:
    """Steps per minute over ``[lo, hi]`` seconds: the steps the clock counts between
    them over their time, on the part of the span within its knots (a recording's first
    annotated strike may come after the walk's first frame: no extrapolation); None
    when that part is shorter than :data:`MIN_SPAN_S`."""
    t, n = (np.asarray(v, float) for v in clock)
    if t.size < 2:
        return None
    lo, hi = max(lo, float(t[0])), min(hi, float(t[-1]))
    if hi - lo < MIN_SPAN_S - 1e-9:
        return None
    steps = float(np.interp(hi, t, n) - np.interp(lo, t, n))
    return 60.0 * steps / (hi - lo)


def clock_to_json(clock: tuple[np.ndarray, np.ndarray]) -> dict:
    """The clock as meta.json holds it: ``{"time_s": [...], "steps": [...]}``."""
    return {"time_s": [round(float(v), 6) for v in clock[0]],
            "steps": [float(v) for v in clock[1]]}


def clock_from_json(d) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`clock_to_json`'s dict back as knots; None for anything else (an older
    meta.json without a clock, a malformed entry)."""
    if not isinstance(d, dict):
        return None
    try:
        t = np.asarray(d["time_s"], float)
        n = np.asarray(d["steps"], float)
    except (KeyError, TypeError, ValueError):
        return None
    if (t.ndim != 1 or t.shape != n.shape or t.size < 2
            or not (np.all(np.isfinite(t)) and np.all(np.isfinite(n)))):
        return None
    return t, n
