"""Frame sources: stream a video file frame by frame (never the whole video in memory)."""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from .errors import MocapError


@dataclass
class VideoInfo:
    path: Path
    fps: float
    width: int
    height: int
    frames: int  # as reported by the container (may be approximate)


def open_video(path: str | Path) -> tuple[cv2.VideoCapture, VideoInfo]:
    """Open a video, checking that it exists and that a first frame decodes."""
    p = Path(path)
    if not p.is_file():
        raise MocapError(f"{p}: no such video file")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        raise MocapError(f"{p}: not a readable video")
    info = VideoInfo(p, float(cap.get(cv2.CAP_PROP_FPS) or 0.0),
                     int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
                     int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
                     int(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
    if info.width <= 0 or info.height <= 0:
        cap.release()
        raise MocapError(f"{p}: video has no frames")
    if not np.isfinite(info.fps) or info.fps <= 0 or info.fps > 1000:
        info.fps = 25.0
    return cap, info


def iter_frames(path: str | Path, start: int = 0, stop: int | None = None
                ) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(index, BGR uint8 frame)`` one at a time."""
    cap, _ = open_video(path)
    try:
        if start:
            cap.set(cv2.CAP_PROP_POS_FRAMES, start)
        i = start
        got_any = False
        while stop is None or i < stop:
            ok, frame = cap.read()
            if not ok:
                break
            got_any = True
            yield i, frame
            i += 1
        if not got_any:
            raise MocapError(f"{path}: video has no decodable frames")
    finally:
        cap.release()


def read_frame(path: str | Path, index: int) -> np.ndarray:
    """One frame by index (BGR)."""
    for _, f in iter_frames(path, index, index + 1):
        return f
    raise MocapError(f"{path}: no frame {index}")


class _Decoder:
    """Frames of an open capture in order, optionally decoded ahead on a second thread.

    OpenCV releases the GIL while it decodes, so a reader thread overlaps decoding with
    the tracking of the previous frames; a small queue bounds the memory it uses.

    A frame whose content is no longer needed can be handed back (:meth:`recycle`) to
    be decoded into again: a fresh HD frame is megabytes of new pages to fault in.  On
    the shipped 1768x994 clip, decoding a frame and keeping a reduced copy cost
    6.5-6.8 ms a frame with a new array per frame against 5.0-5.3 ms into one reused
    buffer (one core).
    """

    def __init__(self, cap: cv2.VideoCapture, ahead: int = 0):
        self.cap = cap
        self._eof = False
        self.last_ms = float("nan")
        self._q: queue.Queue | None = None
        self._free: queue.SimpleQueue = queue.SimpleQueue()  # buffers to decode into
        if ahead > 0:
            self._stop = threading.Event()
            self._q = queue.Queue(maxsize=ahead)
            self._t = threading.Thread(target=self._run, daemon=True)
            self._t.start()

    def recycle(self, frame: np.ndarray) -> None:
        """Decode a later frame into ``frame``'s memory (the caller drops every view of it)."""
        self._free.put(frame)

    def _grab(self) -> tuple[np.ndarray | None, float]:
        """Decode one frame; with it, its presentation time (ms) as the container says."""
        try:
            buf = self._free.get_nowait()
        except queue.Empty:
            buf = None
        ok, f = self.cap.read(buf)
        if not ok:
            return None, float("nan")
        return f, float(self.cap.get(cv2.CAP_PROP_POS_MSEC))

    def _run(self) -> None:
        while not self._stop.is_set():
            item = self._grab()
            while not self._stop.is_set():
                try:
                    self._q.put(item, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if item[0] is None:
                return

    def read(self) -> np.ndarray | None:
        """The next frame, or None at the end (and at every call after it); its
        timestamp (ms) is then :attr:`last_ms`."""
        if self._eof:
            return None
        f, self.last_ms = self._grab() if self._q is None else self._q.get()
        self._eof = f is None
        return f

    def close(self) -> None:
        if self._q is not None:
            self._stop.set()
            self._t.join()
            self._q = None
        self.cap.release()


class FrameSource:
    """One decoding pass over a video, its first frames held back for the set-up.

    The set-up (background median, the walker's size) needs frames before tracking can
    start; decoding the video twice for it cost as much as the tracking on HD video.
    :meth:`read_head` decodes the first ``n`` frames and keeps a reduced copy of each
    (``reduce``, e.g. to the analysis scale); :meth:`frames` then yields those copies
    first (``frame_scale`` < 1: video pixels -> these pixels), each released as it is
    yielded, and goes on decoding from where the head stopped (``frame_scale`` 1).
    Peak memory is the head, whatever the video's length.
    """

    def __init__(self, path: str | Path, threads: int = 1):
        self.path = Path(path)
        self.threads = threads
        cap, self.info = open_video(self.path)
        self._dec = _Decoder(cap, 8 if threads > 1 else 0)
        self.head: list[np.ndarray | None] = []
        self.head_scale = 1.0
        self.times: list[float] = []  # seconds from the first frame, per decoded frame
        self._t0 = 0.0                # the first frame's container timestamp (s)

    def read_head(self, n: int, reduce: Callable[[np.ndarray], np.ndarray],
                  scale: float) -> list[np.ndarray]:
        """Decode up to ``n`` frames from the start; keep and return ``reduce(frame)``."""
        if self.head:
            raise RuntimeError("read_head is called once, before frames()")
        self.head_scale = scale
        while len(self.head) < n:
            f = self._next()
            if f is None:
                break
            r = reduce(f)
            self.head.append(r)
            if not np.may_share_memory(r, f):
                self._dec.recycle(f)  # only its reduced copy is kept
        return list(self.head)

    def _next(self) -> np.ndarray | None:
        """The next decoded frame (None at the end), its time recorded."""
        f = self._dec.read()
        if f is not None:
            self._stamp()
        return f

    def _stamp(self) -> None:
        """Record the frame just decoded's time: the container's timestamp from the
        first frame's (a phone's variable frame rate), or one frame period after the
        previous one where the container has none or it does not increase."""
        t = self._dec.last_ms / 1000.0
        fps = self.info.fps if self.info.fps > 0 else 25.0
        if not self.times:
            self._t0 = t if np.isfinite(t) else 0.0
            self.times.append(0.0)
            return
        t = t - self._t0
        prev = self.times[-1]
        self.times.append(t if np.isfinite(t) and t > prev else prev + 1.0 / fps)

    def time_s(self, index: int) -> float:
        """Seconds from the first frame to frame ``index`` (decoded already)."""
        return self.times[index]

    def restart(self) -> None:
        """Forget the head and decode again from the first frame (a second pass)."""
        self._dec.close()
        cap, self.info = open_video(self.path)
        self._dec = _Decoder(cap, 8 if self.threads > 1 else 0)
        self.head, self.head_scale = [], 1.0
        self.times, self._t0 = [], 0.0

    def frames(self) -> Iterator[tuple[int, np.ndarray, float]]:
        """Yield ``(index, BGR frame, frame_scale)`` for every frame, in order, once."""
        got_any = False
        try:
            for i in range(len(self.head)):
                f, self.head[i] = self.head[i], None  # release as we go
                got_any = True
                yield i, f, self.head_scale
            i = len(self.head)
            while True:
                f = self._next()
                if f is None:
                    break
                got_any = True
                yield i, f, 1.0
                i += 1
            if not got_any:
                raise MocapError(f"{self.path}: video has no decodable frames")
        finally:
            self.close()

    def close(self) -> None:
        self._dec.close()
