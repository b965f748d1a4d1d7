"""Run the tracker on a video and write the track folder: the ``track`` command's body."""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..assets import asset
from ..errors import Interrupted, MocapError
from ..io.track_writer import TrackWriter
from ..motion.model import MotionModel
from ..vision.pipeline import camera_moves, camera_moves_text
from .tracker import Tracker, TrackerSettings

DEFAULT_MODEL = "model_default.npz"


def clock(seconds: float) -> str:
    """``m:ss`` (or ``h:mm:ss``) for a progress line."""
    s = int(round(seconds))
    h, m = divmod(s // 60, 60)
    return f"{h}:{m:02d}:{s % 60:02d}" if h else f"{m}:{s % 60:02d}"


def tracker_settings(settings: TrackerSettings | None, arm_particles: int | None = None,
                     leg_particles: int | None = None, seed: int | None = None
                     ) -> TrackerSettings:
    """The settings a track runs with, as summary.json ``settings`` records them: the
    given ones (or the defaults) with the particle counts and seed that are not None
    (a ``--set seed=1`` in the settings holds unless a seed is passed too)."""
    st = settings or TrackerSettings()
    given = {k: v for k, v in (("arm_particles", arm_particles),
                               ("leg_particles", leg_particles), ("seed", seed)) if v is not None}
    return replace(st, **given)


def track_video(video, out, model=None, background=None, arm_particles: int | None = None,
                leg_particles: int | None = None, seed: int | None = None,
                settings: TrackerSettings | None = None,
                sinks: list | None = None, progress: bool = True,
                height_m: float | None = None, threads: int = 1) -> dict:
    """Track ``video`` into the folder ``out``; returns the summary dictionary.

    ``sinks`` are extra consumers of the FrameResult stream (objects with ``add(result)``
    and ``close()``), e.g. a rerun recording.  ``threads`` > 1 decodes the video on a
    second thread, overlapped with the tracking.
    """
    st = tracker_settings(settings, arm_particles, leg_particles, seed)
    if st.arm_particles < 1 or st.leg_particles < 1:
        raise MocapError("particle counts must be positive")
    m = MotionModel.load(model or asset(DEFAULT_MODEL))
    tracker = Tracker(m, st)
    created = _prepare_out(Path(out))
    t0 = time.perf_counter()
    writer = None
    n = 0
    last_print = t0
    interrupted = False
    leans: list[float] = []   # her trunk's lean per tracked frame (BodyShape.lean)
    depths: list[float] = []  # her sides' depth (pinhole.py's delta) per tracked frame
    try:
        # the video frames are kept in the results only for a sink (the rerun
        # recording logs them); the writer needs the estimates alone
        for r in tracker.run(video, background, threads=threads, keep_frames=bool(sinks)):
            if writer is None:
                writer = TrackWriter(out, tracker.pipeline.info.fps, height_m)
            writer.add(r)
            n += 1
            if r.status != "lost" and r.shape is not None:
                leans.append(getattr(r.shape, "lean", 0.0))
                depths.append(r.lens.delta if r.lens is not None else 0.0)
            for s in sinks or []:
                s.add(r)
            now = time.perf_counter()
            if progress and now - last_print > 1.0:
                total = tracker.pipeline.info.frames
                rate = n / (now - t0)
                left = f", {clock(max(total - n, 0) / rate)} left" if total > n else ""
                print(f"\rtracking frame {n}/{total} ({rate:.0f} frames/s{left})   ",
                      end="", file=sys.stderr, flush=True)
                last_print = now
    except KeyboardInterrupt:
        # minutes of work on a long video are worth keeping: the frames done so far
        # become a valid track folder, marked as interrupted
        if writer is None or all(row[2] == "lost" for row in writer.rows):
            _discard(Path(out), created)
            raise
        interrupted = True
    except BaseException:
        _discard(Path(out), created)
        raise
    if progress and n:
        print("\r" + " " * 72 + "\r", end="", file=sys.stderr)
    if writer is None:
        _discard(Path(out), created)
        raise MocapError(f"{video}: no frames")
    dt = time.perf_counter() - t0
    rows = writer.rows
    if all(r[2] == "lost" for r in rows):
        _discard(Path(out), created)
        f = tracker.follower
        if f is not None and f.frontal >= 5:
            raise MocapError(f"{video}: someone walks toward or away from the camera, not "
                             "across it: mocap-bench tracks side views (film the walk from "
                             "the side)")
        pipe = tracker.pipeline
        if pipe is not None and camera_moves(pipe.camera_shift_px, pipe.info.height):
            raise MocapError(f"{video}: {camera_moves_text(pipe.camera_shift_px)} and "
                             "nobody was tracked: mocap-bench needs a still camera")
        if f is not None and f.cut_top >= 5:
            raise MocapError(f"{video}: someone walks across with the top of the body cut "
                             "off by the frame's top edge and nobody was tracked: mocap-bench "
                             "needs the whole body in view (tilt the camera or step back)")
        if f is not None and f.person > max(1, f.most_walkers):
            raise MocapError(f"{video}: --person {f.person}, but at most {f.most_walkers} "
                             "walker(s) were in view at once")
        raise MocapError(f"{video}: nobody was tracked in the video")
    summary = {
        "frames": n, "fps": n / dt, "direction": tracker.direction,
        "body_height_px": tracker.body_height, "body_width_scale": tracker.width_scale,
        "body_height_evidence": tracker.body_evidence,
        # the trunk's lean the tracker found (deg, + forward; median over tracked frames):
        # it places her shoulders and head, the ten angles have no trunk (DESIGN.md §2)
        "trunk_lean_deg": round(float(np.median(leans)), 2) if leans else None,
        # her sides' depths the tracker found (pinhole.py: the hips' lateral offset over
        # her distance; 0 = both sides in one plane; median over tracked frames)
        "side_depth": round(float(np.median(depths)), 4) if depths else None,
        "lr_decisions": tracker.lr_decisions,
        "lr_confirmations": tracker.lr_confirmations,
        "rate_relocations": tracker.rate_relocations,
        "gaps_filled": tracker.gaps_filled,
        "reinitializations": tracker.reinitializations,
        "seed": st.seed, "settings": st.to_dict(), "video": str(video),
        "video_fps": tracker.pipeline.info.fps, "model": str(model or DEFAULT_MODEL),
        "working_scale": tracker.pipeline.scale,
        "camera_shift_px": tracker.pipeline.camera_shift_px,
        # the background's median temporal spread (grey levels) and the smoothing it
        # called for (working px; 0 for clean video: silhouette.smoothing_sigma)
        "noise": {"level": round(tracker.pipeline.noise_level, 3),
                  "smoothing_px": round(tracker.pipeline.smooth, 3)},
        "video_size": [tracker.pipeline.info.width, tracker.pipeline.info.height],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    f = tracker.follower
    if f is not None and f.followed:
        # the fraction of the followed frames in which her blob touched the frame's top or
        # bottom edge: her head or feet out of view (the body height is then too small)
        summary["cut_by_frame"] = {k: v / f.followed for k, v in f.edge_frames.items()}
    if height_m:
        summary["height_m"] = height_m
    if interrupted:
        summary["interrupted"] = True
    summary = writer.close(summary)
    for s in sinks or []:
        s.close()
    if interrupted:
        raise Interrupted(f"interrupted after {n} frames; those are kept in {out} "
                          "(summary.json \"interrupted\": true)")
    return summary


def _prepare_out(out: Path) -> bool:
    """Make sure the track folder can be written before any work; True if made here."""
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise MocapError(f"{out}: cannot write the track folder there "
                         f"({e.strerror or e})") from None
    return created


def _discard(out: Path, created: bool) -> None:
    """Remove the track folder made by :func:`_prepare_out` if nothing was written."""
    if created:
        try:
            out.rmdir()  # only if still empty
        except OSError:
            pass
