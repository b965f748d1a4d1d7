#!/usr/bin/env python
"""Fig. 2 of the paper on our data: the PEF over global x and the left-thigh angle.

    python scripts/fig2_pef_surface.py [--out fig2_pef_surface.png] [--seed 3]

Renders a synthetic walk (walking left, so the left leg is the near one), takes a frame
mid-sequence, and evaluates the whole-body PEF (eq. 8) on a grid of pelvis x offsets
(+-15 px) and left-hip angle offsets (+-25 deg) around the ground-truth pose, every other
parameter at its true value (the synthetic walker's own proportions, so that the model's
shape is not what is being tested).  Prints where the maximum is, and the number of
local maxima of the surface (1 = smooth, one peak).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.io.tables import read_posture_csv  # noqa: E402
from mocap_bench.pose import IDX  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.synth.truth import true_shape  # noqa: E402
from mocap_bench.vision.pef import body_context, log_pef  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402


def local_maxima(z: np.ndarray) -> list[tuple[int, int]]:
    """Strict local maxima (row, column) of a 2D surface (8-neighbourhood, interior)."""
    c = z[1:-1, 1:-1]
    nb = [z[1 + dy:z.shape[0] - 1 + dy, 1 + dx:z.shape[1] - 1 + dx]
          for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
    r, k = np.nonzero(np.all([c > n for n in nb], axis=0))
    return [(int(a) + 1, int(b) + 1) for a, b in zip(r, k)]


def surface(seq: Path, frame: int, dx: np.ndarray, dh: np.ndarray) -> np.ndarray:
    meta = json.loads((seq / "meta.json").read_text())
    gt = read_posture_csv(seq / "gt_posture.csv").posture
    obs = [o for o in FramePipeline(seq / "video.mp4").frames(0, frame + 1)][-1]
    if obs.feats is None:
        raise SystemExit("the walker is not followed in that frame")
    shape = true_shape(seq)
    X, Hh = np.meshgrid(dx, dh, indexing="ij")
    P = np.tile(gt[frame], (X.size, 1))
    P[:, IDX["x"]] += X.ravel()
    P[:, IDX["l_hip"]] += Hh.ravel()
    ctx = body_context(obs.feats, meta["direction"])
    return log_pef(obs.feats, ctx, P, shape, meta["direction"]).reshape(X.shape)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="fig2_pef_surface.png")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    dx = np.arange(-15, 15.01, 0.5)
    dh = np.arange(-25, 25.01, 1.0)
    with tempfile.TemporaryDirectory() as td:
        seq = Path(td) / "seq"
        meta = synthesize(ROOT / "assets/deepmimic/0walk_forward.txt", seq,
                          SynthSettings(seed=a.seed, direction="left"))
        frame = meta["frames"] // 2
        z = surface(seq, frame, dx, dh)
    pef = np.exp(z - z.max())
    i, j = np.unravel_index(np.argmax(z), z.shape)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, val, lab in ((axes[0], pef, "PEF / max"), (axes[1], z - z.max(), "log PEF - max")):
        im = ax.contourf(dh, dx, val, levels=20, cmap="viridis")
        ax.contour(dh, dx, val, levels=10, colors="white", linewidths=0.5)
        ax.plot(0, 0, "r+", ms=14, mew=2, label="true pose")
        ax.plot(dh[j], dx[i], "wx", ms=10, mew=2, label="PEF maximum")
        ax.set_xlabel("left hip (thigh) angle offset (deg)")
        ax.set_ylabel("global x offset (px)")
        ax.legend(loc="upper right", fontsize=8)
        fig.colorbar(im, ax=ax, label=lab)
    fig.suptitle(f"Fig. 2: PEF around the true pose (frame {frame}, 384x288); "
                 f"right: its log, -(a E_b + (1-a) E_r)/s^2")
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    peaks = local_maxima(z)
    print(f"maximum at x offset {dx[i]:+.1f} px, thigh offset {dh[j]:+.1f} deg; "
          f"local maxima: {len(peaks)}")
    for a_, b_ in peaks:
        if (a_, b_) != (i, j):  # z is the log-PEF: how much lower the PEF is there
            print(f"  another at x {dx[a_]:+.1f} px, thigh {dh[b_]:+.1f} deg: PEF "
                  f"{np.exp(z[a_, b_] - z[i, j]):.1e} of the maximum")
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
