"""``mocap-bench demo``: the main job on the shipped data, in well under a minute.

1. Renders a synthetic walk from shipped motion that the default motion model was not
   trained on (DeepMimic ``0walk_forward``, a body with its own random proportions,
   a passing occluder), with ground truth;
2. tracks it with the default model at the paper's settings (300/100 particles);
3. evaluates the track against the ground truth and prints the table;
4. writes a contact sheet of the recovered model over the frames.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from .assets import DEEPMIMIC_WALKS, asset
from .draw import contact_sheet, draw_skeleton
from .evaluate import evaluate_files
from .io.tables import read_joints_csv
from .synth.sequence import SynthSettings, synthesize
from .tracking.run import track_video
from .video import iter_frames


def overlay_sheet(video: Path, joints: Path, out: Path, n: int = 8, cols: int = 4,
                  width: int = 384, first: int = 0, last: int | None = None) -> Path:
    """Contact sheet of ``video`` with the skeleton of ``joints`` (joints2d.csv) drawn over."""
    frames, kps = read_joints_csv(joints)
    kp = dict(zip(frames.tolist(), kps))
    last = int(frames.max()) if last is None else last
    pick = set(np.linspace(first, last, n).round().astype(int).tolist())
    tiles, labels = [], []
    for i, img in iter_frames(video, first, last + 1):
        if i in pick:
            if i in kp and np.isfinite(kp[i]).all():
                draw_skeleton(img, kp[i], thickness=max(1, img.shape[0] // 200))
            s = width / img.shape[1]
            tiles.append(cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_AREA))
            labels.append(f"frame {i}")
    cv2.imwrite(str(out), contact_sheet(tiles, cols, labels))
    return out


def run_demo(out: Path) -> int:
    t0 = time.perf_counter()
    seq = out / "sequence"
    meta = synthesize(asset(DEEPMIMIC_WALKS[1]), seq,
                      SynthSettings(seed=7, direction="left", occluder=True))
    track = out / "track"
    summary = track_video(seq / "video.mp4", track)
    r = evaluate_files(seq / "gt_posture.csv", track / "posture.csv",
                       seq / "gt_joints2d.csv", track / "joints2d.csv")
    sheet = overlay_sheet(seq / "video.mp4", track / "joints2d.csv", out / "contact_sheet.png")
    dt = time.perf_counter() - t0
    print(f"synthetic walk  : {seq}  ({meta['frames']} frames, {meta['source_motion']}, "
          f"not in the model's training data)")
    print(f"track           : {track}  (posture.csv, joints2d.csv, summary.json)")
    print(f"tracking speed  : {summary['fps']:.0f} frames/s, "
          f"{summary['reinitializations']} re-initializations")
    print(r.table())
    print(f"contact sheet   : {sheet}")
    print(f"done in {dt:.1f} s")
    return 0
