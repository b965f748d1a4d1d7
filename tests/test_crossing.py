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


def test_the_weight_counts_the_padded_overlaps_inside_the_eroded_silhouette():
    """The weight, recomputed here: every near-far pair of leg segments' overlap, each
    cone 2 px wider at both ends, inside the silhouette eroded by a 5x5 square and off
    the trunk and arms, times min(4 |g|, 1) -- 0.4 per pixel for a gradient of 0.1, 1
    for 0.5 (the cap) -- on the whole silhouette and on one cut to a small box through
    the overlaps (its edges cross them on every side, so the erosion's reach shows).
    Without gradients: three zeros."""
    from dataclasses import replace

    import cv2

    from mocap_bench.body import forward_keypoints, near_side
    from mocap_bench.vision.pef import LIMB_SEGMENTS, _raster, to_working

    post = _post(1)
    f = _draw(post, SHAPE, 1).feats
    sw = SHAPE.scaled(f.scale)
    wide = replace(sw, radii={k: (a + 2.0, b + 2.0) for k, (a, b) in sw.radii.items()})
    kps = forward_keypoints(to_working(post[None], f), sw, 1)[0]
    near = near_side(1)
    far = "l" if near == "r" else "r"
    legs = [f"{near}_thigh", f"{near}_shank", f"{far}_thigh", f"{far}_shank"]
    cover = ["trunk", *LIMB_SEGMENTS["l_arm"], *LIMB_SEGMENTS["r_arm"]]
    bits = _raster(f.shape, kps, wide, 1, legs + cover, bits=True)
    ys, xs = np.nonzero((bits & 0b0011 > 0) & (bits & 0b1100 > 0))
    xm, ym = int(np.median(xs)), int(np.median(ys))
    box = np.zeros_like(f.sil)
    box[ym - 4:ym + 4, xm - 4:xm + 4] = f.sil[ym - 4:ym + 4, xm - 4:xm + 4]
    for sil in (f.sil.copy(), box):
        f.sil = sil
        inner = cv2.erode((sil > 0.5).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        inner &= (bits >> 4) == 0
        n = sum(int(np.sum(inner & ((bits >> i) & 1 > 0) & ((bits >> j) & 1 > 0)))
                for i in (0, 1) for j in (2, 3))
        assert n > 3
        for mag, w in ((0.1, 0.4), (0.5, 1.0)):
            f.grad = np.zeros(f.sil.shape + (2,), np.float32)
            f.grad[..., 0] = mag
            assert crossing_costs(f, post, SHAPE, 1)[2] == pytest.approx(w * n, rel=1e-5)
    f.grad = None
    c = crossing_costs(f, post, SHAPE, 1)
    assert c.shape == (3,) and not c.any()


def test_the_log_ratio_needs_weight_and_both_costs():
    assert crossing_log_ratio(np.array([0.2, 0.4, 0.5])) == pytest.approx(np.log(0.5))
    assert crossing_log_ratio(np.array([0.5, 2.0, 3.0])) == pytest.approx(np.log(0.25))
    assert crossing_log_ratio(np.array([4.0, 0.5, 5.0])) == pytest.approx(np.log(8.0))
    for costs in ([0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]):
        assert crossing_log_ratio(np.array(costs)) == 0.0
