"""The repository's own promises: README commands and CI agree."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci/run").read_text().splitlines()
    cmd = [ln for ln in ci if "pytest" in ln and "pip install" in ln]
    assert len(cmd) == 1 and cmd[0].strip() in readme


def test_assets_have_licenses():
    a = ROOT / "assets"
    for f in ("gaitalytics_LICENSE.txt", "pybullet_LICENSE.txt", "sports2d_LICENSE.txt", "README.md"):
        assert (a / f).is_file()


def test_bench_against_a_folder_that_is_no_checkout_is_one_line(tmp_path):
    """scripts/bench_track.py --against needs another checkout of mocap-bench; anything
    else is one clear line and exit 2, before any video is rendered."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_track.py"), "--crossings", "1",
                        "--against", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "not a checkout of mocap-bench" in r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
