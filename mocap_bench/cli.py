"""The ``mocap-bench`` command line (DESIGN.md §4): argument parsing only.

Each sub-command calls into the library; a :class:`MocapError` (bad input) becomes one
line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import Interrupted, MocapError


def cmd_synth(a: argparse.Namespace) -> int:
    from .synth.flags import render_settings
    from .synth.sequence import SynthSettings, synthesize

    st = SynthSettings(seed=a.seed, direction=a.direction, size=a.size, occluder=a.occluder,
                       cycles=a.cycles, max_frames=a.frames, look=a.look, **render_settings(a))
    meta = synthesize(a.motion, a.out, st)
    print(f"wrote {a.out}: {meta['frames']} frames {meta['size'][0]}x{meta['size'][1]} "
          f"@ {meta['fps']:g} fps, direction {meta['direction']:+d}, "
          f"body {meta['body_height_px']:.0f} px, from {meta['source_motion']}")
    return 0


def cmd_learn(a: argparse.Namespace) -> int:
    from .assets import asset
    from .motion.io import load_motion
    from .motion.model import learn_model
    from .motion.normative import compare, load_band

    seqs = [load_motion(m) for m in a.motion]
    model = learn_model(seqs, bin_width=a.bin_width, balance=a.balance)
    model.save(a.out)
    print(f"wrote {a.out}: T={model.T}, {int(model.n_cycles.sum())} cycles (x2 mirrored)")
    for s, p, n in zip(model.sources, model.periods, model.n_cycles):
        print(f"  {s}: period {p:.3f} s, {n} cycles")
    band = load_band(asset("Schwartz2008.json"))
    for r in compare(model.mean, band):
        print(f"  normative {r.joint:5s}: {100 * r.inside:5.1f} % of the cycle inside "
              f"Schwartz 2008 mean+-1SD, RMS to centre {r.rms:5.1f} deg")
    if a.plots:
        from .motion.plots import fig1_plots

        for p in fig1_plots(model, seqs, a.plots, band):
            print(f"  figure {p}")
    return 0


def _check_height_m(h: float | None) -> None:
    if h is not None and not (0.5 <= h <= 2.5):
        raise MocapError(f"--height-m {h} out of range (0.5 to 2.5 m)")


def cmd_track(a: argparse.Namespace) -> int:
    from .tracking.run import track_video

    _check_height_m(a.height_m)
    if a.threads < 1:
        raise MocapError(f"--threads {a.threads}: at least 1")
    if a.threads == 1:
        import cv2

        cv2.setNumThreads(1)
    sinks = []
    if a.rrd or a.live:
        from .io.rerun_log import RerunSink

        video = Path(a.video)
        gt = video.parent if (video.parent / "gt_posture.csv").is_file() else None
        sinks.append(RerunSink(a.rrd, live=a.live, gt_dir=gt))
    if a.live:
        from .viewer import LiveViewer

        sinks.append(LiveViewer())
    if a.person < 1:
        raise MocapError(f"--person {a.person}: 1 is the tallest walker, 2 the next")
    from .tracking.tracker import TrackerSettings

    summary = track_video(a.video, a.out, model=a.model, background=a.background,
                          arm_particles=a.arm_particles, leg_particles=a.leg_particles,
                          seed=a.seed, sinks=sinks, height_m=a.height_m, threads=a.threads,
                          settings=TrackerSettings(person=a.person))
    if a.rrd:
        print(f"wrote {a.rrd}")
    if a.live:
        try:
            input("live recording: press Enter to stop serving ")
        except EOFError:
            pass
        for s in sinks:
            s.stop()
    from .vision.pipeline import camera_moves, camera_moves_text

    for edge, frac in summary.get("cut_by_frame", {}).items():
        if frac > 0.5:
            part = "head" if edge == "top" else "feet"
            print(f"mocap-bench track: warning: her {part} left the frame's {edge} edge in "
                  f"{100 * frac:.0f} % of the frames tracked; the body height and the "
                  f"{'legs' if edge == 'bottom' else 'trunk'} there rest on the model",
                  file=sys.stderr)
    if camera_moves(summary["camera_shift_px"], summary["video_size"][1]):
        print(f"mocap-bench track: warning: {camera_moves_text(summary['camera_shift_px'])}; "
              "the angles assume a still camera", file=sys.stderr)
    print(f"wrote {a.out}: {summary['frames']} frames at {summary['fps']:.1f} frames/s, "
          f"direction {summary['direction']:+d}, body {summary['body_height_px']:.0f} px, "
          f"{summary['reinitializations']} re-initializations")
    g = summary.get("gait") or {}
    if "cadence_spm" in g:
        line = f"gait: cadence {g['cadence_spm']:.1f} steps/min"
        if "step_length_h" in g:
            line += f", step length {g['step_length_h']['mean']:.3f} body heights"
        if "speed_h_per_s" in g:
            line += f", speed {g['speed_h_per_s']:.2f} body heights/s"
        if "speed_m_per_s" in g:
            line += f" ({g['speed_m_per_s']:.2f} m/s)"
        print(line)
    return 0


def cmd_record(a: argparse.Namespace) -> int:
    from .io.rerun_log import record_from_folder

    n = record_from_folder(a.track, a.rrd, a.video, a.gt)
    print(f"wrote {a.rrd}: {n} frames")
    return 0


def cmd_export(a: argparse.Namespace) -> int:
    from .io.export import export

    r = export(a.posture, a.glb, a.bvh)
    for f in (a.glb, a.bvh):
        if f:
            print(f"wrote {f}: {r['frames']} frames at {r['fps']:g} fps")
    return 0


def cmd_batch(a: argparse.Namespace) -> int:
    from .batch import TrackOptions, run_batch

    if a.workers is not None and a.workers < 1:
        raise MocapError(f"--workers {a.workers}: at least 1")
    _check_height_m(a.height_m)
    opts = TrackOptions(model=a.model, background=a.background, arm_particles=a.arm_particles,
                        leg_particles=a.leg_particles, seed=a.seed, height_m=a.height_m)
    rows = run_batch(a.inputs, a.out, opts, workers=a.workers, ray_address=a.ray)
    n = {k: sum(r.status == k for r in rows) for k in ("ok", "skipped", "failed")}
    print(f"wrote {Path(a.out) / 'batch.csv'}: {n['ok']} tracked, {n['skipped']} skipped, "
          f"{n['failed']} failed")
    return 0


def cmd_view(a: argparse.Namespace) -> int:
    from .viewer import serve

    return serve(a.src, host=a.host, port=a.port, gt=a.gt, video=a.video, run_seconds=a.seconds)


def cmd_label(a: argparse.Namespace) -> int:
    from .labels import open_labelling

    lab, resumed = open_labelling(a.video, a.out, a.track, a.every, a.first, a.last)
    print(f"label: {'resumed' if resumed else 'new'} labelling of {len(lab.frames)} frames "
          f"({lab.frames[0]}..{lab.frames[-1]}), {lab.corrections} corrections so far, in {a.out}",
          flush=True)
    if a.no_serve:
        return 0
    from .label_page import serve_labeller
    from .viewer import is_loopback

    if not is_loopback(a.host):
        print(f"label: warning: serving on {a.host}: anyone who can reach this machine can "
              "open the page (it has no authentication)", file=sys.stderr)
    serve_labeller(lab, a.out, host=a.host, port=a.port, run_seconds=a.seconds)
    return 0


def cmd_report(a: argparse.Namespace) -> int:
    from .report import build_report

    r = build_report(a.out, quick=a.quick)
    print(f"wrote {Path(a.out) / 'report.md'} in {r['seconds']:.0f} s")
    return 0


def cmd_eval(a: argparse.Namespace) -> int:
    from .evaluate import evaluate_files

    if bool(a.gt_joints) != bool(a.est_joints):
        raise MocapError("--gt-joints and --est-joints go together")
    r = evaluate_files(a.gt, a.est, a.gt_joints, a.est_joints)
    print(r.table())
    gt_ev = Path(a.gt_events) if a.gt_events else Path(a.gt).parent / "gt_gait_events.csv"
    est_ev = Path(a.est_events) if a.est_events else Path(a.est).parent / "gait_events.csv"
    if a.gt_events or a.est_events or (gt_ev.is_file() and est_ev.is_file()):
        import numpy as np

        from .evaluate import gait_table, score_gait, tracked_span
        from .io.tables import read_events_csv, read_posture_csv

        gt = read_posture_csv(a.gt)
        dt = np.diff(gt.time_s) / np.maximum(np.diff(gt.frame), 1)
        fps = 1.0 / float(np.median(dt)) if len(dt) and np.median(dt) > 0 else 0.0
        if not fps > 0:
            raise MocapError(f"{a.gt}: time_s does not advance; cannot score gait events")
        whole = bool(np.all(np.diff(gt.frame) == 1))   # consecutive frames: a cadence too
        summ = Path(a.est).parent / "summary.json"
        cad = None
        if summ.is_file():
            import json

            try:
                cad = json.loads(summ.read_text()).get("gait", {}).get("cadence_spm")
            except (ValueError, AttributeError):
                raise MocapError(f"{summ}: not a track's summary.json") from None
        g = score_gait(read_events_csv(gt_ev), read_events_csv(est_ev),
                       gt.angles if whole else None, fps, first_frame=int(gt.frame[0]),
                       est_cadence=cad if isinstance(cad, (int, float)) else None,
                       span_s=tracked_span(read_posture_csv(a.est)),
                       true_clock=_step_clock(Path(a.gt).parent / "meta.json"))
        if g:
            print(gait_table(g))
    return 0


def _step_clock(meta: Path):
    """A synthetic folder's exact step clock (meta.json ``step_clock``), or None: no
    meta.json, an older one without it, or one that is not JSON (the cadence's truth is
    then the true angles' strikes)."""
    import json

    from .motion.stepclock import clock_from_json

    try:
        return clock_from_json(json.loads(meta.read_text()).get("step_clock"))
    except (OSError, ValueError, AttributeError):
        return None


def cmd_demo(a: argparse.Namespace) -> int:
    from .demo import run_demo

    return run_demo(Path(a.out))


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="mocap-bench",
        description="Markerless monocular gait capture (Ning, Wang, Hu & Tan): "
                    "joint angles, velocities and a 3D avatar from a side-view walking video.")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="the main job on the shipped data")
    p.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("learn", help="learn the walking motion model (paper §2)")
    p.add_argument("motion", nargs="+", help="training walks (PATH or PATH@START:END seconds); "
                   "the first is the phase reference")
    p.add_argument("--out", required=True, help="model .npz to write")
    p.add_argument("--plots", default=None, help="folder for the Fig. 1 plots")
    p.add_argument("--bin-width", type=float, default=5.0, help="constraint bin width, degrees")
    p.add_argument("--balance", action="store_true",
                   help="every source weighs the same, whatever its number of cycles")
    p.set_defaults(func=cmd_learn)

    p = sub.add_parser("track", help="track a walker in a video (paper §3)")
    p.add_argument("video")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--model", default=None, help="motion model .npz (default: shipped)")
    p.add_argument("--background", default=None, help="background image of the scene")
    p.add_argument("--arm-particles", type=int, default=300)
    p.add_argument("--leg-particles", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rrd", default=None, help="write a rerun recording (.rrd)")
    p.add_argument("--live", action="store_true",
                   help="stream to rerun's web viewer and show the avatar in the viser page")
    p.add_argument("--height-m", type=float, default=None,
                   help="the walker's height in metres: gait parameters in metres too")
    p.add_argument("--threads", type=int, default=2,
                   help="2: decode the video on a second thread while tracking; 1: one "
                        "thread (and OpenCV on one core)")
    p.add_argument("--person", type=int, default=1,
                   help="several people walking at once: follow the N-th tallest (1)")
    p.set_defaults(func=cmd_track)

    p = sub.add_parser("record", help="rerun recording of an existing track folder (no re-tracking)")
    p.add_argument("track", help="track output folder (posture.csv, joints2d.csv)")
    p.add_argument("--rrd", required=True, help=".rrd file to write")
    p.add_argument("--video", default=None, help="the tracked video, to log its frames")
    p.add_argument("--gt", default=None, help="synthetic sequence folder with ground truth")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("export", help="posture.csv to an animated glTF (.glb) and/or BVH")
    p.add_argument("posture", help="posture.csv (or its folder)")
    p.add_argument("--glb", default=None)
    p.add_argument("--bvh", default=None)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("batch", help="track every video of a list or folders (a gait database)")
    p.add_argument("inputs", nargs="+", metavar="VIDEO_OR_DIR")
    p.add_argument("--out", required=True, help="batch folder: one track folder per video")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run on Ray instead: auto, HOST:PORT of a running head, or local")
    p.add_argument("--model", default=None, help="motion model .npz (default: shipped)")
    p.add_argument("--background", default=None, help="background image of the scene")
    p.add_argument("--arm-particles", type=int, default=300)
    p.add_argument("--leg-particles", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--height-m", type=float, default=None)
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("view", help="viser 3D playback of a walk (127.0.0.1 by default)")
    p.add_argument("src", help="track folder or posture.csv")
    p.add_argument("--port", type=int, default=8080, help="port (0: any free port)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--gt", default=None, help="ground-truth posture.csv to show beside")
    p.add_argument("--video", default=None, help="video to show behind the avatar")
    p.add_argument("--seconds", type=float, default=None, help="stop after this long")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("label", help="label keypoints of a real video in the browser "
                                     "(semi-automatic, pre-filled by a track)")
    p.add_argument("video")
    p.add_argument("--out", required=True, help="labelling folder (resumed when it is one)")
    p.add_argument("--track", default=None, help="track folder to pre-fill from "
                                                 "(default: track the video into OUT/track)")
    p.add_argument("--every", type=int, default=5, help="label every K-th frame")
    p.add_argument("--first", type=int, default=None, help="first frame (default: the track's)")
    p.add_argument("--last", type=int, default=None, help="last frame (default: the track's)")
    p.add_argument("--port", type=int, default=8080, help="port (0: any free port)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--seconds", type=float, default=None, help="stop after this long")
    p.add_argument("--no-serve", action="store_true", help="create or check the folder only")
    p.set_defaults(func=cmd_label)

    p = sub.add_parser("report", help="the paper's experiments and ablations, as Markdown")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="one seed, few settings (for tests)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("eval", help="accuracy of a track against ground truth")
    p.add_argument("--gt", required=True, help="ground-truth posture.csv")
    p.add_argument("--est", required=True, help="estimated posture.csv")
    p.add_argument("--gt-joints", default=None)
    p.add_argument("--est-joints", default=None)
    p.add_argument("--gt-events", default=None,
                   help="true gait_events.csv (default: gt_gait_events.csv beside --gt, if any)")
    p.add_argument("--est-events", default=None,
                   help="estimated gait_events.csv (default: gait_events.csv beside --est)")
    p.set_defaults(func=cmd_eval)

    from .synth.flags import add_render_flags, frame_size

    p = sub.add_parser("synth", help="render a synthetic walking sequence with ground truth")
    p.add_argument("motion", help="C3D, DeepMimic JSON, BVH or posture.csv")
    p.add_argument("--out", required=True, help="sequence folder to write")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--direction", choices=["left", "right"], default="right")
    p.add_argument("--size", type=frame_size, default=(384, 288), help="WxH (default 384x288)")
    p.add_argument("--occluder", action="store_true", help="something passes in front")
    p.add_argument("--cycles", type=int, default=None, help="loops of a one-cycle clip")
    p.add_argument("--frames", type=int, default=None, help="at most this many frames")
    from .synth import LOOKS
    p.add_argument("--look", choices=LOOKS, default="colour",
                   help="appearance class: grayscale, dark clothes on a light floor, clothes "
                        "the background's colour, a low sun's shadow, other arm behaviour, "
                        "a hat ...")
    add_render_flags(p)   # --fps --pole --far-shade --radius-scale --perspective --lean
    p.set_defaults(func=cmd_synth)
    return ap


def main(argv: list[str] | None = None) -> int:
    # FFmpeg (inside OpenCV) prints its own lines for a file it cannot read ("moov atom
    # not found"); the error here says it once. Read when the first video is opened;
    # set OPENCV_FFMPEG_LOGLEVEL=32 to see them again.
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        return int(a.func(a) or 0)
    except Interrupted as e:
        print(f"mocap-bench {a.command}: {e}", file=sys.stderr)
        return 130
    except MocapError as e:
        print(f"mocap-bench {a.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mocap-bench {a.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
