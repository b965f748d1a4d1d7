#!/usr/bin/env python
"""Sagittal angles derived from the C3D markers against the file's own Plug-in-Gait angles.

    python scripts/c3d_vs_pig.py [FILE.c3d]

Prints, per joint and side, the mean absolute difference, the mean (signed) offset and
the mean absolute difference once that offset is removed.  Why they differ:

* hip: PiG measures hip flexion from the pelvis, which is tilted forward (the script
  prints the file's mean PiG pelvic tilt); ours (DESIGN.md §2, trunk upright) is from the
  vertical.  PiG also places the hip centre by the Davis regression from measured leg
  length, ours by Harrington et al. (2007) from pelvis width and depth, which moves the
  thigh line by a few more degrees.  Both give a near-constant offset with small spread.
* knee: both are femur-tibia flexion; ours uses the lateral knee and ankle markers in the
  sagittal plane, PiG 3D joint centres with the knee-width offset and thigh-wand twist.
* ankle: PiG refers the foot to the static-trial foot axis (heel-toe offset calibrated
  standing); ours uses the heel->toe marker line with no static trial.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mocap_bench.motion.c3d import read_c3d, read_pig_angles  # noqa: E402
from mocap_bench.pose import ANGLE_IDX  # noqa: E402


def main(argv: list[str]) -> int:
    f = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "assets/treadmill_events.c3d"
    ours = read_c3d(f).angles
    pig = read_pig_angles(f)
    print(f"{f.name}: {len(ours)} frames; derived-from-markers minus Plug-in-Gait (degrees)")
    print(f"{'joint':10s} {'MAD':>6s} {'offset':>7s} {'MAD-offset':>11s} {'corr':>6s}")
    for s in "lr":
        for j in ("hip", "knee", "ankle"):
            k = ANGLE_IDX[f"{s}_{j}"]
            d = ours[:, k] - pig[:, k]
            ok = np.isfinite(d)
            off = d[ok].mean()
            r = np.corrcoef(ours[ok, k], pig[ok, k])[0, 1]
            print(f"{s}_{j:8s} {np.abs(d[ok]).mean():6.2f} {off:7.2f} "
                  f"{np.abs(d[ok] - off).mean():11.2f} {r:6.3f}")
    import ezc3d

    c = ezc3d.c3d(str(f))
    labels = [str(v).strip() for v in c["parameters"]["POINT"]["LABELS"]["value"]]
    if "LPelvisAngles" in labels:
        tilt = c["data"]["points"][0, labels.index("LPelvisAngles")].mean()
        print(f"mean PiG pelvic tilt (LPelvisAngles X): {tilt:.2f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
