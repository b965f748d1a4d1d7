"""MotionSequence: the one type every motion importer returns.

A sequence holds the ten sagittal joint angles of DESIGN.md §2 per frame, in degrees,
at a frame rate, with an optional root trajectory and gait events.  Joints a source
does not cover (the C3D treadmill recording has no arm markers) are NaN columns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import MocapError
from ..pose import ANGLE_NAMES


@dataclass
class MotionSequence:
    """Joint angles of one recorded walk.

    Attributes
    ----------
    angles : (N, 10) float array
        Degrees, contract order (``pose.ANGLE_NAMES``); NaN where a joint is not covered.
    fps : float
        Frames per second.
    source : str
        Where it came from (file name and format), for provenance in models and reports.
    root : (N, 3) float array or None
        Root (pelvis) trajectory in metres, x forward, y up, z right, when the source has one.
    events : dict
        Gait events in seconds, e.g. ``{"l_foot_strike": array([...])}``.
    loop : bool
        True when the clip is one cycle meant to be looped (DeepMimic ``"Loop": "wrap"``).
    """

    angles: np.ndarray
    fps: float
    source: str
    root: np.ndarray | None = None
    events: dict = field(default_factory=dict)
    loop: bool = False

    def __post_init__(self) -> None:
        self.angles = np.asarray(self.angles, dtype=float)
        if self.angles.ndim != 2 or self.angles.shape[1] != len(ANGLE_NAMES):
            raise MocapError(f"{self.source}: angles must be (frames, 10), got {self.angles.shape}")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise MocapError(f"{self.source}: frame rate must be positive, got {self.fps}")
        if len(self.angles) < 2:
            raise MocapError(f"{self.source}: needs at least 2 frames, got {len(self.angles)}")

    @property
    def n_frames(self) -> int:
        return int(self.angles.shape[0])

    @property
    def duration(self) -> float:
        return self.n_frames / self.fps

    @property
    def covered(self) -> np.ndarray:
        """(10,) bool: which joints the source covers (not all-NaN)."""
        return ~np.all(np.isnan(self.angles), axis=0)

    def times(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.fps

    def sliced(self, start_s: float | None, end_s: float | None) -> "MotionSequence":
        """The frames with ``start_s <= t < end_s`` (seconds); events shifted to match."""
        t = self.times()
        a = -np.inf if start_s is None else start_s
        b = np.inf if end_s is None else end_s
        keep = (t >= a - 1e-9) & (t < b - 1e-9)
        if keep.sum() < 2:
            raise MocapError(f"{self.source}: the slice {start_s}:{end_s} s holds no frames")
        t0 = t[keep][0]
        ev = {k: v[(v >= t0) & (v < t[keep][-1] + 1e-9)] - t0 for k, v in self.events.items()}
        root = None if self.root is None else self.root[keep]
        tag = f"@{'' if start_s is None else f'{start_s:g}'}:{'' if end_s is None else f'{end_s:g}'}"
        return MotionSequence(self.angles[keep], self.fps, self.source + tag, root, ev, False)

    def resampled(self, fps: float) -> "MotionSequence":
        """The same motion at another frame rate (cubic B-spline per joint, paper §2.1).

        A looping clip is resampled periodically so that its end joins its start.
        """
        from scipy.interpolate import make_interp_spline  # lazily: 0.4 s to import

        t_new = np.arange(0.0, self.duration - 1e-9 if self.loop else
                          (self.n_frames - 1) / self.fps + 1e-9, 1.0 / fps)
        t = self.times()
        a = self.angles
        if self.loop:
            t = np.append(t, self.duration)
            a = np.vstack([a, a[:1]])
        out = np.full((len(t_new), a.shape[1]), np.nan)
        for j in np.flatnonzero(~np.all(np.isnan(a), axis=0)):
            k = 3 if len(t) > 3 else 1
            bc = "periodic" if self.loop and k == 3 else None
            out[:, j] = make_interp_spline(t, a[:, j], k=k, bc_type=bc)(t_new)
        root = None
        if self.root is not None:
            root = np.stack([np.interp(t_new, self.times(), self.root[:, i]) for i in range(3)], 1)
        return MotionSequence(out, fps, self.source, root, dict(self.events), self.loop)
