"""Foreground silhouette by background subtraction, with shadow suppression.

A pixel is foreground when it differs from the background by more than a noise-adaptive
threshold (a multiple of the frame's robust difference spread), unless it looks like a
shadow: darker than the background by a factor in ``[0.35, 0.95]`` with nearly the same
chromaticity (Cucchiara et al. 2003's HSV shadow test, in normalized RGB).  A small
opening removes speckle; a closing fills thin gaps between limbs and clothes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SilhouetteParams:
    k_noise: float = 4.0        # threshold = max(min_thr, k_noise * robust sigma)
    min_thr: float = 22.0
    shadow_lo: float = 0.35     # brightness ratio range of a shadow
    shadow_hi: float = 0.95
    shadow_chroma: float = 0.045
    open_px: int = 2
    close_px: int = 3


def foreground_mask(frame: np.ndarray, bg: np.ndarray,
                    p: SilhouetteParams = SilhouetteParams()) -> np.ndarray:
    """Binary foreground (uint8 0/1) of a BGR frame against a BGR background."""
    diff = cv2.absdiff(frame, bg)
    b_, g_, r_ = cv2.split(diff)
    d = cv2.max(cv2.max(b_, g_), r_)
    hist = cv2.calcHist([d], [0], None, [256], [0, 256]).ravel()
    med = float(np.searchsorted(np.cumsum(hist), 0.5 * hist.sum()))
    sigma = 1.4826 * med  # most pixels are background: the median difference is noise
    thr = max(p.min_thr, p.k_noise * sigma)
    fg = d > thr
    idx = np.flatnonzero(fg)
    if idx.size:
        # shadow test on the candidates only (normalized-RGB chromaticity, brightness ratio)
        f = frame.reshape(-1, 3)[idx].astype(np.float32)
        b = bg.reshape(-1, 3)[idx].astype(np.float32)
        fs = f.sum(axis=1) + 1.0
        bs = b.sum(axis=1) + 1.0
        ratio = fs / bs
        chroma = np.abs(f / fs[:, None] - b / bs[:, None]).sum(axis=1)
        shadow = (ratio > p.shadow_lo) & (ratio < p.shadow_hi) & (chroma < p.shadow_chroma)
        fg.ravel()[idx[shadow]] = False
    m = fg.astype(np.uint8)
    if p.open_px:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disc(p.open_px))
    if p.close_px:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _disc(p.close_px))
    return m


_DISCS: dict[int, np.ndarray] = {}


def _disc(r: int) -> np.ndarray:
    if r not in _DISCS:
        _DISCS[r] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return _DISCS[r]
