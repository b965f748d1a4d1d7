"""Where each limb's PEF peaks on synthetic frames, against their ground truth.

Shared by ``scripts/pef_peaks.py`` (the table in the notes) and the PEF tests.  For a
frame of a synthetic sequence, each limb's PEF is searched exhaustively on a 1-degree
grid around the true pose (the rest of the body at the truth, the walker's own
proportions), and the argmax compared with the truth in degrees per joint and in pixels
at the limb's keypoints.

A limb counts as *observable* in a frame when at least half of its outline is visible
(not behind a part drawn in front of it) and lies on an image edge
(:func:`~mocap_bench.vision.pef.edge_support`).  An arm over a trunk of the same colour,
or the far arm behind the trunk, leaves no trace in the image; no PEF can peak at the
truth there, and the tracker falls back on the motion model (paper §3).
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..body import forward_keypoints, near_side
from ..io.tables import read_posture_csv
from ..pose import IDX, KP, LIMBS
from ..synth.truth import true_shape
from .pef import PefParams, edge_support, frame_contexts, log_pef
from .pipeline import FramePipeline

COLS = {limb: [IDX[n] for n in names] for limb, names in LIMBS.items()}  # posture columns
ENDS = {"l_leg": ["l_knee", "l_ankle", "l_toe"], "r_leg": ["r_knee", "r_ankle", "r_toe"],
        "l_arm": ["l_elbow", "l_wrist"], "r_arm": ["r_elbow", "r_wrist"]}
OBSERVABLE = 0.5


@dataclass
class Peak:
    """One limb in one frame: the PEF argmax against the truth."""

    sequence: str
    frame: int
    limb: str
    near: bool           # the limb on the camera's side
    support: float       # edge_support at the true pose
    error_deg: np.ndarray  # (joints,) |argmax - truth|
    error_px: float      # worst keypoint distance of the limb, video pixels

    @property
    def observable(self) -> bool:
        return self.support >= OBSERVABLE


def limb_peaks(seq_dir: str | Path, every: int = 3, half_width: float = 8.0,
               limbs: tuple[str, ...] = tuple(COLS), p: PefParams = PefParams()) -> list[Peak]:
    """PEF argmax of every limb in every ``every``-th frame of a synthetic sequence."""
    d = Path(seq_dir)
    meta = json.loads((d / "meta.json").read_text())
    gt = read_posture_csv(d / "gt_posture.csv").posture
    shape, dr = true_shape(d), int(meta["direction"])
    g = np.arange(-half_width, half_width + 0.01, 1.0)
    near = near_side(dr)
    out = []
    for o in FramePipeline(d / "video.mp4").frames():
        if o.feats is None or o.index % every:
            continue
        base = gt[o.index]
        ctxs = frame_contexts(o.feats, base, shape, dr, limbs, p)
        k0 = forward_keypoints(base[None], shape, dr)[0]
        for limb in limbs:
            cols = COLS[limb]
            offs = np.array(list(itertools.product(*[g] * len(cols))))
            P = np.tile(base, (len(offs), 1))
            P[:, cols] += offs
            best = P[np.argmax(log_pef(o.feats, ctxs[limb], P, shape, dr, p))]
            k1 = forward_keypoints(best[None], shape, dr)[0]
            px = max(float(np.linalg.norm(k1[KP[e]] - k0[KP[e]])) for e in ENDS[limb])
            out.append(Peak(d.name, o.index, limb, limb[0] == near,
                            edge_support(o.feats, ctxs[limb], base, shape, dr),
                            np.abs(best[cols] - base[cols]), px))
    return out


def summarize(peaks: list[Peak]) -> dict:
    """Per-joint and keypoint statistics of a set of peaks (empty dict if none)."""
    if not peaks:
        return {}
    e = np.array([p.error_deg for p in peaks])
    px = np.array([p.error_px for p in peaks])
    return {"frames": len(peaks), "median_deg": np.median(e, axis=0),
            "within3_deg": (e <= 3.0).mean(axis=0), "all_within3": float((e <= 3.0).all(1).mean()),
            "median_px": float(np.median(px)), "within2_px": float((px <= 2.0).mean())}
