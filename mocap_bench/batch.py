"""Track many videos: ``mocap-bench batch`` (DESIGN.md §3 ``batch.csv``, §4).

Each video is one task: :func:`track_one` runs the same :func:`~.tracking.run.track_video`
as ``mocap-bench track`` in a private temporary folder and *returns* the folder's files
(a few hundred kB) with the row of ``batch.csv``.  The driver writes them under the batch
folder (atomically: a temporary folder renamed into place), so workers need no shared
disk -- the same task runs in a local process pool (the default) or on a Ray cluster
(``--ray``, the optional ``cluster`` extra).

Resumable: a video whose folder already holds a complete track made with the same
settings is ``skipped``; a video that fails is ``failed`` with its one-line error and does
not stop the others; Ctrl-C keeps every finished video and writes ``batch.csv`` for them.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

from .errors import MocapError
from .io.atomic import write_text
from .tracking.run import clock

VIDEO_EXT = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")
BATCH_HEADER = ["video", "status", "frames", "tracked_frames", "fps", "cadence_spm",
                "speed_h_per_s", "error"]
TRACK_FILES = ("posture.csv", "joints2d.csv", "posture_sd.csv", "gait_events.csv",
               "summary.json")


@dataclass(frozen=True)
class TrackOptions:
    """The ``track`` options a batch passes to every video (they decide "same settings")."""

    model: str | None = None
    background: str | None = None
    arm_particles: int = 300
    leg_particles: int = 100
    seed: int = 0
    height_m: float | None = None


@dataclass
class BatchRow:
    video: str
    status: str                   # ok, failed, skipped
    frames: int | None = None
    tracked_frames: int | None = None
    fps: float | None = None
    cadence_spm: float | None = None
    speed_h_per_s: float | None = None
    error: str = ""
    files: dict = field(default_factory=dict, repr=False)  # name -> bytes (ok rows)

    def csv_row(self) -> list[str]:
        def f(v, fmt):
            return "" if v is None else format(v, fmt)
        return [self.video, self.status, f(self.frames, "d"), f(self.tracked_frames, "d"),
                f(self.fps, ".2f"), f(self.cadence_spm, ".2f"), f(self.speed_h_per_s, ".4f"),
                self.error]


def collect_videos(inputs: Iterable[str | Path]) -> list[Path]:
    """Video files named or found (recursively, sorted) in the folders named."""
    out: list[Path] = []
    for x in inputs:
        p = Path(x)
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if q.is_file() and q.suffix.lower() in VIDEO_EXT)
        elif p.is_file():
            out.append(p)
        else:
            raise MocapError(f"{p}: no such video file or folder")
    seen, uniq = set(), []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(p)
    if not uniq:
        raise MocapError("no video files found in " + ", ".join(map(str, inputs)))
    return uniq


def folder_names(videos: list[Path]) -> list[str]:
    """One track folder name per video, unique: its path below the videos' common folder
    with the separators as ``__`` (``a/walk.mp4`` and ``b/walk.mp4`` do not collide)."""
    res = [v.resolve() for v in videos]
    common = Path(os.path.commonpath([str(r.parent) for r in res]))
    names = []
    for r in res:
        rel = r.relative_to(common).with_suffix("")
        names.append("__".join(rel.parts))
    return names


def track_one(video: str, opts: dict) -> BatchRow:
    """Track one video in a private temporary folder; the row and the files it wrote.

    Runs in a worker (a pool process or a Ray task): everything it needs comes in its
    arguments and everything it made goes back in its return value.
    """
    import cv2

    from .tracking.run import track_video

    cv2.setNumThreads(1)  # one core per task
    o = TrackOptions(**opts)
    with tempfile.TemporaryDirectory(prefix="mocap-batch-") as td:
        out = Path(td) / "track"
        try:
            s = track_video(video, out, model=o.model, background=o.background,
                            arm_particles=o.arm_particles, leg_particles=o.leg_particles,
                            seed=o.seed, progress=False, height_m=o.height_m, threads=1)
        except MocapError as e:
            return BatchRow(video, "failed", error=str(e))
        except Exception as e:  # noqa: BLE001 - one video must not stop the batch
            return BatchRow(video, "failed", error=f"internal error: {type(e).__name__}: {e}")
        files = {n: (out / n).read_bytes() for n in TRACK_FILES if (out / n).is_file()}
        return _row_from(video, s, out, files)


def _row_from(video: str, s: dict, folder: Path, files: dict | None = None,
              status: str = "ok") -> BatchRow:
    """The batch.csv row of a track folder (its summary and posture.csv)."""
    from .io.tables import read_posture_csv

    tracked = sum(x != "lost" for x in read_posture_csv(folder / "posture.csv").status)
    g = s.get("gait") or {}
    return BatchRow(video, status, int(s["frames"]), tracked, float(s["fps"]),
                    g.get("cadence_spm"), g.get("speed_h_per_s"), "", files or {})


def _settings_key(opts: TrackOptions) -> dict:
    """What a finished folder must have been made with to be skipped."""
    from .tracking.run import DEFAULT_MODEL, tracker_settings

    st = tracker_settings(None, opts.arm_particles, opts.leg_particles, opts.seed)
    return {"settings": json.loads(json.dumps(st.to_dict())), "seed": opts.seed,
            "model": str(opts.model or DEFAULT_MODEL), "height_m": opts.height_m}


def already_done(folder: Path, video: Path, opts: TrackOptions) -> dict | None:
    """The summary of a complete track of ``video`` with these settings in ``folder``."""
    if not all((folder / n).is_file() for n in TRACK_FILES):
        return None
    try:
        s = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    key = _settings_key(opts)
    if s.get("interrupted") or Path(s.get("video", "")).resolve() != video.resolve():
        return None
    if (s.get("settings") != key["settings"] or s.get("seed") != key["seed"] or s.get("model") != key["model"]
            or s.get("height_m") != key["height_m"]):
        return None
    return s


def _write_folder(dest: Path, files: dict) -> None:
    """Put a track folder in place atomically (a temporary sibling renamed over it)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="." + dest.name + ".", dir=dest.parent))
    try:
        for n, b in files.items():
            (tmp / n).write_bytes(b)
        if dest.exists():
            shutil.rmtree(dest)
        os.replace(tmp, dest)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def write_batch_csv(path: Path, rows: list[BatchRow]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(BATCH_HEADER)
    for r in rows:
        w.writerow(r.csv_row())
    write_text(path, buf.getvalue())


# --- executors ------------------------------------------------------------------------------
def _local_results(tasks: list[tuple[str, dict]], workers: int) -> Iterator[BatchRow]:
    """Rows as they finish, from a local process pool (or in-process for one worker)."""
    if workers <= 1:
        for v, o in tasks:
            yield track_one(v, o)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
    try:
        futs = [ex.submit(track_one, v, o) for v, o in tasks]
        for f in as_completed(futs):
            yield f.result()
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def _ray_results(tasks: list[tuple[str, dict]], address: str) -> Iterator[BatchRow]:
    """Rows as they finish, from Ray tasks (``address``: auto, HOST:PORT or local)."""
    try:
        import ray
    except ImportError:
        raise MocapError("--ray needs Ray: pip install 'mocap-bench[cluster]'") from None
    try:
        if address == "local":
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as e:
        hint = ""
        if not os.environ.get("RAY_AUTH_MODE") and (Path.home() / ".ray/auth_token").is_file():
            hint = ("; a head started with token authentication (Ray's default since 2.59) "
                    "needs RAY_AUTH_MODE=token here too")
        raise MocapError(f"--ray {address}: cannot connect to a Ray cluster "
                         f"({str(e).splitlines()[0]}{hint})") from None
    try:
        remote = ray.remote(num_cpus=1)(track_one)
        refs = [remote.remote(v, o) for v, o in tasks]
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            yield ray.get(done[0])
    finally:
        ray.shutdown()


# --- driver ---------------------------------------------------------------------------------
def run_batch(inputs: list[str], out: str | Path, opts: TrackOptions = TrackOptions(),
              workers: int | None = None, ray_address: str | None = None,
              progress: bool = True, say: Callable[[str], None] | None = None) -> list[BatchRow]:
    """Track every video of ``inputs`` into ``out``/<name>/; write ``out``/batch.csv."""
    say = say or (lambda s: print(s, file=sys.stderr))
    videos = collect_videos(inputs)
    names = folder_names(videos)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise MocapError(f"{out}: cannot make the batch folder ({e.strerror or e})") from None
    rows: dict[str, BatchRow] = {}
    tasks = []
    for v, n in zip(videos, names):
        s = already_done(out / n, v, opts)
        row = None
        if s is not None:
            try:
                row = _row_from(str(v), s, out / n, status="skipped")
            except MocapError:  # a damaged posture.csv: not done after all
                row = None
        if row is not None:
            rows[str(v)] = row
        else:
            tasks.append((str(v), asdict(opts)))
    dest = {str(v): out / n for v, n in zip(videos, names)}
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    frames = 0
    interrupted = False
    if rows:
        say(f"batch: {len(rows)} of {len(videos)} videos already done (skipped)")
    try:
        gen = (_ray_results(tasks, ray_address) if ray_address
               else _local_results(tasks, min(workers, max(1, len(tasks)))))
        for k, r in enumerate(gen, 1):
            if r.status == "ok":
                _write_folder(dest[r.video], r.files)
                frames += r.frames or 0
            rows[r.video] = r
            el = time.perf_counter() - t0
            left = clock(el / k * (len(tasks) - k))
            line = (f"{r.status:6s} {r.video}" + (f": {r.error}" if r.error else
                                                  f" ({r.tracked_frames}/{r.frames} frames tracked)"))
            if progress:
                line += (f"   [{k}/{len(tasks)} videos, {frames / max(el, 1e-9):.0f} frames/s, "
                         f"{left} left]")
            say(line)
    except KeyboardInterrupt:
        interrupted = True
    ordered = [rows[str(v)] for v in videos if str(v) in rows]
    write_batch_csv(out / "batch.csv", ordered)
    if any(r.status != "failed" for r in ordered):
        try:
            gait_summary_plot(out, ordered, dest)
        except Exception as e:  # noqa: BLE001 - a plot must not lose the batch
            say(f"batch: no gait_summary.png ({type(e).__name__}: {e})")
    if interrupted:
        from .errors import Interrupted

        raise Interrupted(f"interrupted: {len(ordered)} of {len(videos)} videos done are kept "
                          f"in {out} (batch.csv lists them)")
    return ordered


def gait_summary_plot(out: Path, rows: list[BatchRow], dest: dict) -> Path | None:
    """``gait_summary.png``: cadence and speed per video, and each joint's range of motion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .io.tables import read_posture_csv
    from .pose import ANGLE_NAMES

    good = [r for r in rows if r.status in ("ok", "skipped")]
    if not good:
        return None
    rom = []
    for r in good:
        t = read_posture_csv(dest[r.video] / "posture.csv")
        a = t.angles[np.isfinite(t.angles).all(axis=1)]
        if len(a) >= 10:
            rom.append(np.percentile(a, 97.5, axis=0) - np.percentile(a, 2.5, axis=0))
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    labels = [dest[r.video].name for r in good]
    x = np.arange(len(good))
    ax[0].bar(x, [r.cadence_spm or np.nan for r in good], color="tab:blue")
    ax[0].set_title("cadence (steps/min)")
    ax[1].bar(x, [r.speed_h_per_s or np.nan for r in good], color="tab:green")
    ax[1].set_title("speed (body heights/s)")
    for a in ax[:2]:
        a.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    if rom:
        ax[2].boxplot(np.array(rom), tick_labels=list(ANGLE_NAMES))
        ax[2].tick_params(axis="x", rotation=60, labelsize=7)
    ax[2].set_title("range of motion per joint (deg, 2.5-97.5 %)")
    fig.tight_layout()
    path = out / "gait_summary.png"
    tmp = out / ".gait_summary.tmp.png"
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    os.replace(tmp, path)
    return path
