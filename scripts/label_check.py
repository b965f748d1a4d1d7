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
accurate the track is.  The reference's figure is independent of both.  ``--arms``: also
each arm's shoulder and elbow MAE of the track on the frames where that arm's wrist or
elbow was corrected -- the labels there are independent of the pre-filling track.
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
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.evaluate import ARM, LEG  # noqa: E402
from mocap_bench.io.tables import read_joints_csv, read_posture_csv  # noqa: E402
from mocap_bench.labels import is_labelling  # noqa: E402
from mocap_bench.pose import ANGLE_IDX, KP  # noqa: E402
from real_video_check import read_reference, reference_angles  # noqa: E402

PARTS = ("l_wrist", "r_wrist", "l_ankle", "r_ankle", "l_toe", "r_toe")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("labels")
    ap.add_argument("track")
    ap.add_argument("--ref", default=str(ROOT / "docs/reference/sports2d_mediapipe_joints2d.csv"))
    ap.add_argument("--arms", action="store_true",
                    help="also the arms on the frames whose arm joints were corrected")
    a = ap.parse_args()
    try:
        return check(Path(a.labels), Path(a.track), Path(a.ref), a.arms)
    except MocapError as e:
        print(f"label_check: error: {e}", file=sys.stderr)
        return 2


def check(lab: Path, td: Path, ref: Path, arms: bool) -> int:
    if not is_labelling(lab):
        raise MocapError(f"{lab}: not a labelling folder")
    try:
        summ = json.loads((td / "summary.json").read_text())
        H = float(summ["body_height_px"])
    except (OSError, ValueError, KeyError, TypeError):
        raise MocapError(f"{td}: not a track folder (no summary.json with body_height_px)") from None
    if not ref.is_file():
        raise MocapError(f"{ref}: no such file")
    meta = json.loads((lab / "meta.json").read_text())
    d = int(meta["direction"])
    lf, lk = read_joints_csv(lab / "gt_joints2d.csv")
    la = keypoints_to_posture(lk, d)[:, 2:]
    t = read_posture_csv(td / "posture.csv")
    tf, tk = read_joints_csv(td / "joints2d.csv")
    rf, rk, rh = read_reference(ref)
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
    if arms:
        idx = {int(f): i for i, f in enumerate(t.frame)}
        for side in "lr":
            rows = [i for i, f in enumerate(lf) if int(f) in idx and {f"{side}_wrist", f"{side}_elbow"}
                    & set(meta["touched"].get(str(int(f)), []))]
            if not rows:
                continue
            j = [ANGLE_IDX[f"{side}_shoulder"], ANGLE_IDX[f"{side}_elbow"]]
            e = np.abs((t.angles[[idx[int(lf[i])] for i in rows]][:, j] - la[rows][:, j]
                        + 180.0) % 360.0 - 180.0)
            sh, el = np.nanmean(e, axis=0)
            print(f"track, {side} arm on its {len(rows)} corrected frames: shoulder {sh:.1f}, "
                  f"elbow {el:.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
