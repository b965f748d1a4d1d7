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


def locate_phase(images: list[np.ndarray], V: np.ndarray, fps: float,
                 periods_s: np.ndarray = np.linspace(0.85, 1.5, 14)
                 ) -> list[tuple[float, float, float]]:
    """Candidate (phi, dphi, score) for the first frame, best first.

    ``images`` are the first N frames' normalized silhouettes (None where missing).
    The second candidate is the best one half a cycle away (the left/right ambiguity).
    """
    T = len(V)
    ks = [k for k, im in enumerate(images) if im is not None]
    if not ks:
        raise ValueError("no silhouette to initialize from")
    C = np.stack([V.reshape(T, -1) @ images[k].ravel() for k in ks])  # (n, T)
    best = []
    for per in periods_s:
        d = T / (per * fps)
        for phi in range(T):
            idx = np.rint(phi + np.array(ks) * d).astype(int) % T
            best.append((float(C[np.arange(len(ks)), idx].mean()), float(phi), float(d)))
    best.sort(reverse=True)
    score, phi, d = best[0]
    half = [b for b in best if abs(((b[1] - phi - T / 2) + T / 2) % T - T / 2) <= 5]
    out = [(phi, d, score)]
    if half:
        out.append((half[0][1], half[0][2], half[0][0]))
    return out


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
