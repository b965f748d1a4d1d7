"""Write a track output folder (DESIGN.md §3) from the tracker's FrameResult stream.

posture.csv (with angular velocities as a smoothed derivative), joints2d.csv and
summary.json; each written atomically when the stream ends.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..tracking.results import FrameResult
from .atomic import write_text
from .tables import PostureTable, velocities, write_joints_csv, write_posture_csv


class TrackWriter:
    """Collect per-frame results (a few numbers each) and write the folder at the end."""

    def __init__(self, out: str | Path, fps: float):
        self.out = Path(out)
        self.fps = fps
        self.rows: list[tuple] = []

    def add(self, r: FrameResult) -> None:
        kp = r.keypoints if r.keypoints is not None and r.status != "lost" else np.full((17, 2), np.nan)
        post = r.posture if r.status != "lost" else np.full(12, np.nan)
        self.rows.append((r.index, r.time_s, r.status, post, r.phase if r.status != "lost" else np.nan, kp))

    def close(self, summary: dict) -> None:
        if not self.rows:
            raise ValueError("no frames to write")
        frames = np.array([r[0] for r in self.rows])
        post = np.stack([r[3] for r in self.rows])
        table = PostureTable(frames, np.array([r[1] for r in self.rows]), [r[2] for r in self.rows],
                             post[:, :2], np.array([r[4] for r in self.rows]), post[:, 2:],
                             velocities(post[:, 2:], self.fps))
        self.out.mkdir(parents=True, exist_ok=True)
        write_posture_csv(self.out / "posture.csv", table)
        write_joints_csv(self.out / "joints2d.csv", frames, np.stack([r[5] for r in self.rows]))
        write_text(self.out / "summary.json", json.dumps(summary, indent=1, default=float))
