#!/usr/bin/env python
"""Period estimates (autocorrelation, paper §2.1) against the C3D's foot-strike stride times.

    python scripts/check_periods.py

Prints, for the whole treadmill recording and for the default model's training slice,
the autocorrelation period and the mean stride time between consecutive foot strikes of
each side (from the file's EVENT group), with the relative error; then the lag of the
kinematic foot-strike estimate (Zeni et al. 2008) behind the recorded events.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.motion.cycles import estimate_period  # noqa: E402
from mocap_bench.motion.events import foot_strikes  # noqa: E402
from mocap_bench.motion.io import load_motion  # noqa: E402


def main() -> int:
    worst = 0.0
    for spec in ("treadmill_events.c3d", "treadmill_events.c3d@0:8", "treadmill_events.c3d@8:"):
        m = load_motion(ROOT / "assets" / spec)
        per = estimate_period(m.angles, m.fps, name=m.source)
        for s in "lr":
            ev = m.events[f"{s}_foot_strike"]
            stride = float(np.mean(np.diff(ev)))
            err = 100 * (per - stride) / stride
            worst = max(worst, abs(err))
            print(f"{spec:28s} side {s}: period {per:.4f} s, stride {stride:.4f} s "
                  f"({len(ev) - 1} strides), error {err:+.2f} %")
    m = load_motion(ROOT / "assets" / "treadmill_events.c3d")
    for s in "lr":
        z = foot_strikes(m.angles, m.fps, s, lag=0.0) / m.fps
        ev = m.events[f"{s}_foot_strike"]
        d = np.array([ev[np.argmin(np.abs(ev - t))] - t for t in z])
        print(f"foot strike after the ankle's most-forward instant, side {s}: "
              f"{1000 * d.mean():.1f} +- {1000 * d.std():.1f} ms "
              f"({100 * d.mean() / np.mean(np.diff(ev)):.2f} % of the stride)")
    print(f"worst period error: {worst:.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
