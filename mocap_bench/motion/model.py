"""The learned walking motion model and motion constraints (paper §2).

Learning (:func:`learn_model`), step by step as in paper §2.1:

1. each example's period ``T_i`` from the autocorrelation of its joint-angle matrix;
2. B-spline resampling to ``T = 100`` samples per cycle;
3. the phase ``b_i`` of each example against the reference example (the first one
   given) from the predominant peak of their cross-correlation (eq. 1), refined per
   cycle within +-8 samples so that a slightly wrong period does not drift;
4. cutting into normalized cycles ``W_j`` and the per-phase Gaussian ``G(u[i,t], s[i,t])``
   (eq. 2, 3), circular in phase.

Sources cover different joints (the real C3D has legs only, the DeepMimic clips have arms
and legs).  Every cycle is also used mirrored: the left side's cycle is the right side's
half a cycle later, ``M[t] = swap_lr(W)[t + T/2]``, which doubles the data and makes the
model symmetric.  Arms and legs are tied in phase because the clips with arms are aligned
on their legs (the joints they share with the reference); the arm statistics come from the
cycles that have arms.  Phase 0 is the left foot strike (the left ankle farthest ahead of
the pelvis in the mean cycle, Zeni et al. 2008, plus the 2.7 % lag measured on the
C3D's own events), as in clinical gait curves.

Motion constraints (paper §2.2): conditional Gaussians ``p(elbow | shoulder)``,
``p(knee | hip)``, ``p(ankle | knee)`` learned by binning the parent angle (both sides
pooled; kernel-weighted bins widen until they hold ``min_count`` samples, so thin and
empty bins borrow from their neighbours), and a phase-conditional variant
``p(child | parent, t)`` from the per-phase joint Gaussian (regression of child on parent).
Each parameter gets a valid ``[min, max]`` interval: the data range plus a margin, within
the hard anatomical limits of :mod:`mocap_bench.pose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MocapError
from ..pose import ANGLE_IDX, ANGLE_NAMES, angle_limits, mirror_angles
from .cycles import (circular_phase, estimate_period, fill_short_gaps, fold_cycles,
                     resample_cycles)
from .events import ZENI_LAG, ankle_forward
from .sequence import MotionSequence

FORMAT_VERSION = 1
PAIRS: tuple[tuple[str, str], ...] = (("shoulder", "elbow"), ("hip", "knee"), ("knee", "ankle"))


@dataclass
class Conditional:
    """``p(child | parent)`` as binned Gaussians: centres (B,), mean (B,), std (B,), count (B,)."""

    centres: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    count: np.ndarray

    def __call__(self, parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of the child for parent angles (clamped to the learned range)."""
        return (np.interp(parent, self.centres, self.mean),
                np.interp(parent, self.centres, self.std))


@dataclass
class MotionModel:
    """Per-phase Gaussians of the ten angles, motion constraints and provenance."""

    T: int
    mean: np.ndarray            # (T, 10) u[i, t], degrees
    std: np.ndarray             # (T, 10) s[i, t]
    intervals: np.ndarray       # (10, 2) valid [min, max]
    conditionals: dict          # "hip->knee" -> Conditional
    phase_beta: np.ndarray      # (3 pairs, 2 sides, T) regression slope of child on parent
    phase_resid: np.ndarray     # (3, 2, T) residual std
    sources: list
    periods: np.ndarray         # (n_sources,) seconds
    n_cycles: np.ndarray        # (n_sources,)
    extras: dict = field(default_factory=dict)  # optional arrays (e.g. reference cycle V)

    names: tuple = ANGLE_NAMES

    # --- evaluation -------------------------------------------------------------------------
    def at_phase(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u and s at fractional phases in [0, T): linear interpolation, circular.

        A single phase's pair is kept (read-only) for the next asks of it: the tracker
        asks the same two phases a dozen times a frame (eq. 6 for every limb)."""
        if type(phase) is float or (type(phase) is np.ndarray and phase.ndim == 0):
            p = np.float64(float(phase) % self.T)   # one phase: no array arithmetic
        else:
            p = np.asarray(phase, dtype=float) % self.T
        if p.ndim == 0:
            # kept with the tables it came from: a model whose mean or std is replaced
            # computes again (an id() key could be reused by the new array)
            cache = self.__dict__.setdefault("_phase_cache", {})
            hit = cache.get(float(p))
            if hit is None or hit[0] is not self.mean or hit[1] is not self.std:
                if len(cache) > 16:
                    cache.clear()
                pair = self._interpolate(p)
                for a in pair:
                    a.flags.writeable = False
                hit = cache[float(p)] = (self.mean, self.std, pair)
            return hit[2]
        return self._interpolate(p)

    def _interpolate(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i0 = np.floor(p).astype(int)
        w = (p - i0)[..., None]
        i1 = (i0 + 1) % self.T
        return (self.mean[i0] * (1 - w) + self.mean[i1] * w,
                self.std[i0] * (1 - w) + self.std[i1] * w)

    def conditional_phase(self, pair: int, side: int, parent: np.ndarray, phase: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``p(child | parent, phase)``: mean and std (side 0 = left, 1 = right)."""
        par, chi = PAIRS[pair]
        s = "lr"[side]
        u, _ = self.at_phase(phase)
        beta, res = self.phase_regression(pair, side, phase)
        up = u[..., ANGLE_IDX[f"{s}_{par}"]]
        uc = u[..., ANGLE_IDX[f"{s}_{chi}"]]
        return uc + beta * (parent - up), res

    def phase_regression(self, pair: int, side: int, phase: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Slope and residual std of the child on the parent at ``phase`` (circular
        linear interpolation): ``child - u_c = beta (parent - u_p) + N(0, res)``."""
        if isinstance(phase, float):   # the tracker's one phase: the same sums in floats
            t = phase % self.T
            i0 = math.floor(t)
        else:
            t = np.asarray(phase, dtype=float) % self.T
            i0 = np.floor(t).astype(int)
        w = t - i0
        i1 = (i0 + 1) % self.T
        b, r = self.phase_beta[pair, side], self.phase_resid[pair, side]
        return b[i0] * (1 - w) + b[i1] * w, r[i0] * (1 - w) + r[i1] * w

    def clamp(self, angles: np.ndarray) -> np.ndarray:
        """Clamp (..., 10) angles to the valid intervals (paper §2.2)."""
        return np.clip(angles, self.intervals[:, 0], self.intervals[:, 1])

    # --- persistence ------------------------------------------------------------------------
    def to_arrays(self) -> dict:
        d = {
            "format_version": np.array(FORMAT_VERSION),
            "kind": np.array("mocap-bench motion model"),
            "names": np.array(self.names),
            "T": np.array(self.T),
            "means": self.mean, "stds": self.std, "intervals": self.intervals,
            "pairs": np.array(["->".join(p) for p in PAIRS]),
            "phase_beta": self.phase_beta, "phase_resid": self.phase_resid,
            "sources": np.array(self.sources), "periods": self.periods,
            "n_cycles": self.n_cycles,
        }
        for key, c in self.conditionals.items():
            k = key.replace("->", "_")
            d[f"cond_{k}_centres"] = c.centres
            d[f"cond_{k}_mean"] = c.mean
            d[f"cond_{k}_std"] = c.std
            d[f"cond_{k}_count"] = c.count
        for k, v in self.extras.items():
            d[f"extra_{k}"] = np.asarray(v)
        return d

    def save(self, path: str | Path) -> None:
        """Write a self-describing ``.npz`` (no pickle), atomically."""
        from ..io.atomic import atomic_path

        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **self.to_arrays())

    @classmethod
    def load(cls, path: str | Path) -> "MotionModel":
        """Read a model; a wrong, corrupt or newer-version file raises MocapError."""
        p = Path(path)
        if not p.is_file():
            raise MocapError(f"{p}: no such model file")
        try:
            with np.load(p, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except Exception as e:  # noqa: BLE001 - zip, zlib, npy header (ast/tokenize) errors
            raise MocapError(f"{p}: not a readable .npz motion model ({type(e).__name__})") from None
        if "kind" not in d or str(d["kind"]) != "mocap-bench motion model":
            raise MocapError(f"{p}: not a mocap-bench motion model")
        ver = int(d.get("format_version", -1))
        if ver > FORMAT_VERSION:
            raise MocapError(f"{p}: model format version {ver} is newer than this "
                             f"mocap-bench understands ({FORMAT_VERSION}); upgrade mocap-bench")
        if ver < 1:
            raise MocapError(f"{p}: model has no valid format version")
        try:
            T = int(d["T"])
            names = tuple(str(n) for n in d["names"])
            if names != ANGLE_NAMES:
                raise MocapError(f"{p}: model angle names differ from the contract order")
            conds = {}
            for pair in (str(s) for s in d["pairs"]):
                k = pair.replace("->", "_")
                conds[pair] = Conditional(d[f"cond_{k}_centres"], d[f"cond_{k}_mean"],
                                          d[f"cond_{k}_std"], d[f"cond_{k}_count"])
            m = cls(T=T, mean=d["means"], std=d["stds"], intervals=d["intervals"],
                    conditionals=conds, phase_beta=d["phase_beta"],
                    phase_resid=d["phase_resid"], sources=[str(s) for s in d["sources"]],
                    periods=d["periods"], n_cycles=d["n_cycles"],
                    extras={k[6:]: v for k, v in d.items() if k.startswith("extra_")})
        except KeyError as e:
            raise MocapError(f"{p}: model is missing the field {e}") from None
        except (ValueError, TypeError, IndexError) as e:
            raise MocapError(f"{p}: model fields are malformed ({type(e).__name__})") from None
        if m.mean.shape != (T, 10) or m.std.shape != (T, 10) or m.intervals.shape != (10, 2):
            raise MocapError(f"{p}: model arrays have the wrong shapes")
        if not (np.all(np.isfinite(m.mean)) and np.all(np.isfinite(m.std))):
            raise MocapError(f"{p}: model contains NaN or infinite values")
        return m


# --- learning ---------------------------------------------------------------------------------

def _binned_conditional(parent: np.ndarray, child: np.ndarray, bin_width: float,
                        min_count: int, std_floor: float) -> Conditional:
    """Kernel-weighted bins: each bin's Gaussian from samples near its centre; a bin with
    fewer than ``min_count`` samples within one bin width widens its kernel until it has them."""
    ok = np.isfinite(parent) & np.isfinite(child)
    x, y = parent[ok], child[ok]
    if len(x) < min_count:
        raise MocapError("too few samples to learn a motion constraint")
    lo = np.floor(x.min() / bin_width) * bin_width
    hi = np.ceil(x.max() / bin_width) * bin_width
    centres = np.arange(lo, hi + 0.5 * bin_width, bin_width)
    mean = np.empty(len(centres))
    std = np.empty(len(centres))
    count = np.empty(len(centres))
    for b, c in enumerate(centres):
        h = bin_width / 2
        while True:
            sel = np.abs(x - c) <= h
            if sel.sum() >= min_count or h > (hi - lo):
                break
            h *= 1.5
        count[b] = int((np.abs(x - c) <= bin_width / 2).sum())
        w = np.exp(-0.5 * ((x[sel] - c) / max(h, 1e-9)) ** 2)
        m = np.sum(w * y[sel]) / np.sum(w)
        mean[b] = m
        std[b] = max(std_floor, np.sqrt(np.sum(w * (y[sel] - m) ** 2) / np.sum(w)))
    return Conditional(centres, mean, std, count)


def _nanmean0(x: np.ndarray) -> np.ndarray:
    """Mean over axis 0 ignoring NaN; NaN (no warning) where nothing is known."""
    ok = np.isfinite(x)
    n = ok.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.where(ok, x, 0.0).sum(axis=0) / n, np.nan)


def _prepare(seq: MotionSequence, max_gap: int) -> tuple[np.ndarray, float]:
    if seq.covered.sum() == 0:
        raise MocapError(f"{seq.source}: no known joints in this motion")
    a = fill_short_gaps(seq.angles, max_gap, seq.source)
    if seq.loop:
        return a, seq.duration
    return a, estimate_period(a, seq.fps, name=seq.source)


def align_cycles(r: np.ndarray, ref: np.ndarray, start: int, refine: int = 8) -> np.ndarray:
    """The whole cycles of a resampled walk ``r`` (n, J), each aligned on the reference
    cycle ``ref`` (T, J): (k, T, J).

    Paper §2.1 cuts the resampled walk into cycles at the phase of the predominant
    cross-correlation peak (eq. 1, ``start``); a real walk's pace wanders, so each cycle's
    start is refined within ``+-refine`` samples of where the last one ended, to the shift
    with the largest covariance with ``ref`` over the joints both have.  A cycle is taken
    while ``refine`` samples remain after it (its window can still move forward); shifts
    that would leave the walk are not tried.
    """
    T = len(ref)
    cyc = []
    while start + T + refine <= len(r):
        best, best_d = -np.inf, 0
        for d in range(-refine, refine + 1):
            s0 = start + d
            if s0 < 0 or s0 + T > len(r):
                continue
            w = r[s0:s0 + T]
            both = ~(np.all(np.isnan(w), 0) | np.all(np.isnan(ref), 0))
            c = np.sum((w[:, both] - w[:, both].mean(0)) * (ref[:, both] - ref[:, both].mean(0)))
            if c > best:
                best, best_d = c, d
        s0 = start + best_d
        cyc.append(r[s0:s0 + T])
        start = s0 + T
    return np.stack(cyc) if cyc else np.empty((0, T, r.shape[1]))


def learn_model(seqs: list[MotionSequence], T: int = 100, bin_width: float = 5.0,
                min_count: int = 20, std_floor: float = 1.0, margin: float = 5.0,
                max_gap: int = 10, refine: int = 8, balance: bool = False) -> MotionModel:
    """Learn the motion model from example walks (the first is the phase reference).

    ``balance``: every source weighs as much as the one with the most cycles (its cycles
    are repeated), so that a one-cycle clip or the normative mean cycle is not outweighed
    by a long recording of one subject.  The mean is then the average of the sources'
    means, and the spread includes how much the sources differ.
    """
    if not seqs:
        raise MocapError("no training motion given")
    prepared = [_prepare(s, max_gap) for s in seqs]
    resampled = [resample_cycles(a, s.fps, per, T, loop=s.loop)
                 for (a, per), s in zip(prepared, seqs)]
    for r, s in zip(resampled, seqs):
        if len(r) < T:
            raise MocapError(f"{s.source}: shorter than one gait cycle")
    ref = fold_cycles(resampled[0], T).mean(axis=0)
    cycles, n_cycles = [], []
    for r, s in zip(resampled, seqs):
        if s.loop:
            b = circular_phase(r, ref)
            cyc = np.roll(r, -b, axis=0)[None]
        else:
            b = circular_phase(fold_cycles(r, T).mean(axis=0), ref)
            cyc = align_cycles(r, ref, b, refine)
            if not len(cyc):
                raise MocapError(f"{s.source}: no whole gait cycle after phase alignment")
        cycles.append(cyc)
        n_cycles.append(len(cyc))
    if balance:
        most = max(n_cycles)
        cycles = [np.concatenate([c] * (most // len(c)) + [c[:most % len(c)]]) for c in cycles]
    W = np.concatenate(cycles)
    W = np.concatenate([W, np.roll(mirror_angles(W), -T // 2, axis=1)])  # left/right symmetry
    mean = _nanmean0(W)
    if np.isnan(mean).any():
        missing = [ANGLE_NAMES[j] for j in np.flatnonzero(np.isnan(mean).any(0))]
        raise MocapError(f"no training motion covers {', '.join(missing)}")
    strike = int(np.argmax(ankle_forward(mean, "l")) + round(ZENI_LAG * T))
    W = np.roll(W, -strike, axis=1)
    mean = _nanmean0(W)
    std = np.maximum(np.sqrt(_nanmean0((W - mean) ** 2)), std_floor)

    raw = np.concatenate([a for a, _ in prepared])
    lim = angle_limits()
    lo = np.maximum(np.nanmin(raw, axis=0) - margin, lim[:, 0])
    hi = np.minimum(np.nanmax(raw, axis=0) + margin, lim[:, 1])
    # (no column is all NaN here: the mean's check above has stopped any such source)
    intervals = np.stack([lo, hi], 1)
    # the model is symmetric: share intervals between sides
    intervals = np.concatenate([np.minimum(intervals[:5, :1], intervals[5:, :1]),
                                np.maximum(intervals[:5, 1:], intervals[5:, 1:])], 1)
    intervals = np.vstack([intervals, intervals])

    conds = {}
    flat = W.reshape(-1, 10)
    beta = np.zeros((len(PAIRS), 2, T))
    resid = np.zeros((len(PAIRS), 2, T))
    for k, (par, chi) in enumerate(PAIRS):
        x = np.concatenate([flat[:, ANGLE_IDX[f"{s}_{par}"]] for s in "lr"])
        y = np.concatenate([flat[:, ANGLE_IDX[f"{s}_{chi}"]] for s in "lr"])
        conds[f"{par}->{chi}"] = _binned_conditional(x, y, bin_width, min_count, std_floor)
        for si, s in enumerate("lr"):
            xp = W[:, :, ANGLE_IDX[f"{s}_{par}"]]
            yc = W[:, :, ANGLE_IDX[f"{s}_{chi}"]]
            ok = np.isfinite(xp) & np.isfinite(yc)
            for t in range(T):
                xs, ys = xp[ok[:, t], t], yc[ok[:, t], t]
                if len(xs) >= 4:
                    vx = np.var(xs) + 1.0  # ridge: 1 deg^2 keeps thin phases sane
                    c = np.mean((xs - xs.mean()) * (ys - ys.mean()))
                    beta[k, si, t] = c / vx
                    resid[k, si, t] = np.sqrt(max(np.var(ys) - beta[k, si, t] * c, 0.0))
                else:
                    resid[k, si, t] = std[t, ANGLE_IDX[f"{s}_{chi}"]]
    resid = np.maximum(resid, std_floor)
    return MotionModel(T=T, mean=mean, std=std, intervals=intervals, conditionals=conds,
                       phase_beta=beta, phase_resid=resid, sources=[s.source for s in seqs],
                       periods=np.array([p for _, p in prepared]), n_cycles=np.array(n_cycles))
