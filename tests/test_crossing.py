"""The crossing edges' direction as left/right evidence (vision/crossing.py)."""

import numpy as np
import pytest

from mocap_bench.body import BodyShape
from mocap_bench.pose import mirror_angles
from mocap_bench.vision.crossing import crossing_costs, crossing_log_ratio
from test_mutation_guards import DRAWN_POST, _draw

SHAPE = BodyShape.from_height(180.0)
# mid-swing: the swinging thigh and shank cross the stance leg at an angle
CROSS = np.r_[25.0, 30.0, 12.0, 35.0, 5.0, -20.0, 20.0, -8.0, 5.0, -5.0]


def _post(d):
    post = DRAWN_POST.copy()
    post[2:] = CROSS if d > 0 else mirror_angles(CROSS[None])[0]
    return post


def _mirror(post):
    m = post.copy()
    m[2:] = mirror_angles(post[None, 2:])[0]
    return m


@pytest.mark.parametrize("d", [1, -1])
@pytest.mark.parametrize("step", [12, -12])
def test_the_edges_where_the_legs_cross_run_along_the_near_leg(d, step):
    """The near leg painted over the far one, lighter or darker: the posture's own depth
    order costs less than its mirror's, in both directions; the mirror's costs are the
    same two exchanged (same silhouette, same pixels); each cost is within its weight."""
    post = _post(d)
    o = _draw(post, SHAPE, d, shaded=True, step=step)
    own = crossing_costs(o.feats, post, SHAPE, d)
    assert own[2] > 10
    assert 0 <= own[0] <= own[2] and 0 <= own[1] <= own[2]
    assert crossing_log_ratio(own) < -0.5, own
    mir = crossing_costs(o.feats, _mirror(post), SHAPE, d)
    np.testing.assert_allclose(mir, own[[1, 0, 2]], rtol=1e-9)
    assert crossing_log_ratio(mir) == pytest.approx(-crossing_log_ratio(own))


def test_legs_with_no_edge_between_them_say_nothing():
    """One flat colour: no internal edge where the legs cross, no weight, a log-ratio of
    0; features without gradients give nothing either."""
    post = _post(1)
    flat = _draw(post, SHAPE, 1)
    c = crossing_costs(flat.feats, post, SHAPE, 1)
    assert c[2] < 1.0
    assert crossing_log_ratio(np.zeros(3)) == 0.0
    flat.feats.grad = None
    assert not crossing_costs(flat.feats, post, SHAPE, 1).any()


def test_the_cost_is_one_minus_the_alignment_with_each_axis():
    """A gradient field set by hand, normal to the near thigh's axis everywhere and of
    magnitude 0.1 (weight 0.4): the near thigh's overlaps cost nothing for the near
    leg and ``w (1 - |n_far . n_near|)`` per pixel for the far leg."""
    from mocap_bench.body import SEGMENT_NAMES, cone_ends, forward_keypoints, near_side
    from mocap_bench.vision.pef import to_working

    post = _post(1)
    o = _draw(post, SHAPE, 1)
    f = o.feats
    kps = forward_keypoints(to_working(post[None], f), SHAPE.scaled(f.scale), 1)[0]
    near = near_side(1)
    far = "l" if near == "r" else "r"
    idx = [SEGMENT_NAMES.index(s) for s in (f"{near}_thigh", f"{far}_thigh", f"{far}_shank")]
    p0, p1 = cone_ends(kps, SHAPE.scaled(f.scale), 1, idx)
    ax = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    n = np.stack([-ax[:, 1], ax[:, 0]], 1)
    f.grad = np.zeros(f.sil.shape + (2,), np.float32)
    f.grad[...] = 0.1 * n[0]
    c = crossing_costs(f, post, SHAPE, 1)
    assert c[2] > 0
    # every overlap pixel has the near thigh's normal; a pixel under the near shank costs
    # the near leg 1 - |n_shank . n_thigh| too, so the near cost is at most the far one's
    far_costs = 1 - np.abs(n[1:] @ n[0])
    assert c[0] < c[1]
    assert c[1] <= c[2] * far_costs.max() + 1e-6
    assert c[1] >= c[2] * far_costs.min() - 1e-6
