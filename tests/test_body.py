import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mocap_bench.body import (BodyShape, SEGMENT_NAMES, depth_order, foot_sole, forward_keypoints,
                              keypoints_to_posture, project)
from mocap_bench.pose import KP, angle_limits

LIM = angle_limits()


def postures(n):
    unit = arrays(np.float64, (n, 12), elements=st.floats(0, 1, allow_nan=False))
    return unit.map(lambda u: np.hstack([u[:, :2] * 400, LIM[:, 0] + u[:, 2:] * (LIM[:, 1] - LIM[:, 0])]))


@settings(max_examples=60, deadline=None)
@given(postures(8), st.sampled_from([1, -1]), st.floats(40, 2000))
def test_forward_inverse_round_trip(p, direction, height):
    shape = BodyShape.from_height(height)
    k = forward_keypoints(p, shape, direction)
    back = keypoints_to_posture(k, direction)
    assert np.allclose(back, p, atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(postures(4), st.sampled_from([1, -1]))
def test_segment_lengths_are_rigid(p, direction):
    shape = BodyShape.from_height(170.0)
    k = forward_keypoints(p, shape, direction)
    d = lambda a, b: np.linalg.norm(k[:, KP[a]] - k[:, KP[b]], axis=1)
    assert np.allclose(d("l_hip", "l_knee"), shape.thigh)
    assert np.allclose(d("r_knee", "r_ankle"), shape.shank)
    assert np.allclose(d("l_ankle", "l_toe"), shape.foot)
    assert np.allclose(d("r_elbow", "r_wrist"), shape.forearm)


def test_conventions_of_design_section_2():
    shape = BodyShape.from_height(100.0)
    p = np.zeros((1, 12))
    p[0, 2 + 2] = 30.0   # l_hip flexed 30 deg
    for direction in (1, -1):
        k = forward_keypoints(p, shape, direction)[0]
        knee = k[KP["l_knee"]] - k[KP["l_hip"]]
        assert np.sign(knee[0]) == direction       # knee ahead in the walking direction
        assert knee[1] > 0                          # below the hip (y down)
        # the clinical neutral ankle (DESIGN.md §2): the sole level, the toe tip on it,
        # the ankle joint 0.039 H above it, the heel 0.042 H behind the ankle
        toe = k[KP["r_toe"]] - k[KP["r_ankle"]]
        assert np.isclose(toe[1], 0.039 * shape.height) and np.sign(toe[0]) == direction
        assert np.isclose(abs(toe[0]), 0.110 * shape.height)
        heel, tip = foot_sole(k[None], shape, direction, "r")
        assert np.isclose(heel[0, 1], tip[0, 1])
        assert np.isclose(direction * (k[KP["r_ankle"]][0] - heel[0, 0]), 0.042 * shape.height)
        # pelvis height = thigh + shank + ankle height: the sole 0.530 H below it
        assert np.isclose(tip[0, 1] - k[KP["pelvis"]][1], 0.530 * shape.height)
        assert k[KP["head"]][1] < k[KP["neck"]][1] < k[KP["pelvis"]][1]
    # knee flexion puts the shank behind the thigh line
    p2 = np.zeros((1, 12))
    p2[0, 2 + 8] = 40.0  # r_knee
    k = forward_keypoints(p2, shape, 1)[0]
    assert (k[KP["r_ankle"]] - k[KP["r_knee"]])[0] < 0


def test_anthropometric_proportions():
    s = BodyShape.from_height(1.0)
    top = s.trunk + s.neck + 2 * s.head_radius + s.hip_height
    assert abs(top - 1.0) < 1e-9  # sole to crown is the body height (Winter 2009)
    assert abs(s.thigh - 0.245) < 1e-9 and abs(s.upper_arm - 0.186) < 1e-9


def test_projection_quads_and_depth_order():
    shape = BodyShape.from_height(150.0)
    p = np.array([[100, 100, 10, 20, 15, 30, 0, -10, 5, -5, 10, 5.0]])
    pr = project(p, shape, 1)
    assert pr.quads.shape == (1, len(SEGMENT_NAMES), 4, 2)
    i = SEGMENT_NAMES.index("l_thigh")
    w0 = np.linalg.norm(pr.quads[0, i, 0] - pr.quads[0, i, 3])
    assert np.isclose(w0, 2 * shape.radii["thigh"][0])
    order = depth_order(1)
    assert order.index("l_thigh") < order.index("trunk") < order.index("r_thigh")
    assert depth_order(-1).index("r_upper_arm") < depth_order(-1).index("trunk")
    assert set(order) == set(SEGMENT_NAMES) | {"head"}


def test_body_shape_scales_each_segment_and_every_radius():
    """``scales`` multiplies the named segment's length (``thigh``) or its radii
    (``thigh_r``) and nothing else; ``width`` every radius; ``scaled`` every length and
    both ends of every radius."""
    base = BodyShape.from_height(200.0)
    b = BodyShape.from_height(200.0, scales={"thigh": 1.1, "shank_r": 1.2}, width=1.3)
    assert np.isclose(b.thigh, 1.1 * base.thigh) and np.isclose(b.shank, base.shank)
    assert np.isclose(b.thigh, 1.1 * 0.245 * 200.0)
    for k, (r0, r1) in base.radii.items():
        f = 1.3 * (1.2 if k == "shank" else 1.0)
        assert np.allclose(b.radii[k], (f * r0, f * r1)), k
    assert np.allclose(base.radii["shank"], (0.036 * 200.0, 0.024 * 200.0))
    s = base.scaled(0.5)
    assert s.height == 100.0 and np.isclose(s.thigh, 0.5 * base.thigh)
    for k, (r0, r1) in base.radii.items():
        assert np.allclose(s.radii[k], (0.5 * r0, 0.5 * r1)), k


def test_body_shape_refuses_a_height_that_is_no_height():
    import pytest

    for h in (0.0, -3.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=f"body height must be positive, got {h}"):
            BodyShape.from_height(h)


def test_projection_holds_its_ends_and_radii_at_any_size():
    """Projection's ``ends`` are the cones' own centres (cone_ends), ``radii`` each
    segment's (proximal, distal) radius, every quad as wide as them; a body a few pixels
    tall (cones under a pixel long) projects as the same body scaled down."""
    from mocap_bench.body import SEGMENTS, cone_ends

    p = np.array([[100.0, 80.0, 20, 30, 15, 10, 5, -10, 15, -20, 30, -8]])
    big = BodyShape.from_height(300.0)
    pr = project(p, big, 1)
    p0, p1 = cone_ends(forward_keypoints(p, big, 1), big, 1)
    assert pr.ends.shape == (1, len(SEGMENTS), 2, 2)
    assert np.allclose(pr.ends[:, :, 0], p0) and np.allclose(pr.ends[:, :, 1], p1)
    assert np.allclose(pr.radii, [big.radii[r] for *_, r in SEGMENTS])
    width0 = np.linalg.norm(pr.quads[0, :, 0] - pr.quads[0, :, 3], axis=-1)
    assert np.allclose(width0, 2 * pr.radii[:, 0])
    tiny = project(p * np.r_[0.01, 0.01, np.ones(10)], big.scaled(0.01), 1)
    assert np.allclose(tiny.quads, 0.01 * pr.quads, atol=1e-9)


def test_one_frames_keypoints_are_one_posture():
    p = np.array([[100.0, 80.0, 20, 30, 15, 10, 5, -10, 15, -20, 30, -8]])
    k = forward_keypoints(p, BodyShape.from_height(300.0), -1)
    assert np.allclose(keypoints_to_posture(k[0], -1), keypoints_to_posture(k, -1))
    assert np.allclose(keypoints_to_posture(k[0], -1)[0], p[0])


def test_integer_postures_and_keypoints_give_the_floats_answers():
    """Whole-number input (a posture typed by hand, keypoints from a labelling tool in
    whole pixels) is read as floats: the same answers as its float copy."""
    from mocap_bench.body import segment_angles

    shape = BodyShape.from_height(300.0)
    p = np.array([[100, 80, 20, 30, 15, 10, 5, -10, 15, -20, 30, -8]])
    assert np.allclose(forward_keypoints(p, shape, 1), forward_keypoints(p.astype(float), shape, 1))
    assert np.allclose(segment_angles(p), segment_angles(p.astype(float)))
    k = np.round(forward_keypoints(p, shape, 1)).astype(int)
    assert np.allclose(keypoints_to_posture(k, 1), keypoints_to_posture(k.astype(float), 1))
    for side in "lr":
        a, b = foot_sole(k, shape, 1, side), foot_sole(k.astype(float), shape, 1, side)
        assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1])


@settings(max_examples=30, deadline=None)
@given(postures(4), st.sampled_from([1, -1]), st.floats(0.005, 0.06), st.floats(60, 900),
       st.floats(40, 400))
def test_the_trackers_lens_is_the_renderers_camera(p, direction, delta, cx, cy):
    """pinhole.project_keypoints (the tracker's body through a lens) draws the keypoints
    where synth/perspective.py's pinhole camera does for the same camera: her hips
    ``SIDE_OFFSET["leg"]`` H and shoulders ``["arm"]`` H out at ``Z = d_hip / delta``;
    head, neck and pelvis stay; the near side is drawn larger, and ``delta = 0`` or an
    arm share of 0 leaves the one-plane body (or its arms) as they were."""
    from mocap_bench.pinhole import SIDE_OFFSET, project_keypoints, side_scale
    from mocap_bench.synth.perspective import WALKER_HEIGHT_M, Camera
    from mocap_bench.synth.perspective import project as camera_project

    kps = forward_keypoints(p, BodyShape.from_height(170.0), direction)
    Z = SIDE_OFFSET["leg"] * WALKER_HEIGHT_M / delta
    cam = Camera(1000.0, cx, cy, Z, 1.0, 60.0)
    ours = project_keypoints(kps, delta, direction, (cx, cy))
    assert np.allclose(ours, camera_project(kps, cam, direction), atol=1e-9)
    mid = [KP["head"], KP["neck"], KP["pelvis"]]
    assert np.array_equal(ours[:, mid], kps[:, mid])
    assert side_scale(delta, True, "leg") > 1.0 > side_scale(delta, False, "leg")
    assert side_scale(delta, True, "arm") > side_scale(delta, True, "leg")
    assert np.array_equal(project_keypoints(kps, 0.0, direction, (cx, cy)), kps)
    arms = [KP[f"{s}_{j}"] for s in "lr" for j in ("shoulder", "elbow", "wrist")]
    flat = project_keypoints(kps, delta, direction, (cx, cy), arm_share=0.0)
    assert np.array_equal(flat[:, arms], kps[:, arms])
    assert np.allclose(np.delete(flat, arms, 1), np.delete(ours, arms, 1))


def test_sole_frame_of_a_zero_length_foot_points_down_and_lean_moves_the_upper_body():
    """sole_frame: a zero ankle -> toe vector is the straight-down direction turned by the
    tilt (as atan2(0, 0) = 0), in a batch with ordinary feet; apply_lean with one lean
    and with a lean per frame moves the same keypoints by the same offsets."""
    from mocap_bench.body import (FOOT_TILT_DEG, KP, BodyShape, apply_lean,
                                  forward_keypoints, lean_shift, sole_frame)

    ankle = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    toe = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 2.0]])   # zero, zero, forward
    u, up = sole_frame(ankle, toe, 1)
    t = np.radians(FOOT_TILT_DEG)
    down = np.array([np.sin(t), np.cos(t)])   # (0, 1) turned by the tilt, direction +1
    assert np.allclose(u[0], down) and np.allclose(u[1], down)
    assert np.allclose(u[2], [np.cos(t), -np.sin(t)])
    assert np.allclose(np.hypot(up[..., 0], up[..., 1]), 1.0)
    shape = BodyShape.from_height(170.0)
    k = forward_keypoints(np.zeros((2, 12)), shape, 1)
    one = apply_lean(k, shape, 8.0, 1)
    per = apply_lean(k, shape, np.array([8.0, 8.0]), 1)
    assert np.array_equal(one, per)
    sh, nk, hd = lean_shift(shape, 8.0, 1)
    assert np.allclose(one[:, KP["neck"]] - k[:, KP["neck"]], nk)
    assert np.allclose(one[:, KP["head"]] - k[:, KP["head"]], hd)
    assert np.allclose(one[:, KP["l_wrist"]] - k[:, KP["l_wrist"]], sh)
    assert np.array_equal(one[:, KP["l_knee"]], k[:, KP["l_knee"]])
