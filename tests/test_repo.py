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
