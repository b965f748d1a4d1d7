#!/usr/bin/env python
"""How the synthetic walker's own contacts line up with Zeni's events on its true keypoints.

    python scripts/check_contacts.py SEQ_DIR [SEQ_DIR ...]
    python scripts/check_contacts.py --seeds 221 222 223 --looks all   # renders them first

For each synthetic sequence folder, gt_gait_events.csv's strikes and foot offs are
matched with the events ``motion.gait.events_from_keypoints`` finds on gt_joints2d.csv
(the tracker's detector, fed the truth); prints per motion the number of strikes, their
mean offset (Zeni - contact, frames) and the share within +-2 frames, and the same for
foot offs.  This is how the contact definition in ``motion.gait.events_from_contacts``
was checked (tuning seeds 221-223).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.io.tables import read_events_csv, read_joints_csv  # noqa: E402
from mocap_bench.motion.gait import events_from_keypoints  # noqa: E402

MOTIONS = ("deepmimic/0walk_forward.txt", "treadmill_events.c3d")


def offsets(seq: Path) -> dict[str, list[int]]:
    meta = json.loads((seq / "meta.json").read_text())
    _, k = read_joints_csv(seq / "gt_joints2d.csv")
    est = events_from_keypoints(k, meta["direction"], meta["fps"])
    out: dict[str, list[int]] = {"foot_strike": [], "foot_off": []}
    for g in read_events_csv(seq / "gt_gait_events.csv"):
        c = [e.frame - g.frame for e in est if e.event == g.event and e.side == g.side]
        if c and abs(min(c, key=abs)) < 10:
            out[g.event].append(min(c, key=abs))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="*")
    ap.add_argument("--seeds", type=int, nargs="*", default=[])
    ap.add_argument("--looks", nargs="*", default=["colour"])
    a = ap.parse_args()
    dirs = [Path(d) for d in a.dirs]
    tmp = None
    if a.seeds:
        from mocap_bench.synth import LOOKS
        from mocap_bench.synth.sequence import SynthSettings, synthesize

        looks = list(LOOKS) if a.looks == ["all"] else a.looks
        tmp = tempfile.TemporaryDirectory()
        for seed in a.seeds:
            for m in MOTIONS:
                for look in looks:
                    d = Path(tmp.name) / f"{Path(m).stem}_{seed}_{look}"
                    synthesize(ROOT / "assets" / m, d, SynthSettings(seed=seed, look=look))
                    dirs.append(d)
    if not dirs:
        ap.error("give sequence folders or --seeds")
    missing = [d for d in dirs if not all((d / f).is_file() for f in
                                          ("meta.json", "gt_joints2d.csv", "gt_gait_events.csv"))]
    if missing:
        print(f"error: {missing[0]}: not a synthetic sequence folder (meta.json, "
              "gt_joints2d.csv, gt_gait_events.csv)", file=sys.stderr)
        return 2
    groups: dict[str, dict[str, list[int]]] = {}
    for d in dirs:
        g = groups.setdefault(json.loads((d / "meta.json").read_text())["source_motion"], {
            "foot_strike": [], "foot_off": []})
        for kind, o in offsets(d).items():
            g[kind] += o
    for motion, g in groups.items():
        parts = []
        for kind in ("foot_strike", "foot_off"):
            o = np.array(g[kind], float)
            parts.append(f"{kind} {len(o)}: mean {o.mean():+.2f}, within +-2 "
                         f"{np.mean(np.abs(o) <= 2):.0%}" if len(o) else f"{kind} 0")
        print(f"{Path(motion).name}: " + "; ".join(parts))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
