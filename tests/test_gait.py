"""Gait parameters from sub-frame instants and from the tracker's phase (issue 13's
cadence), checked against walks whose cadence is known by construction."""

import subprocess
import sys

import numpy as np
import pytest

from mocap_bench.evaluate import score_gait
from mocap_bench.io.tables import read_events_csv, read_posture_csv, write_events_csv
from mocap_bench.motion.gait import GaitEvent, cadence_between, cadence_from_phase


def _step_phase(n: int, fps: float, spm: float, t0: float = 0.0) -> np.ndarray:
    """Gait phase (0-100 per cycle) of a walker at ``spm`` steps/min, frame by frame."""
    t = np.arange(n) / fps
    return (100.0 * (t - t0) * spm / 120.0) % 100.0


def test_cadence_from_phase_is_the_walker_cadence():
    fps, spm = 25.0, 103.7
    ph = _step_phase(50, fps, spm)
    ph += np.random.default_rng(0).normal(0, 1.0, ph.shape)   # +-1 % of a cycle, per frame
    ok = np.ones(50, bool)
    assert abs(cadence_from_phase(ph % 100, ok, 1, fps) / spm - 1) < 0.01


def test_a_lagging_stretch_does_not_pull_the_cadence():
    """Behind an occluder the last quarter of a pass advances 15 % slowly: a least-squares
    line through the phase says 2.3 % slow, the median of pairwise slopes her cadence."""
    fps, spm, n = 25.0, 100.0, 100
    rate = np.full(n, spm / 120.0 * 100.0 / fps)
    rate[75:] *= 0.85
    ph = np.r_[0.0, np.cumsum(rate[:-1])] % 100.0
    assert abs(cadence_from_phase(ph, np.ones(n, bool), 1, fps) / spm - 1) < 1e-6
    y = np.unwrap(ph % 50.0, period=50.0)
    line = 60.0 * np.polyfit(np.arange(n) / fps, y, 1)[0] / 50.0
    assert line / spm - 1 < -0.02
    # a long pass: pairs of 400 frames spread over it, the same cadence
    ph = _step_phase(3000, fps, spm)
    assert abs(cadence_from_phase(ph, np.ones(3000, bool), 1, fps) / spm - 1) < 1e-6


def test_a_half_cycle_swap_repair_is_not_a_step():
    """A left/right repair moves the phase by half a cycle: the step phase does not see it."""
    fps, spm = 30.0, 110.0
    ph = _step_phase(90, fps, spm)
    ph[45:] = (ph[45:] + 50.0) % 100.0
    ok = np.ones(90, bool)
    assert abs(cadence_from_phase(ph, ok, 1, fps) / spm - 1) < 1e-6
    # the plain cycle phase would count the jump: half a cycle over 3 s is ~10 steps/min
    y = np.unwrap(ph / 100 * 2 * np.pi) / (2 * np.pi)
    naive = 120 * np.polyfit(np.arange(90) / fps, y, 1)[0]
    assert abs(naive - spm) > 5


def test_cadence_from_phase_fits_passes_apart_and_skips_gaps():
    fps, spm = 25.0, 96.0
    ph = _step_phase(120, fps, spm)
    ok = np.ones(120, bool)
    ok[50:70] = False            # she is hidden; the phase across the gap is not a step
    ph[70:] = (ph[70:] + 37.0) % 100.0   # the track resumes at another phase
    d = np.r_[np.ones(50), np.zeros(20), -np.ones(50)].astype(int)
    assert abs(cadence_from_phase(ph, ok, d, fps) / spm - 1) < 1e-6
    assert cadence_from_phase(ph, np.zeros(120, bool), 1, fps) is None   # nothing tracked


def test_strike_instants_between_frames_survive_the_csv(tmp_path):
    """The cadence of strikes rests on their instants: 15.6-frame steps, not 15 or 16."""
    fps = 25.0
    t = 3.3 + 15.6 * np.arange(5)
    ev = [GaitEvent(int(round(x)), "lr"[i % 2], "foot_strike", x / fps) for i, x in enumerate(t)]
    write_events_csv(tmp_path / "gait_events.csv", ev, fps)
    back = read_events_csv(tmp_path / "gait_events.csv")
    assert [e.frame for e in back] == [int(round(x)) for x in t]
    c = cadence_between(back, 0, 10, fps)
    assert abs(c - 60 * fps / 15.6) < 0.05
    whole = [GaitEvent(e.frame, e.side, e.event) for e in back]   # whole frames only
    assert abs(cadence_between(whole, 0, 10, fps) - 60 * fps / 15.6) > 0.1


def test_a_cadence_of_uneven_steps_is_two_steps_a_stride():
    """Left steps of 14 frames, right ones of 16 (a stride of 30 at 25 fps: 100 steps/min).
    Four strikes hold two strides, whichever foot they start from; the steps between the
    first and the last (14, 16, 14) would say 102.3.  With one strike of a side only,
    the steps are all there is."""
    fps = 25.0
    t = np.cumsum([5.0, 14.0, 16.0, 14.0, 16.0, 14.0])
    ev = [GaitEvent(int(round(x)), "lr"[i % 2], "foot_strike", x / fps) for i, x in enumerate(t)]
    assert cadence_between(ev[:4], 0, 10, fps) == pytest.approx(100.0)
    assert cadence_between(ev[1:5], 0, 10, fps) == pytest.approx(100.0)
    assert cadence_between(ev, 0, 10, fps) == pytest.approx(100.0)
    assert cadence_between(ev[:2], 0, 10, fps) == pytest.approx(60 * fps / 14.0)   # one step
    assert cadence_between(ev[:1], 0, 10, fps) is None
    # only the strikes in [lo, hi] count: the last three, one right stride (16 + 14)
    assert cadence_between(ev, t[3] / fps, 10, fps) == pytest.approx(100.0)
    assert cadence_between(ev, t[4] / fps, 10, fps) == pytest.approx(60 * fps / 14.0)


def test_eval_prints_events_and_cadence(tmp_path, assets):
    """``mocap-bench eval`` scores a track's events against the truth beside --gt."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=5, max_frames=60))
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "eval", "--gt",
                        str(seq / "gt_posture.csv"), "--est", str(seq / "gt_posture.csv"),
                        "--est-events", str(seq / "gt_gait_events.csv")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "foot_strike" in r.stdout and "100 % within" in r.stdout
    # the truth against itself: the contacts' whole-frame strikes give the cadence of
    # the true angles within a frame's timing over the walk
    g = score_gait(read_events_csv(seq / "gt_gait_events.csv"),
                   read_events_csv(seq / "gt_gait_events.csv"),
                   read_posture_csv(seq / "gt_posture.csv").angles, 25.0)
    assert g["foot_strike"]["recall"] == 1.0
    assert abs(g["cadence"]["error_pct"]) < 5.0


def _walk_angles(n: int, fps: float, spm: float) -> np.ndarray:
    """(n, 10) angles whose hips swing at ``spm`` steps/min, knees straight: the ankle is
    farthest ahead at each hip's maximum (Zeni), the right half a cycle after the left."""
    from mocap_bench.pose import ANGLE_IDX

    t = np.arange(n) / fps
    w = 2 * np.pi * spm / 120.0
    a = np.zeros((n, 10))
    a[:, ANGLE_IDX["l_hip"]] = 25 * np.sin(w * t)
    a[:, ANGLE_IDX["r_hip"]] = 25 * np.sin(w * t + np.pi)
    return a


def test_score_gait_against_a_walk_of_known_cadence():
    """Strikes 1 frame late, foot offs missing, a cadence 1 % high: each shows."""
    from mocap_bench.evaluate import gait_table
    from mocap_bench.motion.gait import strikes_from_angles

    fps, spm = 25.0, 100.0
    ang = _walk_angles(150, fps, spm)
    truth = strikes_from_angles(ang, fps)
    assert len(truth) >= 8 and {e.side for e in truth} == {"l", "r"}
    late = [GaitEvent(e.frame + 1, e.side, e.event, e.time_s + 1 / fps) for e in truth]
    g = score_gait(truth, late, ang, fps)
    assert g["foot_strike"]["recall"] == 1.0 and g["foot_strike"]["mean_offset"] == 1.0
    assert "foot_off" not in g
    assert abs(g["cadence"]["true_spm"] - spm) < 0.5
    assert abs(g["cadence"]["error_pct"]) < 0.5        # late by the same amount: same cadence
    g = score_gait(truth, late, ang, fps, est_cadence=1.01 * g["cadence"]["true_spm"])
    assert abs(g["cadence"]["error_pct"] - 1.0) < 1e-9
    # the truth counted over the given span only: its first half
    half = (0.0, 75 / fps)
    g2 = score_gait(truth, late, ang, fps, est_cadence=spm, span_s=half)
    first = [e for e in truth if e.time_s <= half[1]]
    assert abs(g2["cadence"]["true_spm"] - cadence_between(first, *half, fps)) < 1e-9
    # frames counted from first_frame: the truth's instants move with it
    g3 = score_gait([GaitEvent(e.frame + 40, e.side, e.event) for e in truth],
                    [GaitEvent(e.frame + 40, e.side, e.event, e.time_s + 40 / fps) for e in truth],
                    ang, fps, first_frame=40)
    assert g3["foot_strike"]["mean_offset"] == 0.0 and abs(g3["cadence"]["error_pct"]) < 1e-6
    assert score_gait(truth, late, None, fps).keys() == {"foot_strike"}   # no angles: no cadence
    lines = gait_table(g).splitlines()
    assert lines[0].startswith("foot_strike") and "100 % within" in lines[0]
    assert "+1.0 %" in lines[-1] and lines[-1].startswith("cadence")


def test_tracked_span_is_the_frames_with_all_angles(tmp_path):
    from mocap_bench.evaluate import tracked_span
    from mocap_bench.io.tables import PostureTable

    n = 10
    ang = np.full((n, 10), 5.0)
    ang[:3] = np.nan
    ang[8:, 4] = np.nan
    t = PostureTable(np.arange(n), np.arange(n) / 25.0, ["tracking"] * n, np.zeros((n, 2)),
                     np.zeros(n), ang, np.zeros((n, 10)))
    assert tracked_span(t) == (3 / 25.0, 7 / 25.0)
    t.angles[:] = np.nan
    assert tracked_span(t) is None


def test_the_truth_cadence_is_counted_where_the_track_has_strikes():
    """Uneven steps (a slow first half, a fast second): the truth's cadence is the
    steps within the estimated strikes' span (+-tol frames), so a track of the second
    half is scored against the fast steps, and a track 3 frames late is outside tol 2."""
    from mocap_bench.pose import ANGLE_IDX

    fps = 25.0
    t = np.arange(200) / fps
    # phase advancing at 90 steps/min, then 110 (a smooth change of pace)
    rate = np.where(t < 4.0, 90.0, 110.0) / 120.0 * 2 * np.pi
    ph = np.cumsum(rate) / fps
    ang = np.zeros((200, 10))
    ang[:, ANGLE_IDX["l_hip"]] = 25 * np.sin(ph)
    ang[:, ANGLE_IDX["r_hip"]] = 25 * np.sin(ph + np.pi)
    from mocap_bench.motion.gait import strikes_from_angles

    truth = strikes_from_angles(ang, fps)
    late = [e for e in truth if e.time_s > 4.5]
    g = score_gait(truth, late, ang, fps)
    assert abs(g["cadence"]["true_spm"] - 110.0) < 2.0, g["cadence"]
    assert abs(g["cadence"]["est_spm"] - 110.0) < 2.0
    three = [GaitEvent(e.frame + 3, e.side, e.event, e.time_s + 3 / fps) for e in late]
    m = score_gait(truth, three, ang, fps)["foot_strike"]
    assert m["recall"] == 0.0 and m["mean_offset"] == 3.0
    m = score_gait(truth, three, ang, fps, tol=3)["foot_strike"]
    assert m["recall"] == 1.0
    # a track of the change of pace, one frame late: the truth's steps are those from
    # its first strike -- one frame before the track's, inside the +-2 frame span
    mid = [GaitEvent(e.frame + 1, e.side, e.event, e.time_s + 1 / fps)
           for e in truth if 3.0 < e.time_s < 6.0]
    lo, hi = mid[0].time_s - 2 / fps, mid[-1].time_s + 2 / fps
    want = cadence_between([e for e in truth], lo, hi, fps)
    assert want != cadence_between(truth, lo + 2 / fps, hi, fps)   # the edge matters here
    assert abs(score_gait(truth, mid, ang, fps)["cadence"]["true_spm"] - want) < 1e-9


def test_score_gait_on_frame_numbers_spans_and_a_late_first_frame():
    """Events without instants are timed by their frame at the video's rate; a span the
    truth has fewer than two strikes in gives no cadence (not a half-made one); the
    truth's instants move with ``first_frame`` (default 0), so on a walk that speeds up
    (no two strides alike) a strike at the span's edge leaves it when the walk starts a
    frame later, and one at its start comes in when it starts a frame earlier."""
    from mocap_bench.motion.gait import strikes_from_angles
    from mocap_bench.pose import ANGLE_IDX

    fps, n = 25.0, 150
    t = np.arange(n) / fps
    phi = 2 * np.pi * (0.7 * t + 0.08 * t ** 2)          # 84 -> 140 steps/min
    ang = np.zeros((n, 10))
    ang[:, ANGLE_IDX["l_hip"]] = 25 * np.sin(phi)
    ang[:, ANGLE_IDX["r_hip"]] = 25 * np.sin(phi + np.pi)
    truth = strikes_from_angles(ang, fps)
    whole = [GaitEvent(e.frame, e.side, e.event) for e in truth]   # frames only
    g = score_gait(whole, whole, ang, fps)
    assert g["foot_strike"]["recall"] == 1.0 and abs(g["cadence"]["error_pct"]) < 2.0
    assert "cadence" not in score_gait(whole, whole, ang, fps, est_cadence=100.0,
                                       span_s=(0.0, 0.1))
    lo, hi = min(e.time_s for e in truth), max(e.time_s for e in truth)
    span = (lo + 0.5 / fps, hi + 0.5 / fps)   # the first strike out, the last in

    def true_spm(first_frame: int | None) -> float:
        kw = {} if first_frame is None else {"first_frame": first_frame}
        return score_gait(whole, whole, ang, fps, est_cadence=100.0, span_s=span,
                          **kw)["cadence"]["true_spm"]

    def moved(k: int) -> float:
        return cadence_between([GaitEvent(e.frame + k, e.side, e.event, e.time_s + k / fps)
                                for e in truth], *span, fps)

    assert true_spm(None) == true_spm(0) == pytest.approx(moved(0))
    assert true_spm(1) == pytest.approx(moved(1))       # the last strike out
    assert abs(true_spm(1) - true_spm(0)) > 1.0
    assert abs(moved(-1) - moved(1)) > 1.0              # a frame earlier: the first in


def test_gait_table_lines_for_each_kind():
    from mocap_bench.evaluate import gait_table

    g = {"foot_strike": {"n": 4, "recall": 0.5, "mean_offset": 1.25},
         "foot_off": {"n": 3, "recall": 1.0, "mean_offset": -0.5}}
    assert gait_table(g).splitlines() == [
        "foot_strike  4 true events, 50 % within 2 frames, mean offset +1.25 frames",
        "foot_off     3 true events, 100 % within 2 frames, mean offset -0.50 frames"]


def _wave(t: np.ndarray, f: float, shift: float = 0.0) -> np.ndarray:
    """A periodic waveform of rate ``f`` (Hz) that is no sinusoid (a 2nd and 3rd harmonic)."""
    w = 2 * np.pi * f * (t - shift)
    return np.sin(w) + 0.4 * np.cos(2 * w + 0.3) + 0.25 * np.sin(3 * w - 1.0)


def test_harmonic_rate_reads_a_short_waveform_in_pieces():
    """Two passes of 2.3 and 1.7 periods, each with its own offset, drift and amplitude,
    noise of a tenth of the swing: the shared rate within 0.5 %, most of the variance
    explained; pure noise explains little; an empty range is None."""
    from mocap_bench.motion.gait import harmonic_rate

    rng = np.random.default_rng(3)
    f, fps = 0.83, 25.0
    t1 = np.arange(0, 2.3 / f, 1 / fps)
    t2 = 10.0 + np.arange(0, 1.7 / f, 1 / fps)
    segs = [(t1, 3.0 + 0.5 * t1 + _wave(t1, f) + rng.normal(0, 0.1, t1.size)),
            (t2, -2.0 - 0.2 * t2 + 2.0 * _wave(t2, f, 0.37) + rng.normal(0, 0.1, t2.size))]
    r, share = harmonic_rate(segs, 0.6, 1.1)
    assert abs(r / f - 1) < 0.005 and share > 0.9
    noise = [(t1, rng.normal(0, 1, t1.size))]
    assert harmonic_rate(noise, 0.6, 1.1)[1] < 0.5
    assert harmonic_rate(segs, 1.1, 0.6) is None and harmonic_rate([], 0.6, 1.1) is None


def test_cadence_from_legs_is_the_stride_rate_of_the_hips():
    """The hips' difference repeats once a stride: 96 steps/min found from a phase's
    guess 8 % off, within 0.5 %."""
    from mocap_bench.motion.gait import cadence_from_legs

    fps, spm, n = 25.0, 96.0, 90
    t = np.arange(n) / fps
    hip = 20 * _wave(t, spm / 120.0) + np.random.default_rng(1).normal(0, 1.0, n)
    c = cadence_from_legs(hip, np.ones(n, bool), 1, fps, around_spm=1.08 * spm)
    assert abs(c / spm - 1) < 0.005
    assert cadence_from_legs(hip, np.ones(n, bool), 1, fps, around_spm=0.0) is None


def test_the_cadence_is_the_weighted_mean_of_the_phase_and_the_legs():
    """Both estimates known: their weighted mean ("phase+legs"), between the two; no
    hips: the phase's alone; no phase: nothing."""
    from mocap_bench.motion.gait import CADENCE_LEGS_WEIGHT, cadence_estimates, choose_cadence

    fps, n = 25.0, 100
    t = np.arange(n) / fps
    ok = np.ones(n, bool)
    est = cadence_estimates(_step_phase(n, fps, 101.0), ok, 1, fps,
                            hip_diff=20 * _wave(t, 99.0 / 120.0))
    assert abs(est["phase"] / 101 - 1) < 1e-6 and abs(est["legs"] / 99 - 1) < 0.005
    c, src = choose_cadence(est)
    w = CADENCE_LEGS_WEIGHT
    assert src == "phase+legs" and c == pytest.approx(w * est["legs"] + (1 - w) * est["phase"])
    assert 0.5 <= w < 1.0   # a share of each: the phase's step clock guards the legs' fit
    assert min(est["legs"], est["phase"]) < c < max(est["legs"], est["phase"])
    alone = cadence_estimates(_step_phase(n, fps, 101.0), ok, 1, fps)
    assert set(alone) == {"phase"} and choose_cadence(alone) == (alone["phase"], "phase")
    assert cadence_estimates(np.full(n, np.nan), ok, 1, fps, hip_diff=np.zeros(n)) == {}


def test_a_phase_that_drifted_from_the_strikes_gives_way_to_them():
    """A phase whose rate is 35 % off the strikes' (it lagged behind an occluder: tuning
    walk 229) no longer sets the cadence; within ``CADENCE_AGREE`` the phase's stands."""
    from mocap_bench.motion.gait import CADENCE_AGREE, gait_parameters

    fps, n = 25.0, 100
    kps = np.zeros((n, 17, 2))
    t = np.array([10.0, 25.0, 40.0, 55.0, 70.0])        # a step every 15 frames: 100 spm
    ev = [GaitEvent(int(x), "lr"[i % 2], "foot_strike", x / fps) for i, x in enumerate(t)]
    ok = dict(direction=1, fps=fps, body_height_px=100.0)
    g = gait_parameters(ev, kps, phase=_step_phase(n, fps, 65.0), **ok)
    assert g["cadence_source"] == "strikes" and g["cadence_spm"] == pytest.approx(100.0)
    assert g["cadence_estimates"]["phase"] == pytest.approx(65.0, rel=1e-3)
    assert g["cadence_estimates"]["strikes"] == pytest.approx(100.0)
    near = 100.0 * (1 + 0.9 * CADENCE_AGREE)
    g = gait_parameters(ev, kps, phase=_step_phase(n, fps, near), **ok)
    assert g["cadence_source"] == "phase" and g["cadence_spm"] == pytest.approx(near, rel=1e-3)
    far = 100.0 * (1 + 1.1 * CADENCE_AGREE)
    assert gait_parameters(ev, kps, phase=_step_phase(n, fps, far), **ok)["cadence_source"] == "strikes"


def test_the_step_clock_counts_her_steps_exactly():
    """A looped clip's cycle starts count two steps a cycle and a recording's alternate
    strikes one step each; the cadence over a span is the steps in it over its time,
    linear between the knots, never extrapolated."""
    from mocap_bench.motion.stepclock import (cadence_over, clock_from_json, clock_to_json,
                                              shifted, step_clock)

    c = step_clock({"cycle_start": np.array([0.0, 1.2, 2.5, 3.7])})
    assert np.allclose(c[1], [0, 2, 4, 6])
    assert abs(cadence_over(c, 0.0, 1.2) - 100.0) < 1e-9          # 2 steps in 1.2 s
    assert abs(cadence_over(c, 0.6, 1.85) - 60 * 2.0 / 1.25) < 1e-9   # a half cycle of each
    # only the part of a span within the knots counts, and it must last a second
    assert abs(cadence_over(c, -0.5, 1.2) - 100.0) < 1e-9
    assert cadence_over(c, -0.1, 0.8) is None and cadence_over(c, 1.0, 1.0) is None
    s = step_clock({"l_foot_strike": [0.5, 1.7], "r_foot_strike": [1.1, 2.3]})
    assert np.allclose(s[0], [0.5, 1.1, 1.7, 2.3]) and np.allclose(s[1], [0, 1, 2, 3])
    assert step_clock({"l_foot_strike": [0.5, 1.1], "r_foot_strike": [1.7]}) is None  # l, l
    assert step_clock({}) is None and step_clock({"l_foot_strike": [0.5, 1.6]}) is None
    m = shifted(s, 0.5)
    assert np.allclose(m[0], [0.0, 0.6, 1.2, 1.8])
    back = clock_from_json(clock_to_json(m))
    assert np.allclose(back[0], m[0]) and np.allclose(back[1], m[1])
    assert clock_from_json(None) is None and clock_from_json({"time_s": [0.0]}) is None
    assert clock_from_json({"time_s": [0, 1], "steps": [0]}) is None


@pytest.mark.parametrize("fps", [25.0, 30.0])
def test_a_synthetic_walk_carries_her_step_clock(tmp_path, assets, fps):
    """meta.json ``step_clock`` is the cadence the walk was built with: a looped clip's
    cycles agree with the true angles' left strikes (the gt phase's slope) within what
    their detection at the video's rate allows, and the C3D's annotated strikes within
    the clip, at 25 and 30 fps; ``eval`` reports the truth it used."""
    import json

    from mocap_bench.motion.stepclock import cadence_over, clock_from_json
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    for motion in ("deepmimic/0walk_forward.txt", "treadmill_events.c3d@8:"):
        seq = tmp_path / motion.split("/")[-1].split(".")[0]
        meta = synthesize(assets / motion if "@" not in motion else f"{assets}/{motion}", seq,
                          SynthSettings(seed=7, fps=fps, max_frames=70))
        clock = clock_from_json(json.loads((seq / "meta.json").read_text())["step_clock"])
        gt = read_posture_csv(seq / "gt_posture.csv")
        span = (0.0, float(gt.time_s[-1]))
        assert clock is not None and min(clock[0][-1], span[1]) - max(clock[0][0], 0.0) > 1.5
        exact = cadence_over(clock, *span)
        by_phase = cadence_from_phase(gt.phase, np.ones(len(gt.phase), bool), meta["direction"], fps)
        assert 80.0 < exact < 130.0 and abs(exact / by_phase - 1.0) < 0.02, (exact, by_phase)
        g = score_gait(read_events_csv(seq / "gt_gait_events.csv"),
                       read_events_csv(seq / "gt_gait_events.csv"), gt.angles, fps,
                       est_cadence=by_phase, span_s=span, true_clock=clock)
        assert g["cadence"]["true_from"] == "step_clock"
        assert abs(g["cadence"]["true_spm"] - exact) < 1e-9
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "eval", "--gt",
                        str(seq / "gt_posture.csv"), "--est", str(seq / "gt_posture.csv"),
                        "--est-events", str(seq / "gt_gait_events.csv")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "by her step clock" in r.stdout
