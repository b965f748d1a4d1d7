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
    # collapsed weights (a particle set far off the image: log-weights all near -800)
    # normalize by their largest, not to zeros over zero
    assert np.allclose(normalize(np.log([0.25, 0.75]) - 800.0), [0.25, 0.75])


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
    # the arm's own q, also where its g is the legs' (nothing else to change)
    same_g = DynamicsParams(g_arm=p.g, q_arm=0.5, q_near_arm=0.3)
    assert same_g.for_limb(("l_shoulder", "l_elbow")).q == 0.5
    assert same_g.for_limb(("r_shoulder", "r_elbow"), near=True).q == 0.3


def test_eq6_per_frame_keeps_its_time_constants_at_any_frame_rate():
    """At k frames per 1/25 s: k steps of the per-frame eq. 6 decay a deviation as one
    step of the 25 fps parameters does, a random walk of k steps spreads as one does,
    eq. 7 takes the same share from the constraint per 1/25 s, and a + b + g = 1; at k = 1
    the parameters themselves."""
    p = DynamicsParams(q_arm=0.7, q_near_arm=0.9)
    assert p.per_frame(1) is p
    for k in (2, 5):
        f = p.per_frame(k)
        assert np.isclose(f.g ** k, p.g) and np.isclose(f.g_arm ** k, p.g_arm)
        assert abs(f.a + f.b + f.g - 1.0) < 1e-12 and f.a == p.a
        assert np.isclose(k * f.l ** 2, p.l ** 2) and np.isclose(k * f.min_std ** 2, p.min_std ** 2)
        for a, b in ((f.q, p.q), (f.q_arm, p.q_arm), (f.q_near_arm, p.q_near_arm)):
            assert np.isclose(1.0 - a ** k, 1.0 - b)
        arm = f.for_limb(("l_shoulder", "l_elbow"))
        assert np.isclose(arm.g, f.g_arm) and abs(arm.a + arm.b + arm.g - 1.0) < 1e-12
        # the eq. 6 mean after k frames: the deviation decayed by the 25 fps g
        u_prev, u_t = np.array([10.0, 0.0]), np.array([20.0, 5.0])
        q = np.array([14.0, -2.0])
        for _ in range(k):
            q = predict_mean(q, u_t, u_t if _ else u_prev, f)
        assert np.allclose(q - u_t, p.g * (np.array([14.0, -2.0]) - u_prev))


import json  # noqa: E402

import pytest  # noqa: E402
from conftest import load_script, rrd_rows  # noqa: E402


def _rendered_walk(request, assets):
    """A short synthetic walk (seed 23, 30 frames), rendered once and kept in pytest's
    cache: the renderer is not under test here, and a mutation run would otherwise
    render it again for every mutant (seconds each).  The cache key is the whole
    package's source and the motion clip (the renderer reads motion/, io/, body.py...),
    so any change renders it again."""
    import hashlib
    from pathlib import Path

    from mocap_bench.synth.sequence import SynthSettings, synthesize

    pkg = Path(__file__).resolve().parents[1] / "mocap_bench"
    h = hashlib.sha1()
    for f in sorted(pkg.rglob("*.py")) + [assets / "deepmimic/0walk_forward.txt"]:
        h.update(f.read_bytes())
    d = Path(request.config.cache.mkdir(f"guards-walk-{h.hexdigest()[:12]}")) / "seq"
    if not (d / "meta.json").is_file():
        synthesize(assets / "deepmimic/0walk_forward.txt", d,
                   SynthSettings(seed=23, direction="right", max_frames=30))
    return d


@pytest.fixture(scope="module")
def frame(request, assets):
    """One rendered frame's features, the true posture and body (a short synthetic walk)."""
    from mocap_bench.synth.truth import true_shape
    from mocap_bench.vision.pipeline import FramePipeline

    d = _rendered_walk(request, assets)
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



def _walk_angles(assets, fps: float, n: int) -> np.ndarray:
    """(n, 10) angles of the DeepMimic walk resampled to ``fps`` (looped): a recorded
    walk to feed the writers without a video."""
    from mocap_bench.motion.io import load_motion

    m = load_motion(assets / "deepmimic/humanoid3d_walk.txt")
    src = (np.arange(n) * m.fps / fps) % (len(m.angles) - 1)
    return np.stack([np.interp(src, np.arange(len(m.angles)), m.angles[:, j]) for j in range(10)], 1)


def _left_walk(assets, fps: float, n: int, x0: float) -> tuple[np.ndarray, ...]:
    """That walk's angles, postures and keypoints for a 300-px body walking left from
    ``x0`` at 4 px a frame."""
    from mocap_bench.body import BodyShape, forward_keypoints

    ang = _walk_angles(assets, fps, n)
    post = np.c_[x0 - 4.0 * np.arange(n), np.full(n, 250.0), ang]
    return ang, post, forward_keypoints(post, BodyShape.from_height(300.0), -1)

def test_track_writer_writes_what_it_was_given(tmp_path, assets):
    """A FrameResult stream made from a recorded walk (no video): posture.csv holds its
    angles and their derivative in deg/s, joints2d.csv its keypoints, posture_sd.csv each
    angle's particle spread and each limb's ESS, lost frames are blank, the feet's
    alternation gives alternating strikes, and summary.json one pass in its direction."""
    from mocap_bench.io.tables import read_events_csv, read_joints_csv, read_sd_csv
    from mocap_bench.io.track_writer import TrackWriter
    from mocap_bench.pose import LIMBS, ANGLE_IDX
    from mocap_bench.tracking.results import FrameResult, LimbState

    fps, n = 25.0, 75
    ang, post, kps = _left_walk(assets, fps, n, 200.0)
    rng = np.random.default_rng(0)
    spread = {"l_arm": 1.0, "r_arm": 2.0, "l_leg": 3.0, "r_leg": 4.0}
    out = tmp_path / "new" / "deeper" / "t"   # the folders are made as needed
    w = TrackWriter(out, fps)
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
    t = read_posture_csv(out / "posture.csv")
    ok = np.array([i not in lost for i in range(n)])
    assert np.allclose(t.angles[ok], ang[ok], atol=0.01) and np.isnan(t.angles[~ok]).all()
    assert t.status[72] == "lost" and t.status[0] == "tracking"
    inner = np.r_[5:68]                  # away from the gap and the ends
    fd = np.gradient(ang, 1.0 / fps, axis=0)
    scale = np.nanmedian(np.abs(fd[inner]))
    assert scale > 20.0                                      # a real motion, not zeros
    # (a 5-frame smoothed slope against a 3-frame one: close, not equal)
    assert np.nanmedian(np.abs(t.velocities[inner] - fd[inner])) < 0.1 * scale
    jf, jk = read_joints_csv(out / "joints2d.csv")
    assert np.allclose(jk[ok], kps[ok], atol=0.01) and np.isnan(jk[~ok]).all()
    sf, sd, es = read_sd_csv(out / "posture_sd.csv")
    for limb, v in spread.items():
        cols = [ANGLE_IDX[x] for x in LIMBS[limb]]
        assert abs(np.nanmedian(sd[ok][:, cols]) - v) < 0.15 * v, limb
    assert np.allclose(es[ok], 400.0) and np.isnan(es[~ok]).all()
    ev = [e for e in read_events_csv(out / "gait_events.csv") if e.event == "foot_strike"]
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
    for arr in (ncc, sd, g_ncc, g_sd):
        assert arr.dtype == np.float32               # "both float32", colour or grey
    # high-passed: both images less their Gaussian blur (sigma 1.5), the same formula
    hn, hsd = texture_correlation(frame, bg, 7, 1.5)
    fh = f - cv2.GaussianBlur(f.astype(np.float32), (0, 0), 1.5)
    bh = b - cv2.GaussianBlur(b.astype(np.float32), (0, 0), 1.5)
    for y, x in ((10, 10), (20, 15), (30, 45)):
        wf, wb = fh[y - 3:y + 4, x - 3:x + 4], bh[y - 3:y + 4, x - 3:x + 4]
        cov = np.mean((wf - wf.mean()) * (wb - wb.mean()))
        assert abs(hn[y, x] - cov / np.sqrt(wf.var() * wb.var())) < 1e-3
    assert np.allclose(hsd, sd, atol=1e-4)        # the spread stays the plain background's
    flat = np.full((20, 20, 3), 90, np.uint8)
    assert np.all(texture_correlation(flat, flat, 7)[1] == 0.0)    # no spread: 0, not a floor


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
    # a high-speed camera's clock (1000 frames/s, 1 ms apart) is a moving clock: the
    # standing-clock bound is a millionth of a frame interval, which shrinks with fps
    th = np.arange(12) / 1000.0
    vh = velocities(np.tile((3.0 * th ** 2)[:, None], (1, 10)), 1000.0, time_s=th)
    np.testing.assert_allclose(vh[:, 0], 6 * th, atol=1e-9)


def test_exposure_gain_and_compensation_against_the_median_ratio():
    """A scene made brighter by a known factor: the gain is the median grey-level ratio
    over the every-4th-pixel grid (dark background pixels and a walker left out), and
    compensation divides it back out -- only beyond the tolerance."""
    from mocap_bench.vision.silhouette import compensate_exposure, exposure_gain

    rng = np.random.default_rng(11)
    bg = rng.integers(30, 150, (64, 80, 3)).astype(np.uint8)
    bg[:8] = 3                                    # dark rows: no ratio is read there
    frame = np.clip(bg.astype(np.float32) * 1.25, 0, 255).astype(np.uint8)
    frame[:8] = 200                               # would pull the ratio up if read
    frame[20:40, 30:40] = 5                       # a dark walker: a minority of the grid
    g = exposure_gain(frame, bg)
    f = frame[::4, ::4].astype(np.float32).sum(-1).ravel()
    b = bg[::4, ::4].astype(np.float32).sum(-1).ravel()
    ok = b > 48.0
    assert abs(g - np.median(f[ok] / b[ok])) < 1e-6 and abs(g - 1.25) < 0.01
    assert abs(exposure_gain(frame, bg, step=1) - 1.25) < 0.01   # the grid's step is used
    # grey frames: the same ratio
    assert abs(exposure_gain(frame[..., 1], bg[..., 1]) - 1.25) < 0.02
    # too few bright background pixels to say: no gain
    assert exposure_gain(frame, np.full_like(bg, 10)) == 1.0
    back = compensate_exposure(frame, bg)
    assert back.dtype == np.uint8 and back.shape == frame.shape
    sel = np.s_[8:20]
    assert np.abs(back[sel].astype(int) - bg[sel].astype(int)).max() <= 2
    assert np.array_equal(back[20:40, 30:40], np.full((20, 10, 3), 4))   # 5 / 1.25
    # within the tolerance: the frame itself, untouched
    near = np.clip(bg.astype(np.float32) * 1.02, 0, 255).astype(np.uint8)
    assert compensate_exposure(near, bg) is near
    assert compensate_exposure(near, bg, tol=0.01) is not near
    assert compensate_exposure(np.zeros_like(bg), bg) is not None   # gain 0: left as is


def test_discs_and_the_texture_correlations_own_properties():
    """``_disc(r)``: a (2r+1)-square disc, mirror-symmetric.  ``texture_correlation``: the same
    after the images are transposed (every filter is isotropic), 1 where the frame is a
    darkened copy of a faint floor (a shadow: cov / sqrt(var f var b) of a scaled copy,
    however small the variances), the background's local spread exactly that of a box
    window, and a high-pass of any sigma changes it."""
    import cv2

    from mocap_bench.vision.silhouette import _disc, texture_correlation

    for r in (1, 2, 3, 5):
        d = _disc(r)
        assert d.shape == (2 * r + 1, 2 * r + 1)   # (OpenCV's ellipse is not its transpose)
        assert np.array_equal(d, d[::-1]) and np.array_equal(d, d[:, ::-1])
        assert d[r].all() and d[:, r].all()
        assert d[0, 0] == 0 or r == 1   # an ellipse, not the square
    rng = np.random.default_rng(4)
    bg = (100.0 + 6.0 * rng.standard_normal((40, 56))).astype(np.float32)
    bg = cv2.GaussianBlur(bg, (0, 0), 1.0)
    fr = (0.8 * bg + 5.0 * rng.standard_normal(bg.shape)).astype(np.float32)
    for hp in (0.0, 1.5):
        n1, s1 = texture_correlation(fr, bg, 7, hp)
        n2, s2 = texture_correlation(fr.T.copy(), bg.T.copy(), 7, hp)
        np.testing.assert_allclose(n1, n2.T, atol=1e-4)
        np.testing.assert_allclose(s1, s2.T, atol=1e-4)
    # the background's spread: a 7x7 window's population std, away from the border
    i, j = 20, 30
    np.testing.assert_allclose(s1[i, j], bg[i - 3:i + 4, j - 3:j + 4].std(), rtol=1e-3)
    n0, _ = texture_correlation(fr, bg, 7, 0.0)
    n08, _ = texture_correlation(fr, bg, 7, 0.8)
    assert np.abs(n08 - n0)[5:-5, 5:-5].mean() > 0.01      # a narrow high-pass too
    for sd in (1.0, 0.5):                                  # faint floors, dark shadows on them
        b = (100.0 + sd * rng.standard_normal((30, 30))).astype(np.float32)
        for g in (0.3, 0.9):
            nc, _ = texture_correlation(g * b, b, 7)
            assert nc[5:-5, 5:-5].min() > 0.99    # (float32 moments: not exactly 1)
    b = bg.copy()                                          # high-passed: still a scaled copy
    nh, _ = texture_correlation(0.5 * b, b, 7, 1.5)
    assert nh[10:-10, 10:-10].min() > 0.99


def test_the_threshold_follows_the_frames_noise():
    """With a noisy frame (every pixel +-6 grey levels off the background) the threshold
    is ``k_noise`` times the robust spread of the difference, above ``min_thr``: a square
    15 levels brighter is lost in the noise, one 30 levels brighter is found."""
    from mocap_bench.vision.silhouette import SilhouetteParams, _robust_sigma, difference, foreground_mask

    rng = np.random.default_rng(2)
    bg = np.full((60, 80, 3), 100, np.uint8)
    fr = (bg.astype(int) + rng.integers(-6, 7, (60, 80, 1))).astype(np.uint8)
    fr[10:30, 5:25] += 15
    fr[10:30, 45:65] += 30
    p = SilhouetteParams()
    assert p.k_noise * _robust_sigma(difference(fr, bg)) > p.min_thr + 3
    m = foreground_mask(fr, bg, p)
    assert m[12:28, 47:63].all() and m[12:28, 7:23].mean() < 0.2


def test_the_thresholds_are_strict_at_their_grey_level():
    """A difference of exactly ``min_thr`` grey levels is not foreground and one of
    exactly ``weak_thr`` is not weak (both tests are ``>``; differences are whole grey
    levels, so the boundary is met), with and without a per-pixel noise map: a square
    12 levels brighter stays out, a square 13 levels brighter is in, and a wide band 6
    levels brighter joined to it stays out (7 levels: joined)."""
    from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask

    p = SilhouetteParams()
    assert p.min_thr == 12.0 and p.weak_thr == 6.0
    bg = np.full((60, 80, 3), 100, np.uint8)
    for band in (6, 7):
        fr = bg.copy()
        fr[10:30, 5:25] += 12        # at the threshold: out
        fr[10:30, 45:65] += 13       # above it: in
        fr[30:44, 45:65] += band     # at / above the weak threshold, joined to it
        for noise in (None, np.zeros((60, 80), np.float32)):
            m = foreground_mask(fr, bg, p, noise)
            assert m[12:28, 47:63].all() and m[12:28, 7:23].sum() == 0
            # the opening keeps the square to its edge (it rounds only the corners' 2 px)
            assert m[10:30, 47:63].all() and m[11:29, 45:65].all()
            assert band == 7 or m.sum() == 392
            assert (m[33:41, 48:62].all() if band == 7 else m[31:44, 45:65].sum() == 0)


def test_difference_sigma_hysteresis_and_holes():
    """The pieces of the foreground mask against direct computations."""
    from mocap_bench.vision.silhouette import _fill_holes, _hysteresis, _robust_sigma, difference

    a = np.zeros((4, 5, 3), np.uint8)
    b = a.copy()
    b[1, 2] = (10, 40, 20)
    b[2, 3] = (0, 0, 7)
    d = difference(b, a)
    assert d.dtype == np.uint8 and d[1, 2] == 40 and d[2, 3] == 7 and d.sum() == 47
    assert np.array_equal(difference(a, b), d)                        # absolute
    assert np.array_equal(difference(b[..., 0], a[..., 0]), b[..., 0])  # grey frames
    # robust sigma: 1.4826 x the median difference
    rng = np.random.default_rng(2)
    dd = rng.integers(0, 21, (50, 50)).astype(np.uint8)
    med = np.searchsorted(np.cumsum(np.bincount(dd.ravel(), minlength=256)), 0.5 * dd.size)
    assert abs(_robust_sigma(dd) - 1.4826 * med) < 1e-6 and 8 <= med <= 12
    # hysteresis: weak regions touching a strong pixel (8-connected, diagonals too) stay
    strong = np.zeros((9, 9), bool)
    weak = np.zeros((9, 9), bool)
    weak[1:4, 1:4] = True
    strong[2, 2] = True
    weak[6:9, 6:9] = True                      # weak only: dropped
    weak[4, 4] = True                          # joins the first block diagonally
    out = _hysteresis(strong, weak | strong)
    assert out[1:5, 1:5].sum() == 10 and not out[6:9, 6:9].any() and out.dtype == bool
    assert out.sum() == 10
    assert _hysteresis(strong, np.zeros_like(weak)) is strong     # no weak region at all
    # holes: enclosed background filled, background touching any border kept
    m = np.zeros((10, 12), np.uint8)
    m[2:8, 2:8] = 1
    m[4:6, 4:6] = 0                            # a hole
    m[0:3, 10] = 1
    m[0:3, 11] = 0                             # a notch open to the right border
    out = _fill_holes(m)
    assert out[4:6, 4:6].all() and out.sum() == m.sum() + 4 and out[0, 11] == 0
    assert m[4, 4] == 0                        # the input is not changed
    ring = np.ones((6, 6), np.uint8)
    ring[1:-1, 1:-1] = 0
    assert _fill_holes(ring).all()
    for edge in (np.s_[0, 1:-1], np.s_[-1, 1:-1], np.s_[1:-1, 0], np.s_[1:-1, -1]):
        r = ring.copy()
        r[edge] = 0                            # open on that side: no hole any more
        assert np.array_equal(_fill_holes(r), r)


def test_foreground_thresholds_shadows_and_noise():
    """The mask's rules on a flat and a textured background: a difference above the
    threshold is foreground, below it is not; a dimmed patch is shadow on a textured
    floor (its texture survives) and on a coloured flat one, not on a grey flat one
    (nothing tells it from dark clothes); the per-pixel noise raises the threshold only
    where it is large."""
    from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask

    P = SilhouetteParams(open_px=0, close_px=0, fill_holes=False, k_weak=0.0)
    bg = np.full((40, 60, 3), 120, np.uint8)
    f = bg.copy()
    f[10:20, 10:20] += 13           # just above min_thr (12)
    f[10:20, 30:40] += 11           # just below
    m = foreground_mask(f, bg, P)
    assert m.dtype == np.uint8 and m[10:20, 10:20].all() and not m[10:20, 30:40].any()
    assert m.sum() == 100
    # the pixel's own noise: 4 x 4 = 16 grey levels there, so +13 no longer counts
    noise = np.zeros((40, 60), np.float32)
    noise[10:20, 10:15] = 4.0
    m = foreground_mask(f, bg, P, noise)
    assert not m[10:20, 10:15].any() and m[10:20, 15:20].all()
    # a flat grey floor, dimmed to 0.6: dark clothes or a shadow -- kept (no evidence)
    d = bg.copy()
    d[5:35, 5:25] = 72
    assert foreground_mask(d, bg, P)[8:32, 8:22].all()
    # a flat coloured floor dimmed with its chromaticity: a shadow
    cbg = np.zeros_like(bg)
    cbg[:] = (60, 120, 180)
    cd = cbg.copy()
    cd[5:35, 5:25] = (36, 72, 108)
    assert not foreground_mask(cd, cbg, P)[8:32, 8:22].any()
    # ... but a change of colour at that brightness is not
    cd[5:35, 5:25] = (108, 72, 36)
    assert foreground_mask(cd, cbg, P)[8:32, 8:22].all()
    # brighter than the floor is never a shadow; darker than shadow_lo neither
    cd[5:35, 5:25] = (15, 30, 45)
    assert foreground_mask(cd, cbg, P)[8:32, 8:22].all()
    # a textured grey floor: dimmed texture is shadow, new texture of that brightness not
    rng = np.random.default_rng(4)
    tex = np.repeat(rng.integers(60, 200, (40, 60, 1)), 3, axis=2).astype(np.uint8)
    sh = tex.copy()
    sh[5:35, 5:25] = (0.6 * tex[5:35, 5:25]).astype(np.uint8)
    assert foreground_mask(sh, tex, P)[8:32, 8:22].mean() < 0.05
    other = tex.copy()
    other[5:35, 5:25] = (0.6 * np.repeat(rng.integers(60, 200, (30, 20, 1)), 3, axis=2)
                         ).astype(np.uint8)
    assert foreground_mask(other, tex, P)[8:32, 8:22].mean() > 0.6


def test_track_writer_two_passes_weights_times_and_metres(tmp_path, assets):
    """A walk right, two frames unknown while she turns, then left, from frame 100 of a
    video with irregular frame times: each pass in its direction, frame numbers and
    times as given (events at the video's frames, at instants between the rows' own
    times), the spread weighted by the particles' weights, x/y and phase written, the
    gait in metres with a height, summary.json on disk the returned one."""
    import json

    from mocap_bench.body import BodyShape, forward_keypoints
    from mocap_bench.io.tables import read_events_csv, read_sd_csv
    from mocap_bench.io.track_writer import TrackWriter, limb_spread
    from mocap_bench.pose import ANGLE_IDX, LIMBS
    from mocap_bench.tracking.results import FrameResult, LimbState

    fps, n, turn = 25.0, 90, (44, 45)
    ang = _walk_angles(assets, fps, n)
    shape = BodyShape.from_height(300.0)
    d = np.where(np.arange(n) < turn[0], 1, -1)
    x = np.where(d > 0, 100.0 + 4.0 * np.arange(n), 100.0 + 4.0 * (88 - np.arange(n)))
    post = np.c_[x, np.full(n, 250.0), ang]
    kps = np.stack([forward_keypoints(post[i:i + 1], shape, int(d[i]))[0] for i in range(n)])
    jitter = np.r_[0.0, np.cumsum(np.where(np.arange(1, n) % 3 == 0, 0.048, 0.036))]
    times = 7.0 + jitter                       # not i / fps: the container's clock
    rng = np.random.default_rng(3)
    w = TrackWriter(tmp_path / "t", fps, height_m=1.70)
    for i in range(n):
        if i in turn:
            w.add(FrameResult.unknown(100 + i, float(times[i])))
            continue
        limbs = {}
        for limb, names in LIMBS.items():
            p = ang[i, [ANGLE_IDX[k] for k in names]] + rng.standard_normal((200, len(names)))
            p[:100] += 6.0                      # half the particles far off ...
            logw = np.r_[np.full(100, -50.0), np.zeros(100)]   # ... with no weight
            limbs[limb] = LimbState(limb, names, p, logw, 100.0, p[100:].mean(0))
        w.add(FrameResult(100 + i, float(times[i]), "tracking", post[i], 3.0 + i, kps[i],
                          limbs=limbs, direction=int(d[i])))
    s = w.close({"body_height_px": 300.0, "fps": fps, "direction": 0})
    assert s["passes"] == [{"first": 100, "last": 143, "direction": 1},
                           {"first": 146, "last": 189, "direction": -1}]
    assert s["direction"] == 1
    assert json.loads((tmp_path / "t" / "summary.json").read_text()) == json.loads(json.dumps(s, default=float))
    t = read_posture_csv(tmp_path / "t" / "posture.csv")
    assert t.frame.tolist() == list(range(100, 190))
    assert np.allclose(t.time_s, times, atol=1e-4)
    ok = ~np.isin(np.arange(n), turn)
    assert np.allclose(t.xy[ok], post[ok, :2], atol=0.01) and np.isnan(t.xy[~ok]).all()
    assert np.allclose(t.phase[ok], 3.0 + np.arange(n)[ok], atol=1e-3)
    # velocities over the rows' own times, not over 1 / fps
    inner = np.r_[5:40]
    fd = np.gradient(ang[:44], times[:44], axis=0)
    assert np.nanmedian(np.abs(t.velocities[inner] - fd[inner])) < 0.1 * np.nanmedian(np.abs(fd[inner]))
    sf, sd, es = read_sd_csv(tmp_path / "t" / "posture_sd.csv")
    assert np.nanmax(sd[ok]) < 2.0 and np.nanmedian(sd[ok]) > 0.6    # the weighted half's ~1
    assert np.allclose(es[ok], 100.0)
    r0 = FrameResult(0, 0.0, "tracking", post[0], 0.0, kps[0], limbs={})
    assert np.isnan(limb_spread(r0)[0]).all() and np.isnan(limb_spread(r0)[1]).all()
    ev = read_events_csv(tmp_path / "t" / "gait_events.csv")
    assert s["gait_events"] == len(ev) >= 6
    assert all(100 <= e.frame < 190 and e.frame - 100 not in turn for e in ev)
    for e in ev:   # an event's time lies within a frame of its row's time
        assert abs(e.time_s - times[e.frame - 100]) <= 0.05, e
    g = s["gait"]
    assert abs(g["step_length_m"]["mean"] - 1.70 * g["step_length_h"]["mean"]) < 1e-9
    assert abs(g["speed_m_per_s"] - 1.70 * g["speed_h_per_s"]) < 1e-9
    # speed from the pelvis over both passes: 4 px a frame of ~40 ms over a 300-px body
    assert 0.25 < g["speed_h_per_s"] < 0.4
    # without a body height: no gait at all
    w2 = TrackWriter(tmp_path / "u", fps)
    for i in range(10):
        w2.add(FrameResult(i, i / fps, "tracking", post[i], 0.0, kps[i], direction=1))
    assert w2.close({"fps": fps})["gait"] == {}
    with pytest.raises(ValueError, match="no frames"):
        TrackWriter(tmp_path / "v", fps).close({})


def _draw(post, shape, d, shaded=False, step=12):
    """A frame drawn from the cone model at ``post`` (no video: milliseconds, so the
    tests that use it stay cheap in the mutation runs) and its features, as an
    Observation-like object.  ``shaded``: each part painted in depth order
    (body.depth_order), the nearer ones ``step`` grey levels lighter (darker when
    negative) -- the internal edges a real walker's near limbs make over the far ones;
    else one flat colour."""
    import cv2

    from mocap_bench.body import SEGMENTS, depth_order, project
    from mocap_bench.vision.features import extract_features

    img = np.full((260, 320, 3), (90, 140, 60), np.uint8)
    mask = np.zeros((260, 320), np.uint8)
    pr = project(post[None], shape, d)
    names = [sg[0] for sg in SEGMENTS]
    order = depth_order(d)
    for k, name in enumerate(order):
        if name == "head":
            c = np.round(pr.head_center[0]).astype(int)
            part = np.zeros_like(mask)
            cv2.circle(part, (int(c[0]), int(c[1])), int(round(pr.head_radius)), 1, -1)
        else:
            part = np.zeros_like(mask)
            cv2.fillConvexPoly(part, np.round(pr.quads[0][names.index(name)]).astype(np.int32), 1)
        grey = (60 if step > 0 else 140) + step * k if shaded else 80
        img[part > 0] = (grey, grey, 200)
        mask |= part
    ys, xs = np.nonzero(mask)
    box = (int(xs.min()) - 8, int(ys.min()) - 8, int(xs.max()) + 9, int(ys.max()) + 9)
    feats = extract_features(img, mask[box[1]:box[3], box[0]:box[2]], box, 1.0)

    class Obs:
        frame = img
        frame_scale = 1.0

    Obs.feats = feats
    return Obs()


DRAWN_POST = np.r_[160.0, 110.0, 15.0, 20.0, 20.0, 10.0, 5.0, -15.0, 25.0, -10.0, 30.0, -5.0]


@pytest.fixture
def drawn():
    """A frame drawn from the cone model (:func:`_draw`), the posture, the body and the
    direction."""
    from mocap_bench.body import BodyShape

    shape = BodyShape.from_height(180.0)
    return _draw(DRAWN_POST, shape, 1), DRAWN_POST.copy(), shape, 1


def test_a_silhouette_without_legs_gives_the_lr_decision_no_evidence(drawn, assets):
    """A frame whose blob is a trunk and shoes joined across a leg-length gap
    (``Blob.legs_gap``) adds nothing to either L/R hypothesis; the same frame with a
    whole blob adds its contour, arm and crossing evidence (``lr_skip_legs_gap=False``
    counts the gapped frame too)."""
    from dataclasses import replace

    from mocap_bench.motion.model import MotionModel
    from mocap_bench.tracking.leftright import N_EVIDENCE
    from mocap_bench.tracking.tracker import Tracker, TrackerSettings, _State
    from mocap_bench.vision.blobs import Blob

    o, post, shape, d = drawn
    model = MotionModel.load(assets / "model_default.npz")
    s = _State(shape, d, 10.0, 2.0, post, {})
    whole = Blob(100, 20, 220, 250, 9000, 160.0, 120.0, 1)
    o.blob, o.occluded = whole, False
    tr = Tracker(model, TrackerSettings())
    ev = tr._lr_score(o, s)
    assert ev.shape == (N_EVIDENCE,) and np.count_nonzero(ev) >= 4
    o.blob = replace(whole, legs_gap=True)
    assert not np.any(tr._lr_score(o, s))
    tr = Tracker(model, TrackerSettings(lr_skip_legs_gap=False))
    np.testing.assert_allclose(tr._lr_score(o, s), ev)
    # nor do such frames count toward the early stop: a clear lead after 30 frames
    # ends the decision only when 30 of them showed her legs; 60 frames end it anyway
    tr = Tracker(model, TrackerSettings())
    tr._k = 1
    a = np.r_[1.0, 10.0, 2.0, 10.0, np.zeros(6)]     # A's own contours cheaper than B's
    b = np.r_[2.0, 10.0, 1.0, 10.0, np.zeros(6)]

    def hyps(n: int) -> list:
        return [[None, [None] * n, a], [None, [None] * n, b]]

    for n, gaps, decided in ((29, 0, False), (30, 0, True), (30, 1, False), (40, 10, True),
                             (59, 59, False), (60, 60, True)):
        tr._gap_frames = gaps
        assert bool(tr._decided(hyps(n))) == decided, (n, gaps)


def test_rerun_sink_logs_what_it_was_given(drawn, tmp_path, assets):
    """A FrameResult stream of a walk (one real frame's evidence behind every result)
    logged to an .rrd and read back: every entity holds the values it was given -- the
    frame in its colours and at video size, model and truth keypoints, angles, the
    prediction, status codes, events, particles coloured by weight, ESS, the cones'
    outlines faded by spread, the PEF maps, the gait events on the heels -- and the file
    appears only when closed."""
    import cv2

    from mocap_bench.body import SEGMENTS, foot_sole, forward_keypoints
    from mocap_bench.draw import limb_confidence, segment_limb
    from mocap_bench.io.rerun_log import LIMB_ENDS, STATUS_CODE, RerunSink, _turbo
    from mocap_bench.io.tables import PostureTable, write_joints_csv, write_posture_csv
    from mocap_bench.io.track_writer import limb_spread
    from mocap_bench.motion.gait import events_from_keypoints
    from mocap_bench.pose import ANGLE_IDX, ANGLE_NAMES, KP, LIMBS
    from mocap_bench.tracking.results import FrameResult, LimbState
    from mocap_bench.vision.pef import frame_contexts, log_pef

    o, post0, shape, d = drawn
    fps, n = 25.0, 40
    ang = _walk_angles(assets, fps, n)
    post = np.c_[post0[0] + 3.0 * d * np.arange(n), np.full(n, post0[1]), ang]
    kps = forward_keypoints(post, shape, d)
    gtd = tmp_path / "gt"
    gtd.mkdir()
    gt_ang = ang + 0.5
    write_posture_csv(gtd / "gt_posture.csv", PostureTable(
        np.arange(n), np.arange(n) / fps, ["gt"] * n, post[:, :2], np.full(n, np.nan), gt_ang,
        np.full_like(gt_ang, np.nan)))
    write_joints_csv(gtd / "gt_joints2d.csv", np.arange(n), kps + 1.0)

    class Half:   # a set-up frame held at half the video's size
        frame = cv2.resize(o.frame, None, fx=0.5, fy=0.5)
        frame_scale = 0.5
        feats = None

    frame_bgr = o.frame.copy()
    rng = np.random.default_rng(8)
    results = []
    for i in range(n):
        if i == 5:
            results.append(FrameResult.unknown(i, i / fps, event="failure (error)"))
            results[-1].obs = o
            continue
        limbs = {}
        for limb, names in LIMBS.items():
            p = ang[i, [ANGLE_IDX[k] for k in names]] + (2.0 + i % 3) * rng.standard_normal((30, len(names)))
            lw = rng.normal(0, 1, 30)
            lw[0] -= 30.0                      # one particle of no weight at all
            limbs[limb] = LimbState(limb, names, p, lw, 7.5 + i, p.mean(0))
        r = FrameResult(i, i / fps, "init" if i < 3 else "tracking", post[i], 0.0, kps[i],
                        predicted=post[i] + np.r_[0, 0, np.full(10, 2.0)], limbs=limbs,
                        xy_logpef=-np.arange(15.0).reshape(3, 5) ** 1.5 + i, direction=d,
                        event="reinitialized" if i == 9 else "", obs=Half() if i == 1 else o,
                        shape=shape)
        results.append(r)
    path = tmp_path / "new" / "dir" / "r.rrd"     # folders made as needed
    sink = RerunSink(path, gt_dir=gtd, jpeg_quality=90)
    for r in results:
        sink.add(r)
    assert sink.frames == n
    assert not path.exists() and (path.parent / ".r.rrd.part").is_file()  # the .part until closed
    sink.close()
    assert path.is_file() and not list(path.parent.glob(".*.part"))
    e = rrd_rows(path)
    # the frame: every result's, RGB in the file (decoded back to the BGR it came from)
    vf = e["/video/frame"]
    assert [f for f, _ in vf] == list(range(n))
    for f, row in (vf[0], vf[1]):
        img = cv2.imdecode(np.asarray(row["EncodedImage:blob"][0], np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == frame_bgr.shape
        assert np.abs(img.astype(int) - frame_bgr.astype(int)).mean() < (4 if f == 0 else 8)
    assert vf[0][1]["EncodedImage:media_type"] == ["image/jpeg"]
    # status codes and events
    st = dict((f, r["Scalars:scalars"][0]) for f, r in e["/status"])
    assert st[0] == STATUS_CODE["init"] == 1.0 and st[5] == STATUS_CODE["lost"] == 0.0
    assert st[20] == STATUS_CODE["tracking"] == 2.0 and len(st) == n
    ev = {f: r for f, r in e["/events"]}
    assert ev[5]["TextLog:text"] == ["frame 5: failure (error)"] and ev[5]["TextLog:level"] == ["WARN"]
    assert ev[9]["TextLog:text"] == ["frame 9: reinitialized"]
    # keypoints: the model (class 0) and the truth (class 1) as given
    mod = dict(e["/video/model"])
    assert sorted(mod) == [i for i in range(n) if i != 5]
    assert np.allclose(mod[12]["Points2D:positions"], kps[12], atol=1e-3)
    assert mod[12]["Points2D:class_ids"] == [0] and mod[12]["Points2D:keypoint_ids"] == list(range(17))
    assert mod[12]["Points2D:radii"] == [2.0] and mod[12]["Points2D:show_labels"] == [False]
    gtk = dict(e["/video/gt"])
    assert len(gtk) == n and np.allclose(gtk[5]["Points2D:positions"], kps[5] + 1.0, atol=0.011)
    assert gtk[5]["Points2D:class_ids"] == [1] and gtk[5]["Points2D:radii"] == [1.5]
    assert gtk[5]["Points2D:keypoint_ids"] == list(range(17))
    assert gtk[5]["Points2D:show_labels"] == [False]
    # angles: estimate, prediction and truth per joint
    for j, name in enumerate(ANGLE_NAMES):
        est = dict((f, r["Scalars:scalars"][0]) for f, r in e[f"/angles/{name}/estimate"])
        pr = dict((f, r["Scalars:scalars"][0]) for f, r in e[f"/angles/{name}/predicted"])
        g = dict((f, r["Scalars:scalars"][0]) for f, r in e[f"/angles/{name}/gt"])
        assert sorted(est) == sorted(mod) and 5 not in pr and len(g) == n
        assert abs(est[30] - ang[30, j]) < 1e-4 and abs(pr[30] - ang[30, j] - 2.0) < 1e-4
        assert abs(g[5] - gt_ang[5, j]) < 2e-3   # the csv keeps 3 decimals
    # particles: each limb's end points, coloured by weight over the largest; ESS
    for limb, ends in LIMB_ENDS.items():
        r = results[17]
        st_ = r.limbs[limb]
        cols = [2 + ANGLE_NAMES.index(k) for k in st_.names]
        P = np.tile(r.posture, (30, 1))
        P[:, cols] = st_.particles
        k = forward_keypoints(P, shape, d)
        want = np.concatenate([k[:, KP[x]] for x in ends])
        row = dict(e[f"/video/particles/{limb}"])[17]
        assert np.allclose(row["Points2D:positions"], want, atol=1e-3)
        w = np.exp(st_.logw - st_.logw.max())     # the heaviest particle 1, in 256 steps
        v = np.rint(255 * np.tile(w / w.max(), len(ends))).astype(np.uint8)
        assert v.min() == 0 and v.max() == 255   # the lightest is 0: the map's own ends
        rgb = cv2.applyColorMap(v[:, None], cv2.COLORMAP_TURBO)[:, 0, ::-1].astype(np.uint32)
        packed = (rgb[:, 0] << 24) | (rgb[:, 1] << 16) | (rgb[:, 2] << 8) | 255
        assert row["Points2D:colors"] == packed.tolist() and np.allclose(row["Points2D:radii"], [0.8])
        ess = dict((f, r_["Scalars:scalars"][0]) for f, r_ in e[f"/filters/ess/{limb}"])
        assert ess[17] == 7.5 + 17 and 5 not in ess
    # the turbo map itself: blue-ish at 0, red-ish at 1, as RGB
    t0, t1 = _turbo(np.array([0.0, 1.0]))
    assert t0[2] > t0[0] and t1[0] > t1[2]
    # outlines: one strip per cone and the head circle, alpha by the limb's spread
    out = dict(e["/video/outline"])[17]
    assert len(out["LineStrips2D:strips"]) == len(SEGMENTS) + 1
    conf = limb_confidence(limb_spread(results[17])[0])
    alpha = [int(round(255 * conf.get(segment_limb(s[0]), 1.0))) for s in SEGMENTS] + [255]
    assert [c & 255 for c in out["LineStrips2D:colors"]] == alpha and len(set(alpha)) > 1
    assert all(c >> 8 == (255 << 16 | 200 << 8) for c in out["LineStrips2D:colors"])
    head = np.array(out["LineStrips2D:strips"][-1])
    assert np.allclose(np.linalg.norm(head - head.mean(0), axis=1).max(), shape.head_radius, rtol=0.05)
    # evidence and PEF maps on the crop
    sil = {f: r for f, r in e["/evidence/silhouette"] if f is not None}
    assert len(sil) == n - 2                    # not the lost frame, not the held one
    fmt = sil[17]["SegmentationImage:format"][0]
    assert (fmt["height"], fmt["width"]) == o.feats.sil.shape
    assert np.array_equal(np.asarray(sil[17]["SegmentationImage:buffer"][0], np.uint8),
                          o.feats.sil.astype(np.uint8).ravel())
    edges = dict(e["/evidence/edges"])[17]
    assert np.array_equal(np.asarray(edges["Image:buffer"][0], np.uint8),
                          (o.feats.edges * 255).astype(np.uint8).ravel())
    # the static annotation contexts: the skeleton's names and edges, two classes
    from mocap_bench.pose import KEYPOINT_NAMES, SKELETON_EDGES

    sc = [r for f, r in e["/evidence/silhouette"] if f is None][0]["AnnotationContext:context"][0]
    assert [(c["class_id"], c["class_description"]["info"]["label"]) for c in sc] == [
        (0, "background"), (1, "walker")]
    vc = [r for f, r in e["/video"] if f is None][0]["AnnotationContext:context"][0]
    assert [(c["class_id"], c["class_description"]["info"]["label"]) for c in vc] == [
        (0, "model"), (1, "ground truth")]
    for c in vc:
        cd = c["class_description"]
        assert [(a["id"], a["label"]) for a in cd["keypoint_annotations"]] == list(enumerate(KEYPOINT_NAMES))
        assert [(k["keypoint0"], k["keypoint1"]) for k in cd["keypoint_connections"]] == [
            (KP[a], KP[b]) for a, b in SKELETON_EDGES]
    assert [c["class_description"]["info"]["color"] for c in sc] == [
        255, (200 << 16 | 80 << 8) | 255]      # background black, the walker green (RGBA)
    from rerun.chunk import RrdReader

    ctx_chunks = [c for c in RrdReader(path).stream() if c.entity_path in ("/video", "/evidence/silhouette")
                  and "AnnotationContext:context" in c.to_record_batch().schema.names]
    assert len(ctx_chunks) == 2 and all(c.is_static for c in ctx_chunks)   # for every frame
    assert vc[0]["class_description"]["info"]["color"] >> 8 == (255 << 16 | 120 << 8)
    assert vc[1]["class_description"]["info"]["color"] >> 8 == (200 << 16 | 200 << 8 | 200)
    gx = dict(e["/pef/global_xy"])[17]
    buf = np.frombuffer(bytes(gx["DepthImage:buffer"][0]), np.float32).reshape(3, 5)
    import rerun as rr

    for m in (gx, dict(e["/pef/l_leg_hip_knee"])[17], dict(e["/pef/r_leg_hip_knee"])[17]):
        # heat maps in turbo, each grid cell a sharp square (not blurred between cells)
        assert m["DepthImage:colormap"] == [rr.components.Colormap.Turbo.value]
        assert m["DepthImage:magnification_filter"] == [rr.components.MagnificationFilter.Nearest.value]
    assert np.allclose(buf, np.exp(-np.arange(15.0).reshape(3, 5) ** 1.5), atol=1e-6)
    lk = dict(e["/pef/l_leg_hip_knee"])[17]
    lmap = np.frombuffer(bytes(lk["DepthImage:buffer"][0]), np.float32).reshape(16, 16)
    g = np.arange(-15.0, 15.0 + 1e-9, 2.0)
    ctx = frame_contexts(o.feats, post[17], shape, d, ("l_leg",))["l_leg"]
    P = np.tile(post[17], (3, 1))
    for q, (a, b) in enumerate(((0, 0), (3, 11), (15, 2))):
        P[q, 2 + ANGLE_IDX["l_hip"]] += g[a]
        P[q, 2 + ANGLE_IDX["l_knee"]] += g[b]
    lp = log_pef(o.feats, ctx, P, shape, d)
    assert lmap.max() == 1.0
    assert np.allclose([lmap[0, 0], lmap[3, 11], lmap[15, 2]], np.exp(lp - lp[0]) * lmap[0, 0], rtol=1e-3)
    assert "/pef/r_leg_hip_knee" in e
    plain = RerunSink(tmp_path / "plain.rrd", pef_maps=False)   # the legs' maps cost time
    plain.add(results[17])
    plain.close()
    ep = rrd_rows(tmp_path / "plain.rrd")
    assert "/pef/global_xy" in ep and not any(k.endswith("_hip_knee") for k in ep)
    # gait events: the track's own detector, at their frames, strikes on the heels
    kp_all = np.where(np.isin(np.arange(n), [5])[:, None, None], np.nan, kps)
    want = events_from_keypoints(kp_all, np.full(n, d), fps)
    texts = [r["TextLog:text"][0] for f, r in e["/events"] if r["TextLog:level"] == ["INFO"]]
    assert len(want) >= 2 and texts == [
        f"frame {w.frame}: {'left' if w.side == 'l' else 'right'} {w.event.replace('_', ' ')}"
        for w in want]
    strikes = [w for w in want if w.event == "foot_strike"]
    fsk = e["/video/foot_strike"]
    assert [f for f, _ in fsk] == [w.frame for w in strikes]
    for (f, row), w in zip(fsk, strikes):
        heel = foot_sole(kps[w.frame][None], shape, d, w.side)[0][0]
        assert np.allclose(row["Points2D:positions"][0], heel, atol=1e-3)
        assert row["Points2D:labels"] == [f"{w.side} strike"]


def test_rerun_sink_on_a_later_stretch_of_a_walk_to_the_left(tmp_path, assets):
    """A walk to the left tracked from frame 20 to 94, lost at 50-52, its video time
    0.3 s ahead of frame / fps: every row sits at its own frame and video time (the
    ``time`` timeline), the gait events are the track's own detector's on that stretch
    at their frames and times, each strike's marker on the heel of a leftward body (in
    its side's colour, as RGB), the cones' outlines closed strips and the head a circle
    of 24 points from angle 0; the layout and the recording under the app id
    "mocap-bench"; a truth of keypoints alone logs keypoints and no angles; no live
    viewer unless asked, and a sink with neither file nor viewer writes nothing."""
    import datetime

    from mocap_bench.body import BodyShape, foot_sole, project
    from mocap_bench.draw import SIDE_COLOURS
    from mocap_bench.io.rerun_log import RerunSink
    from mocap_bench.motion.gait import events_from_keypoints
    from mocap_bench.tracking.results import FrameResult

    fps, lo, n = 25.0, 20, 75
    shape = BodyShape.from_height(300.0)
    _, post, kps = _left_walk(assets, fps, n, 600.0)
    lost = {50, 51, 52}
    t = lambda i: 0.3 + i / fps  # noqa: E731
    from mocap_bench.io.tables import write_joints_csv

    gtd = tmp_path / "gt"   # a truth of keypoints only (no gt_posture.csv)
    gtd.mkdir()
    write_joints_csv(gtd / "gt_joints2d.csv", np.arange(lo, lo + n), kps + 1.0)
    path = tmp_path / "left.rrd"
    sink = RerunSink(path, gt_dir=gtd)
    for k in range(n):
        i = lo + k
        if i in lost:
            sink.add(FrameResult.unknown(i, t(i)))
            continue
        sink.add(FrameResult(i, t(i), "tracking", post[k], 0.0, kps[k], direction=-1,
                             shape=shape))
    assert sink.server is None and sink.url is None   # no live viewer unless asked
    sink.close()
    sink.stop()                                        # nothing to stop: no error
    from rerun.chunk import RrdReader

    rd = RrdReader(path)   # the layout travels with the file, for the viewer's app id
    assert [b.application_id for b in rd.blueprints()] == ["mocap-bench"]
    assert [x.application_id for x in rd.recordings()] == ["mocap-bench"]
    e, et = rrd_rows(path), rrd_rows(path, "time")
    sec = lambda v: v / datetime.timedelta(seconds=1) if isinstance(v, datetime.timedelta) else v / 1e9  # noqa: E731
    st = [(f, sec(tt)) for (f, _), (tt, _) in zip(e["/status"], et["/status"])]
    assert [f for f, _ in st] == list(range(lo, lo + n))
    assert np.allclose([tt for _, tt in st], [t(f) for f, _ in st], atol=1e-6)
    kp = kps.copy()
    kp[[i - lo for i in lost]] = np.nan
    want = events_from_keypoints(kp, np.full(n, -1), fps)
    assert len([w for w in want if w.event == "foot_strike"]) >= 2
    info = [(f, r) for f, r in e["/events"] if r["TextLog:level"] == ["INFO"]]
    info_t = [sec(tt) for tt, r in et["/events"] if r["TextLog:level"] == ["INFO"]]
    assert [r["TextLog:text"][0] for _, r in info] == [
        f"frame {lo + w.frame}: {'left' if w.side == 'l' else 'right'} {w.event.replace('_', ' ')}"
        for w in want]
    assert [f for f, _ in info] == [lo + w.frame for w in want]
    assert np.allclose(info_t, [t(lo + w.frame) for w in want], atol=1e-6)
    strikes = [w for w in want if w.event == "foot_strike"]
    fsk = e["/video/foot_strike"]
    assert [f for f, _ in fsk] == [lo + w.frame for w in strikes]
    for (f, row), w in zip(fsk, strikes):
        heel = foot_sole(kps[w.frame][None], shape, -1, w.side)[0][0]
        assert np.allclose(row["Points2D:positions"][0], heel, atol=1e-3)
        b, g, r_ = (int(c) for c in SIDE_COLOURS[w.side])
        assert row["Points2D:colors"] == [(r_ << 24) | (g << 16) | (b << 8) | 255]
        assert row["Points2D:radii"] == [4.0]
    # the outlines: each cone's quad closed on its first corner, the head a 24-point circle
    out = dict(e["/video/outline"])[lo + 7]
    pr = project(post[7][None], shape, -1)
    strips = [np.asarray(q) for q in out["LineStrips2D:strips"]]
    for q, quad in zip(strips[:-1], pr.quads[0]):
        assert np.allclose(q, np.vstack([quad, quad[:1]]), atol=1e-3)
    head = strips[-1]
    assert len(head) == 24 and np.allclose(head[0], pr.head_center[0] + [pr.head_radius, 0], atol=1e-3)
    assert np.allclose(head[6], pr.head_center[0] + pr.head_radius * np.array(
        [np.cos(12 * np.pi / 23), np.sin(12 * np.pi / 23)]), atol=1e-3)
    assert np.allclose(out["LineStrips2D:radii"], [0.6])
    assert not any(k.startswith("/pef/") for k in e)
    assert len(e["/video/gt"]) == n and not any(k.endswith("/gt") and k.startswith("/angles") for k in e)
    # three tracked frames are enough for the detector to find a strike: it is logged
    short = RerunSink(tmp_path / "short.rrd")
    for k in (29, 30, 31):
        short.add(FrameResult(lo + k, t(lo + k), "tracking", post[k], 0.0, kps[k], direction=-1,
                              shape=shape))
    short.close()
    want3 = events_from_keypoints(kps[29:32], np.full(3, -1), fps)
    es = rrd_rows(tmp_path / "short.rrd")
    assert len(want3) == 1 and [f for f, _ in es["/events"]] == [lo + 29 + w.frame for w in want3]
    # neither a file nor a viewer: the results are taken and nothing is written
    quiet = RerunSink()
    quiet.add(FrameResult(lo, t(lo), "tracking", post[0], 0.0, kps[0], direction=-1, shape=shape))
    quiet.close()
    assert quiet.path is None and quiet.frames == 1 and not list(tmp_path.glob("*.part"))


def test_rerun_blueprint_shows_every_logged_angle_and_entity(drawn, tmp_path):
    """Every view of the default layout looks at something the recording logs, each of
    the ten angles is in a time-series view, and the status view's legend is the codes
    the status is logged with."""
    import fnmatch

    import rerun.blueprint as rrb

    from mocap_bench.io.rerun_log import STATUS_CODE, RerunSink, blueprint
    from mocap_bench.pose import ANGLE_NAMES
    from mocap_bench.tracking.results import FrameResult

    from mocap_bench.body import forward_keypoints
    from mocap_bench.pose import ANGLE_IDX, LIMBS

    o, post, shape, d = drawn
    from mocap_bench.tracking.results import LimbState

    limbs = {}
    for limb, names in LIMBS.items():
        p = np.tile(post[[2 + ANGLE_IDX[k] for k in names]], (5, 1))
        limbs[limb] = LimbState(limb, names, p, np.zeros(5), 5.0, p[0])
    sink = RerunSink(tmp_path / "b.rrd")
    r = FrameResult(3, 0.12, "tracking", post, 0.0, forward_keypoints(post[None], shape, d)[0],
                    predicted=post, limbs=limbs, xy_logpef=np.zeros((3, 3)), direction=d, obs=o,
                    shape=shape, event="reinitialized")
    sink.add(r)
    sink.close()
    logged = {p.lstrip("/") for p in rrd_rows(tmp_path / "b.rrd")}
    views = []

    def walk(x):
        if isinstance(x, (rrb.Horizontal, rrb.Vertical)):
            for k in x.contents:
                walk(k)
        else:
            views.append(x)

    walk(blueprint().root_container)
    assert len(views) >= 10
    for v in views:
        assert any(p == v.origin or p.startswith(v.origin + "/") for p in logged), v.origin
    shown = set()
    for v in views:
        if isinstance(v, rrb.TimeSeriesView) and v.origin == "angles":
            pats = v.contents if isinstance(v.contents, (list, tuple)) else [v.contents]
            for n in ANGLE_NAMES:
                if any(fnmatch.fnmatch(f"angles/{n}/estimate", str(pt)) for pt in pats):
                    shown.add(n)
    assert shown == set(ANGLE_NAMES)
    (status,) = [v for v in views if v.origin == "status"]
    for k, code in STATUS_CODE.items():
        assert f"{int(code)} {k}" in status.name


def test_record_from_folder_logs_the_folder_and_its_video(tmp_path):
    """A recording made from a track folder (no tracking): every row's frame, the model
    where joints2d.csv has keypoints, the angles as written; the folder or its
    posture.csv alike; without joints2d.csv nothing is drawn."""
    import cv2

    from mocap_bench.io.rerun_log import record_from_folder
    from mocap_bench.io.tables import PostureTable, write_joints_csv, write_posture_csv

    n = 12
    vid = tmp_path / "v.avi"
    wr = cv2.VideoWriter(str(vid), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (64, 48))
    for i in range(n):
        wr.write(np.full((48, 64, 3), (20 * i) % 255, np.uint8))
    wr.release()
    d = tmp_path / "track"
    d.mkdir()
    ang = np.linspace(-20, 40, n)[:, None] + np.arange(10)[None]
    ang[4] = np.nan
    xy = np.c_[np.arange(n) * 2.0 + 10, np.full(n, 30.0)]
    xy[4] = np.nan
    st = ["tracking"] * n
    st[4] = "lost"
    write_posture_csv(d / "posture.csv", PostureTable(np.arange(n), np.arange(n) / 25.0, st, xy,
                                                      np.arange(n) * 3.0, ang, np.zeros_like(ang)))
    kps = np.tile(np.arange(34, dtype=float).reshape(17, 2), (n, 1, 1)) + np.arange(n)[:, None, None]
    kps[4] = np.nan
    write_joints_csv(d / "joints2d.csv", np.arange(n), kps)
    gtd = tmp_path / "gt"
    gtd.mkdir()
    write_posture_csv(gtd / "gt_posture.csv", PostureTable(np.arange(n), np.arange(n) / 25.0,
                                                           ["gt"] * n, xy, np.zeros(n), ang + 1.0,
                                                           np.zeros_like(ang)))
    assert record_from_folder(d, tmp_path / "a.rrd", video=vid, gt_dir=gtd) == n
    e = rrd_rows(tmp_path / "a.rrd")
    g = dict((f, r["Scalars:scalars"][0]) for f, r in e["/angles/l_knee/gt"])
    assert abs(g[9] - ang[9, 3] - 1.0) < 2e-3 and 4 not in g
    assert [f for f, _ in e["/video/frame"]] == list(range(n))
    fr = dict(e["/video/frame"])[3]   # the video's own frame at its own size
    img = cv2.imdecode(np.asarray(fr["EncodedImage:blob"][0], np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (48, 64, 3) and abs(float(img.mean()) - 60.0) < 4
    mod = dict(e["/video/model"])
    assert sorted(mod) == [i for i in range(n) if i != 4]
    assert np.allclose(mod[7]["Points2D:positions"], kps[7], atol=0.01)
    est = dict((f, r["Scalars:scalars"][0]) for f, r in e["/angles/l_knee/estimate"])
    assert sorted(est) == sorted(mod) and abs(est[9] - ang[9, 3]) < 2e-3
    status = dict((f, r["Scalars:scalars"][0]) for f, r in e["/status"])
    assert status[4] == 0.0 and status[5] == 2.0
    # posture.csv itself, no video: no frames logged, the model still drawn
    assert record_from_folder(d / "posture.csv", tmp_path / "b.rrd") == n
    e = rrd_rows(tmp_path / "b.rrd")
    assert "/video/frame" not in e and len(e["/video/model"]) == n - 1
    (d / "joints2d.csv").unlink()
    record_from_folder(d, tmp_path / "c.rrd")
    e = rrd_rows(tmp_path / "c.rrd")
    assert "/video/model" not in e and len(e["/status"]) == n
    assert {r["Scalars:scalars"][0] for _, r in e["/status"]} == {0.0}


def _rx(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def test_avatar_hierarchy_poses_like_the_tracker_body(assets):
    """The avatar's segment tree posed by its joint rotations (its own forward
    kinematics, composed here) puts every joint where the tracker's 2D body
    (body.forward_keypoints) puts it, in the sagittal plane and in metres -- the left
    limbs at +x, the right at -x; the foot cone from heel to toe as body.foot_cone; the
    radii the body's."""
    from mocap_bench.avatar import AvatarMotion, avatar_segments, joint_rotation_deg
    from mocap_bench.body import SEGMENTS, BodyShape, cone_ends, forward_keypoints
    from mocap_bench.pose import ANGLE_NAMES, KP

    shape = BodyShape.from_height(1.70, width=1.15)
    rng = np.random.default_rng(6)
    segs = avatar_segments(shape)
    by = {s.name: s for s in segs}
    assert [s.name for s in segs][:3] == ["pelvis", "trunk", "head"] and len(segs) == 13
    for name, s in by.items():
        if s.parent is not None:
            assert segs.index(by[s.parent]) < segs.index(s)       # parents first
    for k in range(3):
        ang = rng.uniform(-30, 40, 10)
        ang[[ANGLE_NAMES.index("l_knee"), ANGLE_NAMES.index("r_knee")]] = rng.uniform(0, 60, 2)
        m = AvatarMotion(np.zeros(1), ang[None], np.zeros((1, 3)), shape, 25.0, np.ones(1, bool))
        R, P = {}, {}
        for s in segs:
            rot = _rx(float(joint_rotation_deg(m, s)[0]))
            if s.parent is None:
                R[s.name], P[s.name] = rot, np.zeros(3)
            else:
                R[s.name] = R[s.parent] @ rot
                P[s.name] = P[s.parent] + R[s.parent] @ np.array(s.offset, float)
        kp = forward_keypoints(np.r_[0.0, 0.0, ang][None], shape, 1)[0]

        def sag(v):   # avatar (x lateral, y up, z forward) -> the 2D body's (forward, down)
            return np.array([v[2], -v[1]])

        for side, x in (("l", 1.0), ("r", -1.0)):
            assert np.allclose(sag(P[f"{side}_shank"]), kp[KP[f"{side}_knee"]], atol=1e-9)
            assert np.allclose(sag(P[f"{side}_foot"]), kp[KP[f"{side}_ankle"]], atol=1e-9)
            assert np.allclose(sag(P[f"{side}_upper_arm"]), kp[KP[f"{side}_shoulder"]], atol=1e-9)
            assert np.allclose(sag(P[f"{side}_forearm"]), kp[KP[f"{side}_elbow"]], atol=1e-9)
            fa = by[f"{side}_forearm"]
            wrist = P[fa.name] + R[fa.name] @ (fa.length * np.array(fa.axis))
            assert np.allclose(sag(wrist), kp[KP[f"{side}_wrist"]], atol=1e-9)
            ft = by[f"{side}_foot"]
            heel = P[ft.name] + R[ft.name] @ np.array(ft.start)
            toe = heel + R[ft.name] @ (ft.length * np.array(ft.axis))
            seg_idx = [i for i, sg in enumerate(SEGMENTS) if sg[0] == f"{side}_foot"]
            a, b = cone_ends(kp[None], shape, 1, seg_idx)
            assert np.allclose(sag(heel), a[0, 0], atol=1e-9) and np.allclose(sag(toe), b[0, 0], atol=1e-9)
            for nm in ("thigh", "shank", "foot", "upper_arm", "forearm"):
                s = by[f"{side}_{nm}"]
                assert (s.r0, s.r1) == tuple(shape.radii[nm]) and s.side == side
            assert np.sign(P[f"{side}_thigh"][0]) == x and np.sign(P[f"{side}_upper_arm"][0]) == x
            assert abs(P[f"{side}_thigh"][0]) == 0.095 * shape.height
            assert abs(P[f"{side}_upper_arm"][0]) == 0.13 * shape.height
        hd = by["head"]
        assert np.allclose(sag(P["head"]), kp[KP["head"]], atol=1e-9) and hd.r0 == shape.head_radius
        assert by["trunk"].length == shape.trunk and by["trunk"].axis == (0, 1, 0)
        assert (by["trunk"].r0, by["trunk"].r1) == tuple(shape.radii["trunk"])


def test_avatar_motion_from_posture_reads_the_summary(tmp_path):
    """posture.csv to avatar motion: pixels to metres by summary.json's body height, the
    walking direction and width from it (or, without one, from the path walked); gaps
    held from the nearest known frame; times from the frame rate; a folder or the
    file; no complete frame is one clear error."""
    import json

    from mocap_bench.avatar import AVATAR_HEIGHT, grounded_pelvis_height, motion_from_posture
    from mocap_bench.body import BodyShape
    from mocap_bench.errors import MocapError
    from mocap_bench.io.tables import PostureTable, write_posture_csv

    n = 10
    ang = np.tile(np.linspace(0, 9, 10), (n, 1)) + np.arange(n)[:, None]
    ang[3] = np.nan
    xy = np.c_[500.0 - 6.0 * np.arange(n), 200.0 + (np.arange(n) % 2)]
    xy[7] = np.nan                               # x, y unknown: not a known frame
    st = ["tracking"] * n
    d = tmp_path / "t"
    d.mkdir()
    write_posture_csv(d / "posture.csv", PostureTable(np.arange(n), np.arange(n) / 25.0, st, xy,
                                                      np.zeros(n), ang, np.zeros_like(ang)))
    (d / "summary.json").write_text(json.dumps({"body_height_px": 340.0, "direction": -1,
                                                "body_width_scale": 1.3}))
    m = motion_from_posture(d)
    assert m.direction == -1 and m.fps == 25.0 and np.allclose(m.times, np.arange(n) / 25.0)
    assert m.known.tolist() == [i not in (3, 7) for i in range(n)]
    assert np.allclose(m.shape.radii["trunk"], BodyShape.from_height(AVATAR_HEIGHT, width=1.3).radii["trunk"])
    k = AVATAR_HEIGHT / 340.0
    held = xy[[0, 1, 2, 2, 4, 5, 6, 6, 8, 9], 0]   # frames 3 and 7 from the one before
    want_z = -1 * (held - 500.0) * k
    assert np.allclose(m.root[:, 2], want_z) and np.all(m.root[:, 0] == 0.0)
    assert m.root[-1, 2] > 0.2                 # walking left in the image is forward
    assert np.allclose(m.angles[3], ang[2])    # held from the nearest known frame
    assert np.allclose(m.root[:, 1], grounded_pelvis_height(m.angles, m.shape))
    m2 = motion_from_posture(d / "posture.csv", summary=d / "summary.json")
    assert np.allclose(m2.root, m.root)
    # another summary: its own height and direction
    (tmp_path / "s.json").write_text(json.dumps({"body_height_px": 170.0, "direction": 1}))
    m3 = motion_from_posture(d, summary=tmp_path / "s.json")
    assert m3.direction == 1 and np.allclose(m3.root[:, 2], -2.0 * m.root[:, 2])
    # a broken summary, or none: the direction from the path walked, a rough height
    (d / "summary.json").write_text("{not json")
    m4 = motion_from_posture(d)
    assert m4.direction == -1 and m4.root[-1, 2] > 0
    assert np.allclose(m4.shape.radii["trunk"], BodyShape.from_height(AVATAR_HEIGHT).radii["trunk"])
    (d / "summary.json").unlink()
    m5 = motion_from_posture(d)
    rough = 3.0 * (1.0 + 60.0)                  # |dy| median 1 px
    assert m5.direction == -1
    assert np.allclose(m5.root[:, 2], m.root[:, 2] / k * (AVATAR_HEIGHT / rough))
    write_posture_csv(d / "posture.csv", PostureTable(np.arange(3), np.arange(3) / 25.0, ["lost"] * 3,
                                                      np.full((3, 2), np.nan), np.zeros(3),
                                                      np.full((3, 10), np.nan), np.full((3, 10), np.nan)))
    with pytest.raises(MocapError, match="no frame with a complete posture"):
        motion_from_posture(d)


def test_evaluate_files_on_shared_frames_with_coverage_swaps_and_keypoints(tmp_path):
    """eval from the files: only the frame numbers both have, coverage from the first
    estimated frame, a frame whose legs are the wrong way round counted as swapped,
    keypoints matched by frame number, the table and the dict carrying the same
    figures; frames in common none, or no complete estimate: one clear error."""
    from mocap_bench.errors import MocapError
    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.io.tables import PostureTable, write_joints_csv, write_posture_csv
    from mocap_bench.pose import ANGLE_NAMES, mirror_angles

    rng = np.random.default_rng(9)
    gframes = np.arange(0, 30)
    eframes = np.arange(5, 40)                 # frames 5-29 in common
    gt = rng.normal(0, 15, (30, 10))
    est = np.full((35, 10), np.nan)
    common = np.arange(5, 30)
    est[common - 5] = gt[common] + rng.normal(0, 2, (25, 10))
    est[[0, 1]] = np.nan                       # the estimate starts at frame 7
    est[10 - 5] = np.nan                       # one lost frame inside
    est[20 - 5] = mirror_angles(gt[20][None])[0] + 0.1   # legs the wrong way round
    gt[20, [ANGLE_NAMES.index("l_hip"), ANGLE_NAMES.index("r_hip")]] = (30.0, -20.0)
    est[20 - 5, [ANGLE_NAMES.index("l_hip"), ANGLE_NAMES.index("r_hip")]] = (-20.0, 30.0)

    def table(frames, a):
        n = len(frames)
        return PostureTable(frames, frames / 25.0, ["tracking"] * n, np.zeros((n, 2)),
                            np.zeros(n), a, np.zeros_like(a))

    write_posture_csv(tmp_path / "gt.csv", table(gframes, gt))
    write_posture_csv(tmp_path / "est.csv", table(eframes, est))
    gk = rng.uniform(0, 50, (30, 17, 2))
    gk[:, :, 1] = np.linspace(10, 190, 17)[None]
    ek = np.full((35, 17, 2), np.nan)
    ek[common - 5] = gk[common] + np.array([6.0, 8.0])   # 10 px off
    write_joints_csv(tmp_path / "gj.csv", gframes, gk)
    write_joints_csv(tmp_path / "ej.csv", eframes[::2], ek[::2])   # every other frame only
    r = evaluate_files(tmp_path / "gt.csv", tmp_path / "est.csv", tmp_path / "gj.csv",
                       tmp_path / "ej.csv")
    G = read_posture_csv(tmp_path / "gt.csv").angles[common]
    E = read_posture_csv(tmp_path / "est.csv").angles[common - 5]
    ok = np.all(np.isfinite(E), axis=1)
    err = np.abs(E[ok] - G[ok])
    assert r.per_joint["l_knee"] == pytest.approx(err[:, ANGLE_NAMES.index("l_knee")].mean())
    assert r.legs == pytest.approx(err[:, [2, 3, 4, 7, 8, 9]].mean())
    assert r.arms == pytest.approx(err[:, [0, 1, 5, 6]].mean()) and r.overall == pytest.approx(err.mean())
    assert r.frames == 23 and r.coverage == pytest.approx(22 / 23)   # frames 7-29, 10 lost
    assert r.swap_rate == pytest.approx(1 / ok.sum())
    # keypoints on the frames with both (every other): 10 px over a 200-px body
    assert r.kp_error_pct == pytest.approx(100 * 10.0 / (180.0 / 0.9), rel=1e-3)
    lines = dict(ln.rsplit(None, 1) for ln in r.table().splitlines()[1:11])
    assert {k.strip(): float(v) for k, v in lines.items()} == pytest.approx(
        {k: round(v, 2) for k, v in r.per_joint.items()}, abs=0.006)
    tab = r.table()
    assert f"coverage {100 * r.coverage:.1f} % of 23 frames" in tab
    assert f"left/right swap rate {100 * r.swap_rate:.1f} %" in tab
    assert f"2D keypoint error {r.kp_error_pct:.2f} % of body height" in tab
    assert r.table().splitlines()[0].split() == ["joint", "MAE", "(deg)"]
    d = r.to_dict()
    assert d == {"per_joint": r.per_joint, "legs": r.legs, "arms": r.arms, "overall": r.overall,
                 "coverage": r.coverage, "frames": 23, "swap_rate": r.swap_rate,
                 "kp_error_pct": r.kp_error_pct}
    assert "keypoint" not in evaluate_files(tmp_path / "gt.csv", tmp_path / "est.csv").table()
    write_posture_csv(tmp_path / "far.csv", table(np.arange(100, 110), gt[:10]))
    with pytest.raises(MocapError, match="share no frame"):
        evaluate_files(tmp_path / "gt.csv", tmp_path / "far.csv")
    write_posture_csv(tmp_path / "none.csv", table(gframes, np.full((30, 10), np.nan)))
    with pytest.raises(MocapError, match="no frame with all ten"):
        evaluate_files(tmp_path / "gt.csv", tmp_path / "none.csv")


def test_kinematics_matrices_are_the_design_sums():
    """body._fk_matrices against DESIGN.md §2 written out: per side the absolute segment
    angles [upper arm, forearm, thigh, shank, foot] = [sh, sh + el, hip, hip - kn,
    an + hip - kn + 90 - FOOT_TILT_DEG], and each distal keypoint the sum of the
    segments above it."""
    from mocap_bench.body import FOOT_TILT_DEG, _fk_matrices
    from mocap_bench.pose import ANGLE_NAMES, KEYPOINT_NAMES, KP

    mix, off, chain = _fk_matrices()
    assert mix.shape == (10, 10) and off.shape == (10,) and chain.shape == (10, len(KEYPOINT_NAMES))
    rng = np.random.default_rng(1)
    a = rng.uniform(-40, 60, 10)
    seg = np.degrees(a @ mix + off)          # degrees in, radians out
    A = dict(zip(ANGLE_NAMES, a))
    for k, s in enumerate("lr"):
        sh, el, hip, kn, an = (A[f"{s}_{j}"] for j in ("shoulder", "elbow", "hip", "knee", "ankle"))
        want = [sh, sh + el, hip, hip - kn, an + hip - kn + 90.0 - FOOT_TILT_DEG]
        assert np.allclose(seg[5 * k:5 * k + 5], want), s
        rows = {n: set(np.flatnonzero(chain[:, KP[f"{s}_{n}"]]) - 5 * k)
                for n in ("elbow", "wrist", "knee", "ankle", "toe")}
        assert rows == {"elbow": {0}, "wrist": {0, 1}, "knee": {2}, "ankle": {2, 3},
                        "toe": {2, 3, 4}}
    assert set(np.flatnonzero(chain.sum(0))) == {KP[f"{s}_{n}"] for s in "lr"
                                                 for n in ("elbow", "wrist", "knee", "ankle", "toe")}
    assert np.all(chain[chain != 0] == 1)


@pytest.mark.parametrize("style", ["cmu", "snake", "mixamo", "lafan", "poser"])
def test_bvh_text_hierarchy_offsets_and_channels(style):
    """bvh_text read by the ``bvh`` package (PyPI): the joint tree and each offset from
    the body's sizes (hip and shoulder half-widths 0.095 H and 0.13 H, left at +x), in
    the unit asked; the root's X, Y, Z the (lateral, up, forward) of the walk; each
    joint's X rotation the contract angle with its sign (-hip, +knee, -ankle,
    -shoulder, -elbow), NaN written as 0; the frame time 1 / fps."""
    from bvh import Bvh

    from mocap_bench.body import FOOT_REST_AXIS, BodyShape
    from mocap_bench.io.bvh import STYLES, bvh_text
    from mocap_bench.pose import ANGLE_NAMES

    shape = BodyShape.from_height(1.8)
    rng = np.random.default_rng(2)
    n = 4
    ang = rng.uniform(-30, 50, (n, 10))
    ang[2, ANGLE_NAMES.index("r_elbow")] = np.nan
    root = rng.uniform(-1, 1, (n, 3))            # (forward, up, lateral) metres
    u = 10.0 if style == "snake" else 100.0
    b = Bvh(bvh_text(ang, root, 30.0, shape, style=style, units=u))
    st = STYLES[style]

    def nm(key, side=""):
        return st["prefix"] + st[key].format(S="Left" if side == "l" else "Right", s=side,
                                              side="left" if side == "l" else "right")

    assert b.nframes == n and abs(b.frame_time - 1 / 30.0) < 1e-6
    H = shape.height
    want = {nm("hips"): (None, (0, 0, 0))}
    for s, x in (("l", 1.0), ("r", -1.0)):
        want[nm("upleg", s)] = (nm("hips"), (x * 0.095 * H, 0, 0))
        want[nm("leg", s)] = (nm("upleg", s), (0, -shape.thigh, 0))
        want[nm("foot", s)] = (nm("leg", s), (0, -shape.shank, 0))
        want[nm("toe", s)] = (nm("foot", s), tuple(shape.foot * np.array(FOOT_REST_AXIS)))
        want[nm("arm", s)] = (nm("neck"), (x * 0.13 * H, -shape.shoulder_drop, 0))
        want[nm("forearm", s)] = (nm("arm", s), (0, -shape.upper_arm, 0))
        want[nm("hand", s)] = (nm("forearm", s), (0, -shape.forearm, 0))
    want[nm("spine")] = (nm("hips"), (0, 0.5 * shape.trunk, 0))
    want[nm("neck")] = (nm("spine"), (0, 0.5 * shape.trunk, 0))
    want[nm("head")] = (nm("neck"), (0, shape.neck + shape.head_radius, 0))
    assert sorted(b.get_joints_names()) == sorted(want)
    for j, (parent, off) in want.items():
        assert np.allclose(b.joint_offset(j), np.array(off) * u, atol=1e-3), j
        if parent is not None:
            assert b.joint_parent(j).name == parent, j
    assert b.joint_channels(nm("hips")) == ["Xposition", "Yposition", "Zposition",
                                            "Zrotation", "Xrotation", "Yrotation"]
    assert b.joint_channels(nm("leg", "l")) == ["Zrotation", "Xrotation", "Yrotation"]
    sign = {"hip": -1, "knee": 1, "ankle": -1, "shoulder": -1, "elbow": -1}
    key = {"hip": "upleg", "knee": "leg", "ankle": "foot", "shoulder": "arm", "elbow": "forearm"}
    for k in range(n):
        got = [b.frame_joint_channel(k, nm("hips"), c) for c in ("Xposition", "Yposition", "Zposition")]
        assert np.allclose(got, root[k, [2, 1, 0]] * u, atol=1e-3)
        for i, a in enumerate(ANGLE_NAMES):
            s, j = a[0], a[2:]
            x = b.frame_joint_channel(k, nm(key[j], s), "Xrotation")
            want_x = 0.0 if np.isnan(ang[k, i]) else sign[j] * ang[k, i]
            assert abs(x - want_x) < 1e-3, (k, a)
            assert b.frame_joint_channel(k, nm(key[j], s), "Zrotation") == 0.0
        for fixed in (nm("toe", "l"), nm("spine"), nm("head"), nm("hand", "r")):
            assert b.frame_joint_channel(k, fixed, "Xrotation") == 0.0
    # the end sites: the toe's 2 % of the height forward, the head's a head radius up,
    # the hands 5 % down
    text = bvh_text(ang, root, 30.0, shape, style=style, units=u)
    ends = [ln.split()[1:] for ln in text.splitlines() if ln.strip().startswith("OFFSET")]
    assert ["0.0000", "0.0000", f"{0.02 * H * u:.4f}"] in ends
    assert ["0.0000", f"{shape.head_radius * u:.4f}", "0.0000"] in ends
    assert ["0.0000", f"{-0.05 * H * u:.4f}", "0.0000"] in ends
    assert text.count("End Site") == 5 and text.splitlines()[0] == "HIERARCHY"


def _cone_masks(post, shape, d, hw, origin, keep):
    """0/1 rasters (h, w), in crop pixels, of each of the model's cones whose segment
    name ``keep`` accepts, and of the head disc."""
    import cv2

    from mocap_bench.body import SEGMENTS, project

    pr = project(post[None], shape, d)
    out = []
    for (name, *_), q in zip(SEGMENTS, pr.quads[0]):
        if keep(name):
            m = np.zeros(hw, np.uint8)
            cv2.fillConvexPoly(m, np.round((q - origin) * 8).astype(np.int32), 1, shift=3)
            out.append(m > 0)
    m = np.zeros(hw, np.uint8)
    c = pr.head_center[0] - origin
    cv2.circle(m, tuple(int(v) for v in np.round(c * 8)), int(round(pr.head_radius * 8)), 1, -1, shift=3)
    return out + [m > 0]


def test_pef_errors_against_a_raster_of_the_model(drawn):
    """eq. 8's two errors on a frame drawn from the model: at the drawn posture both are
    near 0; moved, the region error of the whole-body context (its residual is the whole
    silhouette S) is, from rasters of its cones C_i, (sum |C_i \\ S| + |S| - min(sum
    |C_i & S|, |S|)) / (sum |C_i| + |S|) within the sampling's few per cent (the PEF
    samples points), and the boundary error grows to most of its range once the
    outline is a few tau from the edges; a limb context's PEF prefers the drawn limb;
    the a-weights and s^2 of eq. 8 are the parameters'."""
    from mocap_bench.pose import ANGLE_IDX
    from mocap_bench.vision.pef import (PefParams, body_context, limb_context, limb_errors,
                                        log_pef)

    o, post, shape, d = drawn
    f = o.feats
    p = PefParams()
    ctx = body_context(f, d, p)
    assert ctx.R == pytest.approx(float(f.sil.sum()))
    P = np.tile(post, (5, 1))
    P[1, 0] += 10.0
    P[2, 1] += 12.0
    P[3, 2 + ANGLE_IDX["l_hip"]] += 35.0
    P[4, 0] += 30.0
    eb, er = limb_errors(f, ctx, P, shape, d, p)
    pad = 120   # cones moved out of the crop count as outside the silhouette too
    S = np.pad(f.sil > 0, pad)
    near = "r" if d > 0 else "l"
    keep = lambda n: n == "trunk" or n.startswith(near) or n.endswith(("thigh", "shank", "foot"))  # noqa: E731
    for k in range(len(P)):
        C = _cone_masks(P[k], shape, d, S.shape, f.origin - pad, keep)
        A = sum(c.sum() for c in C)
        outside = sum((c & ~S).sum() for c in C)
        covered = sum((c & S).sum() for c in C)
        want = (outside + S.sum() - min(covered, S.sum())) / (A + S.sum())
        assert abs(er[k] - want) < 0.04, (k, er[k], want)
    # (at the drawn posture a third of the outline lies inside the silhouette, where one
    # cone crosses another and the flat fill has no edge: E_b 0.33 there)
    assert er[0] < 0.02 and eb[0] < 0.4
    assert eb[4] > 0.8 and min(eb[1:]) > eb[0] + 0.2
    lp = log_pef(f, ctx, P, shape, d, p)
    assert np.allclose(lp, -(p.a_body * eb + (1 - p.a_body) * er) / p.s2)
    assert ctx.a == p.a_body
    for limb, a in (("l_leg", p.a_leg), ("l_arm", p.a_arm)):
        lc = limb_context(f, post, shape, d, limb, p)
        assert lc.a == a
        Q = np.tile(post, (3, 1))
        j = ANGLE_IDX["l_knee" if limb == "l_leg" else "l_elbow"]
        Q[1, 2 + j] += 25.0
        Q[2, 2 + j] -= 20.0
        lq = log_pef(f, lc, Q, shape, d, p)
        assert np.argmax(lq) == 0 and lq[0] > -0.3 / p.s2, (limb, lq)
    # a wider tau forgives more; no orientation term scores distance alone
    wide = PefParams(tau_frac=0.1)
    ebw, _ = limb_errors(f, body_context(f, d, wide), P[1:2], shape, d, wide)
    assert ebw[0] < eb[1]
    flat = PefParams(orient=0.0)
    ebf, erf = limb_errors(f, body_context(f, d, flat), P, shape, d, flat)
    assert np.allclose(erf, er) and ebf[0] <= eb[0] + 1e-6


def test_frame_contexts_residuals_occlusion_and_rasters(drawn):
    """Each limb's context on a frame drawn from the model at the posture: the residual
    is the silhouette the other parts' cones leave (inside the limb's own cones, its
    area R within reach), the occlusion mask the union of the parts drawn in front of
    it (body.depth_order: none in front of the near arm, the trunk and near limbs in
    front of the far ones); the bit raster holds each segment's own raster."""
    from mocap_bench.body import depth_order, forward_keypoints, near_side
    from mocap_bench.pose import KP, LIMBS
    from mocap_bench.vision.pef import LIMB_SEGMENTS, _raster, frame_contexts, to_working

    o, post, shape, d = drawn
    f = o.feats
    kps = forward_keypoints(to_working(post[None], f), shape, d)[0]
    order = depth_order(d)
    bits = _raster(f.shape, kps, shape, d, order, bits=True)
    assert bits.dtype == np.uint16
    for i, s in enumerate(order):
        one = _raster(f.shape, kps, shape, d, [s])
        assert one.dtype == np.uint8 and one.max() == 1
        assert np.array_equal((bits & (1 << i)) != 0, one > 0), s
    union = _raster(f.shape, kps, shape, d, order)
    S = f.sil > 0
    assert np.mean(union[S] > 0) > 0.97 and np.mean(S[union > 0]) > 0.9
    ctxs = frame_contexts(f, post, shape, d)
    near, far = near_side(d), "l" if near_side(d) == "r" else "r"
    assert set(ctxs) == set(LIMB_SEGMENTS)
    for limb, c in ctxs.items():
        own = _raster(f.shape, kps, shape, d, LIMB_SEGMENTS[limb]) > 0
        rest = _raster(f.shape, kps, shape, d, [s for s in order if s not in LIMB_SEGMENTS[limb]]) > 0
        res = c.imaps[1:-1, 1:-1, 1]
        assert np.array_equal(res > 0, S & ~rest), limb
        assert np.array_equal(c.imaps[1:-1, 1:-1, 0] > 0, S)
        if res.sum() > 100:   # a limb that shows (the far arm is a sliver of rounding)
            assert np.mean(own[res > 0]) > 0.85   # (the drawing rounds corners to pixels)
        # R: the residual within the limb's reach (1.1 x its length) of its root joint
        root = kps[KP[LIMBS[limb][0]]]
        reach = 1.1 * (shape.upper_arm + shape.forearm if limb.endswith("arm")
                       else shape.thigh + shape.shank + shape.foot)
        yy, xx = np.mgrid[:f.shape[0], :f.shape[1]]
        win = (np.abs(xx - root[0]) <= reach + 1) & (np.abs(yy - root[1]) <= reach + 1)
        assert res[win].sum() - 30 <= c.R <= res[win].sum(), limb
        first_front = max(order.index(s) for s in LIMB_SEGMENTS[limb]) + 1
        front = _raster(f.shape, kps, shape, d, order[first_front:]) > 0 if first_front < len(order) \
            else np.zeros(f.shape, bool)
        if c.omap is None:
            assert not front.any(), limb
        else:
            assert np.array_equal(c.omap[1:-1, 1:-1, 0] > 0, front), limb
        assert c.limb == limb and c.template.seg is not None
    assert ctxs[f"{near}_leg"].R > 300 and ctxs[f"{far}_leg"].R > 100
    assert ctxs[f"{near}_arm"].omap is None
    assert ctxs[f"{far}_arm"].omap is not None and ctxs[f"{far}_leg"].omap is not None
    # one limb asked: the same context as among all
    from mocap_bench.vision.pef import limb_context

    one = limb_context(f, post, shape, d, f"{far}_leg")
    assert np.array_equal(one.imaps, ctxs[f"{far}_leg"].imaps) and one.R == ctxs[f"{far}_leg"].R


@pytest.mark.parametrize("d", [1, -1])
def test_occluding_contour_cost_prefers_the_true_depth_order(d):
    """The near leg painted over the far one (lighter, as a real near limb is lit
    differently) leaves an edge along its outline inside the silhouette: the tracked
    posture costs less than its mirror (legs and arms exchanged, the same silhouette),
    in both walking directions; each point's cost is in [0, 1]; the legs alone count
    fewer points than legs and arm; a flat-coloured drawing, with no internal edge,
    costs about 1 a point; a limb over nothing costs nothing."""
    from mocap_bench.body import BodyShape
    from mocap_bench.pose import mirror_angles
    from mocap_bench.vision.pef import occluding_contour_cost

    shape = BodyShape.from_height(180.0)
    post = DRAWN_POST.copy()
    post[2:] = np.r_[25.0, 30.0, 25.0, 15.0, 5.0, -20.0, 20.0, -15.0, 40.0, -5.0]
    if d < 0:
        post[2:] = mirror_angles(post[None, 2:])[0]
    o = _draw(post, shape, d, shaded=True)
    mir = post.copy()
    mir[2:] = mirror_angles(post[None, 2:])[0]
    c_true, n_true = occluding_contour_cost(o.feats, post, shape, d)
    c_mir, n_mir = occluding_contour_cost(o.feats, mir, shape, d)
    assert n_true > 10 and n_mir > 10
    assert c_true / n_true < 0.8 * (c_mir / n_mir), (c_true / n_true, c_mir / n_mir)
    assert 0.0 <= c_true <= n_true and 0.0 <= c_mir <= n_mir
    c_leg, n_leg = occluding_contour_cost(o.feats, post, shape, d, arm=False)
    assert 0 < n_leg < n_true and c_leg <= c_true
    flat = _draw(post, shape, d)
    c_flat, n_flat = occluding_contour_cost(flat.feats, post, shape, d)
    assert c_flat / n_flat > 0.9
    # a wider search finds the edge from a posture a few pixels off
    off = post.copy()
    off[0] += 3.0 * d
    assert (occluding_contour_cost(o.feats, off, shape, d, search=4)[0]
            <= occluding_contour_cost(o.feats, off, shape, d, search=0)[0])


def test_edge_support_and_limb_chain(drawn):
    """edge_support: most of a limb's outline on the drawn image's edges at the drawn
    posture, little of it once the limb is moved well away; limb_chain: each cone's
    start and axis, the next cone starting where the last ends, as body.cone_ends has
    them (feet from heel to toe)."""
    from mocap_bench.body import SEGMENTS, cone_ends, forward_keypoints
    from mocap_bench.pose import ANGLE_IDX
    from mocap_bench.vision.pef import LIMB_SEGMENTS, edge_support, limb_chain, limb_context

    o, post, shape, d = drawn
    f = o.feats
    ctx = limb_context(f, post, shape, d, "r_leg")
    at = edge_support(f, ctx, post, shape, d)
    moved = post.copy()
    moved[2 + ANGLE_IDX["r_hip"]] += 40.0
    away = edge_support(f, ctx, moved, shape, d)
    assert 0.5 < at <= 1.0 and away < at - 0.3, (at, away)
    assert edge_support(f, ctx, post, shape, d, tol=0.0) < at
    kps = forward_keypoints(post[None], shape, d)
    for limb in ("l_arm", "r_arm", "l_leg", "r_leg"):
        p0, v = limb_chain(post[None], shape, d, limb)
        idx = [i for i, sg in enumerate(SEGMENTS) if sg[0] in LIMB_SEGMENTS[limb]]
        a, b = cone_ends(kps, shape, d, idx)
        assert p0.dtype == np.float32 and p0.shape == (1, len(idx), 2)
        assert np.allclose(p0, a, atol=1e-3) and np.allclose(p0 + v, b, atol=1e-3), limb


def test_pef_templates_params_lookups_and_points(drawn):
    """The PEF's pieces against direct computations: a template's interior grid and
    contour points; the arms' sparser sampling; each limb kind's eq. 8 weight; bilinear
    lookups with the padding outside; the oriented chamfer cost; the padded maps; the
    sample points of a cone on its axis and sides; a scaled body cached."""
    from mocap_bench.body import SEGMENT_NAMES
    from mocap_bench.vision.pef import (_FAR, PefParams, _contour_cost, _edge_maps, _gather_xy,
                                        _points, _scaled, _stack, _template, _unit_axes,
                                        _coefficients, make_template, to_working)

    t = make_template(("l_thigh", "l_shank"), 3, 2, 4)
    assert t.seg.tolist() == [SEGMENT_NAMES.index("l_thigh"), SEGMENT_NAMES.index("l_shank")]
    assert np.allclose(t.iu, [1 / 6, 1 / 6, 0.5, 0.5, 5 / 6, 5 / 6]) and np.allclose(t.iv, [-0.75, 0.75] * 3)
    assert np.allclose(t.cu, np.r_[np.linspace(0.08, 0.92, 4), np.linspace(0.08, 0.92, 4), 1, 1, 1])
    assert np.allclose(t.cv, np.r_[np.ones(4), -np.ones(4), np.zeros(3)])
    assert np.isnan(t.cap[:8]).all() and np.allclose(np.degrees(t.cap[8:]), [-50, 0, 50])
    assert np.allclose(make_template(("trunk",), 2, 1, 2).iv, 0.0)
    p = PefParams()
    arm, leg = _template(("l_upper_arm", "l_forearm"), p), _template(("l_thigh",), p)
    assert len(arm.iu) == p.arm_ku * p.arm_kv and len(arm.cu) == 2 * p.arm_kc + 3
    assert len(leg.iu) == p.ku * p.kv and len(leg.cu) == 2 * p.kc + 3
    dense = _template(("l_upper_arm", "l_forearm"), p, dense=True)
    assert len(dense.iu) == p.ku * p.kv and _template(("l_thigh",), p) is leg
    assert (p.a_for("l_arm"), p.a_for("r_leg"), p.a_for("body")) == (p.a_arm, p.a_leg, p.a_body)
    # bilinear lookups; outside the crop the padding's values (replicated)
    m = np.zeros((4, 5, 1), np.float32)
    m[1:-1, 1:-1, 0] = np.arange(6, dtype=np.float32).reshape(2, 3) * 10
    g = _gather_xy(m, np.array([[0.0, 0.5, 1.25, -3.0]]), np.array([[0.0, 0.0, 0.5, 0.0]]))
    assert np.allclose(g[0, :, 0], [0.0, 5.0, 0.5 * (10 + 40) * 0.75 + 0.5 * (20 + 50) * 0.25, 0.0],
                       atol=0.2)
    # the oriented chamfer: distance alone without orientation, the gradient's agreement
    gmap = np.array([[[0.0, 1.0, 0.0], [1.0, -1.0, 0.0], [10.0, 1.0, 0.0]]], np.float32)
    nx, ny = np.array([[1.0, 1.0, 1.0]]), np.array([[0.0, 0.0, 0.0]])
    c0 = _contour_cost(gmap, nx, ny, tau=2.0, orient=0.0)
    assert np.allclose(c0, [[0.0, 0.5, 1.0]])
    c1 = _contour_cost(gmap, nx, ny, tau=2.0, orient=0.6)
    # point 0: on an edge whose gradient is along the normal (cos 2t = 1): no cost;
    # point 1: half the distance, gradient across the normal (cos 2t = -1): 1 - 0.5 * 0.4
    assert np.allclose(c1, [[0.0, 1.0 - 0.5 * 0.4, 1.0]])
    ny2 = np.array([[1.0, 1.0, 1.0]]) / np.sqrt(2)
    nx2 = ny2.copy()        # 45 degrees: cos^2 = 1/2 against a gradient along x
    assert np.allclose(_contour_cost(gmap[:, :1], nx2[:, :1], ny2[:, :1], 2.0, 0.6), 1 - (0.4 + 0.6 * 0.5))
    # padded maps: the crop inside, far edges and zeros outside
    o, post, shape, d = drawn
    f = o.feats
    cm = _edge_maps(f)
    assert cm.shape == (f.shape[0] + 2, f.shape[1] + 2, 3) and _edge_maps(f) is cm
    assert np.array_equal(cm[1:-1, 1:-1, 0], f.dt) and np.all(cm[0, :, 0] == _FAR)
    assert np.array_equal(cm[1:-1, 1:-1, 1], f.c2) and np.array_equal(cm[1:-1, 1:-1, 2], f.s2)
    im, om = _stack(f, f.sil * 0.5, np.zeros(f.shape, bool))
    assert om is None and im.shape == cm.shape[:2] + (2,) and np.all(im[0] == 0)
    assert np.array_equal(im[1:-1, 1:-1, 0], f.sil) and np.allclose(im[1:-1, 1:-1, 1], 0.5 * f.sil)
    occ = np.zeros(f.shape, bool)
    occ[3, 4] = True
    _, om = _stack(f, f.sil, occ)
    assert om.shape == cm.shape[:2] + (1,) and om[4, 5, 0] == 1.0 and om.sum() == 1.0
    # sample points: interior on the axis at v = 0, sides at +-r, the cap beyond the end
    tt = make_template(("l_thigh",), 2, 1, 2)
    radii = np.array([[4.0, 2.0]])
    c = _coefficients(tt, radii, 0.0)
    x0, y0, ex, ey, L = _unit_axes(np.array([[[10.0, 20.0]]]), np.array([[[0.0, 30.0]]]))
    assert np.allclose([ex[0, 0], ey[0, 0], L[0, 0]], [0.0, 1.0, 30.0])
    x, y = _points(x0, y0, ex, ey, L, c)
    assert np.allclose(x[0, 0, :2], 10.0) and np.allclose(y[0, 0, :2], [27.5, 42.5])
    # contour sides at the local radius, left and right of the axis
    side_r = 4.0 + np.array([0.08, 0.92]) * (2.0 - 4.0)
    assert np.allclose(x[0, 0, 2:4], 10.0 - side_r) and np.allclose(x[0, 0, 4:6], 10.0 + side_r)
    assert np.allclose([x[0, 0, 7], y[0, 0, 7]], [10.0, 20.0 + 30.0 + 2.0])   # the cap middle
    assert _coefficients(tt, radii, 0.0) is c
    # the working body: scaled once, by the feature scale
    assert _scaled(shape, 0.5) is _scaled(shape, 0.5)
    assert _scaled(shape, 0.5).height == pytest.approx(0.5 * shape.height)
    w = to_working(post[None], f)
    assert np.allclose(w[0, :2], post[:2] * f.scale - f.origin) and np.allclose(w[0, 2:], post[2:])


def test_gltf_reader_quaternions_and_accessors():
    """gltf_read.quat_matrix is the rotation of any unit xyzw quaternion (Rodrigues'
    formula for its axis and angle); accessor reads each component type at its view's
    and its own byte offsets."""
    from types import SimpleNamespace as NS

    from mocap_bench.io.gltf_read import accessor, quat_matrix

    rng = np.random.default_rng(12)
    for _ in range(5):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        ang = rng.uniform(-np.pi, np.pi)
        q = np.r_[axis * np.sin(ang / 2), np.cos(ang / 2)]
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
        assert np.allclose(quat_matrix(q), R, atol=1e-12)
    data = {5126: np.arange(6, dtype=np.float32), 5125: np.arange(6, dtype=np.uint32) * 3,
            5123: np.arange(6, dtype=np.uint16) + 7}
    for comp, arr in data.items():
        blob = b"\x00" * 8 + arr.tobytes()
        gl = NS(accessors=[NS(bufferView=0, componentType=comp, count=2, type="VEC2", byteOffset=4)],
                bufferViews=[NS(byteOffset=8)])
        got = accessor(gl, blob, 0)
        step = arr.itemsize
        assert np.array_equal(got, np.frombuffer(blob, arr.dtype, 4, 8 + 4).reshape(2, 2)), comp
        assert got.shape == (2, 2) and got[0, 0] == arr[4 // step]
        gl.accessors[0].type, gl.accessors[0].count, gl.accessors[0].byteOffset = "SCALAR", 3, None
        assert np.array_equal(accessor(gl, blob, 0)[:, 0], arr[:3])


def test_live_viewer_server_binds_localhost_and_stops(tmp_path, capsys):
    """--live's server, in this process: rerun's gRPC server and web viewer started on
    free ports of 127.0.0.1 (the printed addresses say so, and the gRPC port accepts a
    connection there), the recording streamed to it and to the file, and stop() ends
    the server's whole process group."""
    import re
    import socket
    import time

    from mocap_bench.io.rerun_log import RerunSink, _free_port

    a, b = _free_port(), _free_port()
    assert 1024 <= a <= 65535 and 1024 <= b <= 65535
    with socket.socket() as s:      # free: it can be bound again at once
        s.bind(("127.0.0.1", a))
    sink = RerunSink(tmp_path / "live.rrd", live=True)
    try:
        m = re.fullmatch(r"rerun\+http://127\.0\.0\.1:(\d+)/proxy", sink.url)
        assert m, sink.url
        out = capsys.readouterr().out
        assert re.search(r"rerun live: open http://127\.0\.0\.1:\d+/\?url=" + re.escape(sink.url), out), out
        port = int(m.group(1))
        ok = False
        for _ in range(50):
            with socket.socket() as s:
                s.settimeout(0.2)
                ok = s.connect_ex(("127.0.0.1", port)) == 0
            if ok:
                break
            time.sleep(0.1)
        assert ok
        proc = sink.server
        assert proc is not None and proc.poll() is None
        sink.close()
        assert (tmp_path / "live.rrd").is_file()
    finally:
        sink.stop()
    assert sink.server is None and proc.poll() is not None
    sink.stop()                     # twice: nothing left to stop


def test_eq6_samples_spread_by_l_times_both_phases_std_scaled_and_clamped(assets):
    """With q = 1 (no motion constraint) every angle is drawn around the eq. 6 mean with
    std max(l (s_t + s_{t-1}), min_std) x scale, the model's std at both phases; then
    clamped to the valid intervals (both ends)."""
    from mocap_bench.motion.model import MotionModel
    from mocap_bench.pose import ANGLE_IDX
    from mocap_bench.tracking.dynamics import propagate

    m = MotionModel.load(assets / "model_default.npz")
    names = ("l_hip", "l_knee", "l_ankle")
    cols = [ANGLE_IDX[x] for x in names]
    wide = np.tile([[-500.0, 500.0]], (10, 1))
    p = DynamicsParams(q=1.0)
    phase = 40.0
    u_t, s_t = m.at_phase(np.array(phase))
    u_p, s_p = m.at_phase(np.array(phase - 1.3))
    start = np.tile(u_p[cols] + np.array([6.0, -4.0, 2.0]), (20000, 1))
    for scale in (1.0, 2.5):
        out = propagate(start, names, m, phase, phase - 1.3, p, np.random.default_rng(2),
                        scale=scale, intervals=wide)
        mean = predict_mean(start[0], u_t[cols], u_p[cols], p)
        sd = np.maximum(p.l * (s_t[cols] + s_p[cols]), p.min_std) * scale
        assert np.allclose(out.mean(0), mean, atol=0.05 * sd.max())
        assert np.allclose(out.std(0), sd, rtol=0.03), (scale, out.std(0), sd)
    # clamped to the intervals: both ends hold
    tight = wide.copy()
    tight[cols] = np.c_[mean - 0.5, mean + 0.5]
    out = propagate(start, names, m, phase, phase - 1.3, p, np.random.default_rng(3),
                    scale=3.0, intervals=tight)
    assert np.allclose(out.min(0), mean - 0.5) and np.allclose(out.max(0), mean + 0.5)
    out = propagate(start, names, m, phase, phase - 1.3, p, np.random.default_rng(3))
    assert np.all(out >= m.intervals[cols, 0]) and np.all(out <= m.intervals[cols, 1])


def test_evaluate_swap_threshold_is_more_than_five_degrees():
    """A frame counts as swapped when exchanging the legs would cut their mean error by
    more than 5 degrees -- 5.5 counts, 4.5 does not, exactly 5 does not."""
    from mocap_bench.evaluate import evaluate_arrays
    from mocap_bench.pose import ANGLE_NAMES

    gt = np.zeros((3, 10))
    il, ir = ANGLE_NAMES.index("l_hip"), ANGLE_NAMES.index("r_hip")
    gt[:, il], gt[:, ir] = 10.0, -10.0
    est = gt.copy()
    # the hips exchanged and moved back by x: legs error 2 (20 - x) / 6, mirrored 2 x / 6,
    # so the gain of exchanging them is (40 - 4 x) / 6
    for k, cut in enumerate((5.5, 4.5, 5.0)):
        x = (40.0 - 6.0 * cut) / 4.0
        est[k, il], est[k, ir] = -10.0 + x, 10.0 - x
    r = evaluate_arrays(gt, est)
    assert r.swap_rate == pytest.approx(1 / 3)


def test_keypoint_error_is_per_frame_over_that_frame_body_height():
    """The 2D keypoint error is each frame's mean distance over that frame's own body
    height (its keypoints' vertical extent / 0.9), averaged: a walker twice as tall in
    half the frames (she comes nearer) with the same pixel error scores half there."""
    from mocap_bench.evaluate import evaluate_arrays

    gt = np.zeros((4, 10))
    kp = np.zeros((4, 17, 2))
    kp[:, :, 1] = np.linspace(0, 90, 17)[None]
    kp[2:, :, 1] *= 2.0                            # 180 px tall in frames 2 and 3
    est = kp + np.array([3.0, 4.0])                # 5 px everywhere
    r = evaluate_arrays(gt, gt, kp, est)
    want = np.mean([100 * 5 / (90 / 0.9)] * 2 + [100 * 5 / (180 / 0.9)] * 2)
    assert r.kp_error_pct == pytest.approx(want)


def test_track_writer_blanks_lost_rows_and_reads_unknown_directions(tmp_path, assets):
    """A ``lost`` result is a blank row whatever it still carries (a stale posture,
    keypoints, phase, limbs); a tracked result whose direction is unknown (0) is read
    in the summary's direction (the events are those of the same track with -1 given);
    a one-particle limb has spread 0 and ESS 1, not "no particles"."""
    from mocap_bench.io.tables import read_events_csv, read_joints_csv, read_sd_csv
    from mocap_bench.io.track_writer import TrackWriter, limb_spread
    from mocap_bench.pose import ANGLE_IDX, LIMBS
    from mocap_bench.tracking.results import FrameResult, LimbState

    fps, n = 25.0, 80
    ang, post, kps = _left_walk(assets, fps, n, 300.0)
    rng = np.random.default_rng(5)

    def limbs_at(i):
        out = {}
        for limb, names in LIMBS.items():
            p = ang[i, [ANGLE_IDX[k] for k in names]] + rng.standard_normal((50, len(names)))
            out[limb] = LimbState(limb, names, p, np.zeros(50), 50.0, p.mean(0))
        return out

    stale = {30, 31}
    tracks = {}
    for name, d in (("given", -1), ("unknown", 0)):
        w = TrackWriter(tmp_path / name, fps)
        for i in range(n):
            status = "lost" if i in stale else "tracking"
            w.add(FrameResult(i, i / fps, status, post[i], 12.0, kps[i], limbs=limbs_at(i),
                              direction=d))
        tracks[name] = w.close({"body_height_px": 300.0, "fps": fps, "direction": -1})
    t = read_posture_csv(tmp_path / "given" / "posture.csv")
    bad = np.isin(np.arange(n), list(stale))
    assert np.isnan(t.xy[bad]).all() and np.isnan(t.angles[bad]).all()
    assert np.isnan(t.phase[bad]).all() and np.isfinite(t.phase[~bad]).all()
    _, jk = read_joints_csv(tmp_path / "given" / "joints2d.csv")
    assert np.isnan(jk[bad]).all() and np.isfinite(jk[~bad]).all()
    _, sd, es = read_sd_csv(tmp_path / "given" / "posture_sd.csv")
    assert np.isnan(sd[bad]).all() and np.isnan(es[bad]).all() and np.isfinite(es[~bad]).all()
    # the stale frames split the track into two passes, both walking left
    assert tracks["given"]["passes"] == [{"first": 0, "last": 29, "direction": -1},
                                         {"first": 32, "last": 79, "direction": -1}]
    ev_given = read_events_csv(tmp_path / "given" / "gait_events.csv")
    ev_unknown = read_events_csv(tmp_path / "unknown" / "gait_events.csv")
    assert len(ev_given) >= 6
    assert [(e.frame, e.side, e.event) for e in ev_unknown] == \
        [(e.frame, e.side, e.event) for e in ev_given]
    assert tracks["unknown"]["direction"] == -1
    # a limb of one particle: no spread, ESS 1 (NaN means no particles at all)
    names = LIMBS["l_leg"]
    one = LimbState("l_leg", names, ang[:1, [ANGLE_IDX[k] for k in names]], np.zeros(1),
                    1.0, ang[0, [ANGLE_IDX[k] for k in names]])
    sd1, es1 = limb_spread(FrameResult(0, 0.0, "tracking", post[0], 0.0, kps[0],
                                       limbs={"l_leg": one}))
    assert np.allclose(sd1[[ANGLE_IDX[k] for k in names]], 0.0) and es1[2] == 1.0
    assert np.isnan(es1[[0, 1, 3]]).all()


def test_track_writer_times_cadence_and_folder(tmp_path, assets):
    """Velocities and gait over the frames' own times when every row has one (a 30 fps
    clock in a container that says 25: 1.2 times the per-frame rates, not the fps's),
    the cadence from the track's phase, a folder that already exists (``track`` makes it
    first) and NumPy numbers in the summary."""
    import json

    from mocap_bench.body import BodyShape, forward_keypoints
    from mocap_bench.io.track_writer import TrackWriter
    from mocap_bench.motion.gait import cadence_from_phase
    from mocap_bench.tracking.results import FrameResult

    fps, n = 25.0, 60
    t_true = np.arange(n) / 30.0
    ang = np.zeros((n, 10))
    ang[:, 2] = 20.0 * np.sin(2 * np.pi * t_true)        # l_hip, 1 Hz
    ang[:, 7] = -ang[:, 2]
    ang[:, 3] = ang[:, 8] = 10.0
    shape = BodyShape.from_height(300.0)
    post = np.c_[100.0 + 4.0 * np.arange(n), np.full(n, 250.0), ang]
    kps = forward_keypoints(post, shape, 1)
    phase = (100.0 * t_true * 1.0) % 100.0                # one cycle per second
    out = tmp_path / "t"
    out.mkdir()
    w = TrackWriter(out, fps)
    for i in range(n):
        w.add(FrameResult(i, float(t_true[i]), "tracking", post[i], float(phase[i]), kps[i],
                          direction=1))
    s = w.close({"body_height_px": np.float32(300.0), "fps": np.float32(fps), "direction": 1})
    t = read_posture_csv(out / "posture.csv")
    inner = np.r_[5:n - 5]
    fd = np.gradient(ang[:, 2], t_true)
    assert np.allclose(t.velocities[inner, 2], fd[inner], atol=0.03 * np.abs(fd).max())
    assert json.loads((out / "summary.json").read_text())["body_height_px"] == 300.0
    # gait on the same clock: one cycle a second is 120 steps/min and a 1-s stride,
    # not the 100 and 1.2 s that the container's 25 fps would make of 30-fps frames
    g = s["gait"]
    # (the phase's and the hips' own rate, both 120; no silhouette in these results)
    assert g["cadence_source"] == "phase+legs" and g["cadence_spm"] == pytest.approx(120.0, rel=1e-3)
    assert g["cadence_estimates"]["phase"] == pytest.approx(
        cadence_from_phase(phase, np.ones(n, bool), 1, fps, time_s=t_true))
    assert g["cadence_estimates"]["phase"] == pytest.approx(120.0, rel=1e-6)
    assert "feet" not in g["cadence_estimates"]
    # the legs' estimate reads the left hip minus the right one, nothing else (the
    # writer's columns: x, y, then the angles)
    import mocap_bench.io.track_writer as tw

    seen = {}
    real = tw.gait_parameters

    def spy(*args, **kw):
        seen.update(kw)
        return real(*args, **kw)

    try:
        tw.gait_parameters = spy
        w2 = TrackWriter(tmp_path / "t2", fps)
        for i in range(n):
            w2.add(FrameResult(i, float(t_true[i]), "tracking", post[i], float(phase[i]),
                               kps[i], direction=1))
        w2.close({"body_height_px": 300.0, "fps": fps, "direction": 1})
    finally:
        tw.gait_parameters = real
    assert np.array_equal(seen["hip_diff"], post[:, 2 + 2] - post[:, 2 + 7])
    assert g["stride_time_s"]["mean"] == pytest.approx(1.0, abs=0.02)
    assert g["speed_h_per_s"] == pytest.approx(4.0 * 30.0 / 300.0, rel=0.02)
    with pytest.raises(ValueError, match="^no frames to write$"):
        TrackWriter(tmp_path / "v", fps).close({})


def test_foreground_shadow_edges_ratio_bounds_and_noise_floors():
    """The shadow rules at their edges: a dimmed textured patch goes as a whole, its
    border rows and columns too (the texture test's box covers every candidate); of
    two patches of the floor's chromaticity only the one within the shadow's brightness
    range goes; a floor whose texture is within its noise is flat (no texture evidence);
    a weak difference joins a strong region only above the pixel's own noise."""
    from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask

    P = SilhouetteParams(open_px=0, close_px=0, fill_holes=False, k_weak=0.0)
    rng = np.random.default_rng(7)
    tex = np.repeat(rng.integers(60, 200, (40, 60, 1)), 3, axis=2).astype(np.uint8)
    sh = tex.copy()
    sh[5:35, 5:25] = (0.6 * tex[5:35, 5:25]).astype(np.uint8)
    m = foreground_mask(sh, tex, P)
    assert m[5:35, 5:25].mean() < 0.05
    assert m[5:35, 5].sum() + m[5:35, 24].sum() + m[5, 5:25].sum() + m[34, 5:25].sum() <= 4
    # a flat coloured floor: a patch dimmed to 0.6 is shadow, one dimmed to 0.25 is not
    cbg = np.zeros_like(tex)
    cbg[:] = (60, 120, 180)
    two = cbg.copy()
    two[5:35, 5:25] = (36, 72, 108)
    two[5:35, 35:55] = (15, 30, 45)
    m = foreground_mask(two, cbg, P)
    assert not m[5:35, 5:25].any() and m[5:35, 35:55].all()
    # a grey floor whose texture (std ~3) is within its noise (3 grey levels): flat, so
    # a dimmed patch of it is kept (nothing tells it from dark clothes); without the
    # noise the same texture is evidence and the patch is shadow
    low = np.repeat(120 + rng.integers(-5, 6, (40, 60, 1)), 3, axis=2).astype(np.uint8)
    dim = low.copy()
    dim[5:35, 5:25] = (0.6 * low[5:35, 5:25]).astype(np.uint8)
    noise = np.full((40, 60), 3.0, np.float32)
    assert foreground_mask(dim, low, P, noise)[8:32, 8:22].all()
    assert foreground_mask(dim, low, P)[8:32, 8:22].mean() < 0.2
    # hysteresis against the pixel's noise: +8 next to +50 joins where the noise is 1
    # (weak threshold 6), not where it is 4 (2.5 x 4 = 10)
    W = SilhouetteParams(open_px=0, close_px=0, fill_holes=False)
    bg = np.full((40, 60, 3), 100, np.uint8)
    f = bg.copy()
    f[10:30, 10:20] += 50
    f[10:30, 20:30] += 8
    quiet, loud = np.ones((40, 60), np.float32), np.full((40, 60), 4.0, np.float32)
    assert foreground_mask(f, bg, W, quiet)[12:28, 22:28].all()
    m = foreground_mask(f, bg, W, loud)
    assert not m[10:30, 21:30].any() and m[12:28, 12:18].all()


def test_a_soft_shadow_keeps_the_floors_fine_texture():
    """A contact shadow's brightness ramps over a few pixels: the ramp dominates a 7x7
    window's plain correlation with the floor, but a linear ramp passes a Gaussian
    high-pass untouched as zero, so the high-passed frame and floor still correlate
    (the floor's grain, dimmed); something else on the floor does not, either way.  The
    background's spread returned is the plain one (what the flat-floor test needs)."""
    import cv2

    from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask, texture_correlation

    rng = np.random.default_rng(11)
    grain = cv2.GaussianBlur(rng.normal(0, 8, (40, 60)).astype(np.float32), (0, 0), 0.7)
    bg = np.repeat(np.clip(130 + grain, 0, 255)[..., None], 3, axis=2).astype(np.uint8)
    box = np.zeros((40, 60), np.float32)
    box[12:28, 7:23] = 1.0
    k = 1.0 - 0.55 * cv2.GaussianBlur(box, (0, 0), 3.0)   # a soft shadow, down to ~0.5
    frame = np.clip(bg * k[..., None], 0, 255).astype(np.uint8)
    other = rng.integers(40, 120, (20, 20, 3)).astype(np.uint8)
    frame[10:30, 35:55] = other
    plain, sd0 = texture_correlation(frame, bg, 7)
    hp, sd1 = texture_correlation(frame, bg, 7, highpass=1.5)
    ramp, obj = (slice(13, 27), slice(8, 22)), (slice(13, 27), slice(38, 52))
    assert np.median(hp[ramp]) > 0.6 and np.median(hp[ramp]) > np.median(plain[ramp]) + 0.2
    assert np.median(hp[obj]) < 0.3 and np.median(plain[obj]) < 0.3
    np.testing.assert_array_equal(sd0, sd1)
    P = dict(open_px=0, close_px=0, fill_holes=False)
    on = foreground_mask(frame, bg, SilhouetteParams(ncc_highpass=1.5, **P))
    off = foreground_mask(frame, bg, SilhouetteParams(ncc_highpass=0.0, **P))
    assert on[ramp].mean() < 0.1 and on[obj].mean() > 0.9
    assert off[ramp].mean() > 0.9 and off[obj].mean() > 0.9


def test_the_high_passed_shadow_test_speaks_where_the_floor_is_grey():
    """The same soft shadow on a coloured floor: there the chromaticity test carries the
    colour's evidence, and the high-passed texture test is not asked (it is for grey
    backgrounds, where the chromaticity says nothing) -- the plain test alone decides, as
    with the option off.  On the grey floor the option's default calls it shadow."""
    import cv2

    from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask

    rng = np.random.default_rng(11)
    grain = cv2.GaussianBlur(rng.normal(0, 8, (40, 60)).astype(np.float32), (0, 0), 0.7)
    box = np.zeros((40, 60), np.float32)
    box[12:28, 7:23] = 1.0
    k = 1.0 - 0.55 * cv2.GaussianBlur(box, (0, 0), 3.0)
    ramp = (slice(13, 27), slice(8, 22))
    P = dict(open_px=0, close_px=0, fill_holes=False)
    out = {}
    for name, rgb in (("grey", (130, 130, 130)), ("green", (90, 150, 70))):
        bg = np.clip(np.array(rgb, np.float32)[None, None, :] + grain[..., None], 0, 255).astype(np.uint8)
        frame = np.clip(bg * k[..., None], 0, 255).astype(np.uint8)
        out[name] = (foreground_mask(frame, bg, SilhouetteParams(**P)),
                     foreground_mask(frame, bg, SilhouetteParams(ncc_highpass=0.0, **P)))
    assert SilhouetteParams().ncc_highpass > 0
    assert out["grey"][0][ramp].mean() < 0.1 and out["grey"][1][ramp].mean() > 0.9
    np.testing.assert_array_equal(out["green"][0], out["green"][1])
    assert out["green"][0][ramp].mean() > 0.8   # mostly foreground, as with it off
    # one frame, a grey floor beside a green one, a shadow on each: decided per pixel
    both_bg = np.hstack([np.clip(np.array(rgb, np.float32)[None, None, :] + grain[..., None],
                                 0, 255).astype(np.uint8)
                         for rgb in ((130, 130, 130), (90, 150, 70))])
    both = np.clip(both_bg * np.hstack([k, k])[..., None], 0, 255).astype(np.uint8)
    m = foreground_mask(both, both_bg, SilhouetteParams(**P))
    np.testing.assert_array_equal(m[:, :60], out["grey"][0])
    np.testing.assert_array_equal(m[:, 60:], out["green"][0])


def test_the_listed_survivors_carry_known_reasons(tmp_path):
    """tests/mutation_survivors.csv: every row names a mutant of a configured core module
    and one of the report's reason kinds with its own why; a file with an unknown kind is
    refused with its name and the mutant."""
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    mr = load_script("mutation_report")
    listed = mr.read_listed()
    assert len(listed) >= 100
    cfg = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]
    mods = [c.removesuffix(".py").removesuffix("/*").replace("/", ".") for c in cfg]
    for name, (kind, _) in listed.items():
        assert kind in mr.REASONS and "__mutmut_" in name
        assert any(name.startswith(m + ".") for m in mods), name
    import csv

    with (root / "tests/mutation_survivors.csv").open(newline="") as f:
        assert all(len(r["why"]) > 10 for r in csv.DictReader(f))
    bad = tmp_path / "s.csv"
    bad.write_text("mutant,reason,why,change\nmocap_bench.body.x_f__mutmut_1,fine,because,x\n")
    with pytest.raises(ValueError, match="mocap_bench.body.x_f__mutmut_1.*'fine'"):
        mr.read_listed(bad)


def test_gltf_reader_places_a_mesh_under_nodes_without_their_own_pose():
    """gltf_read.world_triangles on a hand-made file: a root node with no translation or
    rotation (glTF's defaults: none, identity) over a child whose rotation the animation
    sets (90 deg about z at the keyframe) and a second child moved 1 m along x: the
    triangle comes out rotated, the other moved, the root adding nothing, and the faces
    as (F, 3) vertex indices."""
    from types import SimpleNamespace as NS

    from mocap_bench.io.gltf_read import world_triangles

    tri = np.array([[1, 0, 0], [0, 2, 0], [0, 0, 3]], np.float32)
    idx = np.array([0, 1, 2], np.uint16)
    q = np.array([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)], np.float32)
    parts = [tri.tobytes(), idx.tobytes() + b"\x00\x00", q.tobytes()]
    offs = np.cumsum([0] + [len(p) for p in parts])[:-1]
    blob = b"".join(parts)
    acc = [NS(bufferView=0, componentType=5126, count=3, type="VEC3", byteOffset=0),
           NS(bufferView=1, componentType=5123, count=3, type="SCALAR", byteOffset=0),
           NS(bufferView=2, componentType=5126, count=1, type="VEC4", byteOffset=0)]
    views = [NS(byteOffset=int(o)) for o in offs]
    prim = NS(attributes=NS(POSITION=0), indices=1, material=0)
    nodes = [NS(translation=None, rotation=None, mesh=None, children=[1, 2]),
             NS(translation=None, rotation=None, mesh=0, children=None),
             NS(translation=[1.0, 0.0, 0.0], rotation=None, mesh=1, children=None)]
    anim = NS(channels=[NS(sampler=0, target=NS(node=1, path="rotation"))],
              samplers=[NS(output=2)])
    gl = NS(nodes=nodes, meshes=[NS(primitives=[prim], name="a"), NS(primitives=[prim], name="b")],
            animations=[anim], scenes=[NS(nodes=[0])], scene=0, accessors=acc, bufferViews=views)
    out = world_triangles(gl, blob, 0)
    assert [name for *_, name in out] == ["a", "b"]
    (va, fa, ma, _), (vb, fb, _, _) = out
    np.testing.assert_allclose(va, [[0, 1, 0], [-2, 0, 0], [0, 0, 3]], atol=1e-6)   # z by 90 deg
    np.testing.assert_allclose(vb, tri + [1, 0, 0], atol=1e-6)
    assert fa.shape == (1, 3) and fa.tolist() == [[0, 1, 2]] and ma == 0


def test_evaluate_where_truth_or_keypoints_are_partial(tmp_path):
    """A frame the truth does not know is left out (not every frame); keypoints need
    both sides (one side alone: no keypoint error); each frame's keypoint error is over
    its own body height (a walker going down a slope); frames a joints file lacks are
    unknown there, on either side; the table's overall line is the overall error."""
    import pytest

    from mocap_bench.evaluate import evaluate_arrays, evaluate_files
    from mocap_bench.io.tables import PostureTable, write_joints_csv, write_posture_csv

    rng = np.random.default_rng(4)
    gt = rng.normal(0, 15, (6, 10))
    est = gt + 2.0
    gt[2, 4] = np.nan                         # the truth's ankle unknown in one frame
    r = evaluate_arrays(gt, est)
    assert r.legs == pytest.approx(2.0) and r.overall == pytest.approx(2.0)
    gk = np.zeros((6, 17, 2))
    gk[..., 1] = np.linspace(10, 190, 17)[None] + 50.0 * np.arange(6)[:, None]  # lower each frame
    ek = gk + np.array([6.0, 8.0])            # 10 px off in every frame
    assert np.isnan(evaluate_arrays(gt, est, gk, None).kp_error_pct)
    assert np.isnan(evaluate_arrays(gt, est, None, ek).kp_error_pct)
    assert evaluate_arrays(gt, est, gk, ek).kp_error_pct == pytest.approx(100 * 10 / (180 / 0.9))

    def table(a):
        n = len(a)
        return PostureTable(np.arange(n), np.arange(n) / 25.0, ["tracking"] * n,
                            np.zeros((n, 2)), np.zeros(n), a, np.zeros_like(a))

    write_posture_csv(tmp_path / "gt.csv", table(np.nan_to_num(gt)))
    write_posture_csv(tmp_path / "est.csv", table(est))
    write_joints_csv(tmp_path / "gj.csv", np.arange(1, 6), gk[1:])   # frame 0 missing
    write_joints_csv(tmp_path / "ej.csv", np.arange(5), ek[:5])      # frame 5 missing
    r = evaluate_files(tmp_path / "gt.csv", tmp_path / "est.csv", tmp_path / "gj.csv",
                       tmp_path / "ej.csv")
    assert r.kp_error_pct == pytest.approx(100 * 10 / (180 / 0.9))
    r1 = evaluate_files(tmp_path / "gt.csv", tmp_path / "est.csv", tmp_path / "gj.csv", None)
    assert np.isnan(r1.kp_error_pct)
    line = [ln for ln in r.table().splitlines() if ln.startswith("overall")]
    assert line == [f"{'overall':12s} {r.overall:9.2f}"]


def test_bvh_default_style_and_the_motion_rows(tmp_path):
    """bvh_text's default naming is CMU's, write_bvh writes the style it is given, and
    the MOTION rows are fixed four-decimal numbers (not exponents)."""
    import re

    from mocap_bench.body import BodyShape
    from mocap_bench.io.bvh import bvh_text, write_bvh

    shape = BodyShape.from_height(1.7)
    ang = np.linspace(-20, 40, 30).reshape(3, 10)
    root = np.array([[0.1, 0.9, 0.0], [0.2, 0.91, 0.01], [0.3, 0.9, 0.0]])
    text = bvh_text(ang, root, 25.0, shape)
    assert text == bvh_text(ang, root, 25.0, shape, style="cmu")
    write_bvh(tmp_path / "s.bvh", ang, root, 25.0, shape, style="snake")
    snake = (tmp_path / "s.bvh").read_text()
    assert "ROOT pelvis" in snake and "JOINT left_thigh" in snake and "Hips" not in snake
    rows = text.split("Frame Time: 0.040000\n")[1].splitlines()
    assert len(rows) == 3
    for r in rows:
        assert all(re.fullmatch(r"-?\d+\.\d{4}", v) for v in r.split()), r


def test_avatar_summary_fields_each_on_their_own(tmp_path):
    """Each summary.json field is used when present whatever the others: a direction
    without a height, a height without a direction, a width without either; a width
    outside 0.5-2 is no width (1), 0.5 and 2 are; without a direction the path decides,
    from the first known frame to the last (a step back at either end or equal ends
    still walk the way the ends say); an untimed track plays at 25 fps."""
    import json

    from mocap_bench.avatar import AVATAR_HEIGHT, _fill, avatar_segments, motion_from_posture
    from mocap_bench.body import BodyShape
    from mocap_bench.io.tables import PostureTable, write_posture_csv

    def walk(x, y=None, timed=True):
        n = len(x)
        d = tmp_path / f"w{len(list(tmp_path.iterdir()))}"
        d.mkdir()
        xy = np.c_[np.asarray(x, float), np.full(n, 200.0) if y is None else y]
        t = np.arange(n) / 25.0 if timed else np.full(n, np.nan)
        write_posture_csv(d / "posture.csv", PostureTable(
            np.arange(n), t, ["tracking"] * n, xy, np.zeros(n), np.full((n, 10), 5.0),
            np.zeros((n, 10))))
        return d

    def with_summary(d, **s):
        (d / "summary.json").write_text(json.dumps(s))
        return motion_from_posture(d)

    right = [500.0 + 6 * i for i in range(8)]
    d = walk(right)
    m = with_summary(d, direction=-1)                 # no height: the rough guess, her direction
    assert m.direction == -1
    m = with_summary(d, body_height_px=170.0)         # no direction: the path's; her height
    assert m.direction == 1 and np.isclose(m.root[-1, 2], 42.0 * AVATAR_HEIGHT / 170.0)
    d_left = walk(right[::-1])
    assert with_summary(d_left, body_height_px=170.0).direction == -1
    trunk = BodyShape.from_height(AVATAR_HEIGHT).radii["trunk"]
    for w, used in ((0.5, 0.5), (2.0, 2.0), (3.0, 1.0), (0.4, 1.0), (float("nan"), 1.0)):
        m = with_summary(d, body_height_px=170.0, direction=1, body_width_scale=w)
        assert np.allclose(m.shape.radii["trunk"], np.multiply(trunk, used)), w
    m = with_summary(d, body_height_px=170.0, direction=1)
    assert np.allclose(m.shape.radii["trunk"], trunk)
    # the path's direction from its ends: a step back after the first frame and before
    # the last, a y far below the x, equal ends
    for x, want in (([500, 499, 503, 506, 509, 512, 499.5, 501], 1),
                    ([500, 503, 506, 509, 512, 515, 503, 500], 1),
                    ([500, 497, 494, 491, 488, 485, 488, 499], -1)):
        dx = walk(x)
        (dx / "summary.json").write_text("{}")
        assert motion_from_posture(dx).direction == want, x
    assert motion_from_posture(walk(right, timed=False)).fps == 25.0
    # a column with no known value is held at 0; the others are still filled
    a = np.array([[np.nan, 1.0], [np.nan, np.nan], [np.nan, 3.0]])
    assert np.array_equal(_fill(a), [[0.0, 1.0], [0.0, 1.0], [0.0, 3.0]])
    # the root at the pelvis with no cone; the head and the feet in the body's planes
    segs = {s.name: s for s in avatar_segments(BodyShape.from_height(1.7))}
    p = segs["pelvis"]
    assert p.offset == (0, 0, 0) and p.length == 0.0 and (p.r0, p.r1) == (0, 0)
    assert segs["head"].offset[0] == 0 and segs["trunk"].offset[0] == 0
    for s in "lr":
        assert segs[f"{s}_foot"].start[0] == 0.0 and segs[f"{s}_foot"].axis[0] == 0.0


def test_track_writer_untimed_rows_unknown_directions_and_no_height(tmp_path, assets):
    """Rows without times (an untimed source): velocities from the frame rate and a
    cadence all the same; rows whose direction is unknown (0) are no pass, and their
    events are found as a rightward walk's when the summary has no direction (or 0); a
    summary without a body height writes no gait parameters rather than NaN ones."""
    import json

    from mocap_bench.body import BodyShape, forward_keypoints
    from mocap_bench.io.track_writer import TrackWriter
    from mocap_bench.tracking.results import FrameResult

    fps, n = 25.0, 75
    ang = _walk_angles(assets, fps, n)
    post = np.c_[100.0 + 4.0 * np.arange(n), np.full(n, 250.0), ang]
    kps = forward_keypoints(post, BodyShape.from_height(300.0), 1)

    def write(out, summary, times):
        w = TrackWriter(out, fps)
        for i in range(n):
            w.add(FrameResult(i, float(times[i]), "tracking", post[i], 2.0 * i, kps[i],
                              direction=0))
        return w.close(summary)

    s = write(tmp_path / "a", {"body_height_px": 300.0, "fps": fps}, np.full(n, np.nan))
    t = read_posture_csv(tmp_path / "a" / "posture.csv")
    fd = np.gradient(ang, 1.0 / fps, axis=0)
    inner = np.r_[5:n - 5]
    assert np.nanmedian(np.abs(t.velocities[inner] - fd[inner])) < 0.1 * np.nanmedian(np.abs(fd[inner]))
    # the phase's 2 units a frame at 25 fps: one step (50 units) a second, on the rate's clock
    # (the walk's hips repeat at their own rate: the legs' estimate is another matter)
    assert s["passes"] == [] and s["gait"]["cadence_estimates"]["phase"] == pytest.approx(60.0)
    # untimed rows: the events' instants on the frame rate's clock (not NaN), so the
    # strikes' cadence is known too
    from mocap_bench.io.tables import read_events_csv
    ev = read_events_csv(tmp_path / "a" / "gait_events.csv")
    assert ev and all(np.isfinite(e.time_s) for e in ev)
    assert np.isfinite(s["gait"]["cadence_estimates"]["strikes"])
    s0 = write(tmp_path / "b", {"body_height_px": 300.0, "fps": fps, "direction": 0},
               np.arange(n) / fps)
    assert s0["gait"]["cadence_spm"] == pytest.approx(s["gait"]["cadence_spm"])
    s1 = write(tmp_path / "c", {"fps": fps, "direction": 1}, np.arange(n) / fps)
    assert s1["gait"] == {}
    assert json.loads((tmp_path / "c" / "summary.json").read_text())["gait"] == {}


def test_eq7_conditional_by_side_floor_and_each_joint():
    """Eq. 7's conditional draws with a stand-in model whose regressions are known: a
    right leg's from side 1's regression (the left's from side 0's), its spread never
    under 1 deg however small the residual, and the ankle still drawn when no knee
    particle was (an rng whose first draw picks none and second all)."""
    from mocap_bench.tracking.dynamics import DynamicsParams, propagate

    class Model:
        intervals = np.tile([-1e3, 1e3], (10, 1))

        def at_phase(self, ph):
            return np.zeros(10), np.ones(10)

        def phase_regression(self, k, side, phase):
            return 0.0, 0.1   # a residual of 0.1 deg: the floor of 1 deg applies

    class Shifted(Model):
        def phase_regression(self, k, side, phase):
            return {0: (0.0, 0.1), 1: (1.0, 0.1)}[side]

    class Rng:
        """standard_normal as NumPy's; random: nothing drawn, then everything."""

        def __init__(self):
            self.g, self.calls = np.random.default_rng(0), 0

        def standard_normal(self, shape):
            return self.g.standard_normal(shape)

        def random(self, n):
            self.calls += 1
            return np.zeros(n) if self.calls == 1 else np.ones(n)

    p = DynamicsParams(q=0.5, a=0.0, b=0.0, g=1.0, l=0.0, min_std=1e-6)   # eq. 6: q_{t-1}
    parts = np.full((4000, 3), 10.0)
    out = propagate(parts, ("l_hip", "l_knee", "l_ankle"), Model(), 0.0, 0.0, p, Rng())
    assert np.allclose(out[:, 1], 10.0, atol=1e-3)           # the knee: none drawn
    assert abs(out[:, 2].mean()) < 0.1 and abs(out[:, 2].std() - 1.0) < 0.05   # the ankle: all
    # every particle conditional: the right knee's mean follows side 1's slope (1 x the hip)
    rng = np.random.default_rng(1)
    p0 = DynamicsParams(q=0.0, a=0.0, b=0.0, g=1.0, l=0.0, min_std=1e-6)
    r = propagate(parts, ("r_hip", "r_knee", "r_ankle"), Shifted(), 0.0, 0.0, p0, rng)
    lft = propagate(parts, ("l_hip", "l_knee", "l_ankle"), Shifted(), 0.0, 0.0, p0, rng)
    assert abs(r[:, 1].mean() - 10.0) < 0.1 and abs(lft[:, 1].mean()) < 0.1


def test_raster_cones_with_their_distal_discs_and_the_head(drawn):
    """_raster against geometry done here in plain NumPy: each segment fills its cone
    (within the axis' span, inside the radius interpolated along it) and a disc of its
    distal radius on its distal end; the head a disc of the head radius.  Pixels far
    from every outline (more than 1.5 px) must agree."""
    from mocap_bench.body import SEGMENTS, cone_ends, forward_keypoints
    from mocap_bench.pose import KP
    from mocap_bench.vision.pef import _raster, to_working

    o, post, shape, d = drawn
    f = o.feats
    kps = forward_keypoints(to_working(post[None], f), shape, d)[0]
    yy, xx = np.mgrid[:f.shape[0], :f.shape[1]]
    P = np.stack([xx + 0.0, yy + 0.0], -1)
    disc_only = 0
    for i, (name, *_, rkey) in enumerate(SEGMENTS):
        p0, p1 = (v[0, 0] for v in cone_ends(kps[None], shape, d, [i]))
        r0, r1 = shape.radii[rkey]
        ax = p1 - p0
        L = np.hypot(*ax)
        u = ax / L
        t = (P - p0) @ u
        perp = np.abs((P - p0) @ np.array([-u[1], u[0]]))
        rad = r0 + np.clip(t / L, 0, 1) * (r1 - r0)
        inside_cone = (t >= 0) & (t <= L) & (perp <= rad)
        disc = np.hypot(*(P - p1).transpose(2, 0, 1)) <= r1
        want = inside_cone | disc
        # the cone's sides are straight from r0 to r1, the disc round: judge away from edges
        edge = (np.abs(perp - rad) < 1.5) & (t > -1.5) & (t < L + 1.5)
        edge |= np.abs(np.hypot(*(P - p1).transpose(2, 0, 1)) - r1) < 1.5
        edge |= (np.abs(t) < 1.5) | (np.abs(t - L) < 1.5)
        got = _raster(f.shape, kps, shape, d, [name]) > 0
        assert np.array_equal(got[~edge], want[~edge]), name
        assert want.sum() > 10, name
        disc_only += int((disc & ~inside_cone & ~edge).sum())
    assert disc_only > 20      # the discs' own pixels (beyond the cones' ends) were judged
    hc = kps[KP["head"]]
    head = np.hypot(xx - hc[0], yy - hc[1])
    got = _raster(f.shape, kps, shape, d, ["head"]) > 0
    far = np.abs(head - shape.head_radius) >= 1.5
    assert np.array_equal(got[far], (head <= shape.head_radius)[far])
    # its size: OpenCV fills the edge pixels a little generously (+6 % here), a radius
    # 1/16 larger would add 13 %
    assert abs(got.sum() / (np.pi * shape.head_radius ** 2) - 1) < 0.1
    # a union is 0/1 whatever the number of segments (the occluding-contour cost
    # interpolates it: a 2 or a 4 would move its half-way line)
    assert set(np.unique(_raster(f.shape, kps, shape, d, [n for n, *_ in SEGMENTS]))) == {0, 1}



def test_pef_geometry_pieces_against_their_definitions(drawn):
    """The pieces the PEF is built from, each against its definition: the sample
    coefficients (interior points at v times the radius interpolated along the cone;
    side points on the radius, at no offset along; the distal cap's points at r1 (cos,
    sin) of their angle; the oriented chamfer's doubled normal angle, pi for the sides);
    a leg chain's foot the heel -> toe cone of body.foot_cone; the whole-body context
    with the near arm (not the far one); a limb's residual area R over its window
    floor(root -+ reach) in the crop, and 0 when that window is off the crop."""
    from mocap_bench.body import SEGMENT_NAMES, cone_ends, forward_keypoints
    from mocap_bench.pose import KP, LIMBS
    from mocap_bench.vision.pef import (PefParams, _chain_axes, _make_coefficients, _template,
                                        body_context, frame_contexts, to_working)

    t = _template(("l_thigh", "l_shank"), PefParams())
    radii = np.array([[6.0, 4.0], [4.0, 2.5]])
    c = _make_coefficients(t, radii, 0.6)
    ki = c.ki
    r_at = radii[:, :1] + t.iu[None] * (radii[:, 1:] - radii[:, :1])
    assert np.allclose(c.B[:, :ki], t.iv[None] * r_at) and np.allclose(c.A[:, :ki], 0)
    side = np.isnan(t.cap)
    rc = radii[:, :1] + t.cu[None] * (radii[:, 1:] - radii[:, :1])
    assert np.allclose(c.A[:, ki:][:, side], 0) and np.allclose(c.B[:, ki:][:, side], (t.cv * rc)[:, side])
    cap = t.cap[~side]
    assert np.allclose(c.A[:, ki:][:, ~side], radii[:, 1:] * np.cos(cap))
    assert np.allclose(c.B[:, ki:][:, ~side], radii[:, 1:] * np.sin(cap))
    theta = np.where(side, np.pi / 2 * t.cv, np.nan_to_num(t.cap))
    assert np.allclose(c.k_cos, 0.3 * np.cos(2 * theta)[None], atol=1e-6)
    assert np.allclose(c.k_sin, 0.3 * np.sin(2 * theta)[None], atol=1e-6)

    o, post, shape, d = drawn
    f = o.feats
    pw = to_working(post[None], f)
    kps = forward_keypoints(pw, shape, d)[0]
    for s in "lr":
        x0, y0, ex, ey, L = _chain_axes(pw, shape, d, f"{s}_leg")
        a, b = (v[0, 0] for v in cone_ends(kps[None], shape, d, [SEGMENT_NAMES.index(f"{s}_foot")]))
        assert np.allclose([x0[0, 2], y0[0, 2]], a, atol=1e-3)
        assert np.allclose([x0[0, 2] + L[2] * ex[0, 2], y0[0, 2] + L[2] * ey[0, 2]], b, atol=1e-3)
        assert np.allclose(np.hypot(ex, ey), 1.0, atol=1e-5)   # unit axes: radii and caps to scale
    for dd, near, far in ((1, "r", "l"), (-1, "l", "r")):
        segs = {SEGMENT_NAMES[i] for i in body_context(f, dd).template.seg}
        assert f"{near}_upper_arm" in segs and f"{near}_forearm" in segs
        assert f"{far}_upper_arm" not in segs and {"l_thigh", "r_thigh", "trunk"} <= segs
    # on the crop filled (windows cut by its edges), and on a crop much larger than the
    # body, filled (every window's own edges inside it)
    from dataclasses import replace

    crops = [replace(f, sil=np.ones(f.shape, np.float32), grad=None)]
    py, px = 200, 250
    big = np.ones((f.shape[0] + 2 * py, f.shape[1] + 2 * px), np.float32)
    grow = lambda a: np.pad(a, ((py, py), (px, px)))  # noqa: E731
    crops.append(replace(f, sil=big, edges=grow(f.edges), dt=grow(f.dt), c2=grow(f.c2),
                         s2=grow(f.s2), origin=f.origin - np.array([px, py]), grad=None))
    for f in crops:
        kps = forward_keypoints(to_working(post[None], f), shape, d)[0]
        h, w = f.shape
        for limb, ctx in frame_contexts(f, post, shape, d).items():
            root = kps[KP[LIMBS[limb][0]]]
            reach = 1.1 * (shape.upper_arm + shape.forearm if limb.endswith("arm")
                           else shape.thigh + shape.shank + shape.foot)
            xs, ys = np.arange(w), np.arange(h)
            inx = (xs >= np.floor(max(0.0, root[0] - reach))) & (xs <= np.floor(root[0] + reach))
            iny = (ys >= np.floor(max(0.0, root[1] - reach))) & (ys <= np.floor(root[1] + reach))
            assert ctx.R == pytest.approx(float(ctx.residual[np.ix_(iny, inx)].sum())), limb
    off = post.copy()
    off[0] -= 10 * h / f.scale          # the whole body far to the crop's left
    assert all(c.R == 0.0 for c in frame_contexts(f, off, shape, d).values())


def test_exposure_gain_thresholds_and_the_pixels_it_counts():
    """The gain is the median ratio over grid pixels brighter than 16 a channel in the
    background (48 for a colour sum, 16 for grey), and needs 50 of them."""
    from mocap_bench.vision.silhouette import exposure_gain

    bg = np.full((40, 40, 3), 16, np.uint8)           # every channel sum exactly 48
    assert exposure_gain(bg * 2, bg) == 1.0           # none counts: no gain
    bg[..., 2] = 17                                   # sums 49 (> 48, not > 51)
    assert exposure_gain((bg * 2).astype(np.uint8), bg) == pytest.approx(2.0)
    g = np.full((40, 40), 20, np.uint8)               # grey: 20 > 16 (not > 32)
    assert exposure_gain((g * 1.5).astype(np.uint8), g) == pytest.approx(1.5)
    small = np.full((40, 20, 3), 100, np.uint8)       # a 10 x 5 grid: 50 pixels, enough
    assert exposure_gain(np.full_like(small, 150), small) == pytest.approx(1.5)
    assert exposure_gain(np.full((36, 20, 3), 150, np.uint8),
                         np.full((36, 20, 3), 100, np.uint8)) == 1.0   # 45: too few


def test_shadow_brightness_ratio_is_one_plus_sums():
    """On a flat coloured background a shadow is decided by the brightness ratio
    (F + 1) / (B + 1) of channel sums within (0.35, 0.95) and the chromaticities f / (F +
    1) and b / (B + 1) within 0.045: three patches whose call turns on the +1s."""
    from mocap_bench.vision.silhouette import foreground_mask

    bg = np.zeros((60, 200, 3), np.uint8)
    bg[:] = (60, 30, 30)
    f = bg.copy()
    f[18:42, 10:40] = (21, 10, 10)      # ratio 42/121 = 0.347: not a shadow
    f[18:42, 80:110] = (21, 10, 11)     # 43/121 = 0.355: a shadow
    f[18:42, 150:180] = (23, 12, 13)    # chromaticity 0.046: not a shadow
    m = foreground_mask(f, bg)
    assert m[22:38, 14:36].mean() > 0.95
    assert m[18:42, 80:110].max() == 0
    assert m[22:38, 154:176].mean() > 0.95


def _textured_floor(h, w, seed=1):
    import cv2

    rng = np.random.default_rng(seed)
    g = np.clip(150 + cv2.GaussianBlur(rng.normal(0, 25, (h, w)), (0, 0), 1.0), 0, 255)
    return np.repeat(g[..., None], 3, 2).astype(np.uint8)


def test_a_shadow_on_the_crops_border_is_tested_to_its_edge():
    """A textured shadow touching the window's top-left corner, and one at the bottom of
    a window taller than it is wide: the texture test covers every candidate pixel, up
    to the first row and column and down to the last rows."""
    from mocap_bench.vision.silhouette import foreground_mask

    bg = _textured_floor(80, 120)
    f = bg.astype(float)
    f[0:12, 0:50] *= 0.55
    f[30:60, 80:100] = 50.0                          # something dark and flat
    m = foreground_mask(np.clip(f, 0, 255).astype(np.uint8), bg)
    assert m[0:12, 0:50].sum() == 0 and m[33:57, 83:97].mean() > 0.95
    tall = _textured_floor(200, 80, seed=2)
    f = tall.astype(float)
    f[150:165, 10:70] *= 0.55                        # below row 80 = the width
    f[20:60, 30:50] = 50.0
    m = foreground_mask(np.clip(f, 0, 255).astype(np.uint8), tall)
    assert m[150:165, 10:70].sum() == 0 and m[23:57, 33:47].mean() > 0.95


def test_the_threshold_follows_the_frames_own_noise():
    """Without a noise map the threshold is max(12, 4 robust sigmas of the difference):
    in a frame with noise of sd 4 a patch 16 levels off stays under it, in a clean frame
    it is foreground."""
    from mocap_bench.vision.silhouette import foreground_mask

    rng = np.random.default_rng(4)
    bg = np.full((100, 140, 3), 120, np.uint8)
    clean = bg.copy()
    clean[30:70, 50:90] = 136
    assert foreground_mask(clean, bg)[35:65, 55:85].mean() > 0.95
    noisy = np.clip(clean + rng.normal(0, 4, clean.shape), 0, 255).astype(np.uint8)
    assert foreground_mask(noisy, bg)[30:70, 50:90].mean() < 0.05


def test_the_closing_bridges_gaps_and_weak_rims_are_opened_by_a_5px_disc():
    """The closing (a disc of radius 3) joins parts 5 px apart; weak-only pixels join a
    strong region where they are at least 5 px thick (the rim opening's disc of radius 2),
    a 4-px weak rim does not, a 6-px weak band does."""
    from mocap_bench.vision.silhouette import foreground_mask

    bg = np.full((120, 160, 3), 120, np.uint8)
    f = bg.copy()
    f[20:100, 30:50] = 40
    f[20:100, 55:75] = 40                     # 5 px of background between two parts
    m = foreground_mask(f, bg)
    assert m[30:90, 50:55].mean() > 0.95
    g = bg.copy()
    g[20:100, 100:120] = 40                   # strong
    g[20:100, 120:124] = 128                  # weak (8 levels), 4 px: a rim
    g[40:46, 60:100] = 128                    # weak, 6 px thick, joined to the strong part
    m = foreground_mask(g, bg)
    assert m[25:95, 121:124].max() == 0
    assert m[41:45, 62:96].mean() > 0.95


def test_the_shadow_texture_test_sees_each_candidate_as_the_whole_frame_would(monkeypatch):
    """The texture test runs on the candidates' box padded by the window: at every
    candidate its correlation is the whole frame's (the box holds the candidate's whole
    7x7 window, and a box clipped at the frame's edge keeps the frame's own border
    rule), for a shadow at the frame's top-left corner and one inside it."""
    from mocap_bench.vision import silhouette as S

    bg = _textured_floor(90, 130, seed=7)
    f = bg.astype(float)
    f[0:10, 0:30] *= 0.55
    f[40:55, 60:90] *= 0.55
    f = np.clip(f, 0, 255).astype(np.uint8)
    calls = []
    real = S.texture_correlation

    def spy(fr, b, win=7, highpass=0.0, **kw):
        out = real(fr, b, win, highpass, **kw)
        calls.append((fr, win, highpass, out[0]))
        return out

    monkeypatch.setattr(S, "texture_correlation", spy)
    S.foreground_mask(f, bg)
    fr, win, hp, ncc = calls[0]
    assert hp == 0.0 and win == 7
    off = fr.__array_interface__["data"][0] - f.__array_interface__["data"][0]
    y0, x0 = divmod(off // f.strides[1], f.shape[1])
    whole, _ = real(f, bg, win, 0.0)
    for ys, xs in ((slice(0, 10), slice(0, 30)), (slice(40, 55), slice(60, 90))):
        yy, xx = np.mgrid[ys, xs]
        assert np.allclose(ncc[yy - y0, xx - x0], whole[yy, xx], atol=1e-4)
    calls.clear()
    S.foreground_mask(f, bg, S.SilhouetteParams(ncc_win=9))
    assert calls and all(c[1] == 9 for c in calls)     # the window asked for, every call
    # a soft shadow (a ramp over 8 px) fails the plain test at its edge: the high-passed
    # one is asked there, at any positive sigma
    g = bg.astype(float)
    ramp = np.clip((np.arange(130) - 40) / 8.0, 0, 1)
    g[50:80] *= (1.0 - 0.45 * ramp)[:, None]
    g = np.clip(g, 0, 255).astype(np.uint8)
    for sigma in (1.5, 0.8):
        calls.clear()
        S.foreground_mask(g, bg, S.SilhouetteParams(ncc_highpass=sigma))
        assert [c[2] for c in calls] == [0.0, sigma]
    calls.clear()
    S.foreground_mask(g, bg, S.SilhouetteParams(ncc_highpass=0.0))
    assert [c[2] for c in calls] == [0.0]


def test_pef_small_pieces_against_geometry(drawn):
    """The contour normals of a straight cone are unit, perpendicular to its axis and
    point away from it; the oriented chamfer at a diagonal normal agrees only with an
    edge of that doubled angle; the scaled body is cached per body and per scale;
    to_working takes integer postures as numbers; limb_context passes its weights on;
    edge_support counts only visible points (a limb with nothing in front: all of them)
    within its default 1.5 px."""
    from mocap_bench.body import BodyShape
    from mocap_bench.vision.pef import (PefParams, _contour_cost, _contour_points, _scaled,
                                        _template, edge_support, limb_context, to_working)

    t = _template(("l_thigh",), PefParams())
    p0 = np.array([[[10.0, 20.0]]], np.float32)
    d = np.array([[[30.0, 40.0]]], np.float32)                # axis (0.6, 0.8), length 50
    x, y, nx, ny = _contour_points(p0, d, t, np.array([[4.0, 4.0]], np.float32))
    assert np.allclose(np.hypot(nx, ny), 1.0, atol=1e-5)
    side = np.isfinite(t.cap[t.cap.size - nx.shape[-1]:]) == False   # noqa: E712 (side points)
    ax = np.array([0.6, 0.8])
    assert np.allclose((nx * ax[0] + ny * ax[1])[..., side], 0.0, atol=1e-5)
    rel = np.stack([x - p0[..., :1, 0], y - p0[..., :1, 1]], -1)
    off = rel - (rel @ ax)[..., None] * ax                     # from the axis to the point
    assert np.all((off[..., 0] * nx + off[..., 1] * ny)[..., side] > 0)
    n = np.array([np.sqrt(0.5)]), np.array([np.sqrt(0.5)])
    g = np.array([[0.0, 0.0, 1.0]])                           # on an edge, doubled angle 90 deg
    assert np.allclose(_contour_cost(g, *n, 4.0, 0.6), 0.0, atol=1e-6)
    g = np.array([[0.0, 0.0, -1.0]])                          # the other diagonal
    assert np.allclose(_contour_cost(g, *n, 4.0, 0.6), 0.6, atol=1e-6)
    a, b = BodyShape.from_height(100.0), BodyShape.from_height(200.0)
    assert _scaled(a, 0.5).height == 50.0 and _scaled(a, 0.25).height == 25.0
    assert _scaled(b, 0.5).height == 100.0
    o, post, shape, dr = drawn
    f = o.feats
    from dataclasses import replace

    ints = np.array([[161, 113] + [0] * 10])
    f37 = replace(f, scale=0.37)                               # crop pixels off the grid
    assert np.allclose(to_working(ints, f37), to_working(ints.astype(float), f37))
    assert not np.allclose(to_working(ints, f37)[0, :2], np.round(to_working(ints, f37)[0, :2]))
    assert limb_context(f, post, shape, dr, "r_arm", PefParams(a_arm=0.3)).a == 0.3
    f = _draw(post, shape, dr, shaded=True).feats              # the parts' own edges
    near = limb_context(f, post, shape, dr, "r_arm")            # nothing in front of it
    assert near.omap is None
    assert 0.5 < edge_support(f, near, post, shape, dr) <= 1.0
    moved = post.copy()
    moved[0] += 2.0 / f.scale                                  # 2 px off its edges
    assert edge_support(f, near, moved, shape, dr) < edge_support(f, near, moved, shape, dr, tol=2.5) - 0.2
    # the near leg, the near arm in front of it: its points under the arm do not count
    # (the arm over it hides part of its outline); all of them visible: at least as many
    leg = limb_context(f, post, shape, dr, "r_leg")
    assert leg.omap is not None and leg.omap.max() == 1.0
    bare = type(leg)(**{**leg.__dict__, "omap": None})
    assert edge_support(f, leg, post, shape, dr) != edge_support(f, bare, post, shape, dr)
    assert 0.0 <= edge_support(f, leg, post, shape, dr) <= 1.0


def test_occluding_contour_cost_against_its_formula(drawn):
    """On the drawn walker with a known gradient field g = (0.0005 (x - cx), 0.00025 (y -
    cy)) (bilinear lookups of it are exact; too weak to saturate) and part of the
    silhouette cut away: the cost is, over the
    near leg's outline points inside the far leg and the near arm's inside the trunk
    (both in the silhouette), the sum of 1 - min(4 max_k |g(p + k n) . n|, 1), k = -2..2
    working pixels along the dense template's unit normal n; the legs alone with
    arm=False; a walker whose legs do not overlap still counts the arm."""
    from dataclasses import replace

    from mocap_bench.body import cone_ends, forward_keypoints, near_side
    from mocap_bench.vision.pef import (LIMB_SEGMENTS, PefParams, _contour_points, _gather_xy,
                                        _raster, _scaled, _seg_radii, _template,
                                        occluding_contour_cost, to_working)

    o, post, shape, dr = drawn
    f0 = o.feats
    hh, ww = f0.shape
    yy, xx = np.mgrid[:hh, :ww].astype(np.float32)
    sil = f0.sil.copy()
    sil[:, : ww // 2 - 2] = 0.0                                # the back half cut away
    def field(cx, cy):
        return replace(f0, grad=np.dstack([0.0005 * (xx - cx), 0.00025 * (yy - cy)]), sil=sil)

    def expected(feats, posture, cx, cy, arm=True):
        shape_w = _scaled(shape, feats.scale)
        kps = forward_keypoints(to_working(posture[None], feats), shape_w, dr)
        ns = near_side(dr)
        fs = "l" if ns == "r" else "r"
        pairs = [(LIMB_SEGMENTS[f"{ns}_leg"], LIMB_SEGMENTS[f"{fs}_leg"]),
                 (LIMB_SEGMENTS[f"{ns}_arm"], ("trunk",))][:2 if arm else 1]
        tot = cnt = 0.0
        for front, behind in pairs:
            m = _raster(feats.shape, kps[0], shape_w, dr, list(behind)).astype(np.float32)
            t = _template(front, PefParams(), dense=True)
            p0, p1 = cone_ends(kps.astype(np.float32), shape_w, dr, t.seg)
            x, y, nx, ny = _contour_points(p0, p1 - p0, t, _seg_radii(t, shape_w))
            pad = np.zeros((hh + 2, ww + 2, 1), np.float32)
            pad[1:-1, 1:-1, 0] = m * feats.sil
            ins = _gather_xy(pad, x, y)[..., 0] > 0.5
            x, y, nx, ny = x[ins], y[ins], nx[ins], ny[ins]
            best = np.zeros(x.shape)
            for k in (-2, -1, 0, 1, 2):
                gx, gy = 0.0005 * (x + k * nx - cx), 0.00025 * (y + k * ny - cy)
                best = np.maximum(best, np.abs(gx * nx + gy * ny))
            tot += float(np.sum(1.0 - np.minimum(4.0 * best, 1.0)))
            cnt += float(x.size)
        return tot, cnt

    for cx, cy in ((0.0, 0.0), (ww / 2.0, hh / 2.0)):         # a field of both signs too
        f = field(cx, cy)
        for arm in (True, False):
            got = occluding_contour_cost(f, post, shape, dr, arm=arm)
            want = expected(f, post, cx, cy, arm)
            assert want[1] >= (10 if arm else 5) and got[1] == want[1], (got, want)
            assert abs(got[0] - want[0]) < 2e-5 * want[1], (got, want)
    # the legs hidden (the silhouette's lower half cut away): no leg point counts, the
    # arm's still do
    low = sil.copy()
    low[int(0.45 * hh):] = 0.0
    cx, cy = ww / 2.0, hh / 2.0
    fl = replace(field(cx, cy), sil=low)
    assert occluding_contour_cost(fl, post, shape, dr, arm=False)[1] == 0.0
    got, want = occluding_contour_cost(fl, post, shape, dr), expected(fl, post, cx, cy)
    assert got[1] == want[1] > 0 and abs(got[0] - want[0]) < 2e-5 * want[1]


def test_limb_errors_edge_cases(drawn):
    """Shifts need exactly one posture (one line saying so); a limb whose outline is all
    hidden has no boundary evidence (E_b 0.5, neither good nor bad); the orientation
    term counts at the default weight (0.6): E_b differs from the plain chamfer's."""
    from dataclasses import replace

    from mocap_bench.vision.pef import PefParams, limb_context, limb_errors

    o, post, shape, dr = drawn
    f = _draw(post, shape, dr, shaded=True).feats
    ctx = limb_context(f, post, shape, dr, "r_leg")
    with pytest.raises(ValueError, match=r"^shifts need exactly one posture$"):
        limb_errors(f, ctx, np.stack([post, post]), shape, dr, shifts=np.zeros((3, 2)))
    hidden = replace(ctx, omap=np.ones_like(ctx.omap))
    eb, er = limb_errors(f, hidden, post[None], shape, dr)
    assert eb.tolist() == [0.5] and eb.dtype == np.float64 and 0.0 <= er[0] <= 1.0
    moved = post.copy()
    moved[2 + 7] += 15.0                                       # r_hip: off its edges
    P = np.stack([post, moved])
    e6, _ = limb_errors(f, ctx, P, shape, dr, PefParams(orient=0.6))
    e0, _ = limb_errors(f, ctx, P, shape, dr, PefParams(orient=0.0))
    assert np.all(np.abs(e6 - e0) > 1e-3) and e6[0] < e6[1]


def test_the_whole_body_pefs_head_disc_against_its_definition(drawn):
    """The head of the whole-body PEF (the global-position search's context) against the
    disc it stands for: its region term the mean of 25 points (the centre and 12 at 0.45
    and at 0.8 of the radius) over a disc of area pi r^2, its boundary term 12 points on
    the circle, each with the circle's outward normal, and a shift moving the disc as it
    moves the posture.  The rest of the body is reduced to the far foot, on maps that
    give it no error, so each figure is the head's alone; the maps near the head are
    smooth, lopsided patterns, and the expected values come from OpenCV's own bilinear
    sampler at points placed here."""
    import cv2
    from dataclasses import replace

    from mocap_bench.body import forward_keypoints
    from mocap_bench.pose import KP
    from mocap_bench.vision.pef import (PefParams, _scaled, body_context, limb_errors,
                                        make_template, to_working)

    o, post, shape, dr = drawn
    f = o.feats
    ctx = body_context(f, dr)
    assert ctx.head and ctx.omap is None
    hw = _scaled(shape, f.scale)
    hr = float(hw.head_radius)
    hc = forward_keypoints(to_working(post[None], f), hw, dr)[0][KP["head"]]
    foot = replace(ctx, template=make_template(("l_foot",), 6, 4, 7), R=0.0)
    n_c = 2 * 7 + 3                       # the foot's contour points: 7 a side, 3 on the cap
    H, W = ctx.imaps.shape[:2]
    X, Y = np.meshgrid(np.arange(W) - 1.0, np.arange(H) - 1.0)   # crop coordinates
    rx, ry = (X - hc[0]) / hr, (Y - hc[1]) / hr
    near_head = np.hypot(rx, ry) < 2.0
    g = (np.exp(-((rx - 0.3) ** 2 + 2.0 * (ry + 0.2) ** 2)) * near_head).astype(np.float32)
    assert g.max() > 0.9

    def sample(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
        mx = (pts[:, 0] + 1.0).astype(np.float32)[None]
        my = (pts[:, 1] + 1.0).astype(np.float32)[None]
        return cv2.remap(m, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]

    phi = 2.0 * np.pi * np.arange(12) / 12.0
    circle = np.stack([np.cos(phi), np.sin(phi)], -1)
    disc = np.concatenate([[[0.0, 0.0]], 0.45 * circle, 0.8 * circle]) * hr + hc
    m = float(sample(g, disc).mean())
    assert 0.2 < m < 0.9

    def maps(sil, res, dt, c2=0.0, s2=0.0):
        im = np.stack([sil, res], -1).astype(np.float32)
        cm = np.stack(np.broadcast_arrays(dt, c2, s2), -1).astype(np.float32)
        return im, cm

    plain = PefParams(orient=0.0)
    # region, the silhouette missing where g is high: E_r = pi r^2 m / (A_foot + pi r^2)
    im, cm = maps(1.0 - g, 0.0 * g, 0.0 * g)
    eb_a, er_a = limb_errors(f, replace(foot, imaps=im, cmaps=cm), post[None], shape, dr, plain)
    # region, the residual there: E_r = (R - pi r^2 m) / (A_foot + pi r^2 + R)
    R = 4.0 * np.pi * hr ** 2              # more than the head covers: not clipped
    im, cm = maps(1.0 + 0.0 * g, g, 0.0 * g)
    _, er_b = limb_errors(f, replace(foot, imaps=im, cmaps=cm, R=R), post[None], shape, dr, plain)
    ea, eb = float(er_a[0]), float(er_b[0])
    assert eb_a[0] == pytest.approx(0.0, abs=1e-6)          # edges everywhere: no boundary cost
    ha = R * (1.0 - eb) / (eb * m / ea + m)                  # the two equations solved
    assert ha == pytest.approx(np.pi * hr ** 2, rel=2e-3)
    assert ha * m / ea - ha > 0.0                            # the foot's own area
    # boundary, plain chamfer: the circle's 12 points at distance tau * g2 from an edge
    tau = plain.tau_frac * hw.height
    g2 = np.clip(1.2 * g, 0.0, 1.0)
    im, cm = maps(1.0 + 0.0 * g, 0.0 * g, tau * g2)
    eb_c, _ = limb_errors(f, replace(foot, imaps=im, cmaps=cm), post[None], shape, dr, plain)
    ring = circle * hr + hc
    want = np.minimum(sample((tau * g2).astype(np.float32), ring), tau) / tau
    assert eb_c[0] == pytest.approx(want.sum() / (n_c + 12), abs=1e-5)
    # boundary, oriented: the foot far from every edge (cost 1 whatever its normals), the
    # head on edges whose orientation turns across it; each point's agreement is with the
    # circle's outward normal (cos^2 of the angle between them, eq. 8's oriented chamfer)
    o6 = PefParams(orient=0.6)
    theta = (1.3 * rx + 0.4 * ry ** 2).astype(np.float32)
    dt = np.where(near_head, 0.0, 1e3).astype(np.float32)
    c2, s2 = np.cos(2 * theta), np.sin(2 * theta)
    im, cm = maps(1.0 + 0.0 * g, 0.0 * g, dt, c2, s2)
    eb_d, _ = limb_errors(f, replace(foot, imaps=im, cmaps=cm), post[None], shape, dr, o6)
    sc2, ss2 = sample(c2.astype(np.float32), ring), sample(s2.astype(np.float32), ring)
    agree = 0.5 * (1.0 + sc2 * np.cos(2 * phi) + ss2 * np.sin(2 * phi))
    cost = 1.0 - ((1.0 - 0.6) + 0.6 * agree)
    assert eb_d[0] == pytest.approx((n_c + cost.sum()) / (n_c + 12), abs=1e-5)
    # a shift moves the head with the posture (the whole-body context, every term)
    im, cm = maps(1.0 - g, g * g, tau * g2, c2, s2)
    full = replace(ctx, imaps=im, cmaps=cm, R=0.0)
    sh = np.array([[0.0, 0.0], [3.0, -2.0], [-1.5, 2.5]])
    e_sh = limb_errors(f, full, post[None], shape, dr, o6, shifts=sh)
    for k, s in enumerate(sh):
        moved = post.copy()
        moved[:2] += s
        e_mv = limb_errors(f, full, moved[None], shape, dr, o6)
        assert e_sh[0][k] == pytest.approx(e_mv[0][0], abs=2e-4)
        assert e_sh[1][k] == pytest.approx(e_mv[1][0], abs=2e-4)
    assert abs(e_sh[0][1] - e_sh[0][0]) > 1e-3 and abs(e_sh[1][1] - e_sh[1][0]) > 1e-3


def test_the_oriented_chamfer_of_a_leg_is_cos_squared_to_each_points_normal(drawn):
    """eq. 8's oriented chamfer on a leg (thigh, shank, foot), as limb_errors forms it
    (each point's agreement from its cone's doubled axis angle and a fixed doubled normal
    offset, no normals computed) against the plain definition: at every contour point
    (``_contour_points``, with explicit unit outward normals) ``1 - (1 - min(d, tau) /
    tau) ((1 - o) + o cos^2(normal - edge normal))``, averaged, on maps where the edge
    distance and the edges' orientation turn across the leg.  The cap points at +-50
    degrees are where the doubled offset's sine counts."""
    import cv2
    from dataclasses import replace

    from mocap_bench.vision.pef import (PefParams, _chain_axes, _contour_points, _scaled,
                                        _seg_radii, limb_context, limb_errors, to_working)

    o, post, shape, dr = drawn
    f = o.feats
    ctx = replace(limb_context(f, post, shape, dr, "r_leg"), omap=None)
    H, W = ctx.cmaps.shape[:2]
    X, Y = np.meshgrid(np.arange(W) - 1.0, np.arange(H) - 1.0)
    hw = _scaled(shape, f.scale)
    p = PefParams(orient=0.6)
    tau = p.tau_frac * hw.height
    theta = (0.05 * X + 0.0007 * (Y - 60.0) ** 2).astype(np.float32)   # edge normal angle
    dt = (0.5 * tau * (1.0 + np.sin(0.11 * X + 0.07 * Y))).astype(np.float32)
    cm = np.stack([dt, np.cos(2 * theta), np.sin(2 * theta)], -1).astype(np.float32)
    P = np.stack([post, post + np.r_[0, 0, 0, 0, 0, 0, 0, 0, 0, 12.0, -20.0, 10.0]])
    e_b, _ = limb_errors(f, replace(ctx, cmaps=cm), P, shape, dr, p)
    x0, y0, ex, ey, L = _chain_axes(to_working(P, f), hw, dr, "r_leg")
    p0 = np.stack([x0, y0], -1)
    d = np.stack([ex * L, ey * L], -1)          # L: (S,) or (N, S)
    x, y, nx, ny = _contour_points(p0, d, ctx.template, _seg_radii(ctx.template, hw))
    assert np.allclose(nx ** 2 + ny ** 2, 1.0, atol=1e-5)
    for k in range(2):
        mx = (x[k].ravel() + 1.0).astype(np.float32)[None]
        my = (y[k].ravel() + 1.0).astype(np.float32)[None]
        g = cv2.remap(cm, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]
        dd, c2, s2 = g[:, 0], g[:, 1], g[:, 2]
        n2c = nx[k].ravel() ** 2 - ny[k].ravel() ** 2          # cos of twice the normal's angle
        n2s = 2.0 * nx[k].ravel() * ny[k].ravel()
        cos_sq = 0.5 * (1.0 + c2 * n2c + s2 * n2s)
        cost = 1.0 - (1.0 - np.minimum(dd, tau) / tau) * ((1.0 - 0.6) + 0.6 * cos_sq)
        assert e_b[k] == pytest.approx(cost.mean(), abs=2e-5)
    assert abs(e_b[1] - e_b[0]) > 1e-3


def test_three_visible_contour_points_are_enough_boundary_evidence(drawn):
    """E_b is the visible points' mean cost from three visible points on (fewer: no
    evidence, 0.5): a leg sampled on its caps only (three points at the distal end of
    each cone), everything hidden but a disc around the toe, leaves exactly the foot's
    three cap points to judge it."""
    from dataclasses import replace

    from mocap_bench.body import forward_keypoints
    from mocap_bench.pose import KP
    from mocap_bench.vision.pef import (PefParams, _scaled, limb_context, limb_errors,
                                        make_template, to_working)

    o, post, shape, dr = drawn
    f = o.feats
    ctx = limb_context(f, post, shape, dr, "r_leg")
    hw = _scaled(shape, f.scale)
    toe = forward_keypoints(to_working(post[None], f), hw, dr)[0][KP["r_toe"]]
    H, W = ctx.cmaps.shape[:2]
    X, Y = np.meshgrid(np.arange(W) - 1.0, np.arange(H) - 1.0)
    om = (np.hypot(X - toe[0], Y - toe[1]) > 9.0).astype(np.float32)[..., None]
    caps = make_template(("r_thigh", "r_shank", "r_foot"), 6, 4, 0)
    tau = PefParams().tau_frac * hw.height
    cm = ctx.cmaps.copy()
    cm[..., 0] = 0.4 * tau                     # every point 0.4 tau from an edge
    c = replace(ctx, template=caps, omap=om, cmaps=cm)
    e_b, _ = limb_errors(f, c, post[None], shape, dr, PefParams(orient=0.0))
    assert e_b[0] == pytest.approx(0.4, abs=1e-5)
    om2 = (np.hypot(X - toe[0], Y - toe[1]) > 0.5).astype(np.float32)[..., None]
    e2, _ = limb_errors(f, replace(c, omap=om2), post[None], shape, dr, PefParams(orient=0.0))
    assert e2.tolist() == [0.5]


def test_the_near_arm_counts_when_the_far_leg_is_out_of_the_crop(drawn):
    """occluding_contour_cost's pairs are independent: with the legs below the crop (no
    far leg to pass in front of), the near arm over the trunk still gives evidence, and
    the legs-only call none."""
    from dataclasses import replace

    from mocap_bench.vision.pef import occluding_contour_cost

    o, post, shape, dr = drawn
    f = replace(o.feats, sil=np.ones_like(o.feats.sil))
    low = post.copy()
    low[1] += 125.0                        # the pelvis below the crop's bottom row
    t_arm, n_arm = occluding_contour_cost(f, low, shape, dr, arm=True)
    t_leg, n_leg = occluding_contour_cost(f, low, shape, dr, arm=False)
    assert n_leg == 0.0 and t_leg == 0.0
    assert n_arm > 0 and 0.0 <= t_arm <= n_arm


def test_edge_support_counts_only_what_nothing_hides(drawn):
    """edge_support is the fraction of a limb's contour points that are visible and on
    an edge: every point on an edge and all hidden gives 0, half hidden a half."""
    from dataclasses import replace

    from mocap_bench.vision.pef import edge_support, limb_context

    o, post, shape, dr = drawn
    f = o.feats
    ctx = limb_context(f, post, shape, dr, "r_leg")
    cm = ctx.cmaps.copy()
    cm[..., 0] = 0.0                        # an edge under every point
    on = replace(ctx, cmaps=cm)
    assert edge_support(f, replace(on, omap=None), post, shape, dr) == pytest.approx(1.0)
    assert edge_support(f, replace(on, omap=np.ones_like(ctx.omap)), post, shape, dr) == 0.0
    half = np.full_like(ctx.omap, 0.5)
    assert edge_support(f, replace(on, omap=half), post, shape, dr) == pytest.approx(0.5)


def test_pef_fast_paths_give_the_reference_errors(drawn):
    """limb_errors' fast paths (pef._chain_errors for a limb, pef._body_errors for the
    whole body, by posture or by shifts) against the reference evaluation
    (pef._generic_errors: keypoints, body.cone_ends, one affine map per cone) on a
    frame drawn from the cone model, both directions: every limb and the body, postures
    scattered +-20 deg and +-6 px, with the orientation term and without, the body with
    an occlusion map too, one posture half outside the crop, and the frame once at a
    working scale of 1/2 -- equal to float32 rounding (remap reads at 1/32 pixel), and
    not a flat case (the errors spread over the postures)."""
    from dataclasses import replace

    from mocap_bench.vision.pef import (LIMB_SEGMENTS, PefParams, _generic_errors,
                                        body_context, limb_context, limb_errors)

    _, post, shape, _ = drawn
    rng = np.random.default_rng(4)
    for dr, k in ((1, 1.0), (-1, 2.0)):
        f = _draw(post, shape, dr, shaded=True).feats
        P = np.tile(post, (24, 1))
        P[:, :2] += rng.normal(0, 6, (24, 2))     # the head's points across its outline too
        P[:, 2:] += rng.normal(0, 20, (24, 10))
        P[0, :2] += (-90.0, 40.0)                 # one body half outside the crop
        if k != 1.0:   # the same frame seen as a video k times larger (working scale 1/k)
            f = replace(f, scale=1.0 / k)
            P[:, :2] = (P[:, :2] + 0.5) * k - 0.5
            shape = shape.scaled(k)
        sh = rng.normal(0, 4, (9, 2))
        for p in (PefParams(), PefParams(orient=0.0)):
            body = body_context(f, dr, p)
            occl = (rng.random(body.imaps.shape[:2] + (1,)) > 0.6).astype(np.float32)
            ctxs = [limb_context(f, post, shape, dr, limb, p) for limb in LIMB_SEGMENTS]
            assert any(c.omap is not None for c in ctxs) and any(c.omap is None for c in ctxs)
            for ctx in ctxs + [body, replace(body, omap=occl)]:
                fast = np.array(limb_errors(f, ctx, P, shape, dr, p))
                ref = np.array(_generic_errors(f, ctx, P, shape, dr, p))
                assert fast.shape == (2, 24) and np.allclose(fast, ref, atol=5e-4), ctx.limb
                assert np.ptp(ref[0]) > 0.05 and np.ptp(ref[1]) > 0.02, ctx.limb
            fast = np.array(limb_errors(f, body, P[1:2], shape, dr, p, shifts=sh))
            ref = np.array(_generic_errors(f, body, P[1:2], shape, dr, p, shifts=sh))
            assert fast.shape == (2, 9) and np.allclose(fast, ref, atol=5e-4)
            assert np.ptp(ref[1]) > 0.01
            # the search's second grid: the same posture at other shifts takes the
            # points kept from the first call; another posture does not
            for q, shifts in ((P[1:2], sh[:4] * 0.5), (P[2:3], sh), (P[2:3], sh[::-1])):
                fast = np.array(limb_errors(f, body, q, shape, dr, p, shifts=shifts))
                ref = np.array(_generic_errors(f, body, q, shape, dr, p, shifts=shifts))
                assert np.allclose(fast, ref, atol=5e-4)
            # a limb's context by shifts: the reference's way, as the posture moved
            moved = np.tile(P[1], (9, 1))
            moved[:, :2] += sh
            by_shift = np.array(limb_errors(f, ctxs[0], P[1:2], shape, dr, p, shifts=sh))
            assert np.allclose(by_shift, limb_errors(f, ctxs[0], moved, shape, dr, p), atol=5e-4)


def test_limb_context_residual_area_is_the_window_within_reach(drawn):
    """frame_contexts' R (eq. 8's residual area within the limb's reach): the residual
    silhouette summed over the square of half-side 1.1 times the limb's length about
    its root (hip or shoulder), clipped to the crop -- computed here from the context's
    own residual and the keypoints, for every limb of both directions."""
    from mocap_bench.body import forward_keypoints
    from mocap_bench.pose import KP, LIMBS
    from mocap_bench.vision.pef import LIMB_SEGMENTS, limb_context, to_working

    _, post, shape, _ = drawn
    for dr in (1, -1):
        f = _draw(post, shape, dr, shaded=True).feats
        kps = forward_keypoints(to_working(post[None], f), shape, dr)[0]
        h, w = f.shape
        for limb in LIMB_SEGMENTS:
            ctx = limb_context(f, post, shape, dr, limb)
            reach = 1.1 * (shape.upper_arm + shape.forearm if limb.endswith("arm")
                           else shape.thigh + shape.shank + shape.foot)
            rx, ry = kps[KP[LIMBS[limb][0]]]
            x0, x1 = int(max(0, rx - reach)), int(min(w, rx + reach + 1))
            y0, y1 = int(max(0, ry - reach)), int(min(h, ry + reach + 1))
            want = float(ctx.residual[y0:y1, x0:x1].sum())
            assert want > 0
            if limb.endswith("arm"):   # an arm's reach leaves the legs out of the window
                assert want < float(ctx.residual.sum())
            assert ctx.R == pytest.approx(want), limb
