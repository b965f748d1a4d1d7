#!/usr/bin/env python
"""A track and an independent 2D reference, each against a labelling of the same video.

    python scripts/label_check.py LABEL_DIR TRACK_DIR
        [--ref docs/reference/sports2d_mediapipe_joints2d.csv]

At the labelled frames (``LABEL_DIR/gt_joints2d.csv``): angles by DESIGN.md §2 from the
keypoints of each source (the track's own posture.csv angles; the reference's from its
keypoints, as ``real_video_check.py`` reads it), the labels' from theirs.  Prints per
source legs, arms and ankles MAE, and the median 2D distance of its wrists, ankles and
toes from the labels in % of the track's body height.  The labels were pre-filled by a
track and corrected where visibly wrong, so where the pre-filling track needed no
correction the labels *are* that track: a track of the same code agrees there by
construction, and the figure says how large the visibly wrong errors were, not how
accurate the track is.  The reference's figure is independent of both.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
from mocap_bench.body import keypoints_to_posture  # noqa: E402
from mocap_bench.evaluate import ARM, LEG  # noqa: E402
from mocap_bench.io.tables import read_joints_csv, read_posture_csv  # noqa: E402
from mocap_bench.pose import ANGLE_IDX, KP  # noqa: E402
from real_video_check import read_reference, reference_angles  # noqa: E402

PARTS = ("l_wrist", "r_wrist", "l_ankle", "r_ankle", "l_toe", "r_toe")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("labels")
    ap.add_argument("track")
    ap.add_argument("--ref", default=str(ROOT / "docs/reference/sports2d_mediapipe_joints2d.csv"))
    a = ap.parse_args()
    lab, td = Path(a.labels), Path(a.track)
    meta = json.loads((lab / "meta.json").read_text())
    d = int(meta["direction"])
    lf, lk = read_joints_csv(lab / "gt_joints2d.csv")
    la = keypoints_to_posture(lk, d)[:, 2:]
    H = float(json.loads((td / "summary.json").read_text())["body_height_px"])
    t = read_posture_csv(td / "posture.csv")
    tf, tk = read_joints_csv(td / "joints2d.csv")
    rf, rk, rh = read_reference(Path(a.ref))
    ra = reference_angles(rk, rh, d)
    ankles = [ANGLE_IDX["l_ankle"], ANGLE_IDX["r_ankle"]]
    print(f"{len(lf)} labelled frames ({meta['corrections']} joints corrected in "
          f"{meta['frames_corrected']} frames); body height {H:.0f} px")
    print(f"{'source':28s} {'legs':>6s} {'arms':>6s} {'ankles':>7s}  median 2D error, % of height")
    print(" " * 52 + "  ".join(f"{p:>7s}" for p in PARTS))
    for name, frames, ang, kps in (("track", t.frame, t.angles, None),
                                   ("reference (MediaPipe)", rf, ra, rk)):
        idx = {int(f): i for i, f in enumerate(frames)}
        common = [i for i, f in enumerate(lf) if int(f) in idx]
        j = [idx[int(lf[i])] for i in common]
        err = np.abs((ang[j] - la[common] + 180.0) % 360.0 - 180.0)
        if kps is None:
            kidx = {int(f): i for i, f in enumerate(tf)}
            kps = tk
            jk = [kidx[int(lf[i])] for i in common]
        else:
            jk = j
        dist = [100 * np.nanmedian(np.hypot(*(kps[jk, KP[p]] - lk[common, KP[p]]).T)) / H
                for p in PARTS]
        print(f"{name:28s} {np.nanmean(err[:, LEG]):6.2f} {np.nanmean(err[:, ARM]):6.2f} "
              f"{np.nanmean(err[:, ankles]):7.2f}  " + "  ".join(f"{v:7.1f}" for v in dist))
    return 0


if __name__ == "__main__":
    sys.exit(main())
