#!/usr/bin/env python
"""A track of a real video against an independent 2D reference (e.g. MediaPipe Pose).

    python scripts/real_video_check.py TRACK_DIR [--ref docs/reference/sports2d_mediapipe_joints2d.csv]
        [--first 59 --last 185] [--split 88 125] [--track-with KEY=VALUE ...]

Angles of the reference by DESIGN.md §2 from its keypoints (the ankle clinically, from
its heel -> toe sole line when it has heels), in the track's walking direction.  Per
frame range (the splits cut ``first..last``) it prints: legs MAE (hips, knees, ankles),
arms MAE, frames with the legs swapped (mirroring the track's legs would cut the legs'
error by more than 5 deg, as in ``evaluate``), and how often the forward foot (the ankle
ahead in the walking direction) agrees with the reference where the feet are apart
(ankles more than 5 % of the body height apart along x).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.body import absolute_angles, keypoints_to_posture, wrap180  # noqa: E402
from mocap_bench.evaluate import ARM, LEG, cue_counts, decision_cues  # noqa: E402
from mocap_bench.io.tables import read_joints_csv, read_posture_csv  # noqa: E402
from mocap_bench.pose import ANGLE_IDX, KEYPOINT_NAMES, KP, mirror_angles  # noqa: E402


def read_reference(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """frames, (N, 17, 2) keypoints and (N, 2, 2) heels (l, r) or None."""
    import csv

    with open(path) as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    col = {n: i for i, n in enumerate(head)}
    val = lambda r, n: float(r[col[n]]) if r[col[n]] != "" else np.nan  # noqa: E731
    frames = np.array([int(r[0]) for r in body])
    kps = np.array([[[val(r, f"{k}_x"), val(r, f"{k}_y")] for k in KEYPOINT_NAMES] for r in body])
    heels = None
    if "l_heel_x" in col:
        heels = np.array([[[val(r, f"{s}_heel_x"), val(r, f"{s}_heel_y")] for s in "lr"] for r in body])
    return frames, kps, heels


def reference_angles(kps: np.ndarray, heels: np.ndarray | None, direction: int) -> np.ndarray:
    """(N, 10) angles of the reference; the ankle from the heel -> toe line if heels exist."""
    a = keypoints_to_posture(kps, direction)[:, 2:]
    if heels is not None:
        for j, s in enumerate("lr"):
            sole = absolute_angles(kps[:, KP[f"{s}_toe"]] - heels[:, j], direction)
            shank = absolute_angles(kps[:, KP[f"{s}_ankle"]] - kps[:, KP[f"{s}_knee"]], direction)
            a[:, ANGLE_IDX[f"{s}_ankle"]] = wrap180(sole - shank - 90.0)
    return a


def forward_foot(kps: np.ndarray, direction: int, min_gap: float) -> np.ndarray:
    """+1 left ankle ahead, -1 right ahead, 0 feet together (per frame)."""
    dx = direction * (kps[:, KP["l_ankle"], 0] - kps[:, KP["r_ankle"], 0])
    out = np.sign(dx)
    out[~(np.abs(dx) > min_gap)] = 0
    return out


def gait_check(td: Path, summ: dict, rf: np.ndarray, rk: np.ndarray, d: int, dt: float,
               first: int, last: int) -> None:
    """The track's foot strikes against the reference's (the same Zeni rule on the
    reference keypoints, ``motion.gait.events_from_keypoints``) over first..last, and the
    track's cadence (summary.json) against the reference's strikes over that span."""
    from dataclasses import replace

    from mocap_bench.io.tables import read_events_csv
    from mocap_bench.motion.gait import cadence_between, events_from_keypoints, match_events

    fps = 1.0 / dt
    sel = (rf >= first) & (rf <= last)
    k = rk[sel]
    ok = np.all(np.isfinite(k.reshape(len(k), -1)), axis=1)
    f0 = int(rf[sel][0])
    ref_ev = [replace(e, frame=f0 + e.frame, time_s=e.time_s + f0 / fps)
              for e in events_from_keypoints(np.where(ok[:, None, None], k, np.nan), d, fps)]
    est_ev = [e for e in read_events_csv(td / "gait_events.csv") if first <= e.frame <= last]
    m = match_events(ref_ev, est_ev, tol=2).get("foot_strike")
    c_ref = cadence_between(ref_ev, first / fps, last / fps, fps)
    c_est = summ.get("gait", {}).get("cadence_spm")
    if m:
        print(f"foot strikes: {int(round(m['recall'] * m['n']))} of {m['n']} of the reference's "
              f"within 2 frames (mean offset {m['mean_offset']:+.1f})")
    if c_ref and c_est:
        print(f"cadence: track {c_est:.1f} steps/min ({summ['gait'].get('cadence_source', '?')}), "
              f"reference's strikes {c_ref:.1f} ({100 * (c_est / c_ref - 1):+.1f} %)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("track")
    ap.add_argument("--ref", default=str(ROOT / "docs/reference/sports2d_mediapipe_joints2d.csv"))
    ap.add_argument("--first", type=int, default=59)
    ap.add_argument("--last", type=int, default=185)
    ap.add_argument("--split", type=int, nargs="*", default=[88, 125])
    ap.add_argument("--per-joint", action="store_true",
                    help="also print each angle's MAE and mean signed error (track - reference)")
    ap.add_argument("--track-with", nargs="*", default=None, metavar="KEY=VALUE",
                    help="first track assets/sports2d_demo.mp4 into TRACK with these "
                         "TrackerSettings changes (e.g. arm_explore=0.1 explore_far=false)")
    a = ap.parse_args()
    td = Path(a.track)
    if a.track_with is not None:
        from mocap_bench.tracking.run import track_video
        from mocap_bench.tracking.tracker import TrackerSettings

        try:
            settings = TrackerSettings().with_changes(a.track_with)
        except ValueError as e:
            ap.error(f"--track-with {e}")
        track_video(ROOT / "assets/sports2d_demo.mp4", td, settings=settings, progress=False)
    summ = json.loads((td / "summary.json").read_text())
    d = int(summ["direction"])
    H = float(summ["body_height_px"])
    post = read_posture_csv(td / "posture.csv")
    jf, jk = read_joints_csv(td / "joints2d.csv")
    rf, rk, rh = read_reference(Path(a.ref))
    frames = np.arange(a.first, a.last + 1)
    est = np.full((len(frames), 10), np.nan)
    ekp = np.full((len(frames), 17, 2), np.nan)
    pmap = {f: i for i, f in enumerate(post.frame)}
    jmap = {f: i for i, f in enumerate(jf)}
    rmap = {f: i for i, f in enumerate(rf)}
    for k, f in enumerate(frames):
        if f in pmap:
            est[k] = post.angles[pmap[f]]
        if f in jmap:
            ekp[k] = jk[jmap[f]]

    def ref_at(fs) -> tuple[np.ndarray, np.ndarray | None]:
        """The reference's keypoints and heels at frames ``fs`` (NaN where it has none)."""
        ri = np.array([rmap.get(f, -1) for f in fs])
        have = (ri >= 0)[:, None, None]
        return (np.where(have, rk[np.maximum(ri, 0)], np.nan),
                None if rh is None else np.where(have, rh[np.maximum(ri, 0)], np.nan))

    rkp, rhe = ref_at(frames)
    ref = reference_angles(rkp, rhe, d)
    err = np.abs(wrap180(est - ref))
    mir = np.abs(wrap180(mirror_angles(est) - ref))
    legs = np.nanmean(err[:, LEG], axis=1)
    swapped = (legs - np.nanmean(mir[:, LEG], axis=1)) > 5.0
    ff_e, ff_r = forward_foot(ekp, d, 0.05 * H), forward_foot(rkp, d, 0.05 * H)
    apart = (ff_e != 0) & (ff_r != 0)
    cuts = [a.first] + [s for s in a.split if a.first < s <= a.last] + [a.last + 1]
    print(f"{'frames':>9s} {'legs MAE':>8s} {'arms MAE':>8s} {'legs swapped':>12s} "
          f"{'forward foot agrees':>19s} {'ankle MAE':>9s}")
    spans = [(cuts[i], cuts[i + 1]) for i in range(len(cuts) - 1)] + [(a.first, a.last + 1)]
    for lo, hi in spans:
        m = (frames >= lo) & (frames < hi)
        ok = m & np.isfinite(legs)
        ank = np.nanmean(err[ok][:, [ANGLE_IDX["l_ankle"], ANGLE_IDX["r_ankle"]]])
        agree = np.mean(ff_e[m & apart] == ff_r[m & apart]) if (m & apart).any() else np.nan
        label = f"{lo}-{hi - 1}" if (lo, hi) != (a.first, a.last + 1) else "all"
        print(f"{label:>9s} {np.nanmean(legs[ok]):8.1f} {np.nanmean(err[ok][:, ARM]):8.1f} "
              f"{int(swapped[ok].sum()):5d} of {int(ok.sum()):3d}  "
              f"{100 * agree:10.0f} % of {int((m & apart).sum()):3d} {ank:9.1f}")
    gait_check(td, summ, rf, rk, d, float(post.time_s[1] - post.time_s[0]) if len(post.time_s) > 1
               else 1 / 30, a.first, a.last)
    # which of the left/right decision's sources read her order (against the reference
    # over the decision's own frames, which start before --first)
    rows = decision_cues(reference_angles(*ref_at(post.frame), d), post.angles,
                         summ.get("lr_decisions", []))
    if rows:
        print("left/right decision sources reading her order: " + cue_counts(rows))
    if a.per_joint:
        from mocap_bench.pose import ANGLE_NAMES

        ok = np.isfinite(legs)
        sig = wrap180(est - ref)[ok]
        print(f"{'angle':>11s} {'MAE':>5s} {'bias':>6s}")
        for j, n in enumerate(ANGLE_NAMES):
            print(f"{n:>11s} {np.nanmean(np.abs(sig[:, j])):5.1f} {np.nanmean(sig[:, j]):+6.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
