"""``mocap-bench demo``: the main job on the shipped data.

Today: renders a synthetic walk from a shipped motion clip (DeepMimic ``0walk_forward``,
which the default motion model will not be trained on), writes its contact sheet, and
prints what was made.  Tracking and evaluation join as those parts land.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from .assets import DEEPMIMIC_WALKS, asset
from .draw import contact_sheet, draw_skeleton
from .io.tables import read_joints_csv
from .synth.sequence import SynthSettings, synthesize
from .video import iter_frames


def run_demo(out: Path) -> int:
    t0 = time.perf_counter()
    seq_dir = out / "sequence"
    meta = synthesize(asset(DEEPMIMIC_WALKS[1]), seq_dir,
                      SynthSettings(seed=7, direction="left", occluder=True))
    frames, kps = read_joints_csv(seq_dir / "gt_joints2d.csv")
    pick = set(np.linspace(0, meta["frames"] - 1, 8).round().astype(int).tolist())
    tiles, labels = [], []
    for i, img in iter_frames(seq_dir / "video.mp4"):
        if i in pick:
            draw_skeleton(img, kps[i])
            tiles.append(img)
            labels.append(f"frame {i}")
    sheet = out / "contact_sheet.png"
    cv2.imwrite(str(sheet), contact_sheet(tiles, 4, labels))
    dt = time.perf_counter() - t0
    print(f"synthetic walk : {seq_dir}  ({meta['frames']} frames, {meta['source_motion']})")
    print(f"contact sheet  : {sheet}")
    print(f"done in {dt:.1f} s")
    return 0
