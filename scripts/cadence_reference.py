#!/usr/bin/env python
"""Is it the tracker or the yardstick? Cadence errors of tracked synthetic walks against
two references and by several slope estimators (issue 13).

    python scripts/cadence_reference.py DIR [DIR ...]

DIR: an ``eval_heldout.py --out`` folder (sequence folders and their ``*_track``
folders).  Per walk: the track's cadence (summary.json ``cadence_spm``, as ``track``
reported it) against the walker's strides between her true angles' strikes over the
tracked span (``strikes_ref``, what ``eval`` took before the step clock), against the true
phase's slope over the same frames (``phase_ref``) and against her exact step clock
(``clock_ref``: meta.json ``step_clock``, what ``eval`` takes now); the others below
against the clock's truth (the strides' where a folder has no clock);
the track's phase slope by several estimators (median of the per-frame increments, 25
%-trimmed mean, Theil-Sen over all frame pairs, one least-squares line per pass, whole
strides only); the tracked hips' stride rate (``legs``) and its weighted mean with
Theil-Sen (``phase+legs``: what ``track`` reports, ``motion.gait.choose_cadence``).  Last lines: how many walks are within 2 % by each.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.evaluate import score_gait, tracked_span  # noqa: E402
from mocap_bench.io.tables import read_events_csv, read_posture_csv  # noqa: E402
from mocap_bench.motion.stepclock import cadence_over, clock_from_json  # noqa: E402
from mocap_bench.motion.gait import (_directed_runs, cadence_estimates,  # noqa: E402
                                     cadence_from_phase, choose_cadence)
from mocap_bench.pose import ANGLE_IDX  # noqa: E402


def robust(ph: np.ndarray, ok: np.ndarray, direction, fps: float,
           angles: np.ndarray | None = None) -> dict:
    """Cadence (steps/min) from the step phase by robust slopes, over each pass; with
    the track's ``angles`` also the hips' stride rate (``legs``) and its weighted mean with
    the Theil-Sen phase (``phase+legs``, what ``track`` reports)."""
    incs, sxx, sxy = [], 0.0, 0.0
    for a, b, _ in _directed_runs(ok, direction):
        if b - a < 3:
            continue
        y = np.unwrap(ph[a:b] % 50.0, period=50.0)
        incs.append(np.diff(y))
        t = np.arange(b - a) - (b - a - 1) / 2.0
        sxx, sxy = sxx + float(t @ t), sxy + float(t @ (y - y.mean()))
    if not incs:
        return {}
    inc = np.sort(np.concatenate(incs))
    k = len(inc) // 4
    spm = lambda s: 60.0 * s * fps / 50.0  # noqa: E731
    out = {"median_inc": spm(np.median(inc)), "trim25": spm(inc[k:len(inc) - k].mean()),
           "lsq": spm(sxy / sxx)}
    ts = cadence_from_phase(ph, ok, direction, fps)   # Theil-Sen, as track takes it
    if ts:
        out["theil_sen"] = ts
        if angles is not None:   # as track takes it: motion/gait.py's own estimates
            hips = angles[:, ANGLE_IDX["l_hip"]] - angles[:, ANGLE_IDX["r_hip"]]
            est = cadence_estimates(ph, ok, direction, fps, hip_diff=hips)
            if est.get("legs"):
                out["legs"] = est["legs"]
                out["phase+legs"] = choose_cadence(est)[0]
    w = whole_strides(ph, ok, direction, fps)
    if w:
        out["whole_strides"] = w
    return out


def whole_strides(ph: np.ndarray, ok: np.ndarray, direction, fps: float) -> float | None:
    """Cadence (steps/min) from the phase over whole strides only: for each frame of a
    pass's first stride, the time the (unwrapped) phase takes to advance by the most
    whole strides the pass holds; the mean of those rates, passes weighted by strides.
    A least-squares slope over a span that is not whole strides weighs a walker's
    uneven left and right steps unevenly; this does not."""
    num = den = 0.0
    for a, b, _ in _directed_runs(ok, direction):
        if b - a < 3:
            continue
        y = np.maximum.accumulate(np.unwrap(ph[a:b] % 50.0, period=50.0))
        t = np.arange(b - a, dtype=float) / fps
        n = int((y[-1] - y[0]) // 100.0)
        if n < 1:
            continue
        starts = np.flatnonzero(y + 100.0 * n <= y[-1])
        t_end = np.interp(y[starts] + 100.0 * n, y, t)
        dt = t_end - t[starts]
        rates = 100.0 * n / dt[dt > 0]
        if rates.size:
            num += n * float(rates.mean())
            den += n
    return 60.0 * (num / den) / 50.0 if den else None


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    rows = []
    for d in map(Path, sys.argv[1:]):
        tracks = sorted(d.glob("*_track"))
        if not tracks:
            print(f"cadence_reference: error: {d}: no *_track folders (an eval_heldout.py --out folder?)",
                  file=sys.stderr)
            return 2
        for est in tracks:
            seq = est.with_name(est.name[:-len("_track")])
            try:
                meta = json.loads((seq / "meta.json").read_text())
                fps = meta["fps"]
                summ = json.loads((est / "summary.json").read_text())
                gt = read_posture_csv(seq / "gt_posture.csv")
                t = read_posture_csv(est / "posture.csv")
                c = score_gait(read_events_csv(seq / "gt_gait_events.csv"),
                               read_events_csv(est / "gait_events.csv"), gt.angles, fps,
                               span_s=tracked_span(t),
                               est_cadence=summ.get("gait", {}).get("cadence_spm")).get("cadence")
            except (OSError, KeyError, ValueError) as e:
                print(f"cadence_reference: error: {est}: {e}", file=sys.stderr)
                return 2
            if not c:
                continue
            ok = np.all(np.isfinite(t.angles), axis=1)
            ph = np.asarray(t.phase, float)
            true_phase = cadence_from_phase(np.asarray(gt.phase, float), ok, summ["direction"], fps)
            clock = clock_from_json(meta.get("step_clock"))
            span = tracked_span(t)
            exact = cadence_over(clock, *span) if clock is not None and span else None
            e = {"strikes_ref": c["error_pct"],
                 "phase_ref": 100 * (c["est_spm"] / true_phase - 1) if true_phase else np.nan,
                 "clock_ref": 100 * (c["est_spm"] / exact - 1) if exact else np.nan}
            ref = exact or c["true_spm"]   # the estimators against the exact truth where known
            e.update({k: 100 * (v / ref - 1)
                      for k, v in robust(ph, ok, summ["direction"], fps, t.angles).items()})
            rows.append((est.name[:-len("_track")], e))
    if not rows:
        print("cadence_reference: error: no walk with a cadence", file=sys.stderr)
        return 2
    keys = list(rows[0][1])
    print(f"{'walk':46s} " + " ".join(f"{k:>11s}" for k in keys))
    for name, e in rows:
        print(f"{name[:46]:46s} " + " ".join(f"{e.get(k, np.nan):+11.2f}" for k in keys))
    for k in keys:
        v = np.abs([e.get(k, np.nan) for _, e in rows])
        print(f"{k}: within 2 % in {int(np.sum(v <= 2))} of {len(v)}, mean |error| {np.nanmean(v):.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
