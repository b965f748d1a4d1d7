"""Accuracy of a track against ground truth (``mocap-bench eval``).

* per-joint mean absolute error (degrees) over the frames where both are known, and the
  leg / arm / overall means;
* coverage: the fraction of frames, from the first estimated frame on, with an estimate;
* 2D keypoint error as a percentage of the body height (when both joints2d files are
  given);
* left/right swap rate: frames where swapping the two legs' angles would cut the legs'
  mean error by more than 5 degrees (the classic side-view confusion);
* gait events, when both sides have them (:func:`score_gait`): per kind the offset of
  each true event's nearest estimate and the recall within 2 frames, and the cadence
  against the walker's own (from the true angles' strikes at sub-frame instants, over
  the span the estimated events cover).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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


def legs_swapped(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per frame of (N, 10) angles known in both: whether mirroring the estimate's legs
    (left and right exchanged) would cut the legs' mean error by more than 5 deg."""
    legs_err = np.abs(est - gt)[:, LEG].mean(axis=1)
    mirrored = np.abs(mirror_angles(est) - gt)[:, LEG].mean(axis=1)
    return legs_err - mirrored > 5.0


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
    swap = float(np.mean(legs_swapped(est[ok], gt[ok])))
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


def score_gait(gt_events: list, est_events: list, gt_angles: np.ndarray | None, fps: float,
               tol: int = 2, first_frame: int = 0, est_cadence: float | None = None,
               span_s: tuple[float, float] | None = None,
               true_clock: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """Events and cadence of a track against ground truth (DESIGN.md §3 gait_events.csv).

    ``foot_strike`` / ``foot_off``: :func:`~mocap_bench.motion.gait.match_events`.
    ``cadence``: both sides' alternate-step cadence over the estimated strikes' span, the
    truth's from the true angles (:func:`~mocap_bench.motion.gait.strikes_from_angles`,
    sub-frame: the truth's whole-frame contacts alone would quantize a short walk's
    cadence by 1/45 of it); ``gt_angles`` are consecutive frames from ``first_frame``
    (None: no cadence, e.g. a labelling of every 5th frame); ``est_cadence`` the track's
    own (summary.json ``gait``, from its phase over the tracked frames) instead of its
    strikes', with ``span_s`` (seconds) the tracked span it covers, where the truth's
    steps are counted; empty when either has fewer than two strikes there.
    ``true_clock``: the walker's exact step clock (meta.json ``step_clock``,
    :mod:`~mocap_bench.motion.stepclock`), which then gives the truth's cadence over
    the span instead of the strikes found again in the true angles (``true_from``
    says which).
    """
    from .motion.gait import cadence_between, match_events, strikes_from_angles
    from .motion.stepclock import cadence_over

    out = match_events(gt_events, est_events, tol)
    est_st = [e for e in est_events if e.event == "foot_strike"]
    if est_st and gt_angles is not None:
        lo = min(e.seconds(fps) for e in est_st) - tol / fps
        hi = max(e.seconds(fps) for e in est_st) + tol / fps
        if est_cadence and span_s is not None:
            lo, hi = span_s
        c_est = est_cadence or cadence_between(est_st, lo, hi, fps)
        c_gt = cadence_over(true_clock, lo, hi) if true_clock is not None else None
        src = "step_clock"
        if c_gt is None:   # no clock, or one that does not cover the span: the strikes
            t0 = first_frame / fps
            truth = [replace(e, frame=e.frame + first_frame, time_s=e.time_s + t0)
                     for e in strikes_from_angles(gt_angles, fps)]
            c_gt, src = cadence_between(truth, lo, hi, fps), "strikes"
        if c_est and c_gt:
            out["cadence"] = {"est_spm": c_est, "true_spm": c_gt,
                              "error_pct": 100.0 * (c_est / c_gt - 1.0), "true_from": src}
    return out


def tracked_span(table) -> tuple[float, float] | None:
    """(first, last) time_s of a posture table's frames with all ten angles: the span a
    track's phase cadence covers."""
    ok = np.flatnonzero(np.all(np.isfinite(table.angles), axis=1))
    return (float(table.time_s[ok[0]]), float(table.time_s[ok[-1]])) if len(ok) else None


def gait_table(g: dict) -> str:
    """Lines for ``mocap-bench eval``: events' recall and offset, cadence error."""
    lines = []
    for kind in ("foot_strike", "foot_off"):
        if kind in g:
            k = g[kind]
            lines.append(f"{kind:12s} {k['n']} true events, {100 * k['recall']:.0f} % within "
                         f"2 frames, mean offset {k['mean_offset']:+.2f} frames")
    if "cadence" in g:
        c = g["cadence"]
        how = " by her step clock" if c.get("true_from") == "step_clock" else ""
        lines.append(f"cadence      {c['est_spm']:.1f} steps/min, true {c['true_spm']:.1f}{how} "
                     f"({c['error_pct']:+.1f} %)")
    return "\n".join(lines)


CUES = ("contour", "arm", "crossing")
"""The left/right decision's sources (summary.json ``lr_decisions``: ``<cue>_log_ratio``)."""


def decision_cues(gt: np.ndarray, est: np.ndarray, decisions: list[dict]) -> list[dict]:
    """Which of each left/right decision's sources read the right order.

    ``gt``, ``est``: (N, 10) angles; ``decisions``: summary.json ``lr_decisions``.  A
    decision is right when the track has the legs the right way round
    (:func:`legs_swapped`) in most of its frames with angles; each source's log-ratio
    is the winner's cost over the loser's (negative: it read the winner's order), so
    it read the right order when its sign agrees with the decision's being right, and
    nothing at exactly 0.  Returns per decision ``{"right": bool, "<cue>": True /
    False / None}``, decisions without angles left out.  A diagnostic of how far a
    renderer's walks share a real camera's: on the real clip the crossing edges read
    jeans' creases the wrong way.
    """
    out = []
    for d in decisions:
        right = _span_right(gt, est, d)
        if right is None:
            continue
        row: dict = {"right": right}
        for c in CUES:
            v = float(d.get(f"{c}_log_ratio", 0.0))
            row[c] = None if v == 0.0 else bool((v < 0) == right)
        out.append(row)
    return out


def decision_checks(gt: np.ndarray, est: np.ndarray, checks: list[dict]) -> list[dict]:
    """Each check of a left/right decision after it (summary.json ``lr_confirmations``)
    against the truth: ``{"right": bool, "log_ratio": float, "undone": bool}``, where
    ``right`` says the track has the legs the right way round (:func:`legs_swapped`) in
    most of the check's frames with angles; checks without angles left out.  Run with
    the check unable to undo (``--set confirm_cross=100``), the log-ratios of right and
    wrong decisions are what a threshold is chosen from."""
    out = []
    for c in checks:
        right = _span_right(gt, est, c)
        if right is not None:
            out.append({"right": right, "log_ratio": float(c["crossing_log_ratio"]),
                        "undone": bool(c["mirrored"])})
    return out


def _span_right(gt: np.ndarray, est: np.ndarray, span: dict) -> bool | None:
    """Whether the track has the legs the right way round (:func:`legs_swapped`) in most
    of the frames with angles of ``span`` (``first_frame``, ``frames``); None without."""
    a, b = int(span["first_frame"]), int(span["first_frame"]) + int(span["frames"])
    e, g = est[a:b], gt[a:b]
    ok = np.all(np.isfinite(e), axis=1) & np.all(np.isfinite(g), axis=1)
    if not ok.any():
        return None
    return bool(np.mean(legs_swapped(e[ok], g[ok])) < 0.5)


def check_summary(rows: list[dict]) -> str:
    """``decision_checks`` rows as one line: how many, how many undone, the highest
    log-ratio of a right track and the log-ratios of the wrong ones."""
    right = [r["log_ratio"] for r in rows if r["right"]]
    wrong = sorted(r["log_ratio"] for r in rows if not r["right"])
    top = f"{max(right):+.3f}" if right else "-"
    return (f"{len(rows)} checks, {sum(r['undone'] for r in rows)} undone; right tracks up to "
            f"{top}, wrong ones at [{', '.join(f'{v:+.3f}' for v in wrong)}]")


def cue_counts(rows: list[dict]) -> str:
    """``decision_cues`` rows as one line: per source, how many read the right order of
    those that read one, and the decisions that were right."""
    parts = []
    for c in CUES:
        said = [r[c] for r in rows if r[c] is not None]
        parts.append(f"{c} {sum(said)}/{len(said)}")
    return ", ".join(parts) + f"; decisions right {sum(r['right'] for r in rows)}/{len(rows)}"
