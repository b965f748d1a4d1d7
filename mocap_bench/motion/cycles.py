"""Gait cycles from joint-angle signals (paper §2.1): period, resampling, phase alignment.

Pure functions on arrays:

* :func:`estimate_period` -- the period ``T_i`` of an example from the autocorrelation of
  its (mean-removed) joint-angle matrix, ``corr(A_i, A_i)``; the predominant peak is the
  first local maximum whose height is at least 80 % of the highest one (so that a
  multiple of the period never wins over the period itself), refined by a parabola.
* :func:`resample_cycles` -- B-spline interpolation of the signal at ``T = 100`` samples
  per period.
* :func:`circular_phase` -- the shift ``b_i`` against a reference cycle from the
  predominant peak of their circular cross-correlation (eq. 1).
"""

from __future__ import annotations

import numpy as np

from ..errors import MocapError


def fill_short_gaps(a: np.ndarray, max_gap: int, name: str = "signal") -> np.ndarray:
    """Interpolate NaN runs of at most ``max_gap`` samples in each covered column.

    Columns that are entirely NaN are left alone (joints a source does not cover);
    a longer gap raises :class:`MocapError`.
    """
    a = np.array(a, dtype=float)
    for j in range(a.shape[1]):
        col = a[:, j]
        bad = np.isnan(col)
        if not bad.any() or bad.all():
            continue
        idx = np.flatnonzero(bad)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        longest = max(len(r) for r in runs)
        if longest > max_gap:
            raise MocapError(f"{name}: a NaN gap of {longest} frames in column {j} "
                             f"(at most {max_gap} are interpolated)")
        good = np.flatnonzero(~bad)
        a[:, j] = np.interp(np.arange(len(col)), good, col[good])
    return a


def autocorrelation(a: np.ndarray) -> np.ndarray:
    """Unbiased autocorrelation of a (frames, joints) matrix summed over joints, r(0) = 1."""
    x = a - a.mean(axis=0)
    n = len(x)
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, nfft, axis=0)
    r = np.fft.irfft(np.abs(f) ** 2, nfft, axis=0)[:n].sum(axis=1)
    r = r / (n - np.arange(n))
    return r / r[0] if r[0] > 0 else r


def estimate_period(a: np.ndarray, fps: float, min_s: float = 0.5, max_s: float = 2.5,
                    name: str = "signal") -> float:
    """Period in seconds of a periodic (frames, joints) signal.

    Raises
    ------
    MocapError
        When the signal is constant, shorter than ~1.5 periods of ``min_s``, or has no
        clear periodicity (the predominant autocorrelation peak is below 0.3).
    """
    a = np.asarray(a, dtype=float)
    a = a[:, ~np.all(np.isnan(a), axis=0)]
    if a.size == 0:
        raise MocapError(f"{name}: no joint angles to learn from")
    if np.isnan(a).any():
        raise MocapError(f"{name}: NaN values left in the joint angles")
    if np.all(np.std(a, axis=0) < 1e-6):
        raise MocapError(f"{name}: the joint angles are constant (no walking cycle)")
    n = len(a)
    r = autocorrelation(a)
    lo = max(1, int(min_s * fps))
    hi = min(n - 2, int(max_s * fps))
    if hi <= lo + 2 or n < 1.2 * lo:
        raise MocapError(f"{name}: too short ({n / fps:.2f} s) to hold one gait cycle")
    # only lags with at least a third of the signal overlapping are trusted
    hi = min(hi, int(n * 2 / 3))
    seg = r[lo:hi + 1]
    peaks = [k for k in range(1, len(seg) - 1) if seg[k] >= seg[k - 1] and seg[k] > seg[k + 1]]
    if not peaks:
        raise MocapError(f"{name}: shorter than one gait cycle or not periodic "
                         f"(no autocorrelation peak between {min_s} and "
                         f"{min(max_s, hi / fps):.2f} s)")
    best = max(seg[k] for k in peaks)
    if best < 0.3:
        raise MocapError(f"{name}: not periodic (autocorrelation peak {best:.2f} < 0.3)")
    k = next(k for k in peaks if seg[k] >= 0.8 * best)
    y0, y1, y2 = seg[k - 1], seg[k], seg[k + 1]
    den = y0 - 2 * y1 + y2
    off = 0.5 * (y0 - y2) / den if abs(den) > 1e-12 else 0.0
    return (lo + k + off) / fps


def periodic_period(n_frames: int, fps: float) -> float:
    """Period of a looping one-cycle clip: its whole length."""
    return n_frames / fps


def resample_cycles(a: np.ndarray, fps: float, period_s: float, T: int = 100,
                    loop: bool = False) -> np.ndarray:
    """Resample a signal to ``T`` samples per period with cubic B-splines (paper §2.1).

    Returns (n_samples, joints) covering every whole period of the input; a looping
    one-cycle clip gives exactly ``T`` samples (periodic spline).
    """
    from scipy.interpolate import make_interp_spline  # lazily: 0.4 s to import

    a = np.asarray(a, dtype=float)
    n = len(a)
    t = np.arange(n) / fps
    if loop:
        t = np.append(t, n / fps)
        a = np.vstack([a, a[:1]])
        t_new = np.arange(T) * period_s / T
        bc = "periodic"
    else:
        n_cycles = int(np.floor((t[-1] + 1e-9) / period_s))
        t_new = np.arange(n_cycles * T) * period_s / T
        bc = None
    out = np.full((len(t_new), a.shape[1]), np.nan)
    for j in np.flatnonzero(~np.all(np.isnan(a), axis=0)):
        out[:, j] = make_interp_spline(t, a[:, j], k=3, bc_type=bc)(t_new)
    return out


def circular_xcorr(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Circular cross-correlation of two (T, joints) cycles over shared joints: c[k] =
    sum_t <x[t + k], ref[t]> after removing each joint's mean."""
    both = ~(np.all(np.isnan(x), 0) | np.all(np.isnan(ref), 0))
    if not both.any():
        raise MocapError("no joints in common with the reference example")
    xa = x[:, both] - x[:, both].mean(0)
    ra = ref[:, both] - ref[:, both].mean(0)
    f = np.fft.rfft(xa, axis=0) * np.conj(np.fft.rfft(ra, axis=0))
    return np.fft.irfft(f, len(x), axis=0).sum(axis=1)


def circular_phase(x: np.ndarray, ref: np.ndarray) -> int:
    """Shift b (in samples) that best aligns cycle ``x`` to ``ref``: ``x[t + b] ~ ref[t]`` (eq. 1)."""
    return int(np.argmax(circular_xcorr(x, ref)))


def fold_cycles(r: np.ndarray, T: int = 100) -> np.ndarray:
    """Cut a resampled signal (k*T, joints) into (k, T, joints) cycles."""
    k = len(r) // T
    return r[:k * T].reshape(k, T, r.shape[1])
