import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest

from conftest import rrd_rows
from mocap_bench.io.tables import read_posture_csv
from mocap_bench.synth.sequence import SynthSettings, synthesize


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, assets):
    d = tmp_path_factory.mktemp("rrd")
    seq = d / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=61, max_frames=50))
    out = d / "track"
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(seq / "video.mp4"),
                        "--out", str(out), "--rrd", str(out / "rec.rrd")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return seq, out


def entities(path):
    """entity path -> list of (frame, values of the last column) rows."""
    return {p: [(f, list(cols.values())[-1]) for f, cols in rows]
            for p, rows in rrd_rows(path).items()}


def test_recording_has_every_view(recorded):
    seq, out = recorded
    e = entities(out / "rec.rrd")
    t = read_posture_csv(out / "posture.csv")
    n = len(t.frame)
    tracked = sum(s != "lost" for s in t.status)
    assert len(e["/video/frame"]) == n and len(e["/status"]) == n
    assert len(e["/video/model"]) == tracked
    assert len(e["/video/gt"]) == n                      # a synthetic folder: ground truth beside
    for limb in ("l_arm", "r_arm", "l_leg", "r_leg"):
        assert len(e[f"/video/particles/{limb}"]) == tracked
        assert len(e[f"/filters/ess/{limb}"]) == tracked
    assert len(e["/pef/global_xy"]) == tracked
    assert len(e["/pef/l_leg_hip_knee"]) == tracked
    assert "/evidence/silhouette" in e and "/evidence/edges" in e
    assert "/video/outline" in e


def test_recorded_angles_equal_the_csv(recorded):
    seq, out = recorded
    e = entities(out / "rec.rrd")
    t = read_posture_csv(out / "posture.csv")
    est = dict(e["/angles/l_knee/estimate"])
    for f, a in zip(t.frame, t.angles[:, 3]):
        if np.isfinite(a):
            assert abs(est[int(f)][0] - a) < 0.01
    gt = read_posture_csv(seq / "gt_posture.csv")
    g = dict(e["/angles/r_hip/gt"])
    assert abs(g[10][0] - gt.angles[10, 7]) < 0.01
    status = dict(e["/status"])
    assert {status[int(f)][0] for f in t.frame} <= {0.0, 1.0, 2.0}


def test_rrd_verifies_and_is_small(recorded):
    _, out = recorded
    rerun = str(Path(sys.executable).parent / "rerun")
    r = subprocess.run([rerun, "rrd", "verify", str(out / "rec.rrd")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    frames = len(read_posture_csv(out / "posture.csv").frame)
    size_per_100 = (out / "rec.rrd").stat().st_size / frames * 100
    assert size_per_100 < 10e6


def test_record_from_an_existing_folder(recorded, tmp_path):
    seq, out = recorded
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "record", str(out), "--rrd",
                        str(tmp_path / "again.rrd"), "--video", str(seq / "video.mp4")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    e = entities(tmp_path / "again.rrd")
    t = read_posture_csv(out / "posture.csv")
    assert len(e["/video/frame"]) == len(t.frame)
    assert len(e["/angles/l_hip/estimate"]) == int(np.isfinite(t.angles[:, 2]).sum())
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "record", str(tmp_path / "nope"),
                        "--rrd", str(tmp_path / "x.rrd")], capture_output=True, text=True)
    assert r.returncode == 2 and not (tmp_path / "x.rrd").exists()


def test_live_serves_on_localhost_and_stops(recorded, tmp_path):
    seq, _ = recorded
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(seq / "video.mp4"),
                        "--out", str(tmp_path / "t"), "--live"], input="\n",
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "http://127.0.0.1:" in r.stdout and "rerun+http://127.0.0.1:" in r.stdout
    assert "viewer (live): http://127.0.0.1:" in r.stdout  # the viser avatar page too
