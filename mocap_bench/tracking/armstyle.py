"""How she holds her near arm, from the PEF over a grid of arm poses (issue 12).

The motion model's arm is the training walks' swinging arm (elbow 4-35 deg).  A walker
who holds the elbows bent, the hands in the pockets or one arm hanging still is far from
it for the whole walk, and eq. 6 and 7 pull every particle back toward the training arm
each frame, so the tracked arm lies between hers and the model's.  Her own arm style is
measured once per pass, at the end of the left/right decision, on the log-PEF of a grid
of near-arm poses that :meth:`Tracker._measure_arms` already scores for her arm's
length: ``lp`` (frames, shoulders, elbows), the rest of the body as tracked.

Two fits of those frames (pure functions on the arrays):

* :func:`held_elbow` -- the single elbow angle that explains all frames best, each at its
  best shoulder.  A swinging arm's best single elbow lay within 37 deg of the model's
  on 280 ordinary tuning walks; an arm held bent at 60-90 deg lies beyond it.
* :func:`swing_fit` -- the model's swing about its cycle mean times a gain, plus a
  constant (shoulder, elbow) offset, bilinear on the grid.  A held arm (gain 0-0.5)
  explains the frames far better than the model's own swing (gain 1); a walker's arm
  seldom does (up to 40 in summed log-PEF on the tuning walks, a held arm 18-68: the
  two overlap, so only the far end is taken).

:func:`held_choice` reads the two into the prior the pass starts from (summary.json
``body_height_evidence.held_choice``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GAINS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5)
"""The swing gains tried: still (0) to half again the model's swing (asymmetric arms)."""


@dataclass(frozen=True)
class SwingFit:
    """The best swing of the model's arm over the frames: ``gain`` times the model's
    deviation from its mean, plus ``offset`` (shoulder, elbow) deg, and ``over_model``
    how much better its summed log-PEF is than the best fit's at gain 1 (the model's own swing with an offset)."""

    gain: float
    offset: tuple[float, float]
    over_model: float
    per_frame: tuple = ()   # each frame's log-PEF gain over the model's swing


def grid_peak(score: np.ndarray, grid: np.ndarray) -> float:
    """Where ``score`` peaks over the evenly spaced ``grid``: its best value's grid point,
    moved to the vertex of the parabola through it and its two neighbours (when the
    best is inside the grid and the parabola opens downward)."""
    i = int(np.argmax(score))
    x = float(grid[i])
    if 0 < i < len(score) - 1:
        den = score[i - 1] - 2.0 * score[i] + score[i + 1]
        if den < -1e-12:
            x += 0.5 * float(grid[1] - grid[0]) * (score[i - 1] - score[i + 1]) / den
    return x


def held_elbow(lp: np.ndarray, elbows: np.ndarray) -> float:
    """The elbow angle (deg) whose near arm, at each frame's best shoulder, has the
    highest log-PEF summed over the frames; between grid values by a parabola.

    ``lp`` (F, S, E): log-PEF of the frames at every (shoulder, elbow) of the grid;
    ``elbows`` (E,): the grid's evenly spaced elbow angles.
    """
    return grid_peak(lp.max(axis=1).sum(axis=0), elbows)


def grid_lookup(lp: np.ndarray, shoulders: np.ndarray, elbows: np.ndarray,
                sh: np.ndarray, el: np.ndarray) -> np.ndarray:
    """Bilinear log-PEF of each frame at poses (sh, el), both (F, K) deg, from ``lp``
    (F, S, E) on the evenly spaced grid (clamped to its bounds): (F, K)."""
    F, nS, nE = lp.shape
    fs = (np.clip(sh, shoulders[0], shoulders[-1]) - shoulders[0]) / (shoulders[1] - shoulders[0])
    fe = (np.clip(el, elbows[0], elbows[-1]) - elbows[0]) / (elbows[1] - elbows[0])
    i0 = np.minimum(fs.astype(int), nS - 2)
    j0 = np.minimum(fe.astype(int), nE - 2)
    ts, te = fs - i0, fe - j0
    f = np.arange(F)[:, None]
    return ((1 - ts) * (1 - te) * lp[f, i0, j0] + ts * (1 - te) * lp[f, i0 + 1, j0]
            + (1 - ts) * te * lp[f, i0, j0 + 1] + ts * te * lp[f, i0 + 1, j0 + 1])


def swing_fit(lp: np.ndarray, shoulders: np.ndarray, elbows: np.ndarray,
              model_arm: np.ndarray, centre: np.ndarray,
              gains: tuple[float, ...] = GAINS) -> SwingFit:
    """The best swing: ``centre + g (model_arm - centre) + offset`` over the frames.

    ``model_arm`` (F, 2): the model's mean (shoulder, elbow) at each frame's phase;
    ``centre`` (2,): its mean over the cycle.  Offsets every 5 deg, shoulder -30..30,
    elbow -30..80 (an elbow held bent is far above the model's).
    """
    ds, de = (a.ravel() for a in np.meshgrid(np.arange(-30.0, 31.0, 5.0),
                                             np.arange(-30.0, 81.0, 5.0), indexing="ij"))
    dev = model_arm - centre
    best, at_model = None, None
    for g in gains:
        sh = centre[0] + g * dev[:, :1] + ds[None]
        el = centre[1] + g * dev[:, 1:] + de[None]
        v = grid_lookup(lp, shoulders, elbows, sh, el)
        w = v.sum(axis=0)
        k = int(np.argmax(w))
        if g == 1.0:
            at_model = (float(w[k]), v[:, k])
        if best is None or w[k] > best[0]:
            best = (float(w[k]), g, float(ds[k]), float(de[k]), v[:, k])
    return SwingFit(best[1], (best[2], best[3]), best[0] - at_model[0],
                    tuple(float(x) for x in best[4] - at_model[1]))


def held_choice(elbow_off: float, fit: SwingFit, elbow_min: float, swing_min: float
                ) -> str | None:
    """Which prior her near arm's pass starts from: ``"elbow"`` (her held elbow alone),
    ``"swing"`` (the swing fit's offset and gain) or None (the model's arm).

    ``elbow_off``: :func:`held_elbow` less the model's mean elbow at those frames.
    ``"elbow"`` when it is held beyond any walking arm's bend (``elbow_off >
    elbow_min``); else ``"swing"`` when a swing explains the frames far better than the
    model's own (``fit.over_model > swing_min``: in the pockets, hanging still).  A
    threshold of 0 turns its branch off.
    """
    if elbow_min > 0 and elbow_off > elbow_min:
        return "elbow"
    if swing_min > 0 and fit.over_model > swing_min:
        return "swing"
    return None
