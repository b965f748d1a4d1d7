"""The paper's Fig. 1 on our data: raw knee curves, mean +- std of thigh and knee, and the
elbow-given-shoulder constraint (matplotlib, written as PNGs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..pose import ANGLE_IDX
from .model import MotionModel
from .sequence import MotionSequence


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(plt, fig, ax, path: Path, xlabel: str, ylabel: str, title: str) -> Path:
    """Label, legend, save and close one figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fig1_plots(model: MotionModel, seqs: list[MotionSequence], out: str | Path,
               band: dict | None = None) -> list[Path]:
    """Write fig1a_knee_raw.png, fig1b_thigh.png, fig1c_knee.png, fig1d_elbow_shoulder.png."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    ph = np.arange(model.T) * 100.0 / model.T

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for s in seqs:
        k = s.angles[:, ANGLE_IDX["l_knee"]]
        t = s.times()
        n = min(len(t), int(3.5 * s.fps))
        ax.plot(t[:n], k[:n], lw=1.2, label=s.source)
    paths.append(_finish(plt, fig, ax, out / "fig1a_knee_raw.png", "time (s)",
                         "left knee flexion (deg)",
                         "Fig. 1(a): raw knee curves -- different periods and phases"))

    for tag, j, title in (("fig1b_thigh", "l_hip", "left thigh (hip flexion)"),
                          ("fig1c_knee", "l_knee", "left knee flexion")):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        u = model.mean[:, ANGLE_IDX[j]]
        s = model.std[:, ANGLE_IDX[j]]
        ax.fill_between(ph, u - s, u + s, color="C0", alpha=0.3, label="model mean +- std")
        ax.plot(ph, u, color="C0", lw=2)
        if band is not None:
            b = band[j[2:]]
            ax.fill_between(np.arange(100), b[:, 0], b[:, 1], color="C3", alpha=0.15,
                            label="Schwartz 2008 free speed +- 1 SD")
        paths.append(_finish(plt, fig, ax, out / f"{tag}.png",
                             "gait cycle (%), 0 = left foot strike", "degrees",
                             f"Fig. 1({tag[4]}): {title}"))

    c = model.conditionals["shoulder->elbow"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for s in seqs:
        for side in "lr":
            x = s.angles[:, ANGLE_IDX[f"{side}_shoulder"]]
            y = s.angles[:, ANGLE_IDX[f"{side}_elbow"]]
            if np.isfinite(x).any():
                ax.scatter(x, y, s=4, alpha=0.4, color="gray")
    ax.fill_between(c.centres, c.mean - c.std, c.mean + c.std, color="C2", alpha=0.3,
                    label="p(elbow | shoulder): mean +- std per bin")
    ax.plot(c.centres, c.mean, color="C2", lw=2)
    paths.append(_finish(plt, fig, ax, out / "fig1d_elbow_shoulder.png",
                         "shoulder flexion (deg)", "elbow flexion (deg)",
                         "Fig. 1(d): elbow given shoulder constraint"))
    return paths
