"""Resampling video frames to the working scale, fast and region by region.

A 1768x994 frame reduced to a third by ``cv2.INTER_AREA`` costs ~9 ms -- more than
decoding it.  The same reduction as exact 2x2 halvings (OpenCV's integer-factor area
path, ~0.6 ms each) followed by one bilinear step of less than 2x costs ~1.3 ms and
averages as well (each halving is a box filter, so the final bilinear step never
aliases more than a 2x reduction does).

:func:`scale_region` computes the same working-scale pixels for a window only, from
the video crop under it: while the walker is followed only the window around her is
resampled (DESIGN.md §6, work on a crop around the person).  Both functions share one
pixel mapping, so a region equals the same window of the whole resampled frame (to
the 1/32 pixel of ``warpAffine``'s sub-pixel table).
"""

from __future__ import annotations

import cv2
import numpy as np


def target_size(shape: tuple[int, ...], scale: float) -> tuple[int, int]:
    """(width, height) of a frame of ``shape`` resized by ``scale`` (as ``cv2.resize``)."""
    return max(1, int(round(shape[1] * scale))), max(1, int(round(shape[0] * scale)))


def halvings(shape: tuple[int, ...], size: tuple[int, int]) -> int:
    """Exact halvings :func:`scale_frame` applies to a frame of ``shape`` for ``size``."""
    return _levels(shape[1], shape[0], size[0], size[1])


def _levels(w: int, h: int, tw: int, th: int) -> int:
    """How many exact halvings keep the frame at least as large as the target."""
    n = 0
    while (w >> (n + 1)) >= tw and (h >> (n + 1)) >= th and (w >> (n + 1)) > 0:
        n += 1
    return n


def _halve(img: np.ndarray, times: int) -> np.ndarray:
    for _ in range(times):
        h, w = img.shape[0] // 2, img.shape[1] // 2
        img = cv2.resize(img[:2 * h, :2 * w], (w, h), interpolation=cv2.INTER_AREA)
    return img


def scale_frame(frame: np.ndarray, scale: float, size: tuple[int, int] | None = None
                ) -> np.ndarray:
    """Resize a frame by ``scale`` (or to ``size`` = (width, height)).

    Exact halvings down to less than twice the target, then bilinear.
    """
    if size is None and abs(scale - 1.0) < 1e-6:
        return frame
    tw, th = size or target_size(frame.shape, scale)
    if (tw, th) == (frame.shape[1], frame.shape[0]):
        return frame
    L = _levels(frame.shape[1], frame.shape[0], tw, th)
    if L == 0 and size is None:  # less than 2x: bilinear by the factor itself
        return cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    img = _halve(frame, L)
    if (tw, th) == (img.shape[1], img.shape[0]):
        return img
    return cv2.resize(img, (tw, th), interpolation=cv2.INTER_LINEAR)


def scale_region(frame: np.ndarray, size: tuple[int, int],
                 box: tuple[int, int, int, int]) -> np.ndarray:
    """``scale_frame(frame, size=size)[y0:y1, x0:x1]`` computed from the crop under it.

    Parameters
    ----------
    frame : the video frame.
    size : (width, height) of the whole working-scale frame.
    box : (x0, y0, x1, y1) window in working-scale pixels.
    """
    x0, y0, x1, y1 = box
    H, W = frame.shape[:2]
    tw, th = size
    L = _levels(W, H, tw, th)
    k = 1 << L
    lw, lh = W >> L, H >> L                  # the halved frame's size
    rx, ry = lw / tw, lh / th                # bilinear step: halved pixels per working pixel
    # halved-frame pixels the bilinear step reads for this window (one of margin)
    u0 = max(0, int(np.floor((x0 + 0.5) * rx - 0.5)) - 1)
    v0 = max(0, int(np.floor((y0 + 0.5) * ry - 0.5)) - 1)
    u1 = min(lw, int(np.ceil((x1 - 0.5) * rx - 0.5)) + 2)
    v1 = min(lh, int(np.ceil((y1 - 0.5) * ry - 0.5)) + 2)
    crop = _halve(frame[v0 * k:v1 * k, u0 * k:u1 * k], L)
    if (lw, lh) == (tw, th):
        return crop[y0 - v0:y1 - v0, x0 - u0:x1 - u0]
    M = np.array([[rx, 0.0, (x0 + 0.5) * rx - 0.5 - u0],
                  [0.0, ry, (y0 + 0.5) * ry - 0.5 - v0]])
    return cv2.warpAffine(crop, M, (x1 - x0, y1 - y0),
                          flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)
