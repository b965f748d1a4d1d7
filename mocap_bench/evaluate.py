"""Accuracy of a track against ground truth (``mocap-bench eval``).

* per-joint mean absolute error (degrees) over the frames where both are known, and the
  leg / arm / overall means;
* coverage: the fraction of frames, from the first estimated frame on, with an estimate;
* 2D keypoint error as a percentage of the body height (when both joints2d files are
  given);
* left/right swap rate: frames where swapping the two legs' angles would cut the legs'
  mean error by more than 5 degrees (the classic side-view confusion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MocapError
from .io.tables import read_joints_csv, read_posture_csv
from .pose import ANGLE_NAMES, mirror_angles

LEG = [i for i, n in enumerate(ANGLE_NAMES) if n[2:] in ("hip", "knee", "ankle")]
ARM = [i for i, n in enumerate(ANGLE_NAMES) if n[2:] in ("shoulder", "elbow")]


@dataclass
class EvalResult:
    per_joint: dict
    legs: float
    arms: float
    overall: float
    coverage: float
    frames: int
    swap_rate: float
    kp_error_pct: float = float("nan")

    def table(self) -> str:
        lines = [f"{'joint':12s} {'MAE (deg)':>9s}"]
        lines += [f"{k:12s} {v:9.2f}" for k, v in self.per_joint.items()]
        lines += [f"{'legs':12s} {self.legs:9.2f}", f"{'arms':12s} {self.arms:9.2f}",
                  f"{'overall':12s} {self.overall:9.2f}",
                  f"coverage {100 * self.coverage:.1f} % of {self.frames} frames after initialization",
                  f"left/right swap rate {100 * self.swap_rate:.1f} %"]
        if np.isfinite(self.kp_error_pct):
            lines.append(f"2D keypoint error {self.kp_error_pct:.2f} % of body height")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"per_joint": self.per_joint, "legs": self.legs, "arms": self.arms,
                "overall": self.overall, "coverage": self.coverage, "frames": self.frames,
                "swap_rate": self.swap_rate, "kp_error_pct": self.kp_error_pct}


def evaluate_arrays(gt: np.ndarray, est: np.ndarray, gt_kp: np.ndarray | None = None,
                    est_kp: np.ndarray | None = None) -> EvalResult:
    """Metrics for aligned (N, 10) angle arrays (NaN = unknown)."""
    known = np.all(np.isfinite(est), axis=1)
    if not known.any():
        raise MocapError("the estimate has no frame with all ten angles")
    first = int(np.argmax(known))
    cov = float(known[first:].mean())
    ok = known & np.all(np.isfinite(gt), axis=1)
    err = np.abs(est[ok] - gt[ok])
    per = {n: float(err[:, i].mean()) for i, n in enumerate(ANGLE_NAMES)}
    legs_err = err[:, LEG].mean(axis=1)
    swapped = np.abs(mirror_angles(est[ok]) - gt[ok])[:, LEG].mean(axis=1)
    swap = float(np.mean(legs_err - swapped > 5.0))
    kp = float("nan")
    if gt_kp is not None and est_kp is not None:
        g, e = gt_kp[ok], est_kp[ok]
        height = np.nanmax(g[..., 1], axis=1) - np.nanmin(g[..., 1], axis=1)
        d = np.linalg.norm(g - e, axis=-1).mean(axis=1)
        kp = float(np.nanmean(100 * d / (height / 0.9)))  # head centre to toes ~ 0.9 H
    return EvalResult(per, float(err[:, LEG].mean()), float(err[:, ARM].mean()),
                      float(err.mean()), cov, int(len(known) - first), swap, kp)


def evaluate_files(gt_path, est_path, gt_joints=None, est_joints=None) -> EvalResult:
    gt = read_posture_csv(gt_path)
    est = read_posture_csv(est_path)
    common, gi, ei = np.intersect1d(gt.frame, est.frame, return_indices=True)
    if len(common) == 0:
        raise MocapError(f"{gt_path} and {est_path} share no frame numbers")
    gk = ek = None
    if gt_joints and est_joints:
        gf, gkp = read_joints_csv(gt_joints)
        ef, ekp = read_joints_csv(est_joints)
        gmap = dict(zip(gf.tolist(), gkp))
        emap = dict(zip(ef.tolist(), ekp))
        gk = np.stack([gmap.get(f, np.full((17, 2), np.nan)) for f in common])
        ek = np.stack([emap.get(f, np.full((17, 2), np.nan)) for f in common])
    return evaluate_arrays(gt.angles[gi], est.angles[ei], gk, ek)
