import json
import re
import subprocess
import sys


def test_quick_report_has_every_table_and_figure_with_the_computed_numbers(tmp_path):
    out = tmp_path / "report"
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "report", "--out", str(out), "--quick"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    md = (out / "report.md").read_text()
    res = json.loads((out / "results.json").read_text())
    for title in ("Training vs novel motion", "Accuracy against particle count", "Ablations", "Figures"):
        assert f"## {title}" in md
    for key, rel in res["figures"].items():
        assert (out / rel).is_file(), key
        assert f"]({rel})" in md
    for name in ("fig1a_knee_raw", "fig1b_thigh", "fig1c_knee", "fig1d_elbow_shoulder",
                 "fig2_pef_surface", "fig5_prediction", "fig6_model_only", "fig7_knee", "particles"):
        assert name in res["figures"]
    # the numbers in the Markdown are the ones the run computed
    for key, v in res["train_vs_novel"].items():
        legs = v["mean_std"]["legs"]
        row = next(line for line in md.splitlines() if line.startswith(f"| {key} |"))
        assert f"{legs[0]:.2f} ± {legs[1]:.2f}" in row
    for key, v in res["ablations"].items():
        arms = v["mean_std"]["arms"]
        row = next(line for line in md.splitlines() if line.startswith(f"| {key} |"))
        assert f"{arms[0]:.2f} ± {arms[1]:.2f}" in row
    m = re.search(r"within 0.5 degrees of the best legs error: \*\*(\d+)\*\*", md)
    assert m and int(m.group(1)) == res["smallest_within_0.5"]
    # the ablation that drops the image evidence is worse than the full tracker, in the
    # angles (legs and arms) and the keypoints.  Not in the legs alone: on this
    # training-like quick walk they come within the tracker seed's spread of the
    # prior's (full 1.95-2.34 deg over seeds 0-2, the motion model alone 2.26; the arms
    # 3.1-3.8 against 5.5)
    full = res["ablations"]["full"]["mean_std"]
    alone = res["ablations"]["motion model alone (Fig. 6)"]["mean_std"]
    assert alone["legs"][0] + alone["arms"][0] > full["legs"][0] + full["arms"][0]
    assert alone["kp"][0] > full["kp"][0]
