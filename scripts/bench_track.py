#!/usr/bin/env python
"""Tracking speed and memory at the paper's settings (300/100 particles, 384x288, one
core, no logging), at two video lengths.

    python scripts/bench_track.py [--crossings 2 8] [--set KEY=VALUE ...]

Renders a held-out walk (``0walk_forward``) across a 384x288 frame, alternately left and
right (same person, same scene), and concatenates K passes into one video; each cut makes
the tracker lose the walker and re-initialize, as a long video with several passes would.  For each length it runs the whole ``track``
pipeline in a fresh process (background estimation, initialization, tracking, writing)
and prints frames, wall time, frames per second and peak resident memory, the median of
``--repeats`` runs (a shared virtual machine's timing wanders by ~5 %).  Last line:
``fps=<N> peak_rss_mb=<M> frames=<F>`` for the longest video.  Each length's line also
gives the frames tracked (not lost) per second: a tracker that loses the walker near
the frame's edges does less work per video and reads faster in frames/s.

    python scripts/bench_track.py --crossings 8 --against OTHER_CHECKOUT [--repeats 5]

The same rendered video tracked by another checkout of mocap-bench (``git worktree add
/tmp/old COMMIT``), its runs interleaved with this one's on the same core: a shared
machine's speed drifts by 10-20 % over minutes, and a pair of runs back to back sees
the same drift.  Each length's line also gives the other's frames/s and tracked frames
and the median of the pairs' ratios (this / other); the last line keeps its form.
That checkout runs its own ``track`` defaults (``--set`` applies to this one only).

    python scripts/bench_track.py --video FILE [--threads 1]

On a user's video instead: decoding alone (OpenCV, every frame, one core) and the whole
``track`` pipeline (``--threads`` cores: 2 decodes on a second thread), each in a fresh
process on the same file, the median of ``--repeats`` runs, process start-up excluded.
Last line: ``fps=<N> decode_fps=<D> ratio=<N/D> peak_rss_mb=<M> frames=<F>``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.video import iter_frames  # noqa: E402

CHILD = """
import json, resource, sys, time
import cv2
threads = int(sys.argv[3]) if len(sys.argv) > 3 else 1
changes = json.loads(sys.argv[4]) if len(sys.argv) > 4 else []
cv2.setNumThreads(threads)  # one core: no thread pool to wake
from mocap_bench.tracking.run import track_video
from mocap_bench.tracking.tracker import TrackerSettings
st = TrackerSettings().with_changes(changes)
t = time.perf_counter()
s = track_video(sys.argv[1], sys.argv[2], progress=False, threads=threads, settings=st)
dt = time.perf_counter() - t
from mocap_bench.io.tables import read_posture_csv
st = read_posture_csv(sys.argv[2] + "/posture.csv").status
print(json.dumps({"frames": s["frames"], "seconds": dt, "fps": s["frames"] / dt,
                  "tracked": sum(x != "lost" for x in st), "reinit": s["reinitializations"],
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


OTHER = """
import csv, json, resource, sys, time
import cv2
cv2.setNumThreads(1)
from mocap_bench.tracking.run import track_video
t = time.perf_counter()
s = track_video(sys.argv[1], sys.argv[2], progress=False)
dt = time.perf_counter() - t
with open(sys.argv[2] + "/posture.csv", newline="") as f:
    tracked = sum(r["status"] != "lost" for r in csv.DictReader(f))
print(json.dumps({"frames": s["frames"], "seconds": dt, "fps": s["frames"] / dt,
                  "tracked": tracked, "reinit": s.get("reinitializations", 0),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""
"""The child for ``--against``: another checkout's ``track`` at its own defaults, using
only what every version of ``tracking.run.track_video`` takes."""


DECODE = """
import json, sys, time
import cv2
cv2.setNumThreads(1)
cap = cv2.VideoCapture(sys.argv[1])
t = time.perf_counter()
n = 0
while cap.read()[0]:
    n += 1
dt = time.perf_counter() - t
print(json.dumps({"frames": n, "fps": n / dt}))
"""


def _median_run(cmd: list[str], env: dict, repeats: int) -> dict | None:
    runs = []
    for _ in range(repeats):
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(ROOT))
        if out.returncode != 0:
            print(out.stderr, file=sys.stderr)
            return None
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    r = sorted(runs, key=lambda x: x["fps"])[len(runs) // 2]
    r["all_fps"] = [round(x["fps"], 1) for x in runs]
    return r


def bench_video(video: Path, threads: int, repeats: int, env: dict, changes: list[str]) -> int:
    """Decode-only and the tracker on one file; the last line compares them."""
    from mocap_bench.video import open_video

    _, info = open_video(video)  # a clear line for a missing or unreadable file
    cores = ",".join(str(c) for c in range(threads))
    dec = _median_run(["taskset", "-c", "0", sys.executable, "-c", DECODE, str(video)],
                      env, repeats)
    if dec is None:
        return 1
    print(f"decode only ({info.width}x{info.height}, one core): {dec['frames']} frames at "
          f"{dec['fps']:.1f} frames/s (median of {dec['all_fps']})")
    with tempfile.TemporaryDirectory() as td:
        r = _median_run(["taskset", "-c", cores, sys.executable, "-c", CHILD, str(video),
                         str(Path(td) / "track"), str(threads), json.dumps(changes)], env, repeats)
    if r is None:
        return 1
    print(f"track ({threads} thread(s) on core(s) {cores}): {r['frames']} frames "
          f"({r['tracked']} tracked, {r['reinit']} re-initializations) at {r['fps']:.1f} "
          f"frames/s (median of {r['all_fps']}), peak RSS {r['peak_rss_mb']:.0f} MB")
    print(f"fps={r['fps']:.1f} decode_fps={dec['fps']:.1f} ratio={r['fps'] / dec['fps']:.2f} "
          f"peak_rss_mb={r['peak_rss_mb']:.0f} frames={r['frames']}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--crossings", type=int, nargs="+", default=[2, 8])
    ap.add_argument("--repeats", type=int, default=3, help="runs per length; the median is kept")
    ap.add_argument("--video", type=Path, default=None,
                    help="benchmark this video instead: decode-only against the tracker")
    ap.add_argument("--threads", type=int, default=1, help="tracker threads (with --video)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="TrackerSettings changes for the tracked runs (e.g. layers=1)")
    ap.add_argument("--against", type=Path, default=None, metavar="CHECKOUT",
                    help="another checkout of mocap-bench tracks the same synthetic video, "
                         "its runs interleaved with this one's")
    a = ap.parse_args()
    from mocap_bench.tracking.tracker import TrackerSettings

    try:
        TrackerSettings().with_changes(a.set)   # a bad --set is one line, before any work
    except ValueError as e:
        ap.error(f"--set {e}")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               OPENCV_FOR_THREADS_NUM="1", PYTHONPATH=str(ROOT))
    other_env = None
    if a.against is not None:
        if a.video is not None:
            ap.error("--against compares on the synthetic bench (without --video)")
        if not (a.against / "mocap_bench" / "tracking" / "run.py").is_file():
            print(f"error: {a.against}: not a checkout of mocap-bench "
                  "(no mocap_bench/tracking/run.py)", file=sys.stderr)
            return 2
        other_env = dict(env, PYTHONPATH=str(a.against.resolve()))
    if a.video is not None:
        if a.threads < 1 or a.threads > (os.cpu_count() or 1):
            print(f"--threads {a.threads}: this machine has {os.cpu_count()} core(s)",
                  file=sys.stderr)
            return 2
        try:
            return bench_video(a.video, a.threads, a.repeats, env, a.set)
        except MocapError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        clips = []
        for k in range(max(a.crossings)):
            d = td / f"clip{k}"
            synthesize(ROOT / "assets/deepmimic/0walk_forward.txt", d,
                       SynthSettings(seed=500, direction="right" if k % 2 else "left"))
            clips.append(d / "video.mp4")
        last = None
        for K in a.crossings:
            video = td / f"long{K}.mp4"
            vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (384, 288))
            for c in clips[:K]:
                for _, f in iter_frames(c):
                    vw.write(f)
            vw.release()
            runs, others = [], []
            for rep in range(a.repeats):
                jobs = [(CHILD, env, ROOT, runs,
                         [str(td / f"track{K}_{rep}"), "1", json.dumps(a.set)])]
                if other_env is not None:   # this one and the other, back to back; in
                    # its own folder (``python -c`` looks in the working folder first)
                    jobs.append((OTHER, other_env, a.against, others, [str(td / f"other{K}_{rep}")]))
                for code, e, cwd, into, args in (jobs if rep % 2 == 0 else jobs[::-1]):
                    out = subprocess.run(["taskset", "-c", "0", sys.executable, "-c", code,
                                          str(video), *args], capture_output=True, text=True,
                                         env=e, cwd=str(cwd))
                    if out.returncode != 0:
                        print(out.stderr, file=sys.stderr)
                        return 1
                    into.append(json.loads(out.stdout.strip().splitlines()[-1]))
            r = sorted(runs, key=lambda x: x["fps"])[len(runs) // 2]  # the median run
            r["all_fps"] = [round(x["fps"], 1) for x in runs]
            print(f"{K} crossing(s): {r['frames']} frames ({r['tracked']} tracked, "
                  f"{r['reinit']} re-initializations) in {r['seconds']:.2f} s = "
                  f"{r['fps']:.1f} frames/s (median of {r['all_fps']}; "
                  f"{r['tracked'] / r['seconds']:.1f} tracked frames/s), "
                  f"peak RSS {r['peak_rss_mb']:.0f} MB")
            if others:
                o = sorted(others, key=lambda x: x["fps"])[len(others) // 2]
                ratios = sorted(x["fps"] / y["fps"] for x, y in zip(runs, others))
                print(f"  {a.against}: {o['fps']:.1f} frames/s (median of "
                      f"{[round(x['fps'], 1) for x in others]}; {o['tracked']} tracked, "
                      f"{o['tracked'] / o['seconds']:.1f} tracked frames/s); this / that, "
                      f"pair by pair: median {ratios[len(ratios) // 2]:.2f} "
                      f"(range {ratios[0]:.2f}-{ratios[-1]:.2f})")
            last = r
    print(f"fps={last['fps']:.1f} peak_rss_mb={last['peak_rss_mb']:.0f} frames={last['frames']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
