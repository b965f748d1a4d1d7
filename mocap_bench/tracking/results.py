"""What the tracker yields per frame; writers (CSV, rerun, viser) consume these."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LimbState:
    """One limb's particle set after weighing: (N, d) particles, (N,) log-weights."""

    limb: str
    names: tuple[str, ...]
    particles: np.ndarray
    logw: np.ndarray
    ess: float
    estimate: np.ndarray


@dataclass
class FrameResult:
    """The tracker's output for one video frame.

    ``posture`` (12,) is NaN when unknown (status ``lost``); ``predicted`` is the dynamic
    model's eq. 6 mean before the image was looked at; ``xy_logpef`` the log-PEF over the
    global-position search grid (rows: y offsets, columns: x offsets, in video pixels
    ``xy_offsets``).
    """

    index: int
    time_s: float
    status: str
    posture: np.ndarray
    phase: float = float("nan")
    keypoints: np.ndarray | None = None
    predicted: np.ndarray | None = None
    limbs: dict = field(default_factory=dict)
    xy_logpef: np.ndarray | None = None
    xy_offsets: tuple | None = None
    error: float = float("nan")
    body_height: float = float("nan")
    direction: int = 0
    event: str = ""              # e.g. "reinitialized", "failure: ..."
    crop_origin: np.ndarray | None = None
    scale: float = float("nan")
    obs: object | None = None    # the frame's Observation (image, features) for loggers
    shape: object | None = None  # the BodyShape used (video pixels)
    lens: object | None = None   # her sides' depths the limbs were drawn with (pinhole.Lens)

    @staticmethod
    def unknown(index: int, time_s: float, status: str = "lost", event: str = "") -> "FrameResult":
        return FrameResult(index, time_s, status, np.full(12, np.nan), event=event)
