#!/usr/bin/env python
"""How well the left/right confirmation tells a mirrored track from a right one.

    python scripts/confirm_check.py --out DIR [eval_heldout.py arguments ...]

e.g. ``--quick --looks all --seeds 221 222 223 224``.  The same walks are tracked twice
by ``scripts/eval_heldout.py``: as usual, and with the ablation ``lr_choose_worse`` (the
decision takes the hypothesis its own evidence reads worse: a track that is mirrored
from its start, whatever the walk's evidence).  Both read the occluding contours on the
held frames too (``confirm_contour_read``).  For every walk with a confirmation in both,
it prints what the frames after the decision read on the right track and on the mirrored
one -- the crossing edges' log-ratio (``Tracker._confirm``'s test) and the occluding
contours' -- and, for thresholds of the crossing test, how many right tracks it would
undo and how many mirrored ones it would catch, with the tracker's own ``confirm_z`` and
``confirm_weight`` (the log-ratio times the root of the edge weight, a floor on the
weight) and with a floor of 300 alone (before): the choice of ``confirm_cross``.  The two runs go at once, one core each; ``--reuse`` reads folders made before.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.tracking.tracker import TrackerSettings  # noqa: E402

THRESHOLDS = (0.04, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3)


def first_confirmations(folder: Path) -> dict[str, dict]:
    """Each walk's first decision and confirmation, by track folder name."""
    out = {}
    for d in sorted(folder.glob("*_track")):
        try:
            s = json.loads((d / "summary.json").read_text())
        except (OSError, ValueError) as e:
            raise SystemExit(f"confirm_check.py: {d / 'summary.json'}: {e}") from None
        if s.get("lr_decisions") and s.get("lr_confirmations"):
            out[d.name[:-6]] = {"decision": s["lr_decisions"][0]["log_ratio"],
                                **s["lr_confirmations"][0]}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--reuse", action="store_true", help="read OUT/right and OUT/wrong as they are")
    a, rest = ap.parse_known_args()
    runs = {"right": ["confirm_contour_read=True"],
            "wrong": ["confirm_contour_read=True", "lr_choose_worse=True"]}
    if "--set" in rest:
        print("confirm_check.py: --set is its own (the two runs' settings)", file=sys.stderr)
        return 2
    procs = [] if a.reuse else [   # the two runs at once, one core each
        subprocess.Popen([sys.executable, str(ROOT / "scripts" / "eval_heldout.py"), *rest,
                          "--out", str(a.out / name), "--set", *changes],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for name, changes in runs.items()]
    for p in procs:
        _, err = p.communicate()
        if p.returncode:
            for q in procs:   # the other run is not left going
                q.kill()
            print(err.strip().splitlines()[-1] if err.strip() else "eval failed", file=sys.stderr)
            return 1
    right, wrong = first_confirmations(a.out / "right"), first_confirmations(a.out / "wrong")
    names = [k for k in right if k in wrong]
    if not names:
        print("confirm_check.py: no walk has a confirmation in both runs", file=sys.stderr)
        return 1
    st = TrackerSettings()

    def col(d: dict, key: str) -> np.ndarray:
        return np.array([d[k].get(key, np.nan) for k in names], float)

    print(f"{len(names)} walks; the decision's |log-ratio| under 0.3 in "
          f"{int((np.abs(col(right, 'decision')) < 0.3).sum())}")
    for key in ("crossing_log_ratio", "contour_log_ratio"):
        r, w = col(right, key), col(wrong, key)
        print(f"{key:20s} right tracks: max {np.nanmax(r):+.3f}, 99th pct "
              f"{np.nanpercentile(r, 99):+.3f}, median {np.nanmedian(r):+.3f} | mirrored: "
              f"min {np.nanmin(w):+.3f}, 10th pct {np.nanpercentile(w, 10):+.3f}, "
              f"median {np.nanmedian(w):+.3f}")
    rc, rw = col(right, "crossing_log_ratio"), col(right, "crossing_weight")
    wc, ww = col(wrong, "crossing_log_ratio"), col(wrong, "crossing_weight")
    zr, zw = rc * np.sqrt(rw), wc * np.sqrt(ww)
    print(f"{'z = log-ratio x sqrt(weight)':28s} right tracks: max {np.nanmax(zr):+.2f} | "
          f"mirrored: 10th pct {np.nanpercentile(zw, 10):+.2f}, median {np.nanmedian(zw):+.2f}")
    weak = np.abs(col(right, "decision")) < 0.3
    rules = {f"z > {st.confirm_z:g}, weight >= {st.confirm_weight:g}":
             lambda c, w: (c * np.sqrt(w) > st.confirm_z) & (w >= st.confirm_weight),
             "weight >= 300": lambda c, w: w >= 300.0}
    for label, extra in rules.items():
        print(f"crossing test, log-ratio over the threshold and {label} "
              f"(confirm_cross = {st.confirm_cross:g}):")
        print(" threshold  right tracks undone  mirrored caught  of those whose decision was weak")
        for th in THRESHOLDS:
            fr = int(((rc > th) & extra(rc, rw)).sum())
            cw = (wc > th) & extra(wc, ww)
            print(f"  {th:8.2f}  {fr:8d} of {len(names):<5d}  {int(cw.sum()):6d} of "
                  f"{len(names):<5d}  {int(cw[weak].sum()):6d} of {int(weak.sum())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
