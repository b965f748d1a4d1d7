"""``mocap-bench report``: the paper's experiments (§4), reproduced and extended.

Sequences are rendered by the synthetic walker from shipped motion: *training* motion is
what the default model learned from (the C3D's first 8 s, ``humanoid3d_walk``), *novel*
motion it never saw (the C3D's last 4 s, ``0walk_forward``), each with bodies drawn per
seed.  Every number is a mean +- standard deviation over seeds (3 in the full run).

Sections: training vs novel at the paper's particle counts and at half and double;
accuracy against particle count (the paper's open question); ablations (no constraints,
random-walk dynamics, boundary term only, region term only, linear weights, no recovery,
the motion model alone); Fig. 1 (model), Fig. 2 (PEF surface), Fig. 5 (prediction vs
refined estimate), Fig. 6 (motion model alone), Fig. 7 (a tracked knee curve).
The Markdown's numbers are written from ``results.json``, which the run also saves.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .assets import asset
from .evaluate import evaluate_files
from .io.atomic import write_text
from .io.tables import read_posture_csv
from .motion.io import load_motion
from .motion.model import MotionModel
from .synth.sequence import SynthSettings, synthesize
from .tracking.run import track_video
from .tracking.tracker import TrackerSettings

TRAINING = ["treadmill_events.c3d@0:8", "deepmimic/humanoid3d_walk.txt"]
NOVEL = ["treadmill_events.c3d@8:", "deepmimic/0walk_forward.txt"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def motion_path(spec: str) -> str:
    """A shipped motion with its optional ``@START:END`` slice, as a loadable path."""
    base, _, rng = spec.partition("@")
    return str(asset(base)) + (f"@{rng}" if rng else "")


def render(out: Path, motions: list[str], seeds: list[int], tag: str) -> list[Path]:
    dirs = []
    for k, seed in enumerate(seeds):
        for j, mo in enumerate(motions):
            d = out / "sequences" / f"{tag}_{j}_{seed}"
            if not (d / "meta.json").is_file():
                synthesize(motion_path(mo), d, SynthSettings(seed=seed, direction="left" if (k + j) % 2 else "right"))
            dirs.append(d)
    return dirs


def run(seqs: list[Path], out: Path, name: str, st: TrackerSettings, arm: int, leg: int) -> dict:
    """Track every sequence with one setting; per-sequence metrics and their mean/std."""
    rows = []
    for d in seqs:
        t = out / "tracks" / f"{name}_{d.name}"
        t0 = time.perf_counter()
        s = track_video(d / "video.mp4", t, settings=st, arm_particles=arm, leg_particles=leg,
                        progress=False)
        fps = s["frames"] / (time.perf_counter() - t0)
        r = evaluate_files(d / "gt_posture.csv", t / "posture.csv", d / "gt_joints2d.csv",
                           t / "joints2d.csv")
        rows.append({"legs": r.legs, "arms": r.arms, "coverage": r.coverage, "swap": r.swap_rate,
                     "kp": r.kp_error_pct, "fps": fps, "track": str(t.relative_to(out)),
                     "seq": str(d.relative_to(out))})
    agg = {k: (float(np.mean([r[k] for r in rows])), float(np.std([r[k] for r in rows])))
           for k in ("legs", "arms", "coverage", "swap", "kp", "fps")}
    return {"rows": rows, "mean_std": agg}


def fmt(ms: tuple[float, float], digits: int = 2, scale: float = 1.0) -> str:
    return f"{ms[0] * scale:.{digits}f} ± {ms[1] * scale:.{digits}f}"


def build_report(out: str | Path, quick: bool = False) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    t_start = time.perf_counter()
    seeds = [901] if quick else [901, 902, 903]
    train = render(out, TRAINING[:1] if quick else TRAINING, seeds, "training")
    novel = render(out, NOVEL[1:] if quick else NOVEL, seeds, "novel")
    base = TrackerSettings()
    res: dict = {"seeds": seeds, "quick": quick, "training_motion": TRAINING, "novel_motion": NOVEL}

    # 1. training vs novel at the paper's counts, half and double
    counts = {"half": (150, 50), "paper": (300, 100), "double": (600, 200)}
    if quick:
        counts = {"paper": (300, 100)}
    res["train_vs_novel"] = {}
    for which, seqs in (("training", train), ("novel", novel)):
        for label, (a, l) in counts.items():
            res["train_vs_novel"][f"{which}/{label}"] = {
                "arm": a, "leg": l, **run(seqs, out, f"tvn_{which}_{label}", base, a, l)}

    # 2. accuracy against particle count on novel sequences
    grid = [25, 100] if quick else [25, 50, 100, 200, 400, 1000]
    res["particles"] = {str(n): run(novel, out, f"count_{n}", base, n, n) for n in grid}
    legs = {int(n): v["mean_std"]["legs"][0] for n, v in res["particles"].items()}
    best = min(legs.values())
    res["smallest_within_0.5"] = int(min(n for n, v in legs.items() if v <= best + 0.5))

    # 3. ablations on novel sequences
    abl = {
        "full": base,
        "no constraints (q = 1)": replace(base, dynamics=replace(base.dynamics, q=1.0)),
        "random-walk dynamics": replace(base, dynamics=replace(base.dynamics, random_walk=True)),
        "boundary term only": replace(base, pef=replace(base.pef, a_arm=1.0, a_leg=1.0, a_body=1.0)),
        "region term only": replace(base, pef=replace(base.pef, a_arm=0.0, a_leg=0.0, a_body=0.0)),
        "no radial term (linear weights)": replace(base, linear_weights=True),
        "no recovery": replace(base, no_recovery=True),
        "motion model alone (Fig. 6)": replace(base, model_only=True),
    }
    if quick:
        abl = {k: abl[k] for k in ("full", "no constraints (q = 1)", "motion model alone (Fig. 6)")}
    res["ablations"] = {k: run(novel, out, f"abl_{i}", st, 300, 100) for i, (k, st) in enumerate(abl.items())}

    # figures
    res["figures"] = _figures(out, figs, train, novel, res)
    res["seconds"] = time.perf_counter() - t_start
    write_text(out / "results.json", json.dumps(res, indent=1))
    write_text(out / "report.md", markdown(res))
    return res


def _figures(out: Path, figs: Path, train, novel, res) -> dict:
    plt = _plt()
    paths = {}
    # Fig. 1: the motion model
    from .motion.normative import load_band
    from .motion.plots import fig1_plots

    model = MotionModel.load(asset("model_default.npz"))
    seqs = [load_motion(motion_path(t)) for t in TRAINING]
    for p in fig1_plots(model, seqs, figs, load_band(asset("Schwartz2008.json"))):
        paths[p.stem] = str(p.relative_to(out))
    # Fig. 2: the PEF surface
    import subprocess
    import sys

    f2 = figs / "fig2_pef_surface.png"
    script = Path(__file__).resolve().parents[1] / "scripts" / "fig2_pef_surface.py"
    r = subprocess.run([sys.executable, str(script), "--out", str(f2)], capture_output=True, text=True)
    lines = r.stdout.strip().splitlines() if r.returncode == 0 and r.stdout else []
    # everything it printed but the figure's path: the maximum and any other local maxima
    res["fig2"] = "; ".join(x.strip() for x in lines[:-1]) if len(lines) > 1 else "failed"
    paths["fig2_pef_surface"] = str(f2.relative_to(out))
    # Fig. 5: prediction vs refined estimate, training vs novel
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
    for ax, key, title in ((axes[0], "training/paper", "training motion"), (axes[1], "novel/paper", "novel motion")):
        row = res["train_vs_novel"][key]["rows"][0]
        _knee_panel(ax, out / row["seq"], out / row["track"], title, predicted=True)
    fig.suptitle("Fig. 5: left knee -- the motion model at the tracked phase (eq. 6's main term), "
                 "the refined estimate, the ground truth")
    fig.tight_layout()
    p = figs / "fig5_prediction.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths["fig5_prediction"] = str(p.relative_to(out))
    # Fig. 6: the motion model alone; Fig. 7: a tracked knee curve
    for tag, key, title in (("fig6_model_only", "motion model alone (Fig. 6)", "Fig. 6: motion model alone (no sampling)"),
                            ("fig7_knee", "full", "Fig. 7: knee angle of a tracked novel walk")):
        fig, ax = plt.subplots(figsize=(7, 3.6))
        row = res["ablations"][key]["rows"][0]
        _knee_panel(ax, out / row["seq"], out / row["track"], title)
        fig.tight_layout()
        p = figs / f"{tag}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths[tag] = str(p.relative_to(out))
    # accuracy against particle count
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ns = sorted(int(n) for n in res["particles"])
    for k, lab in (("legs", "legs"), ("arms", "arms")):
        m = [res["particles"][str(n)]["mean_std"][k] for n in ns]
        ax.errorbar(ns, [a for a, _ in m], yerr=[b for _, b in m], marker="o", label=lab, capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("particles per limb")
    ax.set_ylabel("mean absolute error (deg)")
    ax.set_title("Accuracy against particle count (novel motion)")
    ax.legend()
    fig.tight_layout()
    p = figs / "particles.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths["particles"] = str(p.relative_to(out))
    return paths


def _knee_panel(ax, seq: Path, track: Path, title: str, predicted: bool = False) -> None:
    gt = read_posture_csv(seq / "gt_posture.csv")
    est = read_posture_csv(track / "posture.csv")
    ax.plot(gt.time_s, gt.angles[:, 3], "k-", lw=2, label="ground truth")
    ax.plot(est.time_s, est.angles[:, 3], "C0-", lw=1.5, label="estimate")
    if predicted:
        # the eq. 6 mean is logged by the tracker in the rerun stream; here we show the
        # model mean at the estimated phase, the prediction's main term
        m = MotionModel.load(asset("model_default.npz"))
        ph = est.phase
        ok = np.isfinite(ph)
        u, _ = m.at_phase(ph[ok])
        ax.plot(est.time_s[ok], u[:, 3], "C1--", lw=1.2, label="motion model at the phase")
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("left knee (deg)")
    ax.legend(fontsize=7)


def markdown(res: dict) -> str:
    L = ["# mocap-bench report: the paper's experiments on our data", ""]
    L.append(f"Seeds: {res['seeds']}{' (quick mode)' if res['quick'] else ''}. Training motion "
             f"(the default model learned from it): {', '.join(res['training_motion'])}. Novel motion "
             f"(never seen): {', '.join(res['novel_motion'])}. 384x288, both directions, bodies drawn "
             f"per seed. Every figure is mean ± std over the sequences and seeds; fps counts the "
             f"whole run (set-up included) on one core. Total run time {res['seconds']:.0f} s.")
    L += ["", "## Training vs novel motion, particle counts (paper §4)", "",
          "| set | arm/leg particles | legs MAE (deg) | arms MAE (deg) | swap (%) | fps |",
          "| --- | --- | --- | --- | --- | --- |"]
    for k, v in res["train_vs_novel"].items():
        m = v["mean_std"]
        L.append(f"| {k} | {v['arm']}/{v['leg']} | {fmt(m['legs'])} | {fmt(m['arms'])} | "
                 f"{fmt(m['swap'], 1, 100)} | {fmt(m['fps'], 1)} |")
    L += ["", "## Accuracy against particle count (the paper's open question)", "",
          "| particles per limb | legs MAE (deg) | arms MAE (deg) | fps |", "| --- | --- | --- | --- |"]
    for n, v in sorted(res["particles"].items(), key=lambda x: int(x[0])):
        m = v["mean_std"]
        L.append(f"| {n} | {fmt(m['legs'])} | {fmt(m['arms'])} | {fmt(m['fps'], 1)} |")
    L += ["", f"Smallest count within 0.5 degrees of the best legs error: **{res['smallest_within_0.5']}** per limb.",
          "", f"![particles]({res['figures']['particles']})", "",
          "## Ablations (novel motion, 300/100 particles)", "",
          "| variant | legs MAE (deg) | arms MAE (deg) | coverage (%) | swap (%) | keypoints (% height) |",
          "| --- | --- | --- | --- | --- | --- |"]
    for k, v in res["ablations"].items():
        m = v["mean_std"]
        L.append(f"| {k} | {fmt(m['legs'])} | {fmt(m['arms'])} | {fmt(m['coverage'], 1, 100)} | "
                 f"{fmt(m['swap'], 1, 100)} | {fmt(m['kp'])} |")
    L += ["", "## Figures", ""]
    for k, p in res["figures"].items():
        L += [f"### {k}", "", f"![{k}]({p})", ""]
    L += [f"Fig. 2: {res.get('fig2', '')}", ""]
    return "\n".join(L)
