"""Fast value tests for the core pieces, each against an independent computation
(issue 18: written for the mutation runs, `python scripts/mutation_report.py`)."""

import numpy as np

from mocap_bench.io.tables import (PostureTable, read_posture_csv, savgol_derivative,
                                   velocities, write_posture_csv)
from mocap_bench.tracking.condensation import ess, normalize, systematic_resample, weighted_mean
from mocap_bench.tracking.dynamics import DynamicsParams, predict_mean


def test_velocities_are_a_derivative_over_time_in_degrees_per_second():
    """A quadratic's derivative is exact for a quadratic Savitzky-Golay fit, inside and
    at both ends; a gap splits the runs; a two-frame run gets a plain difference."""
    fps = 30.0
    t = np.arange(40) / fps
    a = np.zeros((40, 10))
    a[:, 3] = 5.0 + 40.0 * t - 25.0 * t ** 2           # deg
    a[:, 7] = 10.0
    a[20:23, 7] = np.nan
    a[30:32, 5] = [1.0, 2.0]
    a[:30, 5] = np.nan
    a[32:, 5] = np.nan
    v = velocities(a, fps)
    assert np.allclose(v[:, 3], 40.0 - 50.0 * t, atol=1e-6)
    assert np.allclose(v[np.isfinite(a[:, 7]), 7], 0.0) and np.isnan(v[20:23, 7]).all()
    assert np.allclose(v[30:32, 5], 30.0)               # 1 deg per frame at 30 fps
    assert np.isnan(v[:30, 5]).all()
    y = np.arange(12.0) ** 2
    assert np.allclose(savgol_derivative(y, 5), 2 * np.arange(12.0))
    assert np.allclose(savgol_derivative(y, 7), 2 * np.arange(12.0))


def test_posture_csv_round_trip_keeps_values_and_gaps(tmp_path):
    n = 6
    ang = np.arange(n * 10, dtype=float).reshape(n, 10) / 7.0
    ang[2] = np.nan
    t = PostureTable(np.arange(n) + 3, np.arange(n) / 25.0, ["init", "tracking", "lost",
                     "tracking", "tracking", "gt"], np.c_[np.arange(n) * 2.0, np.ones(n)],
                     np.linspace(0, 50, n), ang, velocities(ang, 25.0))
    write_posture_csv(tmp_path / "p.csv", t)
    b = read_posture_csv(tmp_path / "p.csv")
    assert list(b.frame) == list(t.frame) and b.status == t.status
    assert np.allclose(b.time_s, t.time_s)
    assert np.allclose(b.angles, t.angles, equal_nan=True, atol=0.01)
    assert np.allclose(b.velocities, t.velocities, equal_nan=True, atol=0.01)
    assert np.allclose(b.xy, t.xy, atol=0.01) and abs(b.fps - 25.0) < 1e-6


def test_condensation_weights_resampling_and_mean():
    logw = np.log(np.array([0.1, 0.2, 0.3, 0.4])) + 7.0   # an offset changes nothing
    w = normalize(logw)
    assert np.allclose(w, [0.1, 0.2, 0.3, 0.4])
    assert abs(ess(logw) - 1.0 / np.sum(w ** 2)) < 1e-9
    assert abs(ess(np.zeros(8)) - 8.0) < 1e-9
    rng = np.random.default_rng(3)
    idx = systematic_resample(w, rng, 1000)
    counts = np.bincount(idx, minlength=4)
    assert np.all(np.abs(counts - 1000 * w) <= 1)      # systematic: within one of n w_i
    assert np.all(np.diff(idx) >= 0)
    assert len(systematic_resample(w, rng)) == 4
    p = np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 5.0], [3.0, 7.0]])
    assert np.allclose(weighted_mean(p, w), [w @ p[:, 0], w @ p[:, 1]])


def test_eq6_mean_is_the_deviation_decaying_by_g():
    p = DynamicsParams()
    u_prev, u_t = np.array([10.0, 0.0]), np.array([20.0, 5.0])
    q_prev = np.array([14.0, -2.0])
    m = predict_mean(q_prev, u_t, u_prev, p)
    assert np.allclose(m - u_t, p.g * (q_prev - u_prev))
    arm = p.for_limb(("l_shoulder", "l_elbow"))
    assert arm.g == p.g_arm and abs(arm.a + arm.b + arm.g - 1.0) < 1e-12
    assert p.for_limb(("l_hip", "l_knee", "l_ankle")) is p
    assert np.allclose(predict_mean(q_prev, u_t, u_prev, DynamicsParams(random_walk=True)), q_prev)


import json  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(scope="module")
def frame(tmp_path_factory, assets):
    """One rendered frame's features, the true posture and body (a short synthetic walk)."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.synth.truth import true_shape
    from mocap_bench.vision.pipeline import FramePipeline

    d = tmp_path_factory.mktemp("guards") / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", d,
               SynthSettings(seed=23, direction="right", max_frames=30))
    gt = read_posture_csv(d / "gt_posture.csv").posture
    o = [o for o in FramePipeline(d / "video.mp4").frames(0, 30) if o.feats is not None][-1]
    direction = json.loads((d / "meta.json").read_text())["direction"]
    return o, gt[o.index], true_shape(d), direction


def test_pef_prefers_the_true_pose_and_shifts_move_the_body(frame):
    """Each near limb's log-PEF is highest at the truth against the same limb moved
    12 deg at one joint; eq. 8's form -(a E_b + (1 - a) E_r) / s^2 with both errors in
    [0, 1]; a shift of the body scores as the posture moved by it."""
    from mocap_bench.body import near_side
    from mocap_bench.vision.pef import (PefParams, body_context, limb_context, limb_errors,
                                        log_pef)
    from mocap_bench.pose import ANGLE_IDX, LIMBS

    o, post, shape, d = frame
    near = near_side(d)
    for limb in (f"{near}_leg", f"{near}_arm"):
        ctx = limb_context(o.feats, post, shape, d, limb)
        P = [post.copy()]
        for name in LIMBS[limb]:
            for s in (-12.0, 12.0):
                q = post.copy()
                q[2 + ANGLE_IDX[name]] += s
                P.append(q)
        P = np.array(P)
        lp = log_pef(o.feats, ctx, P, shape, d)
        assert lp.shape == (len(P),) and np.argmax(lp) == 0, (limb, lp)
        eb, er = limb_errors(o.feats, ctx, P, shape, d)
        assert np.all((eb >= 0) & (eb <= 1) & (er >= 0) & (er <= 1))
        assert np.allclose(lp, -(ctx.a * eb + (1 - ctx.a) * er) / PefParams().s2)
        one = np.array([log_pef(o.feats, ctx, p[None], shape, d)[0] for p in P])
        assert np.allclose(lp, one, atol=1e-5)
    ctx = body_context(o.feats, d, PefParams())
    shifts = np.array([[0.0, 0.0], [6.0, 0.0], [-4.0, 3.0], [0.0, -5.0]])
    by_shift = log_pef(o.feats, ctx, post[None], shape, d, shifts=shifts)
    moved = np.tile(post, (len(shifts), 1))
    moved[:, :2] += shifts
    assert np.allclose(by_shift, log_pef(o.feats, ctx, moved, shape, d), atol=1e-4)
    assert np.argmax(by_shift) == 0


def test_silhouette_covers_the_walker_and_little_else(frame):
    """The foreground of a rendered frame against its background: the true body's
    keypoints fall inside it, and it is a small part of the frame."""
    from mocap_bench.body import forward_keypoints

    o, post, shape, d = frame
    sil = o.feats.sil
    kp = forward_keypoints(post[None], shape, d)[0]
    w = o.feats.to_crop(kp)
    inside = [sil[int(round(y)), int(round(x))] > 0 for x, y in w
              if 0 <= int(round(y)) < sil.shape[0] and 0 <= int(round(x)) < sil.shape[1]]
    assert len(inside) >= 15 and np.mean(inside) >= 0.8
    assert 0.05 < sil.mean() < 0.6


def test_track_writer_writes_what_it_was_given(tmp_path, assets):
    """A FrameResult stream made from a recorded walk (no video): posture.csv holds its
    angles and their derivative in deg/s, joints2d.csv its keypoints, posture_sd.csv each
    angle's particle spread and each limb's ESS, lost frames are blank, the feet's
    alternation gives alternating strikes, and summary.json one pass in its direction."""
    from mocap_bench.body import BodyShape, forward_keypoints
    from mocap_bench.io.tables import read_events_csv, read_joints_csv, read_sd_csv
    from mocap_bench.io.track_writer import TrackWriter
    from mocap_bench.motion.io import load_motion
    from mocap_bench.pose import LIMBS, ANGLE_IDX
    from mocap_bench.tracking.results import FrameResult, LimbState

    m = load_motion(assets / "deepmimic/humanoid3d_walk.txt")
    fps, n = 25.0, 75
    src = (np.arange(n) * m.fps / fps) % (len(m.angles) - 1)
    ang = np.stack([np.interp(src, np.arange(len(m.angles)), m.angles[:, j]) for j in range(10)], 1)
    shape = BodyShape.from_height(300.0)
    post = np.c_[200.0 - 4.0 * np.arange(n), np.full(n, 250.0), ang]   # walking left
    kps = forward_keypoints(post, shape, -1)
    rng = np.random.default_rng(0)
    spread = {"l_arm": 1.0, "r_arm": 2.0, "l_leg": 3.0, "r_leg": 4.0}
    w = TrackWriter(tmp_path / "t", fps)
    lost = {72, 73}
    for i in range(n):
        if i in lost:
            w.add(FrameResult.unknown(i, i / fps))
            continue
        limbs = {}
        for limb, names in LIMBS.items():
            cols = [ANGLE_IDX[x] for x in names]
            p = ang[i, cols] + spread[limb] * rng.standard_normal((400, len(cols)))
            limbs[limb] = LimbState(limb, names, p, np.zeros(400), 400.0, p.mean(0))
        w.add(FrameResult(i, i / fps, "tracking", post[i], 10.0, kps[i], limbs=limbs,
                          direction=-1))
    s = w.close({"body_height_px": 300.0, "fps": fps, "direction": -1})
    t = read_posture_csv(tmp_path / "t" / "posture.csv")
    ok = np.array([i not in lost for i in range(n)])
    assert np.allclose(t.angles[ok], ang[ok], atol=0.01) and np.isnan(t.angles[~ok]).all()
    assert t.status[72] == "lost" and t.status[0] == "tracking"
    inner = np.r_[5:68]                  # away from the gap and the ends
    fd = np.gradient(ang, 1.0 / fps, axis=0)
    scale = np.nanmedian(np.abs(fd[inner]))
    assert scale > 20.0                                      # a real motion, not zeros
    # (a 5-frame smoothed slope against a 3-frame one: close, not equal)
    assert np.nanmedian(np.abs(t.velocities[inner] - fd[inner])) < 0.1 * scale
    jf, jk = read_joints_csv(tmp_path / "t" / "joints2d.csv")
    assert np.allclose(jk[ok], kps[ok], atol=0.01) and np.isnan(jk[~ok]).all()
    sf, sd, es = read_sd_csv(tmp_path / "t" / "posture_sd.csv")
    for limb, v in spread.items():
        cols = [ANGLE_IDX[x] for x in LIMBS[limb]]
        assert abs(np.nanmedian(sd[ok][:, cols]) - v) < 0.15 * v, limb
    assert np.allclose(es[ok], 400.0) and np.isnan(es[~ok]).all()
    ev = [e for e in read_events_csv(tmp_path / "t" / "gait_events.csv") if e.event == "foot_strike"]
    assert len(ev) >= 4 and all(a.side != b.side for a, b in zip(ev, ev[1:]) if b.frame - a.frame < 25)
    assert s["passes"][0] == {"first": 0, "last": 71, "direction": -1} and s["direction"] == -1
    assert s["gait"]["cadence_spm"] > 60


def test_texture_correlation_is_the_local_normalized_cross_correlation():
    """Against the window formula computed directly, colour and grey inputs alike: a
    shadow (the background dimmed) correlates ~1 with it, a new texture does not."""
    import cv2

    from mocap_bench.vision.silhouette import texture_correlation

    rng = np.random.default_rng(5)
    bg = rng.integers(40, 200, (40, 60, 3)).astype(np.uint8)
    frame = bg.copy()
    frame[:, :30] = (0.6 * bg[:, :30]).astype(np.uint8)              # a shadow
    frame[:, 30:] = rng.integers(40, 200, (40, 30, 3)).astype(np.uint8)  # something else
    ncc, sd = texture_correlation(frame, bg, 7)
    f = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(float)
    b = cv2.cvtColor(bg, cv2.COLOR_BGR2GRAY).astype(float)
    for y, x in ((10, 10), (20, 15), (30, 45), (12, 50)):
        wf, wb = f[y - 3:y + 4, x - 3:x + 4], b[y - 3:y + 4, x - 3:x + 4]
        cov = np.mean((wf - wf.mean()) * (wb - wb.mean()))
        assert abs(ncc[y, x] - cov / np.sqrt(wf.var() * wb.var())) < 1e-3
        assert abs(sd[y, x] - wb.std()) < 1e-2
    assert np.median(ncc[5:-5, 5:25]) > 0.95 and np.median(ncc[5:-5, 35:-5]) < 0.3
    g_ncc, g_sd = texture_correlation(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY),
                                      cv2.cvtColor(bg, cv2.COLOR_BGR2GRAY), 7)
    assert np.allclose(g_ncc, ncc, atol=1e-4) and np.allclose(g_sd, sd, atol=1e-4)


@pytest.mark.parametrize("conditional", ["phase", "binned"])
def test_eq7_children_follow_the_motion_constraint(assets, conditional):
    """With q = 0 every knee is drawn from the constraint given its (new) hip: its mean
    is the learned regression on the hip, its spread the residual (phase) or the bin's
    std (binned) -- per particle, not one draw for all."""
    from mocap_bench.motion.model import PAIRS, MotionModel
    from mocap_bench.pose import ANGLE_IDX
    from mocap_bench.tracking.dynamics import propagate

    m = MotionModel.load(assets / "model_default.npz")
    p = DynamicsParams(q=0.0, conditional=conditional)
    names = ("l_hip", "l_knee", "l_ankle")
    phase = 30.0
    u, _ = m.at_phase(np.array(phase))
    start = np.tile(u[[ANGLE_IDX[x] for x in names]], (4000, 1))
    out = propagate(start, names, m, phase, phase - 1.0, p, np.random.default_rng(1),
                    intervals=np.tile([[-180.0, 180.0]], (10, 1)))
    hip, knee = out[:, 0], out[:, 1]
    k = PAIRS.index(("hip", "knee"))
    if conditional == "phase":
        beta, res = m.phase_regression(k, 0, phase)
        mu = u[ANGLE_IDX["l_knee"]] + beta * (hip - u[ANGLE_IDX["l_hip"]])
        sd = max(float(res), 1.0)
    else:
        mu, sd_ = m.conditionals["hip->knee"](hip)
        sd = float(np.mean(np.maximum(sd_, 1.0)))
    resid = knee - mu
    assert abs(resid.mean()) < 0.1 * sd + 0.05
    assert abs(resid.std() / sd - 1.0) < 0.1


def test_velocities_runs_columns_windows_and_bad_timestamps():
    """The pieces of velocities() each against a direct computation: integer angles are
    angles; a column with no value leaves the next columns alone; a one-frame run
    before a longer run leaves that run alone; a run of exactly ``window`` frames gets
    the Savitzky-Golay slope (a quadratic's exact derivative), a shorter one central
    differences; another window is that window's Savitzky-Golay (scipy's, on a cubic);
    a stretch whose timestamps do not increase has no velocity."""
    from scipy.signal import savgol_filter

    t = np.arange(12) / 8.0                # binary fractions: sums of equal times are 0
    q = 3.0 * t ** 2                       # exact derivative 6 t (a quadratic: SG exact)
    a = np.full((12, 10), np.nan)
    a[:, 1] = q
    a[0, 2], a[2:12, 2] = 5.0, q[2:12]     # a lone frame, a gap, then a run of 10
    a[3:8, 3] = q[3:8]                     # a run of exactly 5 frames
    a[3:6, 4] = q[3:6]                     # a run of 3: central differences
    a[:, 5] = t ** 3                       # a cubic: the window shows
    v = velocities(a, 8.0)
    assert np.isnan(v[:, 0]).all()
    np.testing.assert_allclose(v[:, 1], 6 * t, atol=1e-9)
    assert np.isnan(v[0, 2]) and np.isnan(v[1, 2])
    np.testing.assert_allclose(v[2:, 2], 6 * t[2:], atol=1e-9)
    np.testing.assert_allclose(v[3:8, 3], 6 * t[3:8], atol=1e-9)
    np.testing.assert_allclose(v[3:6, 4], np.gradient(q[3:6]) * 8.0, atol=1e-9)
    vi = velocities(np.tile(np.arange(0, 60, 5)[:, None], (1, 10)), 10.0)  # int degrees
    assert vi.dtype == float and np.allclose(vi, 50.0)
    for w in (5, 7):
        np.testing.assert_allclose(velocities(a, 8.0, window=w)[:, 5],
                                   savgol_filter(t ** 3, w, 2, deriv=1, delta=1 / 8.0),
                                   atol=1e-9)
    w7 = velocities(a, 8.0, window=7)
    np.testing.assert_allclose(w7[3:8, 3], np.gradient(q[3:8]) * 8.0, atol=1e-9)
    # timestamps: a stretch where the clock stands still has no velocity (not inf, not
    # the per-frame slope), the rest is over the times
    ts = t.copy()
    ts[6:] = ts[5]                          # frozen from frame 5 on
    vt = velocities(a, 8.0, time_s=ts)
    assert np.isnan(vt[7:, 1]).all() and np.isfinite(vt[:3, 1]).all()
    np.testing.assert_allclose(vt[:3, 1], 6 * t[:3], atol=1e-9)
