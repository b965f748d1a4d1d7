"""Write a track output folder (DESIGN.md §3) from the tracker's FrameResult stream.

posture.csv (with angular velocities as a smoothed derivative), joints2d.csv,
posture_sd.csv (how sure the tracker is: each angle's weighted particle spread and each
limb filter's effective sample size), gait_events.csv (foot strikes and foot offs,
:mod:`~mocap_bench.motion.gait`) and summary.json with its ``gait`` parameters; each
written atomically when the stream ends.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..motion.gait import events_from_keypoints, gait_parameters, passes
from ..pose import ANGLE_IDX
from ..tracking.condensation import normalize, weighted_mean
from ..tracking.results import FrameResult
from .atomic import write_text
from .tables import (PostureTable, velocities, write_events_csv, write_joints_csv,
                     write_posture_csv, write_sd_csv)

LIMB_ORDER = ("l_arm", "r_arm", "l_leg", "r_leg")


def limb_spread(r: FrameResult) -> tuple[np.ndarray, np.ndarray]:
    """(10,) weighted particle std of each angle and (4,) ESS of each limb (NaN: none).

    The spread of the weighted particle set about its weighted mean: how far apart the
    poses are that the PEF still finds plausible -- large for the far arm behind the
    trunk (a flat PEF), small for a leg the image pins down.
    """
    sd = np.full(10, np.nan)
    es = np.full(4, np.nan)
    if r.status == "lost":
        return sd, es
    for j, limb in enumerate(LIMB_ORDER):
        f = r.limbs.get(limb)
        if f is None or len(f.particles) == 0:
            continue
        w = normalize(f.logw)
        mu = weighted_mean(f.particles, w)
        sd[[ANGLE_IDX[n] for n in f.names]] = np.sqrt(w @ (f.particles - mu) ** 2)
        es[j] = f.ess
    return sd, es


class TrackWriter:
    """Collect per-frame results (a few numbers each) and write the folder at the end."""

    def __init__(self, out: str | Path, fps: float, height_m: float | None = None):
        self.out = Path(out)
        self.fps = fps
        self.height_m = height_m
        self.rows: list[tuple] = []
        self.spread: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, r: FrameResult) -> None:
        kp = r.keypoints if r.keypoints is not None and r.status != "lost" else np.full((17, 2), np.nan)
        post = r.posture if r.status != "lost" else np.full(12, np.nan)
        self.rows.append((r.index, r.time_s, r.status, post, r.phase if r.status != "lost" else np.nan, kp,
                          int(r.direction) if r.status != "lost" else 0))
        self.spread.append(limb_spread(r))

    def close(self, summary: dict) -> dict:
        """Write the folder; returns the summary as written (with ``gait``)."""
        if not self.rows:
            raise ValueError("no frames to write")
        frames = np.array([r[0] for r in self.rows])
        post = np.stack([r[3] for r in self.rows])
        times = np.array([r[1] for r in self.rows], float)
        # over the frames' own timestamps (a phone's variable frame rate); over fps only
        # where a row has no time
        timed = bool(np.all(np.isfinite(times)))
        table = PostureTable(frames, times, [r[2] for r in self.rows],
                             post[:, :2], np.array([r[4] for r in self.rows]), post[:, 2:],
                             velocities(post[:, 2:], self.fps, time_s=times if timed else None))
        kps = np.stack([r[5] for r in self.rows])
        summary = dict(summary)
        # each pass in its own walking direction (DESIGN.md §3 passes); frames of a pass
        # whose direction is unknown (0) take the summary's
        direction = np.array([r[6] for r in self.rows])
        summary["passes"] = [{"first": int(frames[p["first"]]), "last": int(frames[p["last"]]),
                              "direction": p["direction"]} for p in passes(direction)]
        if summary["passes"]:
            summary["direction"] = summary["passes"][0]["direction"]
        direction = np.where(direction != 0, direction, int(summary.get("direction", 1) or 1))
        events = events_from_keypoints(kps, direction, self.fps)
        # the events' instants on the rows' own clock (sub-frame instants between rows'
        # times: a variable frame rate's timestamps hold), still indexed by row
        rows = np.arange(len(frames), dtype=float)
        # (untimed rows: the detector's instants on the frame rate's clock, not NaN)
        if timed:
            events = [replace(e, time_s=float(np.interp(e.seconds(self.fps) * self.fps, rows,
                                                        table.time_s)))
                      for e in events]
        H = float(summary.get("body_height_px", float("nan")))
        phase = np.array([r[4] for r in self.rows], float)
        hip_diff = post[:, 2 + ANGLE_IDX["l_hip"]] - post[:, 2 + ANGLE_IDX["r_hip"]]
        summary["gait"] = (gait_parameters(events, kps, direction, self.fps, H, self.height_m,
                                           phase=phase, time_s=table.time_s if timed else None,
                                           hip_diff=hip_diff)
                           if np.isfinite(H) else {})
        # rows -> the video's frame numbers
        events = [replace(e, frame=int(frames[e.frame])) for e in events]
        summary["gait_events"] = len(events)
        self.out.mkdir(parents=True, exist_ok=True)
        write_posture_csv(self.out / "posture.csv", table)
        write_joints_csv(self.out / "joints2d.csv", frames, kps)
        write_sd_csv(self.out / "posture_sd.csv", frames, np.stack([s[0] for s in self.spread]),
                     np.stack([s[1] for s in self.spread]))
        write_events_csv(self.out / "gait_events.csv", events, self.fps)
        write_text(self.out / "summary.json", json.dumps(summary, indent=1, default=float))
        return summary
