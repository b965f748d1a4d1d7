#!/usr/bin/env python
"""Where each limb's PEF peaks, against the ground truth, over many synthetic frames.

    python scripts/pef_peaks.py [--seeds 3 4 5 6 7] [--every 3]

Sequences in both directions (0walk_forward, the C3D, humanoid3d_walk in turn), every
``--every``-th frame: each limb's PEF is searched on a 1-degree grid of +-8 degrees per
joint around the ground-truth pose (the rest of the body at the truth, the walker's own
proportions) and its argmax compared with the truth (:mod:`mocap_bench.vision.pef_check`).
Printed per limb, near and far side apart: over all frames, and over the frames where
the limb is observable (half its outline visible on image edges) -- the median error per
joint, the fraction within 3 degrees per joint and for all joints, and the fraction with
every keypoint of the limb within 2 px.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.vision.pef_check import COLS, limb_peaks, summarize  # noqa: E402

MOTIONS = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d", "deepmimic/humanoid3d_walk.txt"]


def _line(name: str, s: dict) -> str:
    if not s:
        return f"  {name:12s} no frame"
    return (f"  {name:12s} {s['frames']:4d} frames: median error {np.round(s['median_deg'], 1).tolist()} deg, "
            f"within 3 deg {np.round(s['within3_deg'], 2).tolist()} (all joints {s['all_within3']:.2f}), "
            f"keypoints within 2 px {s['within2_px']:.2f} (median {s['median_px']:.2f} px)")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 4, 5, 6, 7])
    ap.add_argument("--every", type=int, default=3)
    a = ap.parse_args()
    peaks = []
    with tempfile.TemporaryDirectory() as td:
        for k, seed in enumerate(a.seeds):
            d = Path(td) / f"seed{seed}"
            synthesize(ROOT / "assets" / MOTIONS[k % 3], d,
                       SynthSettings(seed=seed, direction="left" if k % 2 else "right"))
            peaks += limb_peaks(d, every=a.every)
    for kind in ("leg", "arm"):
        for near in (True, False):
            side = "near" if near else "far"
            ps = [p for p in peaks if p.limb.endswith(kind) and p.near == near]
            print(f"{side} {kind} ({', '.join(l for l in COLS if l.endswith(kind))} by side):")
            print(_line("all", summarize(ps)))
            print(_line("observable", summarize([p for p in ps if p.observable])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
