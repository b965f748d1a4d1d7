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
    # the ablation that drops the image evidence is worse than the full tracker
    full = res["ablations"]["full"]["mean_std"]["legs"][0]
    alone = res["ablations"]["motion model alone (Fig. 6)"]["mean_std"]["legs"][0]
    assert alone > full
