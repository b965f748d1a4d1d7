"""From a video to per-frame evidence: background, working scale, the walker's blob, features.

Set-up (once per video, in the same decoding pass as the tracking): the first frames
(up to ``HEAD_MB`` of them at the analysis scale, ~280 of 1080p video, the whole of a
short clip) are decoded once and held (:class:`~mocap_bench.video.FrameSource`); the
background (given, or the temporal median of frames sampled from them), the per-pixel
noise and the walker's height from their person-like blobs, which fixes the working
scale (features.WORK_HEIGHT pixels per body height).  Then :meth:`FramePipeline.frames`
yields an :class:`Observation` per frame: the held frames first, then the rest of the
video as it is decoded (never the whole video in memory).  A walker so small that the
analysis scale is too coarse for her costs a second pass at full resolution.  A noisy
video (the background's median temporal spread above ``SilhouetteParams.smooth_noise``)
has its frames and background smoothed for the silhouette only
(:func:`~.silhouette.smoothing_sigma`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..errors import MocapError
from ..video import FrameSource
from .background import load_background, median_background, temporal_median, temporal_spread
from .resample import halvings, scale_frame, scale_region, target_size
from .blobs import Blob, BlobFollower, find_blobs, person_fill
from .features import FrameFeatures, crop_box, extract_features, working_scale
from .silhouette import (SilhouetteParams, compensate_exposure, foreground_mask, noise_floors,
                         smoothed, smoothing_sigma)


@dataclass
class Observation:
    """One frame's evidence.  ``feats``/``blob`` are None while no walker is followed."""

    index: int
    frame: np.ndarray | None          # the input frame (BGR, video pixels); None: not kept
    feats: FrameFeatures | None
    blob: Blob | None                 # in working-scale pixels
    scale: float                      # video -> working
    mask: np.ndarray | None = None    # full working-scale foreground (all blobs)
    frame_scale: float = 1.0          # video -> ``frame`` pixels (< 1: a set-up copy)
    occluded: bool = False            # something merged with the walker (the follower's view)
    time_s: float = float("nan")      # seconds from the first frame (the video's timestamps)

    def blob_video(self) -> tuple[float, float, float, float] | None:
        """The walker's bbox (x0, y0, x1, y1) in video pixels."""
        if self.blob is None:
            return None
        b = self.blob
        return (b.x0 / self.scale, b.y0 / self.scale, b.x1 / self.scale, b.y1 / self.scale)


def estimate_walker_height(frames: list[np.ndarray], bg: np.ndarray,
                           p: SilhouetteParams = SilhouetteParams(),
                           noise: np.ndarray | None = None, threads: int = 1) -> float | None:
    """Median height (pixels of these frames) of the tallest person-like blob per frame.

    ``threads`` > 1: the frames' silhouettes on that many threads (OpenCV and NumPy
    release the GIL on whole frames; the result is the same)."""
    H = bg.shape[0]
    floors = None if noise is None else noise_floors(noise, p)

    def tallest(f: np.ndarray) -> int | None:
        blobs, _ = find_blobs(foreground_mask(f, bg, p, noise, floors),
                              min_area=int(0.002 * bg.size / 3))
        ok = [b.h for b in blobs if b.h >= 0.12 * H and b.h >= 1.15 * b.w and person_fill(b)
              and b.x0 > 1 and b.x1 < bg.shape[1] - 1]
        return max(ok) if ok else None

    if threads > 1 and len(frames) > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(threads) as ex:
            found = list(ex.map(tallest, frames))
    else:
        found = [tallest(f) for f in frames]
    hs = [h for h in found if h is not None]
    return float(np.median(hs)) if len(hs) >= 2 else None


CAMERA_SHIFT_FRAC = 0.005
"""A median shift of the frames against the background above this fraction of the
frame height is a moving camera (1.4 px in a 288-line video: there a +-3 px shake took
a walk's legs from 1.86 to 2.44 deg, +-6 px lost her entirely; the shipped real clip,
on a tripod, shows 0.2 px in 994 lines)."""


def camera_moves(shift_px: float, height: int) -> bool:
    return shift_px > CAMERA_SHIFT_FRAC * height


def camera_moves_text(shift_px: float) -> str:
    """The words every message about a moving camera starts with."""
    return f"the camera moves (the scene shifts by {shift_px:.1f} px from frame to frame)"


def camera_shift(frames: list[np.ndarray], bg: np.ndarray) -> float:
    """Median translation (pixels of these frames) of the frames against the background:
    ~0 for a camera on a tripod, a few pixels for a hand-held one.

    Phase correlation of the grey images (a Hanning window against the borders) finds
    the shift of the whole scene; the walker covers a small part of it.  The background
    here is the median of these same frames, so a shaking camera gives each frame's
    deviation from the mean position.
    """
    if not frames:
        return 0.0
    # at most 12 frames at about 160 lines: sub-pixel there is 0.5 % of the height,
    # the threshold, in ~10 ms instead of 0.3 s for 40 frames of 400 lines
    k = min(1.0, 160.0 / bg.shape[0])
    size = (max(8, int(round(bg.shape[1] * k))), max(8, int(round(bg.shape[0] * k))))

    def g(im: np.ndarray) -> np.ndarray:
        im = cv2.resize(im, size, interpolation=cv2.INTER_AREA) if k < 1.0 else im
        return cv2.cvtColor(im, cv2.COLOR_BGR2GRAY).astype(np.float32)

    b = g(bg)
    win = cv2.createHanningWindow(size, cv2.CV_32F)
    pick = np.linspace(0, len(frames) - 1, min(12, len(frames))).round().astype(int)
    shifts = []
    for i in sorted(set(pick.tolist())):
        (dx, dy), _ = cv2.phaseCorrelate(b, g(frames[i]), win)
        shifts.append(float(np.hypot(dx, dy)) / k)
    return float(np.median(shifts))


HEAD_MB = 240.0
"""Memory for the first frames held at the analysis scale (~280 frames of 1080p video)."""


class FramePipeline:
    """Stream a video as Observations of one walker.

    Parameters
    ----------
    video : path of the input video.
    background : optional background image path (otherwise estimated from the video).
    keep_mask : also return each frame's full foreground mask (for logging and overlays).
    samples : frames of the head sampled for the background median and the noise.
    head_mb : memory for the first frames, held at the analysis scale for the set-up.
    threads : > 1 decodes on a second thread (:class:`~mocap_bench.video.FrameSource`).
    """

    def __init__(self, video: str | Path, background: str | Path | None = None,
                 sil_params: SilhouetteParams = SilhouetteParams(), keep_mask: bool = False,
                 samples: int = 40, head_mb: float = HEAD_MB, threads: int = 1):
        self.video = Path(video)
        self.source = FrameSource(self.video, threads)
        try:
            self._set_up(background, sil_params, keep_mask, samples, head_mb)
        except BaseException:
            self.source.close()
            raise

    def _set_up(self, background, sil_params, keep_mask, samples, head_mb) -> None:
        self.info = self.source.info
        self.sil_params = sil_params
        self.keep_mask = keep_mask
        W, H = self.info.width, self.info.height
        s0 = min(1.0, 400.0 / H)
        bg_full = load_background(background, (W, H)) if background else None
        # one decoding pass: the first frames, at the analysis scale, serve the set-up
        # (background, noise, the walker's height) and are then tracked from memory
        per_frame = 3.0 * round(W * s0) * round(H * s0)
        n_head = max(samples, int(head_mb * 2**20 / per_frame))
        # a frame under ~800 lines is reduced by area averaging, here and again to the
        # working scale (one bilinear step of 0.7, then another of 0.6, would alias where
        # the old single INTER_AREA step did not); larger ones by exact halvings first,
        # which prefilter, and a bilinear remainder (fast: HD video is where time goes)
        self.area_head = 0.5 < s0 < 1.0
        head = self.source.read_head(n_head, lambda f: self._reduce(f, s0), s0)
        if len(head) < 3:
            raise MocapError(f"{self.video}: too few frames ({len(head)}) to track")
        pick = np.linspace(0, len(head) - 1, samples).round().astype(int)
        sampled = [head[i] for i in sorted(set(pick.tolist()))]
        del head
        bg0 = scale_frame(bg_full, s0) if bg_full is not None else temporal_median(sampled)
        # frames of another exposure (a cloud, auto-exposure) brought back to the
        # median's, and the median taken again from them
        comp = [compensate_exposure(f, bg0) for f in sampled]
        if any(c is not f for c, f in zip(comp, sampled)):
            sampled = comp
            if bg_full is None:
                bg0 = temporal_median(sampled)
        noise0 = temporal_spread(sampled, bg0)
        # a camera that is not still: each sampled frame's shift against the median
        # (phase correlation, at the analysis scale); reported, not compensated
        self.camera_shift_px = camera_shift(sampled, bg0) / s0
        # a noisy video: frames and background smoothed before the difference, here and
        # in every frame (silhouette.smoothing_sigma; 0 for clean video).  The same
        # sigma in pixels at both scales: here the analysis scale's, only to find her
        # height (the working scale is not known yet)
        self.noise_level = float(np.median(noise0))
        self.smooth = smoothing_sigma(self.noise_level, sil_params)
        if self.smooth > 0:
            look = [smoothed(f, self.smooth) for f in sampled]
            bg_s = smoothed(bg0, self.smooth)
            h0 = estimate_walker_height(look, bg_s, sil_params, temporal_spread(look, bg_s),
                                        self.source.threads)
        else:
            h0 = estimate_walker_height(sampled, bg0, sil_params, noise0, self.source.threads)
        if h0 is None:
            if camera_moves(self.camera_shift_px, H):
                raise MocapError(f"{self.video}: {camera_moves_text(self.camera_shift_px)}: "
                                 "mocap-bench needs a still camera")
            raise MocapError(f"{self.video}: nobody found walking in the video "
                             "(no person-sized moving blob)")
        self.body_height_guess = h0 / s0
        self.scale = working_scale(self.body_height_guess)
        small = self.scale > 1.05 * s0  # a small walker: the head is too coarse to track
        if bg_full is not None:
            self.bg = scale_frame(bg_full, self.scale)
        elif small:
            self.bg = median_background(self.video, self.scale, samples)
        else:
            self.bg = self._reduce(bg0, self.scale / s0)  # as its frames
        if small:
            self.source.restart()  # decode again at full resolution (a second pass)
        self.size_w = (self.bg.shape[1], self.bg.shape[0])
        self.bg_edges = self.bg   # the background the edges are read against
        if self.smooth > 0:   # the noise of the smoothed working-scale frames themselves
            self.bg = smoothed(self.bg, self.smooth)
            if self.sil_params.smooth_edges:
                self.bg_edges = self.bg
            self.noise = temporal_spread(
                [smoothed(self._reduce(f, self.scale / s0, self.size_w), self.smooth)
                 for f in sampled], self.bg)
        else:
            self.noise = cv2.resize(noise0, self.size_w, interpolation=cv2.INTER_LINEAR)
        self.floors = noise_floors(self.noise, self.sil_params)
        self.min_area = int(0.0015 * self.size_w[0] * self.size_w[1])

    def _reduce(self, img: np.ndarray, scale: float,
                size: tuple[int, int] | None = None) -> np.ndarray:
        """The held frames' resampling (and their background's): area averaging for a
        video under ~800 lines, exact halvings and a bilinear remainder otherwise."""
        if self.area_head:
            return cv2.resize(img, size or target_size(img.shape, scale),
                              interpolation=cv2.INTER_AREA)
        return scale_frame(img, scale, size)

    def new_follower(self, person: int = 1) -> BlobFollower:
        """A walker search at the working scale (``person``: which of several walkers,
        by height; 1 = the tallest)."""
        return BlobFollower(self.size_w, expected_height=self.body_height_guess * self.scale,
                            memory_frames=int(round(self.info.fps)), fps=self.info.fps,
                            person=person)

    def observe(self, index: int, frame: np.ndarray, follower: BlobFollower,
                margin: float = 0.15, frame_scale: float = 1.0) -> Observation:
        """Evidence of one frame (``frame_scale``: video -> ``frame`` pixels; its time is
        the source's record of its timestamp).

        While the walker is followed, the silhouette and blobs are computed only in a
        window around its predicted position (DESIGN.md §6: work on a crop around the
        person); otherwise on the whole frame.  A frame more than twice the working
        size is resampled only in that window (:func:`~.resample.scale_region`).
        """
        W, H = self.size_w
        if follower.walker is not None:
            px, py = follower.predicted()
            h = follower.height
            rx0, rx1 = int(max(0, px - 0.9 * h)), int(min(W, px + 0.9 * h))
            ry0, ry1 = int(max(0, py - 0.9 * h)), int(min(H, py + 0.9 * h))
        else:
            rx0, ry0, rx1, ry1 = 0, 0, W, H
        if rx1 - rx0 < 8 or ry1 - ry0 < 8:
            rx0, ry0, rx1, ry1 = 0, 0, W, H
        crop = halvings(frame.shape, self.size_w) > 0 and (rx1 - rx0) * (ry1 - ry0) < W * H
        if crop:  # resample only the window (and, below, the feature box)
            fw = np.empty((H, W, 3), np.uint8)
            fw[ry0:ry1, rx0:rx1] = scale_region(frame, self.size_w, (rx0, ry0, rx1, ry1))
        elif frame_scale != 1.0 and self.area_head:
            fw = self._reduce(frame, self.scale / frame_scale, self.size_w)
        else:
            fw = scale_frame(frame, self.scale / frame_scale)
            if fw.shape[:2] != self.bg.shape[:2]:
                fw = cv2.resize(fw, self.size_w, interpolation=cv2.INTER_LINEAR)
        region = fw[ry0:ry1, rx0:rx1]
        if self.smooth > 0:   # a noisy video: the window smoothed as its background was
            region = smoothed(region, self.smooth)
            if self.sil_params.smooth_edges:
                if np.shares_memory(fw, frame):   # (at scale 1: the frame itself, as read)
                    fw = fw.copy()
                fw[ry0:ry1, rx0:rx1] = region
        # a cloud or auto-exposure: the window back to the background's brightness
        region = compensate_exposure(region, self.bg[ry0:ry1, rx0:rx1])
        mask = foreground_mask(region, self.bg[ry0:ry1, rx0:rx1], self.sil_params,
                               self.noise[ry0:ry1, rx0:rx1], self.floors[ry0:ry1, rx0:rx1])
        # the height of the person looked for: the followed walker's, else the set-up's
        person_h = (follower.height if follower.walker is not None and follower.height
                    else self.body_height_guess * self.scale)
        blobs, lab = find_blobs(mask, self.min_area, offset=(rx0, ry0), person_h=person_h)
        blob = follower.update(blobs)
        feats = None
        if blob is not None:
            box = crop_box((blob.x0, blob.y0, blob.x1, blob.y1), self.size_w, margin)
            if crop and not (box[0] >= rx0 and box[1] >= ry0 and box[2] <= rx1
                             and box[3] <= ry1):
                fw[box[1]:box[3], box[0]:box[2]] = scale_region(frame, self.size_w, box)
            feats = extract_features(fw, lab.mask_of(blob, mask, box), box, self.scale,
                                     bg_w=self.bg_edges)
        full = None
        if self.keep_mask:
            full = np.zeros((H, W), np.uint8)
            full[ry0:ry1, rx0:rx1] = mask
        time_s = (self.source.time_s(index) if index < len(self.source.times)
                  else index / self.info.fps)
        return Observation(index, frame, feats, blob, self.scale, full, frame_scale,
                           bool(follower.occluded), float(time_s))

    def frames(self, start: int = 0, stop: int | None = None, margin: float = 0.15
               ) -> Iterator[Observation]:
        """Yield one Observation per frame from ``start`` (one decoding pass)."""
        follower = self.new_follower()
        self.follower = follower
        for i, frame, fs in self.source.frames():
            if stop is not None and i >= stop:
                break
            if i >= start:
                yield self.observe(i, frame, follower, margin, fs)
