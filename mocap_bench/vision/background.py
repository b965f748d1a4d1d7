"""Background models for a static camera.

With no background image given, :func:`median_background` takes the per-pixel temporal
median of frames sampled evenly over the video: a walker crossing the frame covers any
one pixel for a small fraction of the time, so the median is the empty scene.  For long
or changing scenes (lighting drifts, things that stop) :class:`AdaptiveBackground` wraps
OpenCV's MOG2 mixture model as the fallback.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import MocapError
from ..video import open_video
from .resample import scale_frame


def sample_frames(video: str | Path, scale: float = 1.0, samples: int = 40,
                  start: int = 0, stop: int | None = None) -> list[np.ndarray]:
    """``samples`` frames spread evenly over the video, at ``scale`` (one decoding pass)."""
    cap, info = open_video(video)
    n = info.frames if info.frames > 0 else 10_000
    stop = n if stop is None else min(stop, n)
    want = set(np.linspace(start, max(start, stop - 1), samples).round().astype(int).tolist())
    out = []
    try:
        if start:
            cap.set(cv2.CAP_PROP_POS_FRAMES, start)
        for i in range(start, stop):
            if not cap.grab():  # demux and decode, but no colour conversion for skipped frames
                break
            if i in want:
                ok, f = cap.retrieve()
                if ok:
                    out.append(scale_frame(f, scale))
    finally:
        cap.release()
    return out


def temporal_median(frames: list[np.ndarray]) -> np.ndarray:
    """Per-pixel median of uint8 frames (the upper median for an even count).

    A bitwise search rather than a sort: the median's bits are fixed from the highest
    down, each by counting (with OpenCV, per frame) the pixels below the candidate value
    -- 8 passes of compare-and-add, about four times faster than NumPy's partition
    along the frames.  The comparison's 255 is -1 modulo 256, so subtracting it from the
    uint8 count adds one (the counts stay below 256): no division by 255 per frame.
    """
    n = len(frames)
    if n < 3:
        raise MocapError(f"too few frames ({n}) to estimate a background")
    k = n // 2   # the k-th smallest value (0-based) is the median
    if n > 255:  # the counts are uint8
        a = np.stack([f.reshape(-1) for f in frames], axis=1)
        a.partition(k, axis=1)
        return a[:, k].reshape(frames[0].shape)
    med = np.zeros_like(frames[0])
    cnt = np.empty_like(med)
    for bit in range(7, -1, -1):
        cand = med | np.uint8(1 << bit)
        cnt[...] = 0
        for f in frames:
            np.subtract(cnt, cv2.compare(f, cand, cv2.CMP_LT), out=cnt)
        np.copyto(med, cand, where=cnt <= k)  # at most k values below: the median >= cand
    return med


def temporal_spread(frames: list[np.ndarray], bg: np.ndarray) -> np.ndarray:
    """Per-pixel robust temporal spread of the frames about the background (float32).

    ``1.4826 * median_t |f_t - bg|`` (the largest channel difference): the noise a pixel
    shows when nothing passes -- flickering foliage and compression noise on texture
    are large, a steady wall is small.  A walker covering the pixel in fewer than half
    the samples does not move the median.
    """
    from .silhouette import difference

    d = [difference(f, bg) for f in frames]
    return 1.4826 * temporal_median(d).astype(np.float32)


def median_background(video: str | Path, scale: float = 1.0, samples: int = 40,
                      start: int = 0, stop: int | None = None) -> np.ndarray:
    """Temporal median of ``samples`` frames spread over the video, at ``scale``."""
    frames = sample_frames(video, scale, samples, start, stop)
    if len(frames) < 3:
        raise MocapError(f"{video}: too few frames ({len(frames)}) to estimate a background")
    return temporal_median(frames)


def load_background(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """Read a background image (BGR), optionally checking it matches the video size."""
    p = Path(path)
    if not p.is_file():
        raise MocapError(f"{p}: no such background image")
    img = cv2.imread(str(p), cv2.IMREAD_COLOR)
    if img is None:
        raise MocapError(f"{p}: not a readable image")
    if size is not None and (img.shape[1], img.shape[0]) != tuple(size):
        raise MocapError(f"{p}: background is {img.shape[1]}x{img.shape[0]}, "
                         f"the video is {size[0]}x{size[1]}")
    return img


class AdaptiveBackground:
    """MOG2 background model (OpenCV) for scenes the median cannot describe.

    ``update(frame)`` returns the foreground mask (uint8 0/255, shadows removed) and
    keeps learning; ``background()`` is the model's current background image.
    """

    def __init__(self, history: int = 300, var_threshold: float = 25.0):
        self.mog = cv2.createBackgroundSubtractorMOG2(history=history,
                                                      varThreshold=var_threshold,
                                                      detectShadows=True)

    def update(self, frame: np.ndarray, rate: float = -1.0) -> np.ndarray:
        m = self.mog.apply(frame, learningRate=rate)
        return np.where(m == 255, 255, 0).astype(np.uint8)  # 127 marks shadows

    def background(self) -> np.ndarray:
        return self.mog.getBackgroundImage()
