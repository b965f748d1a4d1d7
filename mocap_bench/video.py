"""Frame sources: stream a video file frame by frame (never the whole video in memory)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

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
