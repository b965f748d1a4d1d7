#!/usr/bin/env python
"""Track held-out synthetic walks and print the eval table (issue 5's targets).

    python scripts/eval_heldout.py [--quick] [--seeds 1 2 ...] [--out DIR] [--far-shade K]
        [--radius-scale R] [--fps F] [--height-frac H] [--looks colour gray ... | all] [--pole]
        [--perspective] [--lean] [--noise SD] [--sizes WxH ...]

Sequences are rendered from motion the default model never saw (``0walk_forward`` and
the last 4 s of the C3D, see scripts/build_default_model.py), with bodies the model never
saw (random proportions, clothes, hair per seed), at 384x288 and 768x576, both
directions, with and without an occluder (``--sizes``: other frame sizes, e.g. HD).  Prints one row per sequence and the means,
then the frames needed to track again after the occluder.  With ``--looks`` every case is
rendered in each appearance class (synth/looks.py) and a last table gives one row per
class (legs, arms, the near arm alone, coverage, swapped frames, body-height error) and
one for all.  Tuning seeds and report seeds are kept apart: tune on 2xx, report 3xx+.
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
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.evaluate import (check_summary, cue_counts, decision_checks,  # noqa: E402
                                  decision_cues, evaluate_files, score_gait, tracked_span)
from mocap_bench.motion.stepclock import clock_from_json  # noqa: E402
from mocap_bench.io.tables import read_events_csv, read_posture_csv  # noqa: E402
from mocap_bench.motion.gait import match_events  # noqa: E402
from mocap_bench.synth.flags import add_render_flags, frame_size, render_settings  # noqa: E402
from mocap_bench.synth.looks import LOOKS  # noqa: E402
from mocap_bench.synth.sequence import SynthSettings, synthesize  # noqa: E402
from mocap_bench.tracking.run import track_video  # noqa: E402
from mocap_bench.tracking.tracker import TrackerSettings  # noqa: E402

HELD_OUT = ["deepmimic/0walk_forward.txt", "treadmill_events.c3d@8:"]


def cases(quick: bool, seeds: list[int], sizes: list[tuple[int, int]] | None = None):
    """The walks of a seed list: (motion, seed, size, direction, occluder) each.

    ``sizes``: the frame sizes drawn (default 384x288, and 768x576 unless ``quick``).

    The direction alternates and every third walk has an occluder, counted over the
    whole list: a seed's walks depend on its place in the list, so ``--seeds 225 226``
    alone are not the walks 225 and 226 have in ``--seeds 221 ... 228``.  Compare runs
    over the very same list.
    """
    out = []
    for k, seed in enumerate(seeds):
        for motion in HELD_OUT:
            for size in sizes or (((384, 288),) if quick else ((384, 288), (768, 576))):
                direction = "left" if (k + len(out)) % 2 else "right"
                occ = (len(out) % 3 == 2)
                out.append((motion, seed, size, direction, occ))
    return out


def recovery_frames(meta: dict, est) -> float:
    """Frames after the occluder's last frame (meta.json) until the track's status
    (``est``, its posture.csv table) is no longer 'lost'."""
    occ = meta["occluder_frames"]
    if not occ:
        return float("nan")
    lost = [s == "lost" for s in est.status]
    k = occ[-1] + 1
    while k < len(lost) and lost[k]:
        k += 1
    return float(k - occ[-1] - 1)


def cadence_error(gt_ev: list, est_ev: list, gt, est, meta: dict, summ: dict) -> float:
    """% error of the track's cadence (summary.json) against the walker's own over the
    tracked span (``evaluate.score_gait``: her exact step clock, meta.json
    ``step_clock``; a folder without one, the truth's strikes from the true angles at
    sub-frame instants); NaN when either has no cadence there.  ``gt``, ``est``: the
    truth's and the track's posture.csv tables."""
    c = score_gait(gt_ev, est_ev, gt.angles, meta["fps"],
                   est_cadence=summ.get("gait", {}).get("cadence_spm"),
                   span_s=tracked_span(est),
                   true_clock=clock_from_json(meta.get("step_clock"))).get("cadence")
    return c["error_pct"] if c else float("nan")


def arms_group(meta: dict, near: str) -> str:
    """The arms look's row of the class table a walk falls in: what her arms do
    (meta.json ``arms``), a held-still arm as the near or the far one, with a bag."""
    a = meta["arms"]
    kind = a["behaviour"]
    if kind == "still":
        kind += "-near" if a.get("still_side") == near else "-far"
    return f"{kind}{'+bag' if a.get('bag') else ''}"


def class_row(label: str, rows: list) -> str:
    """One line of the class table: the means of a group of walks' rows."""
    x = np.array(rows, float)
    return (f"{label:14s} {len(x):3d} {np.nanmean(x[:, 0]):5.2f} {np.nanmean(x[:, 1]):5.2f} "
            f"{np.nanmean(x[:, 7]):8.2f} {100 * np.mean(x[:, 2]):5.1f} "
            f"{100 * np.nanmean(x[:, 3]):5.1f} {np.mean(np.abs(x[:, 8])):13.1f} "
            f"{np.nanmean(x[:, 4]):5.2f}")


def _size(text: str) -> tuple[int, int]:
    """:func:`~mocap_bench.synth.flags.frame_size`, at least 64x64 (the renderer's
    smallest), for ``--sizes``: said before any walk is drawn."""
    w, h = frame_size(text)
    if w < 64 or h < 64:
        raise argparse.ArgumentTypeError(f"{text!r}: at least 64x64")
    return w, h


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="+", default=[201, 202, 203],
                    help="the walks depend on each seed's place in this list (cases())")
    ap.add_argument("--out", default=None)
    ap.add_argument("--sizes", nargs="+", type=_size, default=None, metavar="WxH",
                    help="frame sizes to draw, e.g. 854x480 1280x720 (default 384x288, "
                         "and 768x576 without --quick)")
    add_render_flags(ap)   # --fps --pole --far-shade --radius-scale --perspective --lean:
    #                        every walk drawn so, the same walks otherwise
    ap.add_argument("--height-frac", type=float, default=None,
                    help="body height / frame height (default: 0.5 to 0.6 per seed)")
    ap.add_argument("--looks", nargs="+", default=["colour"],
                    help=f"appearance classes ({', '.join(LOOKS)}, or all)")
    ap.add_argument("--model", default=None, help="motion model .npz (default: the shipped one)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="tracker settings to change (TrackerSettings fields), e.g. swap_window=0")
    a = ap.parse_args()
    try:
        settings = TrackerSettings().with_changes(a.set)
    except ValueError as e:
        ap.error(f"--set {e}")
    looks = list(LOOKS) if a.looks == ["all"] else a.looks
    td = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="heldout-"))
    rows = []
    print(f"{'sequence':44s} {'legs':>5s} {'arms':>5s} {'cov%':>5s} {'swap%':>5s} {'kp%H':>5s} "
          f"{'fps':>5s} {'recov':>5s}")
    per_look: dict[str, list] = {}
    per_arms: dict[str, list] = {}
    per_hat: dict[str, list] = {}
    cues: dict[str, list] = {}   # per look, which left/right sources read the right order
    checks: dict[str, list] = {}  # per look, the decisions read again after them
    strikes = [0, 0]   # foot strikes within +-2 frames of the ground truth, and all
    cadences: list[float] = []   # per walk, % error of the tracked cadence
    for look in looks:
        for motion, seed, size, direction, occ in cases(a.quick, a.seeds, a.sizes):
            name = (f"{Path(motion.split('@')[0]).stem}{'@8' if '@' in motion else ''}_{seed}_"
                    f"{size[0]}_{direction}{'_occ' if occ else ''}"
                    f"{'' if look == 'colour' else '_' + look}{'_pole' if a.pole else ''}"
                    f"{'_persp' if a.perspective else ''}{'_lean' if a.lean else ''}")
            seq = td / name
            synthesize(ROOT / "assets" / motion, seq,
                       SynthSettings(seed=seed, size=size, direction=direction, occluder=occ,
                                     height_frac=a.height_frac, look=look,
                                     **render_settings(a)))
            est = td / (name + "_track")
            try:
                summ = track_video(seq / "video.mp4", est, model=a.model, progress=False,
                                   settings=settings)
            except MocapError as e:  # counted as a sequence with nothing tracked
                print(f"{name:44s} FAILED: {e}", flush=True)
                row = (np.nan, np.nan, 0.0, np.nan, np.nan, np.nan, np.nan, np.nan, -100.0)
                rows.append(row)
                per_look.setdefault(look, []).append(row)
                continue
            r = evaluate_files(seq / "gt_posture.csv", est / "posture.csv",
                               seq / "gt_joints2d.csv", est / "joints2d.csv")
            gt_post = read_posture_csv(seq / "gt_posture.csv")   # read once, used below
            est_post = read_posture_csv(est / "posture.csv")
            meta = json.loads((seq / "meta.json").read_text())
            rec = recovery_frames(meta, est_post) if occ else float("nan")
            near = "r" if meta["direction"] > 0 else "l"
            near_arm = np.mean([r.per_joint[f"{near}_shoulder"], r.per_joint[f"{near}_elbow"]])
            h_err = 100 * (summ["body_height_px"] / meta["body_height_px"] - 1)
            gt_ev = read_events_csv(seq / "gt_gait_events.csv")
            est_ev = read_events_csv(est / "gait_events.csv")
            ev = match_events(gt_ev, est_ev, tol=2).get("foot_strike")
            cad = cadence_error(gt_ev, est_ev, gt_post, est_post, meta, summ)
            if np.isfinite(cad):
                cadences.append(cad)
            if ev:  # strikes within +-2 frames of the walker's own contacts, over all walks
                strikes[0] += int(round(ev["recall"] * ev["n"]))
                strikes[1] += ev["n"]
            strike_txt = f"{ev['recall']:.2f} of {ev['n']}" if ev else "-"
            row = (r.legs, r.arms, r.coverage, r.swap_rate, r.kp_error_pct, summ["fps"], rec,
                   near_arm, h_err)
            rows.append(row)
            per_look.setdefault(look, []).append(row)
            cues.setdefault(look, []).extend(decision_cues(
                gt_post.angles, est_post.angles, summ.get("lr_decisions", [])))
            checks.setdefault(look, []).extend(decision_checks(
                gt_post.angles, est_post.angles, summ.get("lr_confirmations", [])))
            if "arms" in meta:   # the arms look, by what her arms do
                per_arms.setdefault(arms_group(meta, near), []).append(row)
            if "hat" in meta:    # the hats look, by the hat she wears
                per_hat.setdefault(meta["hat"]["style"], []).append(row)
            print(f"{name:44s} {r.legs:5.2f} {r.arms:5.2f} {100 * r.coverage:5.1f} "
                  f"{100 * r.swap_rate:5.1f} {r.kp_error_pct:5.2f} {summ['fps']:5.0f} {rec:5.0f}"
                  f"  near-arm {near_arm:5.2f} height {h_err:+5.1f}%  strikes {strike_txt}"
                  f"  cadence {cad:+5.1f}%",
                  flush=True)
    with np.errstate(all="ignore"):
        m = np.nanmean(np.array(rows, float), axis=0)
    print(f"{'mean':44s} {m[0]:5.2f} {m[1]:5.2f} {100 * m[2]:5.1f} {100 * m[3]:5.1f} "
          f"{m[4]:5.2f} {m[5]:5.0f} {m[6]:5.1f}")
    if len(looks) > 1 or looks != ["colour"]:
        print()
        print(f"{'class':14s} {'n':>3s} {'legs':>5s} {'arms':>5s} {'near-arm':>8s} {'cov%':>5s} "
              f"{'swap%':>5s} {'|height err|%':>13s} {'kp%H':>5s}")
        for look, rr in list(per_look.items()) + [("all", rows)]:
            print(class_row(look, rr))
        if per_arms:
            print("the arms look by behaviour (meta.json arms; a held-still arm near or far):")
            for kind, rr in sorted(per_arms.items()):
                print(class_row(kind, rr))
        if per_hat:
            print("the hats look by style (meta.json hat; signed height error: "
                  + ", ".join(f"{k} {np.mean([r[8] for r in rr]):+.1f} %"
                              for k, rr in sorted(per_hat.items())) + "):")
            for kind, rr in sorted(per_hat.items()):
                print(class_row(kind, rr))
        print("(legs, arms, near-arm, swap and kp over the sequences that tracked; a failed "
              "sequence counts as coverage 0 and height error 100 %)")
        print("the left/right decisions' sources that read the right order (of those that "
              "read one; summary.json lr_decisions):")
        for look, cc in list(cues.items()) + [("all", [c for v in cues.values() for c in v])]:
            if cc:
                print(f"{look:14s} {cue_counts(cc)}")
        print("the decisions read again on the track after them (the crossing edges' "
              "log-ratio, + for the mirror; summary.json lr_confirmations):")
        for look, cc in list(checks.items()) + [("all", [c for v in checks.values() for c in v])]:
            if cc:
                print(f"{look:14s} {check_summary(cc)}")
    if strikes[1]:
        print(f"foot strikes within +-2 frames of the walker's own contacts: {strikes[0]} of "
              f"{strikes[1]} ({100 * strikes[0] / strikes[1]:.0f} %)")
    if cadences:
        c = np.array(cadences)
        print(f"cadence error against the walker's own (her step clock) over the tracked span: "
              f"{c.min():+.1f} .. {c.max():+.1f} %, within 2 % in {np.sum(np.abs(c) <= 2)} of {len(c)}")
    print(f"sequences and tracks in {td}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
