import json

import numpy as np
import pytest

from mocap_bench.body import BodyShape
from mocap_bench.errors import MocapError
from mocap_bench.io.bvh import STYLES, write_bvh
from mocap_bench.io.tables import (PostureTable, read_posture_csv, velocities,
                                   write_posture_csv)
from mocap_bench.motion.c3d import read_c3d, read_pig_angles
from mocap_bench.motion.deepmimic import read_deepmimic
from mocap_bench.motion.io import load_motion
from mocap_bench.pose import ANGLE_IDX


@pytest.fixture(scope="module")
def c3d(assets):
    return read_c3d(assets / "treadmill_events.c3d")


def test_c3d_angles_match_plug_in_gait(c3d, assets):
    pig = read_pig_angles(assets / "treadmill_events.c3d")
    assert c3d.fps == 100.0 and c3d.n_frames == pig.shape[0]
    assert not c3d.covered[ANGLE_IDX["l_shoulder"]]  # no arm markers
    d = np.abs(c3d.angles - pig)
    for s in "lr":
        assert np.nanmean(d[:, ANGLE_IDX[f"{s}_knee"]]) < 2.0
        assert np.nanmean(d[:, ANGLE_IDX[f"{s}_ankle"]]) < 3.0
        # hip differs by the pelvic tilt (PiG measures it from the pelvis), a near-constant offset
        hd = c3d.angles[:, ANGLE_IDX[f"{s}_hip"]] - pig[:, ANGLE_IDX[f"{s}_hip"]]
        assert np.std(hd) < 2.0 and -12 < np.mean(hd) < 0


def test_c3d_events(c3d):
    fs = c3d.events["l_foot_strike"]
    assert len(fs) == 11 and len(c3d.events["r_foot_strike"]) == 11
    assert 1.05 < np.median(np.diff(fs)) < 1.2


@pytest.mark.parametrize("name", ["humanoid3d_walk.txt", "0walk_forward.txt"])
def test_deepmimic_clips(assets, name):
    m = read_deepmimic(assets / "deepmimic" / name)
    assert m.loop and 29 < m.fps < 31 and m.covered.all()
    knee = m.angles[:, ANGLE_IDX["l_knee"]]
    assert 50 < knee.max() < 90 and -5 < knee.min() < 15  # swing flexion ~60-70 deg
    assert 1.0 < m.root[-1, 0] - m.root[0, 0] < 1.4      # ~1.2 m forward travel


@pytest.mark.parametrize("style", sorted(STYLES))
def test_bvh_round_trip_all_naming_styles(tmp_path, assets, style):
    m = read_deepmimic(assets / "deepmimic" / "0walk_forward.txt")
    f = tmp_path / f"walk_{style}.bvh"
    write_bvh(f, m.angles, m.root, m.fps, BodyShape.from_height(1.7), style)
    b = load_motion(f)
    assert abs(b.fps - m.fps) < 0.01
    assert np.abs(b.angles - m.angles).max() < 0.01


def test_bvh_walking_along_another_axis(tmp_path, assets):
    """A BVH whose character walks along +x with a yawed root is still read in its sagittal plane."""
    m = read_deepmimic(assets / "deepmimic" / "0walk_forward.txt")
    f = tmp_path / "walk.bvh"
    write_bvh(f, m.angles, m.root, m.fps, BodyShape.from_height(1.7))
    lines = f.read_text().splitlines()
    i = lines.index("MOTION") + 3
    rows = []
    for ln in lines[i:]:
        v = np.array(ln.split(), float)
        x, z = v[0], v[2]
        v[0], v[2] = z, -x            # travel along +x instead of +z
        v[5] = 90.0                   # Yrotation of the root: face +x
        rows.append(" ".join(f"{t:.4f}" for t in v))
    f.write_text("\n".join(lines[:i] + rows) + "\n")
    b = load_motion(f)
    assert np.abs(b.angles - m.angles).max() < 0.05


def test_posture_csv_round_trip(tmp_path):
    n = 20
    rng = np.random.default_rng(0)
    ang = rng.normal(0, 20, (n, 10))
    ang[3, 2] = np.nan
    t = PostureTable(np.arange(n), np.arange(n) / 25, ["tracking"] * n, rng.uniform(0, 300, (n, 2)),
                     np.linspace(0, 99, n), ang, velocities(ang, 25.0))
    write_posture_csv(tmp_path / "posture.csv", t)
    r = read_posture_csv(tmp_path / "posture.csv")
    assert np.allclose(r.angles, ang, atol=1e-3, equal_nan=True)
    assert r.status == t.status and abs(r.fps - 25) < 1e-6
    line = (tmp_path / "posture.csv").read_text().splitlines()[4]
    assert ",," in line  # unknown value left empty
    m = load_motion(tmp_path / "posture.csv")
    assert m.angles.shape == (n, 10)


def test_velocities_of_a_known_signal():
    t = np.arange(100) / 50.0
    a = np.tile(30 * np.sin(2 * np.pi * t)[:, None], (1, 10))
    v = velocities(a, 50.0)
    true = 30 * 2 * np.pi * np.cos(2 * np.pi * t)
    assert np.abs(v[5:-5, 0] - true[5:-5]).max() < 2.0


def test_velocities_over_timestamps_of_a_variable_frame_rate():
    """A signal sampled at 50 fps for a second, then at 25: over its timestamps the
    derivative is the signal's own; over the index and the average rate it is 1.33 and
    0.67 times too large in the two parts (what a phone's variable rate did before)."""
    t = np.r_[np.arange(50) / 50.0, 1.0 + np.arange(1, 26) / 25.0]
    a = np.tile(30 * np.sin(2 * np.pi * 0.5 * t)[:, None], (1, 10))
    a[60, 3] = np.nan                       # a gap: shorter differences beside it
    true = 30 * np.pi * np.cos(np.pi * t)
    v = velocities(a, 1.0, time_s=t)       # fps is not used with timestamps
    inner = np.r_[3:47, 53:72]
    assert np.abs(v[inner, 0] - true[inner]).max() < 1.0
    assert np.isnan(v[60, 3]) and np.isfinite(v[59, 3]) and np.isfinite(v[61, 3])
    assert np.abs(v[[58, 62], 3] - true[[58, 62]]).max() < 3.0
    avg = len(t) / (t[-1] - t[0])
    naive = velocities(a, avg)
    assert np.median(naive[3:47, 0] / true[3:47]) == pytest.approx(avg / 50.0, rel=0.02)
    assert np.median(naive[53:72, 0] / true[53:72]) == pytest.approx(avg / 25.0, rel=0.02)
    # at a constant rate the timestamps give what fps does
    t2 = np.arange(60) / 25.0
    b = np.tile(np.cos(t2)[:, None], (1, 10))
    assert np.allclose(velocities(b, 25.0, time_s=t2), velocities(b, 25.0), atol=1e-9)


@pytest.mark.parametrize("content,suffix", [
    (b"\x00\x01garbage" * 50, ".c3d"),
    (b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0", ".bvh"),
    (b"{\"Frames\": [[0.03, 1, 2]]}", ".txt"),
    (b"not,a,posture\n1,2,3\n", ".csv"),
    (b"plain words", ".xyz"),
])
def test_bad_motion_files_raise_one_clear_error(tmp_path, content, suffix):
    f = tmp_path / ("bad" + suffix)
    f.write_bytes(content)
    with pytest.raises(MocapError) as e:
        load_motion(f)
    assert "\n" not in str(e.value) and str(f.name) in str(e.value)


def test_deepmimic_with_nan_is_rejected(tmp_path, assets):
    d = json.loads((assets / "deepmimic" / "0walk_forward.txt").read_text())
    d["Frames"][3][10] = float("nan")
    f = tmp_path / "nan.txt"
    f.write_text(json.dumps(d))
    with pytest.raises(MocapError, match="NaN"):
        load_motion(f)


def test_bvh_without_legs_is_rejected(tmp_path):
    f = tmp_path / "arm.bvh"
    f.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                 " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n0 0 0\n0 0 0\n")
    with pytest.raises(MocapError, match="leg joints"):
        load_motion(f)


def test_peaks_and_derivative_match_scipy_signal():
    """Our find_peaks and Savitzky-Golay derivative (written to keep scipy.signal's 0.4 s
    import out of every track) give scipy's answers, ties and plateaus included."""
    from scipy.signal import find_peaks as scipy_peaks, savgol_filter

    from mocap_bench.io.tables import savgol_derivative
    from mocap_bench.motion.events import find_peaks

    rng = np.random.default_rng(0)
    for t in range(600):
        n = int(rng.integers(3, 200))
        f = (np.cumsum(rng.standard_normal(n)) if t % 2
             else np.sin(np.arange(n) / rng.uniform(2, 9)) + 0.3 * rng.standard_normal(n))
        if t % 5 == 0:
            f = np.round(f)   # plateaus and equal heights
        d, prom = int(rng.integers(1, 20)), 0.3 * np.ptp(f)
        assert np.array_equal(find_peaks(f, d, prom), scipy_peaks(f, distance=d, prominence=prom)[0])
        if n >= 5:
            assert np.allclose(savgol_derivative(f, 5), savgol_filter(f, 5, 2, deriv=1))
