"""rerun recordings of the tracker: why it did what it did, frame by frame.

:class:`RerunSink` consumes the tracker's FrameResult stream (the tracker imports no
writer) and logs, on the timelines ``frame`` (sequence) and ``time`` (video time):

* ``video/frame`` the input frame (JPEG-compressed), ``video/model`` the projected model
  as an annotated 17-keypoint skeleton (static annotation context), ``video/outline`` the
  cones' outlines, ``video/gt`` the ground truth when the input is a synthetic sequence;
* ``video/particles/<limb>`` each filter's particles' end points (elbow, wrist; knee,
  ankle, toe) coloured by normalized weight, ``filters/ess/<limb>`` each ESS;
* ``evidence/silhouette`` (segmentation image) and ``evidence/edges`` on the crop;
* ``pef/global_xy`` the PEF over the global-position grid, ``pef/<leg>_hip_knee`` the
  PEF over (hip, knee) around each leg's estimate (like Fig. 2), as colormapped images;
* ``angles/<joint>/{estimate,predicted,gt}``, ``status`` (0 lost, 1 init, 2 tracking) and
  ``events`` (re-initializations, failures, L/R corrections) as text.

Live (``--live``): rerun's own server and web viewer are started bound to 127.0.0.1 and
the recording streams to them while the tracker runs.

A default blueprint lays this out.  With logging off nothing here runs.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..body import SEGMENTS, foot_sole, forward_keypoints, project
from ..draw import SIDE_COLOURS, limb_confidence, segment_limb
from .track_writer import limb_spread
from ..pose import ANGLE_NAMES, KEYPOINT_NAMES, KP, SKELETON_EDGES

STATUS_CODE = {"lost": 0.0, "init": 1.0, "tracking": 2.0}
LIMB_ENDS = {"l_arm": ("l_elbow", "l_wrist"), "r_arm": ("r_elbow", "r_wrist"),
             "l_leg": ("l_knee", "l_ankle", "l_toe"), "r_leg": ("r_knee", "r_ankle", "r_toe")}


def _rr():
    import rerun as rr

    return rr


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_viewer(web_port: int = 0):
    """Start rerun's gRPC server and web viewer bound to 127.0.0.1 (the ``rerun`` CLI that
    ships with rerun-sdk); the SDK's own ``serve_grpc`` listens on every interface."""
    import shutil
    import subprocess
    import sys
    import time

    from ..errors import MocapError

    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    grpc = _free_port()
    web = web_port or _free_port()
    proc = subprocess.Popen([exe, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
                             "--web-viewer-port", str(web)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # its own group: stop() ends it all
    time.sleep(1.0)
    if proc.poll() is not None:
        raise MocapError("could not start rerun's viewer server for --live")
    url = f"rerun+http://127.0.0.1:{grpc}/proxy"
    return proc, url, f"http://127.0.0.1:{web}/?url={url}"


def blueprint():
    """The default layout: video with model and particles, evidence, PEF maps, angles."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="video", name="Video: model (colour), ground truth (grey), particles"),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="evidence", name="Evidence: silhouette + edges (crop)"),
                    rrb.Spatial2DView(origin="pef/global_xy", name="PEF over global (x, y)"),
                    rrb.Spatial2DView(origin="pef/l_leg_hip_knee", name="PEF left leg (hip x knee)"),
                    rrb.Spatial2DView(origin="pef/r_leg_hip_knee", name="PEF right leg (hip x knee)"),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="angles", contents=["angles/l_hip/**", "angles/l_knee/**",
                                                           "angles/r_hip/**", "angles/r_knee/**"],
                                   name="Hips and knees: estimate, prediction, ground truth"),
                rrb.TimeSeriesView(origin="angles", contents=["angles/l_shoulder/**", "angles/l_elbow/**",
                                                           "angles/r_shoulder/**", "angles/r_elbow/**"],
                                   name="Arms: estimate, prediction, ground truth"),
                rrb.TimeSeriesView(origin="angles", contents=["angles/l_ankle/**", "angles/r_ankle/**"],
                                   name="Ankles"),
                rrb.TimeSeriesView(origin="filters", name="Particle filters: ESS"),
                rrb.Horizontal(rrb.TimeSeriesView(origin="status", name="Status 0 lost 1 init 2 tracking"),
                               rrb.TextLogView(origin="events", name="Events")),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _log_static(rec) -> None:
    rr = _rr()
    kp = [rr.AnnotationInfo(id=i, label=n) for i, n in enumerate(KEYPOINT_NAMES)]
    conn = [(KP[a], KP[b]) for a, b in SKELETON_EDGES]
    rec.log("video", rr.AnnotationContext([
        rr.ClassDescription(info=rr.AnnotationInfo(id=0, label="model", color=(255, 120, 0)),
                            keypoint_annotations=kp, keypoint_connections=conn),
        rr.ClassDescription(info=rr.AnnotationInfo(id=1, label="ground truth", color=(200, 200, 200)),
                            keypoint_annotations=kp, keypoint_connections=conn),
    ]), static=True)
    rec.log("evidence/silhouette", rr.AnnotationContext([
        rr.AnnotationInfo(id=0, label="background", color=(0, 0, 0)),
        rr.AnnotationInfo(id=1, label="walker", color=(0, 200, 80))]), static=True)


def _turbo(w: np.ndarray) -> np.ndarray:
    """RGB colours for weights in [0, 1] (OpenCV's turbo colormap)."""
    v = np.clip(np.rint(255 * w), 0, 255).astype(np.uint8)[:, None]
    return cv2.applyColorMap(v, cv2.COLORMAP_TURBO)[:, 0, ::-1]


class RerunSink:
    """Log a FrameResult stream to an .rrd file and/or a live viewer.

    Parameters
    ----------
    path : .rrd file to write (None: live only).
    live : serve the recording over gRPC on 127.0.0.1 with rerun's web viewer.
    gt_dir : a synthetic sequence folder whose ground truth is logged beside the model.
    pef_maps : also compute and log the legs' (hip, knee) PEF maps (costs time).
    """

    def __init__(self, path: str | Path | None = None, live: bool = False,
                 gt_dir: str | Path | None = None, pef_maps: bool = True,
                 jpeg_quality: int = 75, web_port: int = 0):
        rr = _rr()
        self.rec = rr.RecordingStream("mocap-bench")
        self.path = Path(path) if path else None
        self.tmp = None
        self.url = None
        bp = blueprint()
        sinks = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = self.path.with_name("." + self.path.name + ".part")
            sinks.append(rr.FileSink(str(self.tmp)))
        self.server = None
        if live:
            self.server, self.url, web = _start_viewer(web_port)
            sinks.append(rr.GrpcSink(self.url))
            print(f"rerun live: open {web} in a browser (or run: rerun {self.url})", flush=True)
        if sinks:
            self.rec.set_sinks(*sinks, default_blueprint=bp)
        _log_static(self.rec)
        self.gt = self._load_gt(gt_dir) if gt_dir else None
        self.pef_maps = pef_maps
        self.q = jpeg_quality
        self.frames = 0
        self._kps: dict[int, np.ndarray] = {}   # tracked keypoints, for the gait events
        self._times: dict[int, float] = {}
        self._shapes: dict[int, object] = {}   # each frame's tracked body (for the heels)
        self._directions: dict[int, int] = {}

    @staticmethod
    def _load_gt(d) -> dict:
        from .tables import read_joints_csv, read_posture_csv

        d = Path(d)
        out = {}
        if (d / "gt_posture.csv").is_file():
            t = read_posture_csv(d / "gt_posture.csv")
            out["angles"] = dict(zip(t.frame.tolist(), t.angles))
        if (d / "gt_joints2d.csv").is_file():
            f, k = read_joints_csv(d / "gt_joints2d.csv")
            out["kps"] = dict(zip(f.tolist(), k))
        return out

    def add(self, r) -> None:
        rr = _rr()
        rec = self.rec
        rec.set_time("frame", sequence=int(r.index))
        rec.set_time("time", duration=float(r.time_s))
        self.frames += 1
        obs = r.obs
        if obs is not None:
            img = obs.frame
            fs = getattr(obs, "frame_scale", 1.0)
            if fs != 1.0:  # a set-up copy at the analysis scale: back to video pixels
                img = cv2.resize(img, (int(round(img.shape[1] / fs)),
                                       int(round(img.shape[0] / fs))),
                                 interpolation=cv2.INTER_LINEAR)
            rec.log("video/frame", rr.Image(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
                    .compress(jpeg_quality=self.q))
        rec.log("status", rr.Scalars([STATUS_CODE.get(r.status, 0.0)]))
        if r.event:
            rec.log("events", rr.TextLog(f"frame {r.index}: {r.event}", level="WARN"))
        if self.gt is not None:
            if r.index in self.gt.get("kps", {}):
                rec.log("video/gt", rr.Points2D(self.gt["kps"][r.index], class_ids=1,
                                                keypoint_ids=np.arange(17), radii=1.5,
                                                show_labels=False))
            if r.index in self.gt.get("angles", {}):
                for n, v in zip(ANGLE_NAMES, self.gt["angles"][r.index]):
                    if np.isfinite(v):
                        rec.log(f"angles/{n}/gt", rr.Scalars([float(v)]))
        if r.status == "lost" or not np.all(np.isfinite(r.posture)):
            return
        self._directions[int(r.index)] = int(r.direction) or 1
        self._kps[int(r.index)] = np.asarray(r.keypoints, float)
        self._times[int(r.index)] = float(r.time_s)
        if r.shape is not None:
            self._shapes[int(r.index)] = r.shape
        rec.log("video/model", rr.Points2D(r.keypoints, class_ids=0, keypoint_ids=np.arange(17),
                                           radii=2.0, show_labels=False))
        for n, v, pv in zip(ANGLE_NAMES, r.posture[2:], (r.predicted if r.predicted is not None
                                                        else np.full(12, np.nan))[2:]):
            rec.log(f"angles/{n}/estimate", rr.Scalars([float(v)]))
            if np.isfinite(pv):
                rec.log(f"angles/{n}/predicted", rr.Scalars([float(pv)]))
        if r.shape is not None:
            pr = project(r.posture[None], r.shape, r.direction)
            strips = [np.vstack([q, q[:1]]) for q in pr.quads[0]]
            ang = np.linspace(0, 2 * np.pi, 24)
            strips.append(pr.head_center[0] + pr.head_radius * np.c_[np.cos(ang), np.sin(ang)])
            # each limb's cones faded by its particle spread (posture_sd.csv's numbers)
            conf = limb_confidence(limb_spread(r)[0])
            alpha = [conf.get(segment_limb(name), 1.0) for name, *_ in SEGMENTS] + [1.0]
            colors = [(255, 200, 0, int(round(255 * a))) for a in alpha]
            rec.log("video/outline", rr.LineStrips2D(strips, colors=colors, radii=0.6))
            self._particles(r)
        if obs is not None and obs.feats is not None:
            f = obs.feats
            rec.log("evidence/silhouette", rr.SegmentationImage(f.sil.astype(np.uint8)))
            rec.log("evidence/edges", rr.Image((f.edges * 255).astype(np.uint8)))
            if r.xy_logpef is not None:
                g = np.exp(r.xy_logpef - r.xy_logpef.max()).astype(np.float32)
                rec.log("pef/global_xy", rr.DepthImage(g, colormap="turbo",
                                                       magnification_filter="nearest"))
            if self.pef_maps and r.shape is not None:
                self._leg_maps(r)

    def _particles(self, r) -> None:
        rr = _rr()
        for limb, st in r.limbs.items():
            cols = [2 + ANGLE_NAMES.index(n) for n in st.names]
            P = np.tile(r.posture, (len(st.particles), 1))
            P[:, cols] = st.particles
            k = forward_keypoints(P, r.shape, r.direction)
            if r.lens is not None:   # her sides at their depths, as the PEF drew them
                k = r.lens.keypoints(k, r.direction)
            ends = np.concatenate([k[:, KP[e]] for e in LIMB_ENDS[limb]])
            w = np.exp(st.logw - st.logw.max())
            w = w / w.max()
            self.rec.log(f"video/particles/{limb}",
                         rr.Points2D(ends, colors=_turbo(np.tile(w, len(LIMB_ENDS[limb]))), radii=0.8))
            self.rec.log(f"filters/ess/{limb}", rr.Scalars([float(st.ess)]))

    def _leg_maps(self, r, span: float = 15.0, step: float = 2.0) -> None:
        from ..vision.pef import frame_contexts, log_pef

        rr = _rr()
        f = r.obs.feats
        ctxs = frame_contexts(f, r.posture, r.shape, r.direction, ("l_leg", "r_leg"))
        g = np.arange(-span, span + 1e-9, step)
        H, K = np.meshgrid(g, g, indexing="ij")
        for limb in ("l_leg", "r_leg"):
            hi, ki = 2 + ANGLE_NAMES.index(f"{limb[0]}_hip"), 2 + ANGLE_NAMES.index(f"{limb[0]}_knee")
            P = np.tile(r.posture, (H.size, 1))
            P[:, hi] += H.ravel()
            P[:, ki] += K.ravel()
            lp = log_pef(f, ctxs[limb], P, r.shape, r.direction).reshape(H.shape)
            img = np.exp(lp - lp.max()).astype(np.float32)
            self.rec.log(f"pef/{limb}_hip_knee", rr.DepthImage(img, colormap="turbo",
                                                               magnification_filter="nearest"))

    def _log_gait_events(self) -> None:
        """Foot strikes and foot offs (the same detector as gait_events.csv) as events at
        their frames, and each strike as a marker on the heel in the video view."""
        from ..motion.gait import events_from_keypoints

        f = np.array(sorted(self._times))
        t = np.array([self._times[i] for i in f])
        ok = np.diff(t) > 0
        if len(f) < 3 or not ok.any():
            return
        fps = float(np.median(np.diff(f)[ok] / np.diff(t)[ok]))
        rr = _rr()
        lo, hi = min(self._kps), max(self._kps)
        kps = np.full((hi - lo + 1, 17, 2), np.nan)
        direction = np.ones(hi - lo + 1, int)
        for i, k in self._kps.items():
            kps[i - lo] = k
            direction[i - lo] = self._directions[i]
        for e in events_from_keypoints(kps, direction, fps):
            self.rec.set_time("frame", sequence=lo + e.frame)
            self.rec.set_time("time", duration=self._times.get(lo + e.frame, (lo + e.frame) / fps))
            side = "left" if e.side == "l" else "right"
            self.rec.log("events", rr.TextLog(f"frame {lo + e.frame}: {side} "
                                              f"{e.event.replace('_', ' ')}", level="INFO"))
            shape = self._shapes.get(lo + e.frame)
            if e.event == "foot_strike" and shape is not None:
                heel = foot_sole(kps[e.frame][None], shape, int(direction[e.frame]), e.side)[0][0]
                bgr = SIDE_COLOURS[e.side]   # the sheets' side colours, as RGB
                self.rec.log("video/foot_strike", rr.Points2D(
                    [heel], radii=4.0, colors=bgr[::-1], labels=[f"{e.side} strike"]))

    def close(self) -> None:
        """Log the gait events, flush, and move the finished file into place (never a
        half-written .rrd)."""
        import os

        self._log_gait_events()
        self.rec.flush()
        if self.path is not None:
            self.rec.disconnect()
            os.replace(self.tmp, self.path)

    def stop(self) -> None:
        """Stop the live viewer server, if any."""
        if self.server is not None:
            import os
            import signal

            try:
                os.killpg(self.server.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            self.server.wait(timeout=10)
            self.server = None


def record_from_folder(track_dir: str | Path, out: str | Path, video: str | Path | None = None,
                       gt_dir: str | Path | None = None) -> int:
    """Write a recording from an existing track folder (posture and keypoints, no
    re-tracking); with ``video`` the frames too.  Returns the number of frames logged."""
    from ..errors import MocapError
    from ..tracking.results import FrameResult
    from ..video import iter_frames
    from .tables import read_joints_csv, read_posture_csv

    d = Path(track_dir)
    t = read_posture_csv(d / "posture.csv" if d.is_dir() else d)
    jp = (d if d.is_dir() else d.parent) / "joints2d.csv"
    kps = dict(zip(*read_joints_csv(jp))) if jp.is_file() else {}
    kps = {int(k): v for k, v in kps.items()}
    frames = {}
    if video:
        frames = {i: f for i, f in iter_frames(video)}
        if not frames:
            raise MocapError(f"{video}: no frames")
    sink = RerunSink(out, gt_dir=gt_dir, pef_maps=False)

    class _Obs:
        def __init__(self, frame):
            self.frame = frame
            self.feats = None

    for k in range(len(t.frame)):
        i = int(t.frame[k])
        r = FrameResult(i, float(t.time_s[k]), t.status[k], np.r_[t.xy[k], t.angles[k]],
                        float(t.phase[k]), kps.get(i))
        r.obs = _Obs(frames[i]) if i in frames else None
        if r.keypoints is None:
            r.status = "lost"  # nothing to draw for this frame
        sink.add(r)
    sink.close()
    return len(t.frame)
