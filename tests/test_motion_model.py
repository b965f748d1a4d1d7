import subprocess
import sys

import numpy as np
import pytest

from mocap_bench.errors import MocapError
from mocap_bench.motion.cycles import (circular_phase, estimate_period, fill_short_gaps)
from mocap_bench.motion.model import FORMAT_VERSION, MotionModel, learn_model
from mocap_bench.motion.normative import compare, load_band
from mocap_bench.motion.sequence import MotionSequence
from mocap_bench.pose import ANGLE_IDX


def template(phase01: np.ndarray) -> np.ndarray:
    """A gait-like cycle (10 joints) as harmonics of the phase in [0, 1); right = left + 1/2."""
    out = np.zeros((len(phase01), 10))
    for side, off in (("l", 0.0), ("r", 0.5)):
        p = 2 * np.pi * (phase01 + off)
        out[:, ANGLE_IDX[f"{side}_hip"]] = 10 + 20 * np.cos(p)
        out[:, ANGLE_IDX[f"{side}_knee"]] = 25 + 20 * np.cos(2 * (p - 4.2)) * 0.5 + 25 * np.cos(p - 4.4)
        out[:, ANGLE_IDX[f"{side}_ankle"]] = 3 + 8 * np.sin(2 * p)
        out[:, ANGLE_IDX[f"{side}_shoulder"]] = -8 * np.cos(p)
        out[:, ANGLE_IDX[f"{side}_elbow"]] = 20 + 6 * np.cos(p + 0.3)
    return out


def walk(period, phase0, seconds=8.0, fps=100.0, noise=0.0, seed=0, source="synthetic"):
    t = np.arange(int(seconds * fps)) / fps
    a = template((t / period + phase0) % 1.0)
    a += noise * np.random.default_rng(seed).standard_normal(a.shape)
    return MotionSequence(a, fps, source)


@pytest.mark.parametrize("period", [0.9, 1.07, 1.31])
@pytest.mark.parametrize("fps", [30.0, 100.0])
def test_period_within_one_percent(period, fps):
    s = walk(period, 0.13, fps=fps, noise=0.5)
    est = estimate_period(s.angles, s.fps)
    assert abs(est - period) / period < 0.01


@pytest.mark.parametrize("shift", [0, 7, 33, 64, 99])
def test_phase_recovered_exactly(shift):
    T = 100
    ref = template(np.arange(T) / T)
    x = np.roll(ref, -shift, axis=0)  # x[t] = ref[t + shift]... so aligning x needs -shift
    b = circular_phase(x, ref)
    assert (b + shift) % T == 0


def test_learned_mean_recovers_template_across_periods_and_phases():
    ref = walk(1.0, 0.0, seconds=4.0)
    others = [walk(0.93, 0.21, noise=0.3, seed=1), walk(1.17, 0.62, noise=0.3, seed=2)]
    m = learn_model([ref] + others)
    assert np.allclose(m.periods, [1.0, 0.93, 1.17], rtol=0.01)
    # the learned mean is the template up to the global phase origin (foot strike): find it
    T = m.T
    tpl = template(np.arange(T) / T)
    errs = [np.abs(np.roll(tpl, -k, axis=0) - m.mean).mean() for k in range(T)]
    assert min(errs) < 0.6  # degrees: the noise and resampling only
    assert np.argsort(errs)[1] in ((np.argmin(errs) + d) % T for d in (-1, 1))  # one clear peak
    # left/right symmetry: right = left half a cycle later
    assert np.allclose(m.mean[:, 7], np.roll(m.mean[:, 2], -50), atol=0.5)


def test_phase_zero_is_left_foot_strike_on_real_data(assets):
    from mocap_bench.motion.events import ankle_forward
    from mocap_bench.motion.io import load_motion

    m = learn_model([load_motion(assets / "treadmill_events.c3d"),
                     load_motion(assets / "deepmimic/humanoid3d_walk.txt")])
    # the ankle is most forward just before foot strike (2.7 % of the cycle)
    assert np.argmax(ankle_forward(m.mean, "l")) in (96, 97, 98)


def test_conditionals_and_intervals():
    m = learn_model([walk(1.0, 0.0, noise=0.5), walk(1.1, 0.4, noise=0.5, seed=3)])
    c = m.conditionals["hip->knee"]
    assert np.all(np.diff(c.centres) == 5.0) and np.all(c.std >= 1.0)
    mu, sd = c(np.array([-100.0, 500.0]))  # clamped to the learned range
    assert np.all(np.isfinite(mu)) and np.all(np.isfinite(sd))
    lo, hi = m.intervals[ANGLE_IDX["l_hip"]]
    assert lo <= 10 - 20 - 1 and hi >= 10 + 20 + 1 and hi - lo < 40 + 2 * 5 + 4
    clamped = m.clamp(np.full((3, 10), 1000.0))
    assert np.all(clamped == m.intervals[:, 1])
    mean, sd = m.conditional_phase(1, 0, np.array([m.mean[10, ANGLE_IDX["l_hip"]]]), np.array([10.0]))
    assert abs(mean[0] - m.mean[10, ANGLE_IDX["l_knee"]]) < 1e-6 and sd[0] >= 1.0


def test_save_load_round_trip_and_bad_files(tmp_path):
    m = learn_model([walk(1.0, 0.0)])
    f = tmp_path / "m.npz"
    m.save(f)
    with np.load(f, allow_pickle=False) as z:
        assert {"names", "T", "means", "stds", "intervals", "sources", "format_version"} <= set(z.files)
    m2 = MotionModel.load(f)
    assert np.allclose(m2.mean, m.mean) and m2.sources == m.sources
    assert np.allclose(m2.conditionals["knee->ankle"].mean, m.conditionals["knee->ankle"].mean)
    (tmp_path / "corrupt.npz").write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(MocapError, match="not a readable"):
        MotionModel.load(tmp_path / "corrupt.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(MocapError, match="not a mocap-bench motion model"):
        MotionModel.load(tmp_path / "other.npz")
    d = m.to_arrays()
    d["format_version"] = np.array(FORMAT_VERSION + 1)
    np.savez(tmp_path / "newer.npz", **d)
    with pytest.raises(MocapError, match="newer"):
        MotionModel.load(tmp_path / "newer.npz")
    with pytest.raises(MocapError, match="no such"):
        MotionModel.load(tmp_path / "missing.npz")


def test_nan_gaps_short_filled_long_rejected():
    s = walk(1.0, 0.0)
    a = s.angles.copy()
    a[100:105, 3] = np.nan
    filled = fill_short_gaps(a, 10)
    assert np.isfinite(filled).all() and np.abs(filled[100:105, 3] - s.angles[100:105, 3]).max() < 2
    a[200:260, 2] = np.nan
    with pytest.raises(MocapError, match="gap of 60"):
        learn_model([MotionSequence(a, 100.0, "gappy")])


@pytest.mark.parametrize("make,msg", [
    (lambda: walk(1.0, 0.0, seconds=0.7), "too short|shorter"),
    (lambda: MotionSequence(np.full((500, 10), 12.0), 100.0, "flat"), "constant"),
    (lambda: MotionSequence(np.random.default_rng(0).normal(0, 10, (800, 10)), 100.0, "noise"),
     "not periodic|shorter"),
    (lambda: MotionSequence(np.full((500, 10), np.nan), 100.0, "empty"), "no known joints"),
])
def test_bad_training_signals(make, msg):
    with pytest.raises(MocapError, match=msg):
        learn_model([make()])


def test_arms_from_partial_sources():
    legs = walk(1.0, 0.0)
    legs.angles[:, [0, 1, 5, 6]] = np.nan
    full = walk(1.1, 0.3, seconds=5)
    m = learn_model([legs, full])
    assert np.isfinite(m.mean).all()
    with pytest.raises(MocapError) as e:
        learn_model([legs])
    assert str(e.value) == "no training motion covers l_shoulder, l_elbow, r_shoulder, r_elbow"
    with pytest.raises(MocapError) as e:
        learn_model([])
    assert str(e.value) == "no training motion given"


def test_default_model_and_normative_report(assets):
    m = MotionModel.load(assets / "model_default.npz")
    assert m.T == 100 and any("c3d" in s.lower() for s in m.sources)
    assert not any("0walk_forward" in s for s in m.sources)  # held out
    rows = compare(m.mean, load_band(assets / "Schwartz2008.json"))
    assert [r.joint for r in rows] == ["hip", "knee", "ankle"]
    for r in rows:
        assert 0.0 <= r.inside <= 1.0 and r.rms < 15.0


def test_default_model_is_rebuilt_deterministically(tmp_path, assets):
    from mocap_bench.motion.io import load_motion

    sys.path.insert(0, str(assets.parent / "scripts"))
    from build_default_model import TRAINING

    m = learn_model([load_motion(assets / t) for t in TRAINING], balance=True)
    shipped = MotionModel.load(assets / "model_default.npz")
    assert np.allclose(m.mean, shipped.mean) and np.allclose(m.std, shipped.std)


@pytest.mark.slow
def test_cli_learn_with_plots(tmp_path, assets):
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "learn",
                        str(assets / "treadmill_events.c3d@0:8"),
                        str(assets / "deepmimic/humanoid3d_walk.txt"),
                        "--out", str(tmp_path / "m.npz"), "--plots", str(tmp_path / "plots")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "normative knee" in r.stdout
    names = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert names == ["fig1a_knee_raw.png", "fig1b_thigh.png", "fig1c_knee.png",
                     "fig1d_elbow_shoulder.png"]
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "learn",
                        str(assets / "treadmill_events.c3d"), "--out", str(tmp_path / "legs.npz")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "legs.npz").exists()


def test_normative_curves_as_a_looped_leg_cycle(assets):
    """The Schwartz file's band centres (mean - SD, mean + SD columns), hip from the
    vertical (flexion minus pelvic tilt), the right leg half a cycle after the left."""
    import json

    from mocap_bench.motion.io import load_motion
    from mocap_bench.pose import ANGLE_IDX

    seq = load_motion(assets / "Schwartz2008.json")
    d = json.loads((assets / "Schwartz2008.json").read_text())["Schwartz2008"]["Free"]
    knee = np.array(d["KneeAngles"]["X"])[:-1]
    hip = np.array(d["HipAngles"]["X"])[:-1]
    tilt = np.array(d["PelvisAngles"]["X"])[:-1]
    assert seq.loop and len(seq.angles) == len(knee) == 50
    assert np.allclose(seq.angles[:, ANGLE_IDX["l_knee"]], (knee[:, 1] + knee[:, 2]) / 2)
    assert np.allclose(seq.angles[:, ANGLE_IDX["l_hip"]],
                       (hip[:, 1] + hip[:, 2]) / 2 - (tilt[:, 1] + tilt[:, 2]) / 2)
    assert np.allclose(seq.angles[25, ANGLE_IDX["r_knee"]], seq.angles[0, ANGLE_IDX["l_knee"]])
    assert np.isnan(seq.angles[:, ANGLE_IDX["l_elbow"]]).all()


def test_balanced_sources_weigh_the_same():
    """Balanced, a one-cycle clip moves the mean as far as a many-cycle recording: the
    mean of a long walk and of a looped clip 10 deg off is halfway between them."""
    from mocap_bench.motion.sequence import MotionSequence

    long = walk(1.1, 0.0, seconds=12)
    per = 1.1
    n = int(round(per * long.fps))
    clip = MotionSequence(long.angles[:n] + 10.0, long.fps, "clip", loop=True)
    plain, balanced = learn_model([long, clip]), learn_model([long, clip], balance=True)
    alone = learn_model([long])
    cycles = int(plain.n_cycles[0])
    assert cycles >= 8 and list(balanced.n_cycles) == list(plain.n_cycles)
    legs = [2, 3, 7, 8]
    shift_plain = np.mean(plain.mean[:, legs] - alone.mean[:, legs])
    shift_bal = np.mean(balanced.mean[:, legs] - alone.mean[:, legs])
    assert abs(shift_plain - 10.0 / (cycles + 1)) < 1.0
    assert abs(shift_bal - 5.0) < 1.0


def test_learned_constraints_against_a_known_linear_relation():
    """A walk whose knee is exactly 0.5 x hip + 30 plus noise of 2 degrees at every
    phase: the per-phase regression finds slope 0.5 and residual 2; the binned
    conditional's mean at each centre is 0.5 c + 30; the intervals are the recorded
    range plus the margin, shared by both sides and clipped to the joint limits; the
    periods and cycle counts are the sources'; at_phase and phase_regression interpolate
    circularly between phases."""
    from mocap_bench.motion.model import PAIRS, _binned_conditional
    from mocap_bench.pose import angle_limits

    rng = np.random.default_rng(4)
    fps, period, secs = 100.0, 1.0, 30.0
    t = np.arange(int(secs * fps)) / fps
    a = template((t / period) % 1.0)
    for s in "lr":   # a hip that varies stride to stride, the knee following it exactly
        h = ANGLE_IDX[f"{s}_hip"]
        a[:, h] += 5.0 * np.sin(2 * np.pi * t / 7.3)
        a[:, ANGLE_IDX[f"{s}_knee"]] = 0.5 * a[:, h] + 30.0 + 2.0 * rng.standard_normal(len(t))
    a[:, ANGLE_IDX["r_elbow"]] = np.clip(a[:, ANGLE_IDX["r_elbow"]], None, 24.0)
    short = walk(1.2, 0.3, seconds=4.0)
    both = learn_model([MotionSequence(a, fps, "linear"), short], margin=5.0)
    assert both.sources == ["linear", "synthetic"]
    assert np.allclose(both.periods, [1.0, 1.2], atol=0.01)
    assert both.n_cycles.tolist()[0] in (28, 29) and both.n_cycles[1] in (2, 3)
    m = learn_model([MotionSequence(a, fps, "linear")])   # one source: no between-source spread
    k = [i for i, p in enumerate(PAIRS) if p == ("hip", "knee")][0]
    for side in (0, 1):
        beta, res = m.phase_regression(k, side, np.arange(m.T))
        assert abs(np.median(beta) - 0.5) < 0.1 and abs(np.median(res) - 2.0) < 0.5
        # between phases: the straight line between the neighbours, circularly
        b2, r2 = m.phase_regression(k, side, np.array([m.T - 0.25, 10.5]))
        assert np.isclose(b2[0], 0.25 * m.phase_beta[k, side, -1] + 0.75 * m.phase_beta[k, side, 0])
        assert np.isclose(r2[1], 0.5 * (m.phase_resid[k, side, 10] + m.phase_resid[k, side, 11]))
    u, s = m.at_phase(np.array([m.T - 0.25, 3.0, m.T + 3.0]))
    assert np.allclose(u[0], 0.25 * m.mean[-1] + 0.75 * m.mean[0])
    assert np.allclose(s[0], 0.25 * m.std[-1] + 0.75 * m.std[0])
    assert np.allclose(u[1], m.mean[3]) and np.allclose(u[2], m.mean[3])
    # one phase: the same pair again (kept, read-only), and computed anew from a model
    # whose tables were replaced
    u1, s1 = m.at_phase(np.array(10.5))
    assert m.at_phase(np.array(10.5))[0] is u1 and not u1.flags.writeable
    assert np.allclose(u1, 0.5 * (m.mean[10] + m.mean[11]))
    m.mean, m.std = m.mean + 7.0, m.std * 2.0
    u2, s2 = m.at_phase(np.array(10.5))
    assert np.allclose(u2, u1 + 7.0) and np.allclose(s2, 2.0 * s1)
    # the conditional p(knee | hip): the line at each centre (the noise averages out)
    c = m.conditionals["hip->knee"]
    mid = (c.count >= 100)
    line = a[:, [ANGLE_IDX["l_hip"], ANGLE_IDX["r_hip"]]]
    assert mid.sum() >= 5 and c.centres.min() <= line.min() + 5 and c.centres.max() >= line.max() - 5
    cm = c.mean[mid]
    assert np.median(np.abs(cm - (0.5 * c.centres[mid] + 30.0))) < 3.0
    # intervals: each side's range plus the margin, the wider of the two sides, limits
    lim = angle_limits()
    raw = np.concatenate([a, short.angles])
    for j in range(5):
        lo = min(raw[:, j].min(), raw[:, j + 5].min()) - 5.0
        hi = max(raw[:, j].max(), raw[:, j + 5].max()) + 5.0
        want = [max(lo, lim[j, 0], lim[j + 5, 0]), min(hi, lim[j, 1], lim[j + 5, 1])]
        assert np.allclose(both.intervals[j], want, atol=1e-6)
        assert np.allclose(both.intervals[j + 5], want, atol=1e-6)
    # the binned conditional by hand: a sparse bin widens its kernel to min_count samples
    x = np.r_[np.zeros(30), np.full(3, 20.0)]
    y = np.r_[np.full(30, 5.0), np.full(3, 9.0)]
    bc = _binned_conditional(x, y, 5.0, 10, 1.0)
    assert bc.centres.tolist() == [0.0, 5.0, 10.0, 15.0, 20.0]
    assert bc.count.tolist() == [30, 0, 0, 0, 3] and bc.mean[0] == 5.0 and bc.std[0] == 1.0
    assert 5.0 < bc.mean[-1] < 9.0 and bc.std[-1] > 1.0      # widened: mixes both groups
    with pytest.raises(MocapError, match="too few samples"):
        _binned_conditional(np.arange(5.0), np.arange(5.0), 5.0, 10, 1.0)


def test_model_file_refusals_name_the_problem_and_a_round_trip_keeps_everything(tmp_path, assets):
    """MotionModel.load: every field back after save (periods, cycle counts, the
    conditionals' counts, extras); a pickle is refused (no pickle for data files), as
    is a file without a format version, with one array of the wrong shape, a NaN in the
    spreads or the angles in another order -- each one line naming the file and what is
    wrong. clamp holds angles to both ends of their intervals; the phase conditional is
    the child's mean plus the slope times the parent's deviation."""
    import pickle

    m = MotionModel.load(assets / "model_default.npz")
    m.extras = {"note": np.array([1.5, 2.5])}
    m.save(tmp_path / "m.npz")
    b = MotionModel.load(tmp_path / "m.npz")
    assert np.array_equal(b.periods, m.periods) and np.array_equal(b.n_cycles, m.n_cycles)
    for k, c in m.conditionals.items():
        assert np.array_equal(b.conditionals[k].count, c.count), k
    assert np.array_equal(b.extras["note"], [1.5, 2.5])

    def refused(name, says, arrays=None, raw=None):
        p = tmp_path / name
        if raw is not None:
            p.write_bytes(raw)
        else:
            np.savez(p, **arrays)
        with pytest.raises(MocapError) as e:
            MotionModel.load(p)
        assert str(e.value) == f"{p}: {says}", str(e.value)

    refused("pickled.npz", "not a readable .npz motion model (ValueError)",
            raw=pickle.dumps({"kind": "mocap-bench motion model"}))
    good = m.to_arrays()
    refused("nover.npz", "model has no valid format version",
            {k: v for k, v in good.items() if k != "format_version"})
    assert FORMAT_VERSION >= 1
    refused("iv.npz", "model arrays have the wrong shapes", dict(good, intervals=np.zeros((10, 3))))
    refused("std.npz", "model arrays have the wrong shapes", dict(good, stds=good["stds"][:, :9]))
    bad = good["stds"].copy()
    bad[3, 2] = np.nan
    refused("nan.npz", "model contains NaN or infinite values", dict(good, stds=bad))
    refused("names.npz", "model angle names differ from the contract order",
            dict(good, names=good["names"][::-1]))
    refused("nofield.npz", "model is missing the field 'phase_beta'",
            {k: v for k, v in good.items() if k != "phase_beta"})
    refused("badT.npz", "model fields are malformed (ValueError)", dict(good, T=np.array("x")))
    lo, hi = m.intervals[:, 0], m.intervals[:, 1]
    assert np.array_equal(m.clamp(np.stack([lo - 5, hi + 5])), np.stack([lo, hi]))
    u, _ = m.at_phase(np.array(30.0))
    beta, res = m.phase_regression(1, 0, np.array(30.0))
    mu, sd = m.conditional_phase(1, 0, np.array(u[2] + 4.0), np.array(30.0))
    assert mu == pytest.approx(u[3] + 4.0 * beta) and sd == pytest.approx(res)


def _binned_by_hand(x, y, width, min_count, floor):
    """Paper §2.2's binned Gaussians, written out here loop by loop: bins of ``width``
    from the floor of the smallest parent to the ceiling of the largest; in each, the
    samples within half a width -- the window grown by half again until it holds
    ``min_count`` or spans the range --, Gaussian-weighted by their distance to the
    centre (sigma = the window's half width)."""
    keep = [(a, b) for a, b in zip(x, y) if np.isfinite(a) and np.isfinite(b)]
    xs = np.array([a for a, _ in keep])
    ys = np.array([b for _, b in keep])
    lo = np.floor(xs.min() / width) * width
    hi = np.ceil(xs.max() / width) * width
    rows = []
    c = lo
    while c <= hi + 1e-9:
        h = width / 2
        while np.sum(np.abs(xs - c) <= h) < min_count and h <= hi - lo:
            h *= 1.5
        sel = np.abs(xs - c) <= h
        w = np.exp(-0.5 * ((xs[sel] - c) / h) ** 2)
        m = np.sum(w * ys[sel]) / np.sum(w)
        sd = max(floor, float(np.sqrt(np.sum(w * (ys[sel] - m) ** 2) / np.sum(w))))
        rows.append((c, m, sd, int(np.sum(np.abs(xs - c) <= width / 2))))
        c += width
    return np.array(rows)


def test_the_motion_constraint_is_the_binned_gaussians_computed_by_hand():
    """_binned_conditional against the loop above: on a noisy relation with a gap wider
    than the range's far end (bins that must grow across it), unknown children, half-
    degree bins; on whole-degree parents with 2-degree bins, where samples sit exactly on
    a window's edge (counted in); the std floor reached in some bins; exactly
    ``min_count`` samples are enough, fewer are one clear error."""
    from mocap_bench.motion.model import _binned_conditional

    rng = np.random.default_rng(5)
    x = np.r_[rng.uniform(-20.3, -2.0, 300), rng.uniform(10.0, 21.6, 40)]
    y = 0.5 * x + np.where(x > 0, 3.0, 0.2) * rng.standard_normal(len(x))
    y[::9] = np.nan
    xi = rng.integers(-6, 7, 80).astype(float)
    yi = 2.0 * xi + rng.standard_normal(80)
    for px, py, width in ((x, y, 0.5), (xi, yi, 2.0)):
        c = _binned_conditional(px, py, width, 5, 0.8)
        want = _binned_by_hand(px, py, width, 5, 0.8)
        assert len(c.centres) == len(want)
        assert np.allclose(c.centres, want[:, 0]) and np.allclose(c.mean, want[:, 1])
        assert np.allclose(c.std, want[:, 2]) and np.array_equal(c.count, want[:, 3])
    c = _binned_conditional(x, y, 0.5, 5, 0.8)
    assert (c.std == 0.8).any() and (c.std > 0.8).any() and (c.count < 5).any()
    _binned_conditional(np.arange(5.0), np.arange(5.0), 1.0, 5, 0.5)
    with pytest.raises(MocapError) as e:
        _binned_conditional(np.arange(4.0), np.arange(4.0), 1.0, 5, 0.5)
    assert str(e.value) == "too few samples to learn a motion constraint"


def test_training_errors_name_their_source_and_one_sample_is_a_mean():
    """A training walk's error line starts with its own name (a long gap, a constant
    signal), and the per-phase mean of a column known in a single cycle is that value."""
    from mocap_bench.motion.model import _nanmean0

    s = walk(1.0, 0.0)
    a = s.angles.copy()
    a[200:260, 2] = np.nan
    with pytest.raises(MocapError, match=r"^gappy: .*gap of 60"):
        learn_model([MotionSequence(a, 100.0, "gappy")])
    with pytest.raises(MocapError, match=r"^flat: the joint angles are constant"):
        learn_model([MotionSequence(np.full((500, 10), 12.0), 100.0, "flat")])
    x = np.array([[np.nan, 1.0], [4.0, 3.0], [np.nan, np.nan]])
    m = _nanmean0(x)
    assert m[0] == 4.0 and m[1] == 2.0
    assert np.isnan(_nanmean0(np.full((2, 1), np.nan))[0])


def test_per_phase_regression_is_ridged_by_one_square_degree():
    """The knee exactly 0.5 x hip + 30 plus noise of 0.5 deg, the hip varying stride to
    stride with variance v across cycles at each phase: eq. 7's per-phase slope is the
    ridge estimate cov / (var + 1) = 0.5 v / (v + 1), and its residual sqrt(sigma^2 +
    0.25 v / (v + 1)) (here under the default 1-deg floor, so a lower floor is asked);
    both sides, one (2, T) table per pair."""
    from mocap_bench.motion.model import PAIRS

    rng = np.random.default_rng(4)
    fps, sig = 100.0, 0.5
    t = np.arange(3000) / fps
    a = template(t % 1.0)
    for s in "lr":
        h = ANGLE_IDX[f"{s}_hip"]
        a[:, h] += 5.0 * np.sin(2 * np.pi * t / 7.3)
        a[:, ANGLE_IDX[f"{s}_knee"]] = 0.5 * a[:, h] + 30.0 + sig * rng.standard_normal(len(t))
    m = learn_model([MotionSequence(a, fps, "linear")], std_floor=0.05)
    assert m.n_cycles.tolist() == [29]
    assert m.phase_beta.shape == m.phase_resid.shape == (len(PAIRS), 2, m.T)
    v = np.var(5.0 * np.sin(2 * np.pi * (np.arange(29) + 0.5) / 7.3))   # across cycles
    k = PAIRS.index(("hip", "knee"))
    for side in (0, 1):
        assert abs(np.median(m.phase_beta[k, side]) - 0.5 * v / (v + 1.0)) < 0.015
        assert abs(np.median(m.phase_resid[k, side]) - np.sqrt(sig ** 2 + 0.25 * v / (v + 1.0))) < 0.1


def test_whole_cycles_counted_exactly_and_a_coarser_cycle():
    """Whole cycles only, counted exactly: this walk holds one in 301 frames and two in
    302; in 201 none, an error named by its source; a model of T = 50 samples per cycle
    is learned at that resolution (resampled, folded and aligned at 50, not 100)."""
    assert learn_model([walk(1.0, 0.0, seconds=3.015)]).n_cycles.tolist() == [1]   # 301
    assert learn_model([walk(1.0, 0.0, seconds=3.025)]).n_cycles.tolist() == [2]   # 302
    with pytest.raises(MocapError, match=r"^short: no whole gait cycle after phase alignment"):
        learn_model([walk(1.0, 0.0, seconds=2.015, source="short")])
    m = learn_model([walk(1.0, 0.0)], T=50)
    full = learn_model([walk(1.0, 0.0)])
    assert m.T == 50 and m.mean.shape == (50, 10) and m.phase_beta.shape[-1] == 50
    # the same cycle at half the samples (its phase 0 rounded to the coarser grid): each
    # joint's range and mean over the cycle, and the shape within a sample's shift
    assert np.allclose(np.ptp(m.mean, 0), np.ptp(full.mean, 0), atol=1.0)
    assert np.allclose(m.mean.mean(0), full.mean.mean(0), atol=0.5)
    assert min(np.abs(np.roll(m.mean, k, 0) - full.mean[::2]).max() for k in (-1, 0, 1)) < 3.0


def test_cycles_are_aligned_on_the_joints_both_sources_have():
    """A legs-only first source (the phase reference) and a whole walk whose pace drifts
    +-6 %: each of the second walk's cycles is re-aligned on the legs the two share, so
    its arms (known from it alone) keep their full swing in the mean: the shoulder's 16
    deg and the hip's 40 within 0.2."""
    fps = 100.0
    t = np.arange(1200) / fps
    legs = template(t % 1.0)
    legs[:, [ANGLE_IDX[k] for k in ("l_shoulder", "l_elbow", "r_shoulder", "r_elbow")]] = np.nan
    ph = np.cumsum(1.0 / (1.0 + 0.06 * np.sin(2 * np.pi * t / 5.0))) / fps
    full = template((ph + 0.3) % 1.0)
    m = learn_model([MotionSequence(legs, fps, "legs"), MotionSequence(full, fps, "full")])
    assert m.n_cycles.tolist() == [10, 10]
    assert np.ptp(m.mean[:, ANGLE_IDX["l_shoulder"]]) > 15.8
    assert np.ptp(m.mean[:, ANGLE_IDX["l_hip"]]) > 39.8
    # and the other way round: a whole first walk, a drifting legs-only one
    drift = template((ph + 0.3) % 1.0)
    drift[:, [ANGLE_IDX[k] for k in ("l_shoulder", "l_elbow", "r_shoulder", "r_elbow")]] = np.nan
    m = learn_model([MotionSequence(template(t % 1.0), fps, "full"), MotionSequence(drift, fps, "legs")])
    assert np.ptp(m.mean[:, ANGLE_IDX["l_hip"]]) > 39.8


def test_gap_limit_and_the_regression_on_few_cycles():
    """A gap of 10 frames is filled, one of 11 stops the source (the default max_gap).
    With two cycles (four with the mirrored copies) eq. 7's per-phase regression is fitted
    (a knee that follows the hip exactly: a small residual); with one (two samples a
    phase) the residual is the child's own spread."""
    from mocap_bench.motion.model import PAIRS

    s = walk(1.0, 0.0)
    a = s.angles.copy()
    a[300:310, 3] = np.nan
    learn_model([MotionSequence(a, 100.0, "ten")])
    a[300:311, 3] = np.nan
    with pytest.raises(MocapError, match=r"^eleven: .*gap of 11"):
        learn_model([MotionSequence(a, 100.0, "eleven")])
    k = PAIRS.index(("hip", "knee"))
    for n, regressed in ((302, True), (250, False)):
        t = np.arange(n) / 100.0
        b = template(t % 1.0)
        for sd in "lr":
            h = ANGLE_IDX[f"{sd}_hip"]
            b[:, h] += 4.0 * (t > 1.0)                   # the second cycle 4 deg higher
            b[:, ANGLE_IDX[f"{sd}_knee"]] = 0.5 * b[:, h] + 30.0
        m = learn_model([MotionSequence(b, 100.0, "few")], std_floor=0.01)
        assert m.n_cycles.tolist() == [2 if regressed else 1]
        res = m.phase_resid[k, 0]
        knee_sd = np.maximum(m.std[:, ANGLE_IDX["l_knee"]], 0.01)
        assert np.all(np.isfinite(res))
        if regressed:
            assert np.median(res) < 0.5 * np.median(knee_sd)
        else:
            assert np.allclose(res, knee_sd)


def test_align_cycles_tries_every_shift_of_its_window():
    """Each cycle's start is refined over every shift in +-refine (the last one included,
    shifts that would leave the walk skipped, not ending the search), and a cycle is taken
    while its window still fits: on a walk of whole copies of one cycle with repeated
    samples put in (a pause), every cycle cut is the cycle itself exactly when the pause
    is within the window, and one sample off when it is not."""
    from mocap_bench.motion.model import align_cycles

    t = np.arange(100) / 100.0
    base = np.stack([40 * np.sin(2 * np.pi * t + k) + 10 * np.sin(6 * np.pi * t + 2 * k)
                     for k in range(10)], -1)
    base[:, 9] = np.nan                       # a joint the walk never has

    def walk(first: int, n: int) -> np.ndarray:
        return base[(np.arange(n) - first) % 100]

    def paused(w: np.ndarray, at: int, k: int) -> np.ndarray:
        return np.concatenate([w[:at], w[at - k:at], w[at:]])[:len(w)]

    def exact(c: np.ndarray) -> bool:
        return c.shape == base.shape and np.allclose(c, base, equal_nan=True, atol=1e-12)

    w = walk(92, 600)                         # cycles at 92, ..., 492: the last ends at 592
    c = align_cycles(w, base, 92)
    assert len(c) == 5 and all(exact(x) for x in c)    # 492 + 100 + 8 == 600: still taken
    assert len(align_cycles(w[:599], base, 92)) == 4
    c = align_cycles(paused(w, 492, 8), base, 92)       # the last cycle 8 late: 500..600
    assert len(c) == 5 and all(exact(x) for x in c)
    c = align_cycles(paused(w, 392, 9), base, 92)       # 9 late: beyond the window
    assert len(c) == 4 and all(exact(x) for x in c[:3]) and not exact(c[3])
    assert np.allclose(c[3], paused(w, 392, 9)[400:500], equal_nan=True)  # the nearest allowed
    c = align_cycles(paused(w, 392, 9), base, 92, refine=9)
    assert all(exact(x) for x in c)
    v = paused(walk(0, 600), 100, 4)                    # the first cycle 4 early
    c = align_cycles(v, base, 4)                        # shifts below -4 leave the walk
    assert len(c) == 5 and all(exact(x) for x in c)
    assert align_cycles(w[:107], base, 0).shape == (0, 100, 10)


def test_learn_model_refines_each_cycle_within_8_samples(monkeypatch):
    """learn_model cuts a walk with align_cycles' window of +-8 samples (8 % of a cycle:
    a real walker's pace wanders by less between strides), from the fold's phase."""
    from mocap_bench.motion import model as M

    seen = []
    real = M.align_cycles

    def spy(r, ref, start, refine=None):  # None: learn_model left it to align_cycles
        seen.append(refine)
        return real(r, ref, start, 8 if refine is None else refine)

    monkeypatch.setattr(M, "align_cycles", spy)
    M.learn_model([walk(1.0, 0.0), walk(1.1, 0.4, seed=3)])
    assert seen == [8, 8]
    seen.clear()
    M.learn_model([walk(1.0, 0.0), walk(1.1, 0.4, seed=3)], refine=3)
    assert seen == [3, 3]


def test_learn_model_bins_hold_20_samples_by_default(monkeypatch):
    """eq. 7's binned Gaussians widen their kernel until a bin holds 20 samples (the
    README's figure): learn_model passes that count to every conditional."""
    from mocap_bench.motion import model as M

    seen = []
    real = M._binned_conditional

    def spy(x, y, bin_width, min_count, std_floor):
        seen.append(min_count)
        return real(x, y, bin_width, min_count, std_floor)

    monkeypatch.setattr(M, "_binned_conditional", spy)
    M.learn_model([walk(1.0, 0.0), walk(1.1, 0.4, seed=3)])
    assert seen and set(seen) == {20}
