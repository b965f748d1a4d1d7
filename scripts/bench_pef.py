#!/usr/bin/env python
"""Benchmark of the PEF and the frame features at the paper's settings, on one core.

    python scripts/bench_pef.py [--frames N]

Renders a 384x288 synthetic walk, then times (a) feature extraction per frame
(silhouette, blob, crop, Sobel/Canny edges, distance transform with orientations) and
(b) the PEF of whole particle sets: 300 particles per arm and 100 per leg (paper §4),
the rest of the body fixed.  The per-frame cost of each limb's context (residual
silhouette and occlusion masks, built once per limb and frame) is printed apart.
Figures are medians over ``--passes`` passes.  Last line:
``pef_evals_per_s=<N> features_ms=<M>``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

cv2.setNumThreads(1)

from mocap_bench.body import BodyShape  # noqa: E402
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.vision.pef import frame_contexts, log_pef  # noqa: E402
from mocap_bench.vision.pef_check import COLS  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402
from mocap_bench.video import iter_frames  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COUNTS = {"l_arm": 300, "r_arm": 300, "l_leg": 100, "r_leg": 100}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--passes", type=int, default=5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        seq = Path(td) / "seq"
        synthesize(ROOT / "assets/deepmimic/0walk_forward.txt", seq,
                   SynthSettings(seed=11, max_frames=a.frames))
        meta = json.loads((seq / "meta.json").read_text())
        gt = read_posture_csv(seq / "gt_posture.csv").posture
        fp = FramePipeline(seq / "video.mp4")
        frames = [f for _, f in iter_frames(seq / "video.mp4")]
        # (a) features: everything per frame after the one-off background set-up;
        # the median over passes damps the timing noise of a shared virtual machine
        t_feats = []
        for _ in range(a.passes):
            follower = fp.new_follower()
            feats = []
            t0 = time.perf_counter()
            for i, f in enumerate(frames):
                feats.append((i, fp.observe(i, f, follower).feats))
            t_feats.append((time.perf_counter() - t0) / len(frames))
        t_feat = float(np.median(t_feats))
        # (b) PEF of particle sets; limb contexts (once per limb and frame) timed apart
        shape = BodyShape.from_height(meta["body_height_px"])
        rng = np.random.default_rng(0)
        rates, ctx_ms = [], []
        for _ in range(a.passes):
            n_eval, t_pef, t_ctx, n_fr = 0, 0.0, 0.0, 0
            for i, ft in feats:
                if ft is None:
                    continue
                n_fr += 1
                base = gt[i]
                t0 = time.perf_counter()
                ctxs = frame_contexts(ft, base, shape, meta["direction"])
                t_ctx += time.perf_counter() - t0
                for limb, cols in COLS.items():
                    ctx = ctxs[limb]
                    P = np.tile(base, (COUNTS[limb], 1))
                    P[:, cols] += rng.normal(0, 5, (COUNTS[limb], len(cols)))
                    t2 = time.perf_counter()
                    log_pef(ft, ctx, P, shape, meta["direction"])
                    t3 = time.perf_counter()
                    t_pef += t3 - t2
                    n_eval += COUNTS[limb]
            rates.append(n_eval / t_pef)
            ctx_ms.append(1000 * t_ctx / n_fr)
    rate = float(np.median(rates))
    per_frame = 1000 * sum(COUNTS.values()) / rate
    print(f"frames={len(frames)} size=384x288 body={meta['body_height_px']:.0f}px "
          f"scale={fp.scale:.3f} limb-particles/frame={sum(COUNTS.values())} passes={a.passes}")
    print(f"PEF {per_frame:.2f} ms/frame + limb contexts {np.median(ctx_ms):.2f} ms/frame "
          f"(= {sum(COUNTS.values()) / (per_frame + np.median(ctx_ms)) * 1000:.0f} evals/s with contexts)")
    print(f"pef_evals_per_s={rate:.0f} features_ms={1000 * t_feat:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
