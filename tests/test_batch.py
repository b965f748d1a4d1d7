"""mocap-bench batch: a local pool and a real Ray head, failures, byte-identity, resume."""

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mocap_bench.synth.sequence import SynthSettings, synthesize

CSV_FILES = ("posture.csv", "joints2d.csv", "posture_sd.csv", "gait_events.csv")
TIMING = ("fps", "peak_rss_mb")  # wall-clock figures: the only summary keys that may differ


@pytest.fixture(scope="module")
def videos(tmp_path_factory, assets):
    """Three short synthetic walks (two of them named video.mp4 in their own folders) and
    one corrupt file."""
    d = tmp_path_factory.mktemp("batch_in")
    for name, motion, seed, direction in (("a", "deepmimic/0walk_forward.txt", 91, "right"),
                                          ("b", "treadmill_events.c3d", 92, "left")):
        synthesize(assets / motion, d / name, SynthSettings(seed=seed, direction=direction,
                                                            max_frames=45))
    shutil.copy(d / "a" / "video.mp4", d / "third.mp4")
    (d / "broken.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + os.urandom(2000))
    return d


def run_cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "mocap_bench.cli", *args], capture_output=True,
                          text=True, timeout=900, env=env)


def read_batch(out: Path) -> dict:
    with open(out / "batch.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["video", "status", "frames", "tracked_frames", "fps", "cadence_spm",
                       "speed_h_per_s", "error"]  # DESIGN.md §3
    return {Path(r[0]).name if Path(r[0]).name != "video.mp4" else Path(r[0]).parent.name: r
            for r in rows[1:]}


def check_batch(videos: Path, out: Path, tmp_path: Path) -> None:
    rows = read_batch(out)
    assert set(rows) == {"a", "b", "third.mp4", "broken.mp4"}
    assert rows["broken.mp4"][1] == "failed" and "broken.mp4" in rows["broken.mp4"][7]
    for k in ("a", "b", "third.mp4"):
        assert rows[k][1] == "ok" and int(rows[k][3]) > 20 and rows[k][7] == ""
    # one folder per video, no collision between the two video.mp4
    folders = {p.name for p in out.iterdir() if p.is_dir()}
    assert folders == {"a__video", "b__video", "third"}
    # each folder is what `track` alone writes with the same options
    r = run_cli("track", str(videos / "b" / "video.mp4"), "--out", str(tmp_path / "alone"),
                "--threads", "1")
    assert r.returncode == 0, r.stderr
    for f in CSV_FILES:
        assert (out / "b__video" / f).read_bytes() == (tmp_path / "alone" / f).read_bytes()
    sa = json.loads((out / "b__video" / "summary.json").read_text())
    sb = json.loads((tmp_path / "alone" / "summary.json").read_text())
    assert {k: v for k, v in sa.items() if k not in TIMING} == \
        {k: v for k, v in sb.items() if k not in TIMING}


def test_batch_local_pool(videos, tmp_path):
    out = tmp_path / "out"
    r = run_cli("batch", str(videos), "--out", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    check_batch(videos, out, tmp_path)
    assert (out / "gait_summary.png").stat().st_size > 10_000
    # a second run skips what is done (same settings) and retries only the failure
    before = (out / "a__video" / "posture.csv").stat().st_mtime_ns
    r = run_cli("batch", str(videos), "--out", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr
    rows = read_batch(out)
    assert [rows[k][1] for k in ("a", "b", "third.mp4")] == ["skipped"] * 3
    assert rows["broken.mp4"][1] == "failed"
    assert (out / "a__video" / "posture.csv").stat().st_mtime_ns == before
    # other settings: not the same track, so not skipped
    r = run_cli("batch", str(videos / "third.mp4"), "--out", str(out), "--seed", "3")
    assert r.returncode == 0 and read_batch(out)["third.mp4"][1] == "ok"


def test_batch_bad_input(tmp_path):
    r = run_cli("batch", str(tmp_path / "nothing_here"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    (tmp_path / "empty").mkdir()
    r = run_cli("batch", str(tmp_path / "empty"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "no video" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("batch", str(tmp_path / "empty"), "--out", str(tmp_path / "o"), "--workers", "0")
    assert r.returncode == 2 and "--workers" in r.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_batch_on_a_ray_head(videos, tmp_path):
    pytest.importorskip("ray", reason="Ray is the optional 'cluster' extra: "
                                      "pip install 'mocap-bench[cluster]'")
    ray_bin = Path(sys.executable).parent / "ray"
    port = _free_port()
    env = dict(os.environ, RAY_AUTH_MODE="disabled")
    head = subprocess.Popen([str(ray_bin), "start", "--head", "--port", str(port),
                             "--num-cpus", "2", "--include-dashboard=false", "--block"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:  # the head is up when its GCS port answers
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.5)
        out = tmp_path / "out"
        for attempt in range(4):  # the GCS port answers a little before the head is ready
            time.sleep(2.0 + 3.0 * attempt)
            r = run_cli("batch", str(videos), "--out", str(out), "--ray", f"127.0.0.1:{port}",
                        env=env)
            if r.returncode == 0 or "cannot connect" not in r.stderr:
                break
        assert r.returncode == 0, r.stderr
        check_batch(videos, out, tmp_path)
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
