"""The left/right decision's arithmetic (tracking/leftright.py), on evidence set by hand."""

import numpy as np
import pytest

from mocap_bench.tracking.leftright import (N_EVIDENCE, decision_undone, hypothesis_costs,
                                            log_ratio, lr_parts, lr_sums, mirrored,
                                            own_contour_log_ratio)


def _ev(contour=(0.0, 0.0, 0.0, 0.0), arm=(0.0, 0.0, 0.0), cross=(0.0, 0.0, 0.0)):
    e = np.r_[contour, arm, cross].astype(float)
    assert e.shape == (N_EVIDENCE,)
    return e


def test_each_hypothesis_is_judged_with_the_other_ones_mirror():
    """A's contour cost is A's own plus B's mirror's, over A's points plus B's mirror's;
    the arm errors likewise; the frames counted are both hypotheses'."""
    a = _ev((2.0, 10.0, 6.0, 12.0), (3.0, 5.0, 8.0))
    b = _ev((4.0, 20.0, 1.0, 8.0), (6.0, 2.0, 8.0))
    own, n, arm, k = lr_sums(a, b)
    np.testing.assert_allclose(own, [2.0 + 1.0, 4.0 + 6.0])
    np.testing.assert_allclose(n, [10.0 + 8.0, 20.0 + 12.0])
    np.testing.assert_allclose(arm, [3.0 + 2.0, 6.0 + 5.0])
    assert k == 16.0
    np.testing.assert_allclose(hypothesis_costs(a, b, 0.5),
                               [3 / 18 + 0.5 * 5 / 16, 10 / 32 + 0.5 * 11 / 16])
    np.testing.assert_allclose(hypothesis_costs(a, b, 0.0), [3 / 18, 10 / 32])


def test_each_source_is_its_own_log_ratio_and_they_add():
    a = _ev((2.0, 10.0, 6.0, 12.0), (3.0, 5.0, 8.0), (1.0, 4.0, 10.0))
    b = _ev((4.0, 20.0, 1.0, 8.0), (6.0, 2.0, 8.0), (2.0, 3.0, 6.0))
    contour, arm, cross, frames = lr_parts(a, b)
    assert contour == pytest.approx(np.log((3 / 18) / (10 / 32)))
    assert arm == pytest.approx(np.log((5 / 16) / (11 / 16)))
    # A's own crossing cost with B's mirror's (B's far leg is A's near leg)
    assert cross == pytest.approx(np.log((1.0 + 3.0) / (2.0 + 4.0)))
    assert frames == 8.0
    assert log_ratio(a, b, 0.5, 2.0) == pytest.approx(contour + 0.5 * arm + 2.0 * cross)
    assert log_ratio(a, b, 0.0, 0.0) == pytest.approx(contour)
    # exchanging the hypotheses exchanges the verdict
    assert log_ratio(b, a, 0.5, 2.0) == pytest.approx(-log_ratio(a, b, 0.5, 2.0))


def test_no_evidence_decides_nothing():
    z = np.zeros(N_EVIDENCE)
    assert lr_parts(z, z) == (0.0, 0.0, 0.0, 0.0)
    assert log_ratio(z, z, 1.0, 1.0) == 0.0
    np.testing.assert_allclose(hypothesis_costs(z, z), [1.0, 1.0])


def test_the_mirror_exchanges_the_sides_and_keeps_the_position():
    post = np.r_[100.0, 50.0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    m = mirrored(post)
    np.testing.assert_array_equal(m[:2], post[:2])
    np.testing.assert_array_equal(m[2:], np.r_[6, 7, 8, 9, 10, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(mirrored(m), post)


def test_a_single_point_or_frame_is_evidence():
    """One contour point, one arm frame, a crossing weight under 1: each counts as
    evidence (the thresholds are "any", not "more than one")."""
    from mocap_bench.tracking.leftright import hypothesis_costs, log_ratio, lr_parts

    a = np.zeros(10)
    b = np.zeros(10)
    a[0], a[1] = 0.2, 0.5          # A: cost 0.2 over half a point; B's mirror: 0.4 over half
    b[2], b[3] = 0.4, 0.5
    b[0], b[1], a[2], a[3] = 0.6, 0.5, 0.3, 0.5
    a[4], b[5], a[6] = 0.1, 0.05, 0.5   # arm errors over one frame in all (k = 1)
    b[4], a[5], b[6] = 0.3, 0.1, 0.5
    own = np.array([0.2 + 0.4, 0.6 + 0.3])       # per point, n = 1 each
    arm = np.array([0.1 + 0.05, 0.3 + 0.1])      # per frame, k = 1
    assert np.allclose(hypothesis_costs(a, b, 1.0), own + arm)
    contour, arm_lr, _, frames = lr_parts(a, b)
    assert contour == pytest.approx(np.log(own[0] / own[1]))
    assert arm_lr == pytest.approx(np.log(arm[0] / arm[1])) and frames == 0.5
    a[7:10] = (0.2, 0.8, 1.0)
    b[7:10] = (0.6, 0.4, 1.0)     # A's order with B's mirror: 0.2 + 0.4 against 0.6 + 0.8
    cross = np.log(0.6 / 1.4)
    assert log_ratio(a, b, 1.0, 0.5) == pytest.approx(contour + arm_lr + 0.5 * cross)


def test_the_crossing_edges_break_a_tie_and_do_not_overrule_two_outline_cues():
    """With ``cross_tiebreak`` the crossing counts only where the contours and the near
    arm disagree or one is silent; where both say A, a crossing that says B (as on the
    real clip's grey copy) does not turn the verdict."""
    a = _ev((2.0, 10.0, 6.0, 12.0), (3.0, 5.0, 8.0), (6.0, 1.0, 10.0))
    b = _ev((4.0, 20.0, 1.0, 8.0), (6.0, 2.0, 8.0), (1.0, 6.0, 10.0))
    contour, arm, cross, _ = lr_parts(a, b)
    assert contour < 0 and arm < 0 and cross > 0          # both outlines say A, the crossing B
    assert log_ratio(a, b, 1.0, 2.0) > 0                  # summed, the crossing wins
    assert log_ratio(a, b, 1.0, 2.0, cross_tiebreak=True) == pytest.approx(contour + arm)
    assert log_ratio(b, a, 1.0, 2.0, cross_tiebreak=True) == pytest.approx(-(contour + arm))
    # the arm says B: the outlines disagree, the crossing breaks the tie
    a2, b2 = a.copy(), b.copy()
    a2[4:7], b2[4:7] = (6.0, 2.0, 8.0), (3.0, 5.0, 8.0)
    c2, arm2, cross2, _ = lr_parts(a2, b2)
    assert c2 < 0 < arm2
    assert log_ratio(a2, b2, 1.0, 2.0, cross_tiebreak=True) == pytest.approx(c2 + arm2 + 2.0 * cross2)
    # no arm evidence at all (weight 0): the crossing counts
    assert log_ratio(a, b, 0.0, 2.0, cross_tiebreak=True) == pytest.approx(contour + 2.0 * cross)


def test_decision_cues_say_which_source_read_the_right_order():
    """evaluate.decision_cues: a decision whose track has the legs the right way round is
    right, its mirror wrong; a source read the right order when its sign (negative: the
    winner's order) agrees with that, and nothing at 0; frames outside the decision and
    decisions without angles do not count.  cue_counts tallies them."""
    from mocap_bench.evaluate import cue_counts, decision_cues
    from mocap_bench.pose import ANGLE_IDX

    n = 60
    t = np.arange(n) / 25.0
    gt = np.zeros((n, 10))
    for side, ph in (("l", 0.0), ("r", np.pi)):
        gt[:, ANGLE_IDX[f"{side}_hip"]] = 20 * np.sin(2 * np.pi * t + ph)
        gt[:, ANGLE_IDX[f"{side}_knee"]] = 30 + 25 * np.sin(2 * np.pi * t + ph + 1.0)
    mirrored = gt.copy()
    mirrored[:, 5:], mirrored[:, :5] = gt[:, :5], gt[:, 5:]
    est = np.where(np.arange(n)[:, None] < 30, gt, mirrored)   # right, then mirrored
    dec = [{"first_frame": 0, "frames": 30, "contour_log_ratio": -0.2,
            "arm_log_ratio": 0.1, "crossing_log_ratio": 0.0},
           {"first_frame": 30, "frames": 30, "contour_log_ratio": -0.2,
            "arm_log_ratio": 0.1, "crossing_log_ratio": -0.5}]
    rows = decision_cues(gt, est, dec)
    assert rows[0] == {"right": True, "contour": True, "arm": False, "crossing": None}
    assert rows[1] == {"right": False, "contour": False, "arm": True, "crossing": False}
    assert cue_counts(rows) == "contour 1/2, arm 1/2, crossing 0/1; decisions right 1/2"
    est2 = est.copy()
    est2[:30] = np.nan
    assert len(decision_cues(gt, est2, dec)) == 1
    # the decisions read again after them (lr_confirmations): right or wrong the same way
    from mocap_bench.evaluate import check_summary, decision_checks

    chk = [{"first_frame": 0, "frames": 30, "crossing_log_ratio": -0.3, "mirrored": False},
           {"first_frame": 30, "frames": 30, "crossing_log_ratio": 0.15, "mirrored": False},
           {"first_frame": 10, "frames": 10, "crossing_log_ratio": 0.5, "mirrored": True}]
    rows = decision_checks(gt, est, chk)
    assert [r["right"] for r in rows] == [True, False, True]
    assert check_summary(rows) == ("3 checks, 1 undone; right tracks up to +0.500, "
                                   "wrong ones at [+0.150]")
    assert len(decision_checks(gt, est2, chk)) == 1


def test_a_decision_is_undone_only_on_enough_crossing_evidence_for_the_mirror():
    """The crossing edges of the decided track (own cost, mirror's cost, weight) undo the
    decision when the mirror is cheaper by more than the log-ratio, on enough weight."""
    t = np.log(1.5)
    assert decision_undone(np.array([16.0, 10.0, 500.0]), t, 300.0)       # log 1.6 > log 1.5
    assert not decision_undone(np.array([14.0, 10.0, 500.0]), t, 300.0)   # log 1.4
    assert not decision_undone(np.array([16.0, 10.0, 299.0]), t, 300.0)   # too little seen
    assert not decision_undone(np.array([10.0, 16.0, 500.0]), t, 300.0)   # its own order
    assert not decision_undone(np.zeros(3), -1.0, 0.0)                    # nothing seen
    # the ratio's spread falls as 1/sqrt(weight): log 1.6 = 0.47 is 10.5 on 500 of weight,
    # 2.1 on 20, 1.5 on 10
    assert decision_undone(np.array([16.0, 10.0, 500.0]), t, 0.0, 5.0)
    assert not decision_undone(np.array([16.0, 10.0, 20.0]), t, 0.0, 5.0)
    assert decision_undone(np.array([16.0, 10.0, 20.0]), t, 0.0, 2.0)
    assert not decision_undone(np.array([16.0, 10.0, 10.0]), t, 0.0, 2.0)


def test_one_tracks_contour_evidence_is_the_log_ratio_of_its_mean_costs():
    """(cost, points) of the track's pose, then of its mirror: log(mean own / mean
    mirror), negative when its own depth order fits the outlines better; nothing to say
    (0) when either side has no points."""
    assert own_contour_log_ratio(np.array([2.0, 10.0, 6.0, 12.0])) == pytest.approx(
        np.log(0.2 / 0.5))
    assert own_contour_log_ratio(np.array([6.0, 12.0, 2.0, 10.0])) > 0
    assert own_contour_log_ratio(np.array([2.0, 10.0, 0.0, 0.0])) == 0.0
    assert own_contour_log_ratio(np.zeros(4)) == 0.0
