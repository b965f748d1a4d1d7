"""CONDENSATION building blocks (Isard & Blake 1998; paper §3): weights, ESS, resampling.

Small pure functions, weights in and indexes out, after filterpy's
``monte_carlo/resampling.py``.  Weights are kept as log-weights: the PEF is an
exponential of an error, and its logs add without underflow.
"""

from __future__ import annotations

import numpy as np


def normalize(logw: np.ndarray) -> np.ndarray:
    """Normalized weights from log-weights (max-subtracted for stability)."""
    w = np.exp(logw - logw.max())
    return w / w.sum()


def ess(logw: np.ndarray) -> float:
    """Effective sample size ``1 / sum(w^2)`` of normalized weights (Kong et al. 1994)."""
    return ess_of(normalize(logw))


def ess_of(w: np.ndarray) -> float:
    """:func:`ess` of weights already normalized (a caller that also resamples them)."""
    return float(1.0 / np.sum(w * w))


def systematic_resample(w: np.ndarray, rng: np.random.Generator, n: int | None = None
                        ) -> np.ndarray:
    """Systematic resampling (Kitagawa 1996): one uniform draw, n evenly spaced pointers.

    Low variance and O(N).  Returns the indexes of the particles to keep; ``n`` (default
    the input count) may differ, to grow or shrink a particle set.
    """
    n = len(w) if n is None else n
    positions = (rng.random() + np.arange(n)) / n
    cum = np.cumsum(w)
    cum[-1] = 1.0
    return np.searchsorted(cum, positions)


def weighted_mean(particles: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The weighted mean of (N, d) particles."""
    return np.sum(particles * w[:, None], axis=0)
