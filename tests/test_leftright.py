"""The left/right decision's arithmetic (tracking/leftright.py), on evidence set by hand."""

import numpy as np
import pytest

from mocap_bench.tracking.leftright import (N_EVIDENCE, hypothesis_costs, log_ratio, lr_parts,
                                            lr_sums, mirrored)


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
