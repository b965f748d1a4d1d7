"""The reference gait cycle V and initialization by correlation (paper §3.1).

V holds, for each of the T = 100 phases, the average *normalized silhouette image* of a
walker at that phase: the walker's silhouette cut to its box, scaled to a fixed height,
centred on its centroid, mirrored to a common walking direction, zero-mean and unit-norm.
It is learned from sequences that the synthetic walker renders from the *training*
motion (never from a test sequence) and stored with the motion model.

To initialize, the first N frames' normalized images are compared with V by normalized
correlation, and the phase ``phi`` of the first frame and the phase rate ``dphi`` per
frame (from the walking period) maximize ``sum_k corr(I_k, V[phi + k dphi])``.  A side
view cannot tell the left leg forward from the right one in a silhouette, so the phase
half a cycle away is returned as the second candidate, for the PEF to decide.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

IMG_H, IMG_W = 64, 48


def normalized_silhouette(sil: np.ndarray, direction: int) -> np.ndarray | None:
    """(IMG_H, IMG_W) zero-mean, unit-norm image of a 0/1 silhouette (None if empty)."""
    ys, xs = np.nonzero(sil)
    if len(ys) < 20:
        return None
    y0, y1 = ys.min(), ys.max() + 1
    h = y1 - y0
    s = (IMG_H - 4) / h
    cx = xs.mean()
    M = np.array([[s, 0, IMG_W / 2 - s * cx], [0, s, 2 - s * y0]], np.float32)
    img = cv2.warpAffine(sil.astype(np.float32), M, (IMG_W, IMG_H), flags=cv2.INTER_AREA)
    if direction < 0:
        img = img[:, ::-1]
    img = img - img.mean()
    n = np.linalg.norm(img)
    return (img / n).astype(np.float32) if n > 0 else None


def build_reference_cycle(images: list[np.ndarray], phases: list[float], T: int = 100
                          ) -> np.ndarray:
    """Average normalized images per phase bin (circular interpolation of empty bins)."""
    acc = np.zeros((T, IMG_H, IMG_W), np.float64)
    cnt = np.zeros(T)
    for img, ph in zip(images, phases):
        if img is None or not np.isfinite(ph):
            continue
        k = int(round(ph)) % T
        acc[k] += img
        cnt[k] += 1
    if (cnt > 0).sum() < T // 4:
        raise ValueError("too few phases covered to build a reference cycle")
    have = np.flatnonzero(cnt > 0)
    V = np.zeros_like(acc)
    for k in range(T):
        if cnt[k]:
            V[k] = acc[k] / cnt[k]
        else:  # nearest covered bins on both sides, linearly
            d = (have - k) % T
            after = have[np.argmin(d)]
            before = have[np.argmax(d)]
            da, db = (after - k) % T, (k - before) % T
            V[k] = (acc[after] / cnt[after] * db + acc[before] / cnt[before] * da) / (da + db)
    V -= V.mean(axis=(1, 2), keepdims=True)
    V /= np.linalg.norm(V.reshape(T, -1), axis=1)[:, None, None] + 1e-12
    return V.astype(np.float32)


def _correlations(images: list[np.ndarray | None], V: np.ndarray, what: str
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(ks, C): the indices of the images present and their normalized correlation with
    each phase of the reference cycle, (n, T) -- what :func:`locate_phase` and
    :func:`locate_rate` search.  ``what`` completes the error's "no silhouette to ..."."""
    T = len(V)
    ks = np.array([k for k, im in enumerate(images) if im is not None], int)
    if len(ks) == 0:
        raise ValueError(f"no silhouette to {what}")
    return ks, np.stack([V.reshape(T, -1) @ images[k].ravel() for k in ks])


def locate_phase(images: list[np.ndarray], V: np.ndarray, fps: float,
                 periods_s: np.ndarray = np.linspace(0.85, 1.5, 14)
                 ) -> list[tuple[float, float, float]]:
    """Candidate (phi, dphi, score) for the first frame, best first.

    ``images`` are the first N frames' normalized silhouettes (None where missing).
    The second candidate is the best one half a cycle away (the left/right ambiguity).
    """
    T = len(V)
    ks, C = _correlations(images, V, "initialize from")
    rows = np.arange(len(ks))[None, :]
    phis = np.arange(T, dtype=float)[:, None]
    phi_list = phis[:, 0].tolist()
    best = []
    for per in periods_s:   # every phase at once, as locate_rate
        d = T / (per * fps)
        idx = np.rint(phis + ks[None, :] * d).astype(int) % T               # (T, n)
        sc = C[rows, idx].mean(axis=1)
        best.extend(zip(sc.tolist(), phi_list, [float(d)] * T))
    best.sort(reverse=True)
    score, phi, d = best[0]
    half = [b for b in best if abs(((b[1] - phi - T / 2) + T / 2) % T - T / 2) <= 5]
    out = [(phi, d, score)]
    if half:
        out.append((half[0][1], half[0][2], half[0][0]))
    return out


RATE_PERIODS_S = np.geomspace(0.7, 1.6, 84)
"""Gait cycles (seconds) :func:`locate_rate` tries: the tracker's phase-rate limits
(``Tracker._update_phase``), 1 % apart."""


def locate_rate(images: list[np.ndarray | None], V: np.ndarray, fps: float,
                periods_s: np.ndarray = RATE_PERIODS_S) -> tuple[float, float, float]:
    """(phi, dphi, score): the phase of ``images[0]``'s frame and the phase rate per frame
    that best explain a run of consecutive frames' normalized silhouettes (None where a
    frame has none) by the reference cycle -- :func:`locate_phase`'s correlation, on a
    finer grid of cycles and over every phase at once.

    Why again after the initialization: its ``init_frames`` silhouettes are 0.2 s, a
    sixth of a cycle, so the rate they give is a guess (+35 % on a tuning walk); the
    left/right decision's 30-60 frames hold one to two steps, and over those the rate is
    within ~6 % (tuning walks).  The half-cycle twin ``phi + T/2`` explains them as well.
    """
    T = len(V)
    ks, C = _correlations(images, V, "locate the rate from")
    rows = np.arange(len(ks))[None, :]
    phis = np.arange(T, dtype=float)[:, None]
    best = (-np.inf, 0.0, 0.0)
    for per in periods_s:
        d = T / (per * fps)
        idx = np.rint(phis + ks[None, :] * d).astype(int) % T               # (T, n)
        sc = C[rows, idx].mean(axis=1)
        j = int(np.argmax(sc))
        if sc[j] > best[0]:
            best = (float(sc[j]), float(j), float(d))
    return best[1], best[2], best[0]


def step_frames(images: list[np.ndarray | None], fps: float,
                cycle_s: tuple[float, float] = (RATE_PERIODS_S[0], RATE_PERIODS_S[-1])
                ) -> float | None:
    """The step period in frames of a run of consecutive frames' normalized silhouettes
    (None where a frame has none), from the silhouettes alone: the lag, between half
    the shortest and half the longest gait cycle of ``cycle_s``, at which frames are
    most alike on average (the mean of ``images[i] . images[i + lag]``), refined by a
    parabola.  None without a lag in range that two frames span.

    A side view shows the left step and the right step alike, so the silhouettes repeat
    every step (BenAbdelkader, Cutler & Davis 2002, self-similarity of a walker).  This
    needs no reference cycle, so it is a check on :func:`locate_rate` that does not
    share its errors: on tuning walks the reference cycle read two clean treadmill walks
    14 % slow; their self-similarity said their rate within 1 %.
    """
    ks = np.array([k for k, im in enumerate(images) if im is not None])
    if len(ks) < 3:
        return None
    X = np.stack([images[k].ravel() for k in ks]).astype(np.float64)
    S = X @ X.T
    lag = ks[None, :] - ks[:, None]
    lo = max(1, int(np.floor(0.5 * cycle_s[0] * fps)))
    hi = int(np.ceil(0.5 * cycle_s[1] * fps))
    lags = np.arange(lo - 1, hi + 2)
    a = np.array([S[lag == L].mean() if L > 0 and np.any(lag == L) else np.nan for L in lags])
    inner = np.isfinite(a[1:-1])
    if not inner.any():
        return None
    j = 1 + int(np.nanargmax(np.where(inner, a[1:-1], -np.inf)))
    L = float(lags[j])
    if np.isfinite(a[j - 1]) and np.isfinite(a[j + 1]):
        den = a[j - 1] - 2 * a[j] + a[j + 1]
        if den < 0:
            L += 0.5 * (a[j - 1] - a[j + 1]) / den
    return L


def reference_cycle_from_sequences(seq_dirs: list[Path]) -> np.ndarray:
    """Build V from synthetic sequence folders rendered from training motion.

    Uses each folder's video with its own background image and its ground-truth phase
    (the walker is rendered, so its phase is known); the silhouettes come from the same
    pipeline the tracker uses.
    """
    from ..io.tables import read_posture_csv
    from ..vision.pipeline import FramePipeline
    import json

    images, phases = [], []
    for d in seq_dirs:
        meta = json.loads((Path(d) / "meta.json").read_text())
        gt = read_posture_csv(Path(d) / "gt_posture.csv")
        fp = FramePipeline(Path(d) / "video.mp4", background=Path(d) / "background.png")
        for o in fp.frames():
            if o.feats is None:
                continue
            images.append(normalized_silhouette(o.feats.sil, meta["direction"]))
            phases.append(float(gt.phase[o.index]))
    return build_reference_cycle(images, phases)
