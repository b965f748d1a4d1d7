#!/usr/bin/env python
"""Batch throughput: videos per minute at 1 and 2 local workers (``mocap-bench batch``).

    python scripts/bench_batch.py [--videos 6] [--workers 1 2]

Renders ``--videos`` held-out synthetic walks (384x288, 25 fps, both directions, ~3 s
each), then runs the whole ``batch`` command on them once per worker count, each into a
fresh folder (nothing skipped), and prints wall time and videos per minute; the last line
``videos_per_min_<N>=<V>`` for each N.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--videos", type=int, default=6)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args()
    motions = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d", "deepmimic/humanoid3d_walk.txt"]
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        for k in range(a.videos):
            synthesize(ROOT / "assets" / motions[k % 3], td / "in" / f"walk{k}",
                       SynthSettings(seed=600 + k, direction="left" if k % 2 else "right"))
        out = []
        for w in a.workers:
            t = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "batch", str(td / "in"),
                                "--out", str(td / f"out{w}"), "--workers", str(w)],
                               capture_output=True, text=True)
            dt = time.perf_counter() - t
            if r.returncode != 0:
                print(r.stderr, file=sys.stderr)
                return 1
            vpm = 60.0 * a.videos / dt
            print(f"{w} worker(s): {a.videos} videos in {dt:.1f} s = {vpm:.1f} videos/min")
            out.append(f"videos_per_min_{w}={vpm:.1f}")
    print(" ".join(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
