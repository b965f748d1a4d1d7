#!/usr/bin/env python
"""Cost of rerun logging at 384x288: tracking speed with and without ``--rrd`` and the
recording's size per 100 frames.

    python scripts/bench_rerun.py

Last line: ``fps_off=<N> fps_on=<M> rrd_mb_per_100_frames=<S>``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.io.rerun_log import RerunSink  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.tracking.run import track_video  # noqa: E402


def main() -> int:
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        synthesize(ROOT / "assets/deepmimic/0walk_forward.txt", td / "seq", SynthSettings(seed=71))
        v = td / "seq" / "video.mp4"
        t = time.perf_counter()
        s = track_video(v, td / "off", progress=False)
        off = s["frames"] / (time.perf_counter() - t)
        t = time.perf_counter()
        sink = RerunSink(td / "on.rrd", gt_dir=td / "seq")
        s = track_video(v, td / "on", progress=False, sinks=[sink])
        on = s["frames"] / (time.perf_counter() - t)
        size = (td / "on.rrd").stat().st_size / s["frames"] * 100 / 1e6
    print(f"{s['frames']} frames at 384x288: {off:.1f} frames/s without logging, {on:.1f} with "
          f"the full recording (PEF maps included); {size:.2f} MB per 100 frames")
    print(f"fps_off={off:.1f} fps_on={on:.1f} rrd_mb_per_100_frames={size:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
