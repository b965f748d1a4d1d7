"""Making walks long enough to render: looping a one-cycle clip with natural variation,
and arms for sources that only cover the legs.
"""

from __future__ import annotations

import numpy as np

from ..pose import ANGLE_IDX
from .sequence import MotionSequence


def loop_cycles(seq: MotionSequence, cycles: int, rng: np.random.Generator,
                period_jitter: float = 0.03, gain_jitter: float = 0.05,
                offset_jitter: float = 1.0) -> MotionSequence:
    """Repeat a one-cycle clip ``cycles`` times with small cycle-to-cycle variation.

    Each cycle k gets its own duration scale ``1 + N(0, period_jitter)``, amplitude gain
    ``1 + N(0, gain_jitter)`` per joint about the joint's mean, and offset
    ``N(0, offset_jitter)`` degrees; the parameters are interpolated smoothly between
    cycle centres so that there is no jump at the joins.  Output at the clip's fps.
    """
    from scipy.interpolate import make_interp_spline  # lazily: 0.4 s to import

    n = seq.n_frames
    a = seq.angles
    cov = seq.covered
    t = np.arange(n + 1) / n
    aa = np.vstack([a, a[:1]])
    spl = make_interp_spline(t, np.nan_to_num(aa), k=3, bc_type="periodic")
    durations = n * (1.0 + period_jitter * rng.standard_normal(cycles))
    gains = 1.0 + gain_jitter * rng.standard_normal((cycles, 10))
    offs = offset_jitter * rng.standard_normal((cycles, 10))
    total = int(np.floor(durations.sum()))
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    frames = np.arange(total, dtype=float)
    k = np.clip(np.searchsorted(edges, frames, side="right") - 1, 0, cycles - 1)
    phase = (frames - edges[k]) / durations[k] + k  # continuous cycle count
    centres = np.arange(cycles) + 0.5
    g = np.stack([np.interp(phase, centres, gains[:, j]) for j in range(10)], 1)
    o = np.stack([np.interp(phase, centres, offs[:, j]) for j in range(10)], 1)
    base = spl(phase % 1.0)
    mean = np.nanmean(a, axis=0)
    out = np.nan_to_num(mean) + g * (base - np.nan_to_num(mean)) + o
    out[:, ~cov] = np.nan
    # when each cycle begins (seconds): the walk's exact step clock (motion/stepclock.py)
    return MotionSequence(out, seq.fps, f"{seq.source} x{cycles} cycles", None,
                          {"cycle_start": edges / seq.fps}, False)


def add_arm_swing(seq: MotionSequence) -> MotionSequence:
    """Arms for a legs-only walk: each arm swings in counter-phase with its own leg.

    ``shoulder = 0.55 * (mean(hip) - hip) + 2`` and an elbow flexed more when the arm is
    ahead: ``elbow = 18 + 0.45 * max(shoulder, 0)`` -- the classic coupling of arm and
    leg swing in normal walking (amplitudes from Murray et al. 1967's ranges).  Only used
    to draw a plausible person; the motion model learns arms from sources that have them.
    """
    a = seq.angles.copy()
    for s in "lr":
        if np.all(np.isnan(a[:, ANGLE_IDX[f"{s}_shoulder"]])):
            hip = a[:, ANGLE_IDX[f"{s}_hip"]]
            sh = 0.55 * (np.nanmean(hip) - hip) + 2.0
            a[:, ANGLE_IDX[f"{s}_shoulder"]] = sh
            a[:, ANGLE_IDX[f"{s}_elbow"]] = 18.0 + 0.45 * np.maximum(sh, 0.0)
    return MotionSequence(a, seq.fps, seq.source, seq.root, seq.events, seq.loop)
