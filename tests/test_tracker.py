import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from mocap_bench.evaluate import evaluate_arrays, evaluate_files
from mocap_bench.io.tables import JOINTS_HEADER, POSTURE_HEADER, read_posture_csv
from mocap_bench.motion.model import MotionModel
from mocap_bench.pose import ANGLE_IDX, mirror_angles
from mocap_bench.synth.sequence import SynthSettings, synthesize
from mocap_bench.tracking.condensation import ess, normalize, systematic_resample
from mocap_bench.tracking.dynamics import DynamicsParams, propagate
from mocap_bench.tracking.run import track_video


@pytest.fixture(scope="module")
def held_out(tmp_path_factory, assets):
    """A walk from motion and a body the default model never saw; tracked once."""
    d = tmp_path_factory.mktemp("track")
    seq = d / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=41, direction="right"))
    out = d / "track"
    summary = track_video(seq / "video.mp4", out, progress=False)
    return seq, out, summary


@pytest.mark.slow
def test_track_folder_follows_the_contract(held_out):
    seq, out, summary = held_out
    assert (out / "posture.csv").read_text().splitlines()[0] == ",".join(POSTURE_HEADER)
    assert (out / "joints2d.csv").read_text().splitlines()[0] == ",".join(JOINTS_HEADER)
    s = json.loads((out / "summary.json").read_text())
    for k in ("frames", "fps", "direction", "body_height_px", "reinitializations", "seed", "settings"):
        assert k in s
    meta = json.loads((seq / "meta.json").read_text())
    assert s["direction"] == meta["direction"]                     # estimated, not read
    # DESIGN.md §3 passes: one walk across the frame, one pass, in its direction
    assert [p["direction"] for p in s["passes"]] == [meta["direction"]]
    assert s["passes"][0]["first"] <= s["passes"][0]["last"] < meta["frames"]
    assert abs(s["body_height_px"] - meta["body_height_px"]) < 0.12 * meta["body_height_px"]
    ev = s["body_height_evidence"]   # what the height rests on
    assert ev["blob_height_px"]["median"] == s["body_height_px"] and ev["init_frames"] >= 5
    assert ev["blob_height_px"]["min"] <= s["body_height_px"] <= ev["blob_height_px"]["max"]
    assert 0 <= ev["joined_parts_frames"] <= ev["init_frames"]
    assert abs(ev["setup_estimate_px"] / s["body_height_px"] - 1) < 0.25
    # her arm's length, from the decision's frames (Tracker._measure_arms), near the
    # renderer's own scale of her arm (upper arm and forearm, meta.json)
    sc = meta["appearance"]["scales"]
    lo, hi = min(s["settings"]["arm_scales"]), max(s["settings"]["arm_scales"])
    assert lo <= ev["arm_scale"] <= hi
    assert abs(ev["arm_scale"] - 0.5 * (sc["upper_arm"] + sc["forearm"])) < 0.1, (ev, sc)
    # a swinging arm is not taken for one held bent (Tracker._measure_held)
    assert ev["held_elbow_offset"] <= s["settings"]["held_elbow_min"]
    assert ev["arm_swing"]["over_model"] <= s["settings"]["held_swing_min"]
    # the left/right decision and its evidence: one per initialization, the winner's cost
    # below the loser's (negative log-ratio), its frames within the settings' window
    dec = s["lr_decisions"]
    assert len(dec) == s["reinitializations"] + 1
    for d in dec:
        assert d["log_ratio"] <= 0
        st = s["settings"]
        outlines = d["contour_log_ratio"] + st["lr_arm_weight"] * d["arm_log_ratio"]
        # the crossing edges break a tie of the outline cues, they never overrule them
        agree = d["contour_log_ratio"] * st["lr_arm_weight"] * d["arm_log_ratio"] > 0
        cross = 0.0 if st["lr_cross_tiebreak"] and agree else st["lr_cross_weight"]
        assert d["log_ratio"] == pytest.approx(outlines + cross * d["crossing_log_ratio"])
        assert 1 <= d["evidence_frames"] <= d["frames"] <= s["settings"]["decide_frames"]
        assert 0 <= d["frames_without_legs"] <= d["frames"]
        assert d["clear"] == (d["log_ratio"] < np.log(s["settings"]["decide_margin"]))
        if d["frames"] - d["frames_without_legs"] < st["decide_early"]:   # chosen early
            assert d["frames"] >= st["decide_min"] and -d["log_ratio"] >= st["decide_sure"]
            assert d["contour_log_ratio"] <= 0                     # no source against it
            assert st["lr_arm_weight"] <= 0 or d["arm_log_ratio"] <= 0
            assert st["lr_cross_weight"] <= 0 or d["crossing_log_ratio"] <= 0
        lo, hi = st["depth_range"]    # each hypothesis's side depth while both ran
        assert len(d["side_depth"]) == 2 and all(lo <= v <= hi for v in d["side_depth"])
    t = read_posture_csv(out / "posture.csv")
    assert len(t.frame) == meta["frames"] and set(t.status) <= {"init", "tracking", "lost"}
    first = t.status.index("init")
    assert all(st == "init" for st in t.status[first:first + 5])
    known = np.isfinite(t.angles).all(axis=1)
    assert np.isfinite(t.velocities[known][2:-2]).all()
    assert np.all(np.isnan(t.angles[[st == "lost" for st in t.status]]))


@pytest.mark.slow
def test_held_out_accuracy(held_out):
    """Targets of the tracker issue on one held-out walk (the full table: eval_heldout.py)."""
    seq, out, _ = held_out
    r = evaluate_files(seq / "gt_posture.csv", out / "posture.csv",
                       seq / "gt_joints2d.csv", out / "joints2d.csv")
    assert r.legs <= 4.0 and r.arms <= 6.5
    assert r.coverage >= 0.95 and r.swap_rate <= 0.02
    assert r.kp_error_pct < 4.0


def test_evaluate_swap_and_coverage():
    rng = np.random.default_rng(0)
    gt = rng.normal(0, 20, (50, 10))
    est = gt.copy()
    est[:10] = np.nan                  # before initialization: not counted
    est[30:35] = np.nan                # lost: counts against coverage
    est[40:45] = np.concatenate([gt[40:45, 5:], gt[40:45, :5]], axis=1)  # legs swapped
    r = evaluate_arrays(gt, est)
    assert r.coverage == pytest.approx(35 / 40)
    assert r.swap_rate == pytest.approx(5 / 35)


def test_evaluate_against_a_second_computation():
    """The eval figures recomputed independently: legs are hips, knees and ankles, arms
    are shoulders and elbows, and the keypoint error is the Euclidean distance."""
    from mocap_bench.pose import ANGLE_NAMES

    rng = np.random.default_rng(5)
    gt = rng.normal(0, 20, (40, 10))
    off = np.zeros(10)
    for i, n in enumerate(ANGLE_NAMES):  # 2 deg on every leg joint, 7 on every arm joint
        off[i] = 2.0 if n.endswith(("hip", "knee", "ankle")) else 7.0
    r = evaluate_arrays(gt, gt + off)
    assert r.legs == pytest.approx(2.0) and r.arms == pytest.approx(7.0)
    assert r.overall == pytest.approx((6 * 2.0 + 4 * 7.0) / 10)
    assert r.per_joint["l_knee"] == pytest.approx(2.0)
    assert r.per_joint["r_elbow"] == pytest.approx(7.0)
    table = r.table().splitlines()
    assert [ln.split() for ln in table if ln.startswith(("legs", "arms"))] == [
        ["legs", "2.00"], ["arms", "7.00"]]
    # keypoints: every estimate 3 px right and 4 px down is 5 px off (not 3, not 4)
    kp = rng.uniform(0, 100, (40, 17, 2))
    kp[:, :, 1] = np.linspace(0, 180, 17)[None]  # the body 180 px from top to bottom
    r = evaluate_arrays(gt, gt, kp, kp + np.array([3.0, 4.0]))
    assert r.kp_error_pct == pytest.approx(100 * 5.0 / (180.0 / 0.9))
    r = evaluate_arrays(gt, gt, kp, kp + np.array([0.0, 4.0]))  # in y only: still counted
    assert r.kp_error_pct == pytest.approx(100 * 4.0 / (180.0 / 0.9))


@pytest.mark.slow
def test_an_arm_held_bent_is_found(tmp_path, assets):
    """A walker who holds her elbows bent at ~64 deg (the arms look; the training arm
    bends 4-35 deg): the decision's frames measure her held elbow (``held_elbow_min``)
    and the near arm is tracked bent from the pass's start.  Without the measurement
    the tracked elbow stays near the training arm's range for much of the walk."""
    from mocap_bench.synth.looks import draw_look
    from mocap_bench.tracking.tracker import TrackerSettings

    seed = 263   # a tuning seed: bent, no bag
    look = draw_look("arms", seed)
    assert look.arms == "bent" and not look.bag
    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq,
               SynthSettings(seed=seed, direction="right", look="arms", max_frames=75))
    gt = read_posture_csv(seq / "gt_posture.csv").angles[:, ANGLE_IDX["r_elbow"]]
    err = {}
    for on in (True, False):
        out = tmp_path / f"track_{on}"
        st = TrackerSettings() if on else TrackerSettings().with_changes(["held_elbow_min=0"])
        s = track_video(seq / "video.mp4", out, progress=False, settings=st)
        est = read_posture_csv(out / "posture.csv")
        ok = np.array([x != "lost" for x in est.status])
        err[on] = float(np.nanmean(np.abs(est.angles[ok, ANGLE_IDX["r_elbow"]] - gt[ok])))
        if on:
            assert s["body_height_evidence"]["held_elbow_offset"] > 35
    assert err[True] < 14.0 and err[False] > err[True] + 5.0, err


@pytest.mark.slow
def test_a_noisy_video_is_tracked_whole(tmp_path, assets):
    """Sensor noise of 14 grey levels (a dark scene; our renderer's own is 2-5): with
    the silhouette's frames smoothed (``SilhouetteParams.smooth_noise``) her legs and
    height are tracked as in a clean video; without, thresholds of 4x the noise lose
    her trousers, the body is measured a fifth short and the legs drift."""
    from mocap_bench.tracking.tracker import TrackerSettings

    seq = tmp_path / "seq"
    meta = synthesize(assets / "deepmimic/0walk_forward.txt", seq,
                      SynthSettings(seed=402, direction="right", noise=14.0, max_frames=60))
    res = {}
    for on in (True, False):
        st = TrackerSettings().with_changes([] if on else ["silhouette.smooth_noise=0"])
        s = track_video(seq / "video.mp4", tmp_path / f"t{on}", progress=False, settings=st)
        res[on] = (s["body_height_px"] / meta["body_height_px"] - 1.0,
                   evaluate_files(seq / "gt_posture.csv", tmp_path / f"t{on}/posture.csv"))
        assert (s["noise"]["smoothing_px"] > 0) == on and s["noise"]["level"] > 10
    (h_on, r_on), (h_off, r_off) = res[True], res[False]
    assert abs(h_on) < 0.06 and r_on.legs < 3.5 and r_on.coverage > 0.98, (h_on, r_on)
    assert r_on.swap_rate < 0.05
    assert h_off < -0.12 and r_off.legs > r_on.legs + 1.0, (h_off, r_off)


@pytest.mark.slow
def test_the_backward_pass_keeps_the_left_right_decision(tmp_path, assets):
    """At 10 fps a step is five frames: tracked again backward from the decision's end,
    the legs of this walk once read the same foot ahead twice, and the step check
    mirrored the backward pass's state -- unseen (those frames keep the forward pass's
    events), so the pass's first 12 frames came out mirrored (legs 12 deg, 57 % of
    frames swapped).  The step check is the forward pass's alone."""
    seq = tmp_path / "seq"
    synthesize(str(assets / "treadmill_events.c3d") + "@8:", seq,
               SynthSettings(seed=402, direction="right", fps=10.0))
    track_video(seq / "video.mp4", tmp_path / "t", progress=False)
    r = evaluate_files(seq / "gt_posture.csv", tmp_path / "t/posture.csv")
    assert r.swap_rate < 0.05 and r.legs < 4.0, r


@pytest.mark.slow
def test_a_panel_carried_past_the_other_way_is_no_turn(tmp_path, assets):
    """A panel as tall as she is carried past her the other way: as it leaves her, its
    blob and hers moving back together read as her turning back, and the pass ends.
    She is found again walking her way 9 frames later; the frames between are a gap
    filled by the motion model (Tracker._fill_gap), not frames lost.  (The walk is
    report walk 0walk_forward_422_384_right_occ_matched, where this was found.)"""
    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq,
               SynthSettings(seed=422, direction="right", occluder=True, look="matched"))
    s = track_video(seq / "video.mp4", tmp_path / "t", progress=False)
    est = read_posture_csv(tmp_path / "t" / "posture.csv")
    first = next(i for i, x in enumerate(est.status) if x != "lost")
    assert all(x != "lost" for x in est.status[first:]), est.status
    assert [p["direction"] for p in s["passes"]] == [1]   # one pass, the gap in it
    assert len(s["gaps_filled"]) == 1
    gt = read_posture_csv(seq / "gt_posture.csv")
    gap = slice(s["gaps_filled"][0]["first"], s["gaps_filled"][0]["last"] + 1)
    # carried where she walked: her place within a tenth of her height
    assert np.abs(est.xy[gap, 0] - gt.xy[gap, 0]).max() < 0.1 * s["body_height_px"]


@pytest.mark.slow
def test_written_velocities_are_degrees_per_second(held_out):
    """posture.csv ``_vel`` against finite differences of its own angles over time_s."""
    _, out, _ = held_out
    t = read_posture_csv(out / "posture.csv")
    dt = np.diff(t.time_s)
    fd = np.diff(t.angles, axis=0) / dt[:, None]          # deg/s between frames
    mid = 0.5 * (t.velocities[1:] + t.velocities[:-1])    # the written ones, between frames
    ok = np.isfinite(fd) & np.isfinite(mid)
    ok[:3] = ok[-3:] = False
    a, b = fd[ok], mid[ok]
    assert ok.sum() > 200
    # a smoothed derivative: close to the finite difference, and at its scale (deg/frame
    # would be 25x smaller, deg/min 60x larger)
    assert 0.7 < np.median(np.abs(b)) / np.median(np.abs(a)) < 1.3
    assert np.corrcoef(a, b)[0, 1] > 0.8


def _hidden_walk(tmp_path, assets, frames: int):
    """A walk whose middle ``frames`` frames are replaced by the empty scene: the
    sequence folder, the video and the hidden span [a, b)."""
    from mocap_bench.video import iter_frames

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq,
               SynthSettings(seed=41, direction="right", size=(768, 288)))
    meta = json.loads((seq / "meta.json").read_text())
    bg = cv2.imread(str(seq / "background.png"))
    n = meta["frames"]
    a = n // 2 - frames // 2
    b = a + frames
    video = tmp_path / "hidden.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), meta["fps"],
                         (bg.shape[1], bg.shape[0]))
    for i, f in iter_frames(seq / "video.mp4"):
        vw.write(bg if a <= i < b else f)
    vw.release()
    return seq, video, a, b


@pytest.mark.slow
def test_a_forced_failure_is_recovered(tmp_path, assets):
    """The walker hidden for a second (her frames replaced by the empty scene): the
    tracker must give up while she is gone and re-initialize when she is back; a
    second is longer than the gaps it fills (``fill_gap_s``)."""
    seq, video, a, b = _hidden_walk(tmp_path, assets, 25)   # 25 frames = 1 s at 25 fps
    s = track_video(video, tmp_path / "track", progress=False)
    assert s["gaps_filled"] == []
    assert s["reinitializations"] == 1
    t = read_posture_csv(tmp_path / "track/posture.csv")
    st = np.array(t.status)
    assert (st[a:b] == "lost").sum() >= 12                 # it did not invent her
    back = np.flatnonzero((st == "init") & (t.frame >= b))
    assert back.size and t.frame[back[0]] <= b + 10        # found again within 10 frames
    after = t.frame >= t.frame[back[0]] + 5
    gt = read_posture_csv(seq / "gt_posture.csv")
    r = evaluate_arrays(gt.angles[after], t.angles[after])
    assert r.legs < 4.0 and r.swap_rate == 0.0             # and tracked well after it


@pytest.mark.slow
def test_a_walker_hidden_whole_for_half_a_second_is_carried_by_the_motion_model(
        tmp_path, assets):
    """Hidden whole for 12 frames (0.48 s at 25 fps: a pole, a panel), longer than the
    tracker coasts: her blob is lost and she is found again by a new initialization,
    and the frames between are filled by the motion model (``Tracker._fill_gap``)
    rather than left lost -- near her true pose, since she walked on at her cadence.
    With ``fill_gap_s=0`` those frames are lost."""
    from mocap_bench.tracking.tracker import TrackerSettings

    seq, video, a, b = _hidden_walk(tmp_path, assets, 12)
    gt = read_posture_csv(seq / "gt_posture.csv")
    lost = {}
    for fill in (True, False):
        st = TrackerSettings() if fill else TrackerSettings().with_changes(["fill_gap_s=0"])
        s = track_video(video, tmp_path / f"track_{fill}", progress=False, settings=st)
        assert s["reinitializations"] == 1   # she was lost and found again either way
        t = read_posture_csv(tmp_path / f"track_{fill}/posture.csv")
        st_ = np.array(t.status)
        lost[fill] = int((st_[a:b] == "lost").sum())
        if fill:
            (g,) = s["gaps_filled"]
            assert g["first"] <= a + 6 and g["last"] >= b - 1   # the hidden frames
            span = (t.frame >= g["first"]) & (t.frame <= g["last"])
            assert (st_[span] == "tracking").all()
            r = evaluate_arrays(gt.angles[span], t.angles[span])
            assert r.legs < 8.0 and r.swap_rate == 0.0, r
            # where she is: between the ends, at her pace
            x = t.posture[span, 0]
            assert np.all(np.diff(x) > 0)
            assert np.abs(x - gt.posture[span, 0]).max() < 0.05 * s["body_height_px"]
        else:
            assert s["gaps_filled"] == []
    assert lost[True] == 0 and lost[False] >= 6, lost


def test_condensation_pieces():
    rng = np.random.default_rng(1)
    logw = np.log(np.array([0.7, 0.1, 0.1, 0.1]))
    assert ess(logw) == pytest.approx(1 / (0.49 + 0.03))
    idx = systematic_resample(normalize(logw), rng)
    assert len(idx) == 4 and np.sum(idx == 0) in (2, 3)
    assert ess(np.zeros(100)) == pytest.approx(100)


def test_dynamics_follow_the_model_and_stay_in_the_intervals(assets):
    m = MotionModel.load(assets / "model_default.npz")
    rng = np.random.default_rng(2)
    names = ("l_hip", "l_knee", "l_ankle")
    parts = np.tile(m.mean[10, 2:5], (2000, 1)) + 8.0
    out = propagate(parts, names, m, 11.0, 10.0, DynamicsParams(), rng)
    assert np.all(out >= m.intervals[2:5, 0]) and np.all(out <= m.intervals[2:5, 1])
    # the deviation from the mean decays by g (eq. 6 with a = 1, b = -g)
    dev = np.median(out[:, 0]) - m.mean[11, 2]
    assert 0.5 * 8 < dev < 0.9 * 8
    wild = propagate(parts + 100.0, names, m, 11.0, 10.0, DynamicsParams(), rng)
    assert np.all(wild <= m.intervals[2:5, 1])  # clamped (paper §2.2)
    # the random-walk ablation has no motion constraint either: every knee and ankle a
    # random step from where it was, whatever q (the conditional would pull them to the
    # training walk's, 8 deg away)
    rw = propagate(parts, names, m, 11.0, 10.0, DynamicsParams(random_walk=True, q=0.0), rng)
    assert np.all(np.abs(np.median(rw - parts, axis=0)) < 0.5)
    # eq. 6's spread: l (s_t + s_{t-1}), at least min_std, per joint (q = 1: eq. 6 alone)
    from mocap_bench.tracking.dynamics import predict_mean

    p1 = DynamicsParams(q=1.0)
    one = np.tile(m.mean[10, 2:5], (4000, 1))
    out1 = propagate(one, names, m, 11.0, 10.0, p1, rng, intervals=np.c_[np.full(10, -1e3), np.full(10, 1e3)])
    u_t, s_t = m.at_phase(np.array(11.0))
    u_p, s_p = m.at_phase(np.array(10.0))
    want = np.maximum(p1.l * (s_t[2:5] + s_p[2:5]), p1.min_std)
    resid = out1 - predict_mean(one, u_t[2:5], u_p[2:5], p1)
    np.testing.assert_allclose(resid.std(axis=0), want, rtol=0.06)


def test_the_elbows_motion_constraint_has_its_own_q(assets):
    """Eq. 7 for the arm: a share 1 - q_arm of the elbows is drawn from the shoulder's
    conditional (the training walks' elbow, ~20-30 deg), the rest by eq. 6 from where
    they were; q_arm = 1 keeps a held bent elbow (90 deg) where eq. 6 puts it, and so
    does q_near_arm = 1 for the near arm only.  The
    legs' q is not the arms': the knees come out the same whatever q_arm."""
    m = MotionModel.load(assets / "model_default.npz")
    arm = ("l_shoulder", "l_elbow")
    parts = np.tile([5.0, 90.0], (4000, 1))
    iv = m.intervals.copy()
    iv[[0, 5]], iv[[1, 6]] = (-60.0, 70.0), (0.0, 130.0)   # the tracker's arm limits
    drawn = {}
    for q in (0.8, 1.0):
        out = propagate(parts, arm, m, 11.0, 10.0, DynamicsParams(q_arm=q),
                        np.random.default_rng(4), intervals=iv)
        drawn[q] = np.mean(out[:, 1] < 60.0)
    assert drawn[1.0] == 0.0
    assert 0.15 < drawn[0.8] < 0.25
    # the near arm has its own q: q_near_arm for it, q_arm for the far arm
    p = DynamicsParams(q_near_arm=1.0)
    near, far = (propagate(parts, arm, m, 11.0, 10.0, p, np.random.default_rng(4),
                           intervals=iv, near=n) for n in (True, False))
    assert np.mean(near[:, 1] < 60.0) == 0.0 and 0.15 < np.mean(far[:, 1] < 60.0) < 0.25
    legs = ("l_hip", "l_knee", "l_ankle")
    lp = np.tile(m.mean[10, 2:5], (500, 1))
    a, b = (propagate(lp, legs, m, 11.0, 10.0, DynamicsParams(q_arm=q), np.random.default_rng(5))
            for q in (0.8, 1.0))
    np.testing.assert_array_equal(a, b)


def test_an_arm_offset_centres_eq6_and_eq7_on_her_own_mean_arm(assets):
    """``propagate(offset=...)``: eq. 6's ``u_t`` and ``u_{t-1}`` and eq. 7's means move
    by the walker's own mean deviation, so an elbow held at the mean + 50 deg stays there
    (g_arm's decay and the conditional both pull toward it) while without the offset the
    conditional draws a share back to the training arm; a leg without one is unchanged."""
    m = MotionModel.load(assets / "model_default.npz")
    arm = ("l_shoulder", "l_elbow")
    iv = m.intervals.copy()
    iv[[0, 5]], iv[[1, 6]] = (-60.0, 70.0), (0.0, 130.0)
    u, _ = m.at_phase(np.array(11.0))
    off = np.array([10.0, 50.0])
    held = u[[ANGLE_IDX[n] for n in arm]] + off
    parts = np.tile(held, (4000, 1))
    out = propagate(parts, arm, m, 11.0, 10.0, DynamicsParams(), np.random.default_rng(4),
                    intervals=iv, offset=off)
    np.testing.assert_allclose(out.mean(axis=0), held, atol=2.0)
    assert np.mean(np.abs(out[:, 1] - held[1]) > 25.0) < 0.01
    plain = propagate(parts, arm, m, 11.0, 10.0, DynamicsParams(), np.random.default_rng(4),
                      intervals=iv)
    assert 0.15 < np.mean(np.abs(plain[:, 1] - held[1]) > 25.0) < 0.25
    legs = ("l_hip", "l_knee", "l_ankle")
    lp = np.tile(m.mean[10, 2:5], (500, 1))
    a, b = (propagate(lp, legs, m, 11.0, 10.0, DynamicsParams(), np.random.default_rng(5),
                      offset=o) for o in (None, np.zeros(3)))
    np.testing.assert_array_equal(a, b)


def test_an_arm_swing_gain_scales_eq6s_mean_arm(assets):
    """``propagate(swing=(gain, centre))``: eq. 6's and eq. 7's mean arm is the model's
    swing about its cycle mean times the gain (Tracker._measure_held: an arm held still
    or in the pockets swings far less than the training arm).  Gain 1 is the model's
    own arm; gain 0 holds the arm at the cycle mean, wherever the phase is."""
    m = MotionModel.load(assets / "model_default.npz")
    arm = ("l_shoulder", "l_elbow")
    cols = [ANGLE_IDX[n] for n in arm]
    um, _ = m.at_phase(np.arange(m.T, dtype=float))
    c = um.mean(axis=0)
    p = DynamicsParams(q_arm=1.0)   # eq. 6 alone: its mean is the test
    for ph in (5.0, 30.0):          # the shoulder forward, then back
        start = np.tile(c[cols], (4000, 1))
        still = propagate(start, arm, m, ph, ph - 1.0, p, np.random.default_rng(3),
                          swing=(0.0, c))
        np.testing.assert_allclose(still.mean(axis=0), c[cols], atol=0.3)
        own, plain = (propagate(start, arm, m, ph, ph - 1.0, p, np.random.default_rng(3),
                                swing=sw) for sw in ((1.0, c), None))
        np.testing.assert_allclose(own, plain, atol=1e-9)
    u5, _ = m.at_phase(np.array(5.0))
    u30, _ = m.at_phase(np.array(30.0))
    assert abs(u5[cols[0]] - u30[cols[0]]) > 10.0   # the model's shoulder does swing


def test_the_near_arms_offset_is_learned_from_its_estimates(assets):
    """``Tracker._learn_offset``: an exponential average of the estimate's deviation from
    the model's mean at the phase, with time constant ``arm_offset_tau`` s; ``_offset``
    gives it less ``arm_offset_min`` deg (a soft threshold) with ``arm_offset_full`` 0,
    else whole beyond ``arm_offset_full``, none under ``arm_offset_min`` and a ramp of
    its share between; the far arm ``arm_offset_far`` times the near arm's."""
    from types import SimpleNamespace

    from mocap_bench.tracking.tracker import Tracker, TrackerSettings, _State

    m = MotionModel.load(assets / "model_default.npz")
    tr = Tracker(m, TrackerSettings(seed=1, arm_offset_tau=1.0, arm_offset_min=0.0,
                                    arm_offset_far=0.0, arm_offset_full=0.0))
    tr.pipeline = SimpleNamespace(info=SimpleNamespace(fps=25.0))
    s = _State(None, 1, 11.0, 1.0, np.zeros(12), {})
    idx = [ANGLE_IDX["r_shoulder"], ANGLE_IDX["r_elbow"]]
    u, _ = m.at_phase(np.array(11.0))
    est = u[idx] + np.array([4.0, 40.0])
    tr._learn_offset(s, "r_arm", idx, est)
    np.testing.assert_allclose(s.offset["r_arm"], [4.0 / 25, 40.0 / 25])
    for _ in range(24 * 4):
        tr._learn_offset(s, "r_arm", idx, est)
    np.testing.assert_allclose(s.offset["r_arm"], [4.0, 40.0], rtol=0.03)
    np.testing.assert_allclose(tr._offset(s, "r_arm"), s.offset["r_arm"])
    assert tr._offset(s, "l_arm") is None                  # the far arm: none of it
    tr.st = TrackerSettings(arm_offset_min=6.0, arm_offset_far=0.5, arm_offset_full=0.0)
    near = [0.0, s.offset["r_arm"][1] - 6.0]
    np.testing.assert_allclose(tr._offset(s, "r_arm"), near)
    np.testing.assert_allclose(tr._offset(s, "l_arm"), [0.0, 0.5 * s.offset["r_arm"][1] - 6.0])
    s.direction = -1                                        # walking left: l is the near arm
    assert tr._offset(s, "r_arm") is not None and tr._offset(s, "l_arm") is None
    s.direction = 1
    assert tr._offset(s, "l_leg") is None and tr._offset(s, "r_leg") is None  # arms only
    # the ramp (the default's kind): none under 6, whole beyond 12, its share linear between
    tr.st = TrackerSettings(arm_offset_min=6.0, arm_offset_far=0.5, arm_offset_full=12.0)
    assert TrackerSettings().arm_offset_full > TrackerSettings().arm_offset_min
    s.offset["r_arm"] = np.array([4.0, 40.0])
    np.testing.assert_allclose(tr._offset(s, "r_arm"), [0.0, 40.0])
    np.testing.assert_allclose(tr._offset(s, "l_arm"), [0.0, 20.0])     # 2 and 20: the far arm
    s.offset["r_arm"] = np.array([9.0, -10.5])
    np.testing.assert_allclose(tr._offset(s, "r_arm"), [9.0 * 0.5, -10.5 * 0.75])
    s.offset["r_arm"] = np.array([6.0, -12.0])                          # the ramp's two ends
    np.testing.assert_allclose(tr._offset(s, "r_arm"), [0.0, -12.0])


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "mocap_bench.cli", *args],
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_cli_track_bad_inputs(tmp_path, assets):
    r = run_cli("track", str(tmp_path / "missing.mp4"), "--out", str(tmp_path / "o1"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    (tmp_path / "junk.mp4").write_bytes(b"not a video at all")
    r = run_cli("track", str(tmp_path / "junk.mp4"), "--out", str(tmp_path / "o2"))
    # one line: ours, not FFmpeg's own "moov atom not found" beside it
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [f"mocap-bench track: error: {tmp_path / 'junk.mp4'}: "
                                             "not a readable video"]
    # a video of an empty scene: nobody to track, nothing written
    bg = cv2.imread(str(assets.parent / "docs/img/synth_sheet.jpg"))[:288, :384]
    vw = cv2.VideoWriter(str(tmp_path / "empty.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 25, (384, 288))
    for _ in range(30):
        vw.write(bg)
    vw.release()
    r = run_cli("track", str(tmp_path / "empty.mp4"), "--out", str(tmp_path / "o3"))
    assert r.returncode == 2 and "nobody" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o3" / "posture.csv").exists()
    # ... with the decoding thread too (it must not keep the process alive)
    r = run_cli("track", str(tmp_path / "empty.mp4"), "--out", str(tmp_path / "o4"),
                "--threads", "2")
    assert r.returncode == 2 and "nobody" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run_cli("track", str(tmp_path / "empty.mp4"), "--out", str(tmp_path / "o5"),
                "--threads", "0")
    assert r.returncode == 2 and "--threads" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("eval", "--gt", str(tmp_path / "x.csv"), "--est", str(tmp_path / "y.csv"))
    assert r.returncode == 2


@pytest.mark.slow
def test_unwritable_output_fails_before_any_work(tmp_path, synth_right):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    r = run_cli("track", str(synth_right / "video.mp4"), "--out", str(blocker / "track"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "cannot write the track folder" in r.stderr and "Traceback" not in r.stderr
    assert "tracking frame" not in r.stderr  # it did not track first


@pytest.mark.slow
def test_an_interrupted_track_keeps_the_frames_done(tmp_path, synth_right):
    """Ctrl-C after part of a long video: a valid folder of the frames so far."""
    from mocap_bench.errors import Interrupted
    from mocap_bench.io.tables import read_posture_csv
    from mocap_bench.tracking.run import track_video

    class CtrlC:  # a sink that is "interrupted" at its 60th frame
        n = 0

        def add(self, r):
            self.n += 1
            if self.n == 60:
                raise KeyboardInterrupt

        def close(self):
            pass

    out = tmp_path / "t"
    with pytest.raises(Interrupted):
        track_video(synth_right / "video.mp4", out, sinks=[CtrlC()], progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["frames"] == 60
    t = read_posture_csv(out / "posture.csv")
    assert len(t.frame) == 60 and any(x != "lost" for x in t.status)
    for f in ("joints2d.csv", "posture_sd.csv", "gait_events.csv"):
        assert (out / f).is_file()
    # interrupted before anyone was tracked: nothing is kept, the made folder is removed

    class Early(CtrlC):
        def add(self, r):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        track_video(synth_right / "video.mp4", tmp_path / "u", sinks=[Early()], progress=False)
    assert not (tmp_path / "u").exists()


@pytest.mark.slow
def test_demo_runs_and_prints_the_table(tmp_path):
    r = run_cli("demo", "--out", str(tmp_path / "demo"))
    assert r.returncode == 0, r.stderr
    for word in ("legs", "arms", "coverage", "swap", "frames/s", "contact sheet"):
        assert word in r.stdout
    assert (tmp_path / "demo" / "track" / "posture.csv").is_file()
    assert (tmp_path / "demo" / "contact_sheet.png").is_file()


@pytest.mark.slow
def test_real_video_walker_followed_until_she_leaves(tmp_path, assets):
    """The shipped real video: she walks right to left past a grey box while a second man
    jumps off it (frames ~150-230).  She is tracked from when she is in view until she
    walks out at the left side, always moving her way, and the man is never taken for
    her: no re-initialization elsewhere after she has left."""
    out = tmp_path / "real"
    summary = track_video(assets / "sports2d_demo.mp4", out, progress=False)
    t = read_posture_csv(out / "posture.csv")
    tracked = np.array([s != "lost" for s in t.status])
    assert summary["direction"] == -1
    assert tracked[60:195].mean() >= 0.9, np.flatnonzero(~tracked[60:195]) + 60
    assert not tracked[210:].any()                      # she is gone; nobody replaces her
    x = t.posture[:, 0]
    ok = np.flatnonzero(tracked & np.isfinite(x))
    assert np.all(np.diff(x[ok]) < 40)                   # never jumps back to the right


@pytest.mark.slow
def test_real_video_in_grey_has_her_right_foot_forward(tmp_path, assets):
    """The real clip as a grey camera gives it: her legs the right way round, against
    the independent reference (MediaPipe's keypoints, docs/reference).  The left/right
    decision must rest on what any copy of the clip shows: in grey the crossing edges
    read her jeans' creases the wrong way while the contours and the near arm say the
    right order, and summed at weight 2 the crossing had the walk mirrored throughout
    (the forward foot agreeing in 2 % of frames; ``lr_cross_tiebreak``)."""
    cap = cv2.VideoCapture(str(assets / "sports2d_demo.mp4"))
    fps = cap.get(cv2.CAP_PROP_FPS)
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    grey = tmp_path / "grey.mp4"
    vw = cv2.VideoWriter(str(grey), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    while True:
        ok, f = cap.read()
        if not ok:
            break
        vw.write(cv2.cvtColor(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR))
    vw.release()
    out = tmp_path / "track"
    summary = track_video(grey, out, progress=False)
    agree, apart = _forward_foot_agreement(out, summary, assets)
    assert apart >= 80
    assert agree >= 0.9, agree


def _forward_foot_agreement(out, summary: dict, assets) -> tuple[float, int]:
    """The real clip's track in ``out`` against MediaPipe's keypoints (docs/reference),
    frames 59-185: the share of the frames with the feet apart in both where the same
    foot is ahead, and how many such frames."""
    from conftest import load_script
    rvc = load_script("real_video_check")
    from mocap_bench.io.tables import read_joints_csv

    rf, rk, _ = rvc.read_reference(assets.parent / "docs/reference/sports2d_mediapipe_joints2d.csv")
    jf, jk = read_joints_csv(out / "joints2d.csv")
    frames = np.arange(59, 186)
    assert np.all(rf[np.searchsorted(rf, frames)] == frames)
    assert np.all(jf[np.searchsorted(jf, frames)] == frames)
    ref = rk[np.searchsorted(rf, frames)]
    est = jk[np.searchsorted(jf, frames)]
    gap = 0.05 * summary["body_height_px"]
    ff_e = rvc.forward_foot(est, summary["direction"], gap)
    ff_r = rvc.forward_foot(ref, summary["direction"], gap)
    apart = (ff_e != 0) & (ff_r != 0)
    return float(np.mean(ff_e[apart] == ff_r[apart])), int(apart.sum())


@pytest.mark.slow
def test_real_video_decided_the_wrong_way_is_righted_after_the_decision(tmp_path, assets):
    """The real clip with its left/right decision forced the wrong way (the ablation
    ``lr_choose_worse``): the crossing edges read on the converged track after it say
    the mirror's order, the decision is undone, and her right foot is forward where
    MediaPipe's is.  Over the clip's variants these read +0.12 to +0.62 where a right
    track reads -0.17 to -0.54; at the old threshold of 0.2 half of them stayed
    mirrored."""
    from mocap_bench.tracking.tracker import TrackerSettings

    out = tmp_path / "track"
    summary = track_video(assets / "sports2d_demo.mp4", out, progress=False,
                          settings=TrackerSettings(lr_choose_worse=True))
    assert summary["lr_confirmations"][0]["mirrored"]
    agree, apart = _forward_foot_agreement(out, summary, assets)
    assert apart >= 80
    assert agree >= 0.9, agree


@pytest.mark.slow
def test_a_walker_found_behind_a_pole_is_not_followed_as_a_ghost(tmp_path, assets):
    """Tuning walk 223 (C3D, walking left) with a static pole: she is found while the
    pole hides most of her, her blob is lost when she comes out of it faster than the
    part that showed, and the tracker must say so and find her again where she is --
    before, both L/R hypotheses coasted on the pole to the decision's end (20 frames a
    quarter body height or more off her) and her too-slow remembered pace kept her from
    being re-found for 15 more frames (``decide_fails``, ``BlobFollower.pace_known``)."""
    seq = tmp_path / "seq"
    synthesize(assets / "treadmill_events.c3d@8:", seq,
               SynthSettings(seed=223, direction="left", pole=True))
    track_video(seq / "video.mp4", tmp_path / "track", progress=False)
    gt = read_posture_csv(seq / "gt_posture.csv")
    t = read_posture_csv(tmp_path / "track" / "posture.csv")
    H = json.loads((seq / "meta.json").read_text())["body_height_px"]
    tracked = np.array([st != "lost" for st in t.status])
    off = np.abs(t.posture[:, 0] - gt.posture[:, 0]) / H
    assert tracked.sum() >= 0.8 * len(tracked), tracked.sum()
    assert (off[tracked] > 0.25).sum() <= 5, np.flatnonzero(tracked & (off > 0.25))


@pytest.mark.slow
def test_track_folder_has_events_confidence_and_gait(held_out):
    """gait_events.csv, posture_sd.csv and summary.json ``gait`` follow DESIGN.md §3, and
    the detected foot strikes sit on the synthetic walker's own foot contacts."""
    from mocap_bench.evaluate import score_gait, tracked_span
    from mocap_bench.io.tables import EVENTS_HEADER, SD_HEADER, read_events_csv

    seq, out, summary = held_out
    assert (out / "gait_events.csv").read_text().splitlines()[0] == ",".join(EVENTS_HEADER)
    lines = (out / "posture_sd.csv").read_text().splitlines()
    assert lines[0] == ",".join(SD_HEADER)
    t = read_posture_csv(out / "posture.csv")
    assert len(lines) - 1 == len(t.frame)
    rows = [r.split(",") for r in lines[1:]]
    tracked = [i for i, st in enumerate(t.status) if st == "tracking"]
    sd = np.array([[float(v) for v in rows[i][1:11]] for i in tracked])
    es = np.array([[float(v) for v in rows[i][11:]] for i in tracked])
    assert np.all(sd >= 0) and np.all(es >= 1) and np.all(es <= 300)
    lost = [i for i, st in enumerate(t.status) if st == "lost"]
    assert all(v == "" for i in lost for v in rows[i][1:])
    g = summary["gait"]
    assert {"cadence_spm", "stride_time_s", "step_length_h", "speed_h_per_s"} <= set(g)
    gt = read_events_csv(seq / "gt_gait_events.csv")
    est = read_events_csv(out / "gait_events.csv")
    # issue 13's targets: strikes within +-2 frames of the walker's own contacts for
    # >= 95 % of strikes, cadence within 2 % of the walker's own (her exact step clock,
    # meta.json step_clock; the track's from its phase over every tracked frame)
    from mocap_bench.motion.stepclock import clock_from_json

    meta = json.loads((seq / "meta.json").read_text())
    sc = score_gait(gt, est, read_posture_csv(seq / "gt_posture.csv").angles, meta["fps"],
                    est_cadence=g["cadence_spm"], span_s=tracked_span(t),
                    true_clock=clock_from_json(meta.get("step_clock")))
    assert sc["cadence"]["true_from"] == "step_clock"
    assert g["cadence_source"] == "phase+legs"
    assert sc["foot_strike"]["n"] >= 3 and sc["foot_strike"]["recall"] >= 0.95, sc
    assert abs(sc["cadence"]["error_pct"]) < 2.0, sc["cadence"]
    # the strikes alone (sub-frame instants from gait_events.csv) agree within a step's
    # timing: one frame over the span
    by_strikes = score_gait(gt, est, read_posture_csv(seq / "gt_posture.csv").angles,
                            meta["fps"])["cadence"]
    assert abs(by_strikes["error_pct"]) < 5.0, by_strikes


def test_step_check_finds_a_slip_within_the_step():
    """The forward foot alternates; a bounce (the same foot ahead twice) is a slip, found
    as soon as the feet are apart again, and reported once."""
    from mocap_bench.tracking.steps import StepCheck

    t = np.arange(120)
    d = 0.35 * np.sin(2 * np.pi * t / 36)           # alternating steps, 18 frames each
    sc = StepCheck()
    assert not any(sc.update(v) for v in d) and sc.steps >= 6
    bounce = d.copy()
    bounce[54:72] = np.abs(bounce[54:72]) * np.sign(bounce[50])  # one step bounces back
    sc = StepCheck()
    found = [i for i, v in enumerate(bounce) if sc.update(v)]
    assert len(found) == 1 and 54 <= found[0] <= 64, found
    assert not any(sc.update(v) for v in np.abs(d[:10]) * 0 + 0.01)  # feet together: nothing


def test_explore_lets_the_image_win_only_when_it_is_better(assets):
    """Arms: candidates over the whole range replace the lightest particles only when the
    best of them beats the tracked set by the margin; else the set is untouched."""
    from mocap_bench.tracking.tracker import Tracker, TrackerSettings

    tr = Tracker(MotionModel.load(assets / "model_default.npz"), TrackerSettings(seed=1, arm_explore=0.1))
    parts = np.tile([10.0, 20.0], (50, 1))
    logw = np.zeros(50)
    far = lambda pp: -np.abs(pp[:, 1] - 90.0)              # noqa: E731  the image: elbow 90

    def explore(t, image, cols):   # the tracker's order: draw, weigh, then choose
        cand = t._explorers(parts, cols)
        return t._explore(parts, logw, image(parts), cand, image(cand))

    p2, w2 = explore(tr, far, [2 + 0, 2 + 1])
    best = int(np.argmax(w2))
    assert (p2[:, 1] != 20).sum() == 5                      # 10 % of the set entered
    assert abs(p2[best, 1] - 90) < 70 - 1.0                 # the heaviest is nearer the image
    flat = lambda pp: np.zeros(len(pp))                     # noqa: E731  the far arm: flat PEF
    p3, w3 = explore(tr, flat, [2, 3])
    assert np.array_equal(p3, parts) and np.array_equal(w3, logw)
    # by default only the elbow is explored: the candidates keep tracked shoulders
    assert tr.st.explore_elbow_only and np.all(p2[:, 0] == 10.0)
    both = Tracker(MotionModel.load(assets / "model_default.npz"),
                   TrackerSettings(seed=1, arm_explore=0.1, explore_elbow_only=False))
    p4, _ = explore(both, far, [2 + 0, 2 + 1])
    assert (p4[:, 0] != 10.0).sum() == 5                    # shoulders drawn too


@pytest.mark.slow
def test_the_first_frames_are_tracked_again_backward(held_out, tmp_path, monkeypatch):
    """A start from a wrong phase (as when she emerges from behind a tree) is repaired:
    the frames after the initialization, tracked again backward from the converged
    state, are closer to the truth than the forward pass; statuses stay the forward's."""
    import mocap_bench.tracking.tracker as tr

    located = tr.locate_phase

    def late(images, V, fps):  # the located phase an eighth of a cycle off
        (phi, dphi, score), *rest = located(images, V, fps)
        return [((phi + V.shape[0] / 8) % V.shape[0], dphi, score), *rest]

    monkeypatch.setattr(tr, "locate_phase", late)
    seq, _, _ = held_out
    gt = read_posture_csv(seq / "gt_posture.csv")
    err, status = {}, {}
    for k in (0, tr.TrackerSettings().backward_frames):
        track_video(seq / "video.mp4", tmp_path / str(k), progress=False,
                    settings=tr.TrackerSettings(backward_frames=k))
        t = read_posture_csv(tmp_path / str(k) / "posture.csv")
        first = t.status.index("init")
        span = slice(first, first + 6)   # where a wrong start shows (then both converge)
        err[k], status[k] = evaluate_arrays(gt.angles[span], t.angles[span]).legs, t.status
    off, on = err.values()
    assert list(status.values())[0] == list(status.values())[1]
    assert on < 0.75 * off, err


def test_settings_changes_from_key_value_pairs():
    """The scripts' --set: typed values, nested dynamics/pef fields, a clear error."""
    from mocap_bench.tracking.tracker import TrackerSettings

    s = TrackerSettings().with_changes(["arm_explore=0.1", "explore_far=false",
                                        "dynamics.g=0.85", "backward_frames=12"])
    assert (s.arm_explore, s.explore_far, s.dynamics.g, s.backward_frames) == (0.1, False, 0.85, 12)
    assert s.pef == TrackerSettings().pef and s.leg_particles == TrackerSettings().leg_particles
    for bad in (["nope=1"], ["arm_explore="], ["foo.g=1"], ["backward_frames=abc"]):
        with pytest.raises(ValueError, match=bad[0].split("=")[0]):
            TrackerSettings().with_changes(bad)


def test_settings_hold_their_seed_and_particles_unless_passed():
    """``--set seed=1`` (settings) is what runs unless a seed is passed explicitly
    (before, track_video's own defaults overwrote the settings' seed and particle counts
    silently)."""
    from mocap_bench.tracking.run import tracker_settings
    from mocap_bench.tracking.tracker import TrackerSettings

    st = TrackerSettings().with_changes(["seed=7", "arm_particles=40"])
    assert tracker_settings(st).seed == 7 and tracker_settings(st).arm_particles == 40
    assert tracker_settings(st, seed=2).seed == 2
    assert tracker_settings(st, 30, 20, None).arm_particles == 30
    assert tracker_settings(None) == TrackerSettings()



@pytest.mark.slow
def test_the_crossing_edges_decide_left_and_right(tmp_path):
    """A tuning walk (seed 226, clothes of the wall's and floor's colour, far limbs drawn
    at 0.60 of the near ones) whose occluding contours say nothing (log-ratio ~0) and
    whose arm cue points the wrong way: the direction of the edges where the legs cross
    decides it (without that source it was tracked mirrored throughout:
    ``eval_heldout.py --quick --seeds 224 225 226 --looks matched --set
    lr_cross_weight=0``); the track is not mirrored and its legs are right."""
    from conftest import ASSETS
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    seq, out = tmp_path / "seq", tmp_path / "track"
    meta = synthesize(ASSETS / "deepmimic/0walk_forward.txt", seq,
                      SynthSettings(seed=226, direction="right", look="matched"))
    assert meta["far_shade"] == pytest.approx(0.60, abs=0.01)
    s = track_video(seq / "video.mp4", out, progress=False)
    dec = s["lr_decisions"]
    assert len(dec) == 1
    # contours: -0.065 since the near arm learns its own mean (its outline is in them;
    # -0.03 before): still a fifth of the crossing edges' say
    assert abs(dec[0]["contour_log_ratio"]) < 0.1 and dec[0]["crossing_log_ratio"] < -0.3
    r = evaluate_files(seq / "gt_posture.csv", out / "posture.csv")
    assert r.swap_rate == 0.0 and r.legs < 3.0 and r.coverage > 0.98


def test_the_body_height_is_measured_again_over_the_decision(assets):
    """The decision's frames (something merged with her left out) replace a 5-frame
    initial height that is off by more than 1 %, and the pelvis keeps its feet on the
    ground: it moves by the change of the leg's drop."""
    from types import SimpleNamespace

    from mocap_bench.body import BodyShape
    from mocap_bench.tracking.results import FrameResult
    from mocap_bench.tracking.tracker import Tracker, TrackerSettings, _foot_drop, _State

    model = MotionModel.load(assets / "model_default.npz")
    tr = Tracker(model, TrackerSettings())
    tr.width_scale = 1.1

    def result(h_working: float, occluded: bool = False) -> FrameResult:
        r = FrameResult.unknown(0, 0.0, "init")
        r.obs = SimpleNamespace(blob=SimpleNamespace(h=h_working), scale=0.5,
                                occluded=occluded)
        return r

    angles = model.at_phase(np.array(10.0))[0]
    post = np.r_[100.0, 200.0, angles]
    # 30 frames of a 170-px walker (85 working px), 5 of them with a 240-px merge that
    # the follower flagged as occluded, 8 with a shadow joined under her feet (+10 %,
    # not flagged): the median is 170, not the initial 190
    res = ([result(85.0) for _ in range(17)] + [result(93.5) for _ in range(8)]
           + [result(120.0, True) for _ in range(5)])
    old = BodyShape.from_height(190.0, width=1.1)
    s = _State(old, 1, 10.0, 3.0, post.copy(), {})
    tr._remeasure_height(res, s)
    assert s.shape.height == pytest.approx(170.0)
    assert s.shape.radii == BodyShape.from_height(170.0, width=1.1).radii
    assert tr.body_height == pytest.approx(170.0)
    assert tr.body_evidence["decision_frames"] == 25
    assert tr.body_evidence["decision_height_px"] == pytest.approx(170.0)
    # the median follows the shadow once it joins more than half the frames; the lower
    # quartile does not
    s4 = _State(old, 1, 10.0, 3.0, post.copy(), {})
    tr._remeasure_height([result(85.0)] * 12 + [result(93.5)] * 13, s4)
    assert s4.shape.height == pytest.approx(187.0)
    tr.st = TrackerSettings(height_percentile=25.0)
    s5 = _State(old, 1, 10.0, 3.0, post.copy(), {})
    tr._remeasure_height([result(85.0)] * 12 + [result(93.5)] * 13, s5)
    assert s5.shape.height == pytest.approx(170.0)
    tr.st = TrackerSettings()
    assert s.posture[1] == pytest.approx(200.0 + _foot_drop(angles, old)
                                         - _foot_drop(angles, s.shape))
    assert s.posture[1] > 200.0          # a shorter body: the pelvis nearer the ground
    np.testing.assert_array_equal(s.posture[[0] + list(range(2, 12))], post[[0] + list(range(2, 12))])
    # within 1 %: the initial body stays (no needless change of the model)
    s2 = _State(BodyShape.from_height(171.0, width=1.1), 1, 10.0, 3.0, post.copy(), {})
    tr._remeasure_height(res, s2)
    assert s2.shape.height == 171.0 and s2.posture[1] == 200.0
    # switched off
    tr.st = TrackerSettings(height_update=0.0)
    s3 = _State(old, 1, 10.0, 3.0, post.copy(), {})
    tr._remeasure_height(res, s3)
    assert s3.shape is old


def test_locate_rate_reads_phase_and_rate_over_a_run_of_frames():
    """A run of 40 frames whose silhouettes are a reference cycle's at a known phase and
    rate (plus noise, three frames missing): the rate within 2 % and the first frame's
    phase within 2 units; a cycle whose two steps look alike: its step period from the
    frames' self-similarity within 3 %."""
    from mocap_bench.tracking.refcycle import (IMG_H, IMG_W, locate_phase, locate_rate,
                                               step_frames)

    rng = np.random.default_rng(4)
    T = 100
    # a smooth cycle of images: a few Fourier modes in phase
    base = rng.normal(size=(6, IMG_H, IMG_W)).astype(np.float32)
    ph = 2 * np.pi * np.arange(T) / T
    V = (base[0] + np.cos(ph)[:, None, None] * base[1] + np.sin(ph)[:, None, None] * base[2]
         + np.cos(2 * ph)[:, None, None] * base[3] + np.sin(3 * ph)[:, None, None] * base[4])
    V -= V.mean(axis=(1, 2), keepdims=True)
    V /= np.linalg.norm(V.reshape(T, -1), axis=1)[:, None, None]
    fps, d, phi0 = 25.0, 3.48, 37.0
    imgs = []
    for k in range(40):
        im = V[int(round(phi0 + k * d)) % T] + rng.normal(0, 0.01, (IMG_H, IMG_W))
        imgs.append((im / np.linalg.norm(im)).astype(np.float32))
    for k in (7, 8, 20):
        imgs[k] = None
    phi, rate, score = locate_rate(imgs, V.astype(np.float32), fps)
    assert abs(rate / d - 1) < 0.02 and abs(phi - phi0) <= 2 and score > 0.8
    # the initialization's five frames (paper §3.1): the phase within 2 units, the rate
    # on its coarse grid of 14 cycles, best first, and the best half a cycle away next
    (p1, r1, s1), (p2, _, s2) = locate_phase(imgs[:5], V.astype(np.float32), fps)
    assert abs(p1 - phi0) <= 2 and abs(r1 / d - 1) < 0.06 and s1 >= s2
    assert abs(((p2 - p1) % T) - T / 2) <= 5
    with pytest.raises(ValueError, match="no silhouette"):
        locate_rate([None, None], V, fps)
    # the same frames' own step period: the half-cycle repeats (T/2 / rate frames)
    half = np.r_[V[:50], V[:50]]          # a side view: each step's silhouettes alike
    imgs = [half[int(round(phi0 + k * d)) % T].copy() for k in range(40)]
    imgs[11] = None
    L = step_frames(imgs, fps)
    assert abs(L / (50 / d) - 1) < 0.03
    assert step_frames([None] * 5 + imgs[:2], fps) is None


@pytest.mark.slow
def test_a_phase_rate_guessed_35_percent_fast_is_located_again(tmp_path, assets, monkeypatch):
    """The initialization's rate from 0.2 s of silhouettes can be far off; forced 35 %
    fast on a held-out low-contrast walk (the legs barely show, so the phase's nudges
    cannot undo it), the decision's frames locate it again (summary.json
    ``rate_relocations``) and the legs are not mirrored; with the relocation off the
    phase runs away: the cadence 1.7x hers and the legs 8.9 deg (29 % of the frames
    mirrored before session 50's follower, 5 % with it: where in her step the runaway
    phase crosses hers is chance)."""
    import mocap_bench.tracking.tracker as tr

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=43, direction="left",
                                                                  look="low_contrast"))
    real = tr.locate_phase

    def fast(images, V, fps, *a, **k):
        return [(phi, 1.35 * d, sc) for phi, d, sc in real(images, V, fps, *a, **k)]

    monkeypatch.setattr(tr, "locate_phase", fast)
    out = {}
    for tol in (0.15, 0.0):
        o = tmp_path / f"t{tol}"
        s = track_video(seq / "video.mp4", o, progress=False,
                        settings=tr.TrackerSettings(rate_tolerance=tol))
        out[tol] = (s, evaluate_files(seq / "gt_posture.csv", o / "posture.csv"))
    s, e = out[0.15]
    assert len(s["rate_relocations"]) >= 1
    r = s["rate_relocations"][0]
    assert r["to"] < r["from"] / 1.15
    assert e.swap_rate < 0.05 and e.legs < 7.0, e
    s0, e0 = out[0.0]
    assert s0["rate_relocations"] == []
    assert s0["gait"]["cadence_spm"] > 1.3 * s["gait"]["cadence_spm"]
    assert e0.legs > 1.5 * e.legs, e0


@pytest.mark.parametrize("seed", [40, 46])   # leaning back 7.9 deg, forward 9.7 deg
def test_a_leaning_walker_is_tracked_leaning(tmp_path, assets, seed):
    """Real walkers are seldom upright.  With the trunk's lean estimated
    (``estimate_lean``, the default) the tracker finds it within a few degrees and puts
    her shoulders and head where they are; with an upright body (``estimate_lean=false``,
    as before) the keypoints and the legs pay for it."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video
    from mocap_bench.tracking.tracker import TrackerSettings

    seq = tmp_path / "seq"
    meta = synthesize(assets / "deepmimic/0walk_forward.txt", seq,
                      SynthSettings(seed=seed, lean=True, direction="left" if seed % 2 else "right"))
    res = {}
    for on in (True, False):
        out = tmp_path / f"t{on}"
        s = track_video(seq / "video.mp4", out, progress=False,
                        settings=TrackerSettings(estimate_lean=on))
        res[on] = (s, evaluate_files(seq / "gt_posture.csv", out / "posture.csv",
                                     seq / "gt_joints2d.csv", out / "joints2d.csv"))
    lean = meta["lean"]["mean_deg"]
    assert abs(res[True][0]["trunk_lean_deg"] - lean) < 3.0
    assert res[False][0]["trunk_lean_deg"] == 0.0
    assert res[True][1].kp_error_pct < res[False][1].kp_error_pct
    # measured: seed 40 lean -5.75 (true -7.9), legs 2.48 vs 3.16 upright, keypoints
    # 1.18 vs 1.95 % H; seed 46 8.38 (9.67), legs 2.78 vs 3.43, 1.88 vs 2.87 % H
    assert res[True][1].legs < res[False][1].legs and res[True][1].swap_rate == 0.0


@pytest.mark.parametrize("seed", [40, 47])   # walking right and left
def test_a_walker_through_a_lens_is_tracked_with_her_sides_apart(tmp_path, assets, seed):
    """A camera sees her near and far sides at two depths (``synth --perspective``).
    With the depth between them estimated (``estimate_depth``, the default; pinhole.py)
    the tracker finds it near the camera's and tracks the legs and keypoints better than
    its one-plane body (``estimate_depth=false``, as before); on the same walk drawn in
    one plane it finds almost none."""
    from mocap_bench.pinhole import SIDE_OFFSET
    from mocap_bench.synth.perspective import WALKER_HEIGHT_M
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video
    from mocap_bench.tracking.tracker import TrackerSettings

    res = {}
    for lens in (True, False):
        seq = tmp_path / f"seq{lens}"
        meta = synthesize(assets / "deepmimic/0walk_forward.txt", seq,
                          SynthSettings(seed=seed, perspective=lens,
                                        direction="left" if seed % 2 else "right"))
        for on in ((True, False) if lens else (True,)):
            out = tmp_path / f"t{lens}{on}"
            s = track_video(seq / "video.mp4", out, progress=False,
                            settings=TrackerSettings(estimate_depth=on))
            res[lens, on] = (s, evaluate_files(seq / "gt_posture.csv", out / "posture.csv",
                                               seq / "gt_joints2d.csv", out / "joints2d.csv"))
        if lens:
            true = SIDE_OFFSET["leg"] * WALKER_HEIGHT_M / meta["camera"]["depth_m"]
    # measured: seed 40 delta 0.0220 (true 0.0265), legs 2.29 vs 2.80 in one plane,
    # keypoints 1.81 vs 2.17 % H; seed 47 0.0247 (0.0246), 2.20 vs 2.80, 1.70 vs 2.07;
    # drawn in one plane 0.0004 and -0.0004
    (s, e), (s0, e0) = res[True, True], res[True, False]
    assert abs(s["side_depth"] - true) < 0.4 * true and s0["side_depth"] == 0.0
    assert e.legs < e0.legs and e.kp_error_pct < e0.kp_error_pct and e.swap_rate == 0.0
    assert abs(res[False, True][0]["side_depth"]) < 0.005
    # while both left/right hypotheses ran, the right one measured her sides apart and
    # the mirrored one (her far leg called the near one) less (summary.json
    # lr_decisions side_depth: winner, loser; 126 of 128 pinhole tuning walks so)
    win, lose = s["lr_decisions"][0]["side_depth"]
    assert win > 0.0 and win > lose + 0.005, (win, lose)


def _evidence(contour_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Two hypotheses' evidence whose occluding contours alone say ``log(c_A / c_B)``:
    A's own outline and B's mirror cost ``c_A`` a point, B's and A's mirror ``c_B``."""
    ca, cb = 0.1 * np.exp(contour_ratio), 0.1
    a = np.zeros(10)
    b = np.zeros(10)
    a[:4] = (10 * ca, 10, 10 * cb, 10)   # own cost, points, mirror cost, points
    b[:4] = (10 * cb, 10, 10 * ca, 10)
    return a, b


def test_a_decision_beyond_doubt_drops_the_loser_early_and_concludes_at_the_usual_length(assets):
    """``decide_sure``: from ``decide_min`` frames a log-ratio beyond it, with no source
    against it, stops the loser; the winner alone is decided at ``decide_early`` frames
    (its rate and backward pass want them); a doubtful lead waits as before, and frames
    without legs count toward neither length."""
    from mocap_bench.tracking.tracker import Tracker, TrackerSettings
    st = TrackerSettings()
    tr = Tracker(MotionModel.load(assets / "model_default.npz"), st)
    tr._k, tr._gap_frames = 1, 0

    def hyps(n: int, ratio: float) -> list[list]:
        a, b = _evidence(ratio)
        return [[None, [None] * n, a], [None, [None] * n, b]]

    sure = -1.5 * st.decide_sure
    doubt = 0.5 * (np.log(st.decide_margin) - st.decide_sure)   # clear, not sure
    assert tr._log_ratio(hyps(20, sure)) == pytest.approx(sure)
    assert not tr._sure(hyps(st.decide_min - 1, sure))
    assert tr._sure(hyps(st.decide_min, sure))
    assert not tr._sure(hyps(st.decide_min, doubt)) and not tr._decided(hyps(st.decide_min, doubt))
    assert not tr._sure(hyps(st.decide_early, sure))            # from then on the usual test
    assert tr._decided(hyps(st.decide_early, doubt))
    one = hyps(st.decide_early - 1, sure)[:1]                   # the winner alone
    assert not tr._decided(one)
    assert tr._decided(hyps(st.decide_early, sure)[:1])
    # a sure total with one source reading the other order is not beyond doubt: the
    # crossing edges a little for B (log(1.1) at weight 2) against the contours for A
    h = hyps(st.decide_min, sure)
    h[0][2][7:10], h[1][2][7:10] = (1.1, 1.0, 1.0), (1.0, 1.1, 1.0)
    assert tr._log_ratio(h) <= -st.decide_sure and not tr._sure(h)
    tr._gap_frames = 3
    assert not tr._sure(hyps(st.decide_min + 2, sure)) and tr._sure(hyps(st.decide_min + 3, sure))
    assert not tr._decided(hyps(st.decide_early + 2, sure)[:1])
    tr.st = TrackerSettings(decide_sure=0.0)
    assert not tr._sure(hyps(st.decide_min, 5 * sure))


def test_a_decision_undone_after_it_mirrors_the_frames_held_and_holding_changes_nothing(
        synth_right, tmp_path):
    """After a left/right decision its frames and ``confirm_frames`` more are held while
    the crossing edges are read on the decided track.  Held, they are the same results
    (posture.csv as without holding); undone (a threshold every walk passes), each held
    frame is its mirror (left and right exchanged, the position kept), and summary.json
    ``lr_confirmations`` says so."""
    from mocap_bench.tracking.run import track_video
    from mocap_bench.tracking.tracker import TrackerSettings

    runs = {}
    for name, changes in (("held", []), ("off", ["confirm_frames=0"]),
                          ("undone", ["confirm_cross=-10", "confirm_weight=0",
                                      "confirm_z=-1e9"])):
        s = track_video(synth_right / "video.mp4", tmp_path / name, progress=False,
                        settings=TrackerSettings().with_changes(changes))
        runs[name] = (s, read_posture_csv(tmp_path / name / "posture.csv"))
    held, off, undone = runs["held"], runs["off"], runs["undone"]
    assert ((tmp_path / "held/posture.csv").read_bytes()
            == (tmp_path / "off/posture.csv").read_bytes())
    assert off[0]["lr_confirmations"] == []
    c = held[0]["lr_confirmations"][0]
    assert not c["mirrored"] and c["crossing_log_ratio"] < 0   # her order read right
    u = undone[0]["lr_confirmations"][0]
    assert u["mirrored"] and (u["first_frame"], u["frames"]) == (c["first_frame"], c["frames"])
    a, b = u["first_frame"], u["first_frame"] + u["frames"]
    ok = np.isfinite(held[1].angles[a:b]).all(1)
    assert ok.sum() > 30
    np.testing.assert_array_equal(undone[1].angles[a:b][ok], mirror_angles(held[1].angles[a:b][ok]))
    np.testing.assert_array_equal(undone[1].xy[a:b][ok], held[1].xy[a:b][ok])


def test_a_wrong_decision_is_undone_by_the_crossing_edges_read_after_it(synth_right, tmp_path):
    """The ablation ``lr_choose_worse`` takes the hypothesis the decision's evidence reads
    worse: without the confirmation (``confirm_frames=0``) the walk is then tracked
    mirrored; with it, the crossing edges read on the converged track after the decision
    say so, and the held frames and the state are mirrored back (the left leg is the
    left leg again)."""
    from mocap_bench.tracking.tracker import TrackerSettings

    def run(name: str, changes: list[str]):
        s = track_video(synth_right / "video.mp4", tmp_path / name, progress=False,
                        settings=TrackerSettings().with_changes(changes))
        return s, evaluate_files(synth_right / "gt_posture.csv", tmp_path / name / "posture.csv")

    _, e0 = run("unconfirmed", ["lr_choose_worse=True", "confirm_frames=0"])
    assert e0.swap_rate > 0.5, e0        # tracked mirrored
    s1, e1 = run("confirmed", ["lr_choose_worse=True", "confirm_contour_read=True"])
    c = s1["lr_confirmations"][0]
    assert c["mirrored"] and c["crossing_log_ratio"] > TrackerSettings().confirm_cross
    assert "contour_log_ratio" in c
    assert e1.swap_rate < 0.1 and e1.legs < 5.0, e1   # tracked right


def test_results_keep_the_video_frame_only_when_asked(synth_right, assets):
    """Without a sink that logs images the results (held back up to 90 frames around a
    left/right decision) drop the frame; the estimates are the same either way."""
    from mocap_bench.tracking.tracker import Tracker

    model = MotionModel.load(assets / "model_default.npz")
    kept = list(Tracker(model).run(synth_right / "video.mp4"))
    dropped = list(Tracker(model).run(synth_right / "video.mp4", keep_frames=False))
    assert all(r.obs is not None and r.obs.frame is not None for r in kept)
    assert all(r.obs is None or r.obs.frame is None for r in dropped)
    np.testing.assert_array_equal(np.array([r.posture for r in kept]),
                                  np.array([r.posture for r in dropped]))
