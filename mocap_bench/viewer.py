"""``mocap-bench view``: the cone avatar replaying the walk in a viser web page (paper §4.2).

A viser server (127.0.0.1 by default) shows the avatar (truncated cones, a sphere head,
sized from the avatar BodyShape, the left side blue and the right red) on a ground grid,
animated from posture.csv, with a trail of the feet; the ground-truth avatar beside it
when the folder holds (or ``--gt`` names) a synthetic sequence's ground truth; the video
frame on a plane behind it when the video is known.  GUI: a Playback folder (frame
slider, play, speed, loop) and camera presets (side, front, top, orbit); a frame counter.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from .avatar import AvatarMotion, avatar_segments, joint_rotation_deg, motion_from_posture
from .body import FOOT_REST_AXIS
from .draw import segment_limb
from .errors import MocapError
from .io.gltf import COLOURS, cone_mesh


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    p = np.r_[0.0, v]
    qc = q * np.array([1, -1, -1, -1])
    return _qmul(_qmul(q, p), qc)[1:]


def _confidence(folder: Path, n: int, known: np.ndarray | None = None
                ) -> dict[str, np.ndarray]:
    """Per limb, (n,) opacity per frame from the folder's posture_sd.csv (1 where unknown).

    ``known`` (n,) bool, the frames with a tracked posture: such a frame without any
    spread (filled through an occlusion by the motion model, ``Tracker._fill_gap``: no
    particles) is drawn at the floor, as the contact sheet and the rerun recording draw
    it (:func:`~.draw.limb_confidence`)."""
    from .draw import limb_confidence
    from .io.tables import read_sd_csv

    path = folder / "posture_sd.csv"
    out: dict[str, np.ndarray] = {}
    if not path.is_file():
        return out
    try:
        frames, sd, _ = read_sd_csv(path)
    except MocapError:
        return out
    for limb in ("l_arm", "r_arm", "l_leg", "r_leg"):
        out[limb] = np.ones(n)
    for f, row in zip(frames, sd):
        if 0 <= f < n and (np.isfinite(row).any() or (known is not None and known[f])):
            for limb, a in limb_confidence(row).items():
                out[limb][f] = a
    return out


def _strike_marks(folder: Path, m: AvatarMotion, segs) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, 3) at the striking heel of every foot strike in gait_events.csv (the
    avatar's heel at that frame, on the feet trail), coloured by side, and colours (K, 3)."""
    from .io.tables import read_events_csv

    path = folder / "gait_events.csv"
    pts, cols = [], []
    if path.is_file():
        heel_back = -(m.shape.heel) * np.array([0.0, 0.0, 1.0]) + np.array([0.0, -m.shape.ankle_height, 0.0])
        for e in read_events_csv(path):
            if e.event != "foot_strike" or not 0 <= e.frame < len(m.times):
                continue
            p, q = avatar_pose(m, e.frame, segs)[f"{e.side}_foot"]
            pts.append(p + _qrot(q, heel_back))
            cols.append([40, 80, 255] if e.side == "l" else [255, 60, 40])
    return (np.array(pts, np.float32).reshape(-1, 3), np.array(cols, np.uint8).reshape(-1, 3))


def avatar_pose(m: AvatarMotion, i: int, segs) -> dict:
    """World (position, wxyz) of every segment's joint node at frame i (y up, z forward)."""
    out = {}
    for s in segs:
        th = np.radians(joint_rotation_deg(m, s)[i]) if s.angle else 0.0
        local = np.array([np.cos(th / 2), np.sin(th / 2), 0.0, 0.0])
        if s.parent is None:
            out[s.name] = (m.root[i] + np.asarray(s.offset), local)
        else:
            pp, pq = out[s.parent]
            out[s.name] = (pp + _qrot(pq, np.asarray(s.offset, float)), _qmul(pq, local))
    return out


class AvatarScene:
    """One avatar's meshes in a viser scene, moved frame by frame."""

    def __init__(self, server, m: AvatarMotion, prefix: str, offset=(0.0, 0.0, 0.0),
                 confidence: dict[str, np.ndarray] | None = None):
        self.m = m
        self.segs = avatar_segments(m.shape)
        self.offset = np.asarray(offset, float)
        self.handles = {}
        # per limb, (N,) opacity from posture_sd.csv (draw.limb_confidence): a limb the
        # particles disagree on is drawn faded
        self.confidence = confidence or {}
        self._alpha: dict[str, float] = {}
        for s in self.segs:
            if s.length <= 0 and s.name != "head":
                continue
            v, f = cone_mesh(s.length, s.r0, s.r1, s.axis)
            v = v + np.asarray(s.start, v.dtype)
            col = tuple(int(c) for c in (np.array(COLOURS[s.side][:3]) * 255).astype(np.uint8))
            self.handles[s.name] = server.scene.add_mesh_simple(
                f"{prefix}/{s.name}", v.astype(np.float32), f.reshape(-1, 3).astype(np.uint32),
                color=col, opacity=1.0)

    def show(self, i: int) -> None:
        pose = avatar_pose(self.m, i, self.segs)
        for name, h in self.handles.items():
            p, q = pose[name]
            h.position = tuple(p + self.offset)
            h.wxyz = tuple(q)
            a = self.confidence.get(segment_limb(name))
            if a is not None and i < len(a):
                v = round(float(a[i]) * 5) / 5   # five levels: few messages while playing
                if self._alpha.get(name, 1.0) != v:
                    h.opacity = v
                    self._alpha[name] = v

    def set_visible(self, v: bool) -> None:
        for h in self.handles.values():
            h.visible = v


def _find_gt(src: Path, gt: str | None) -> Path | None:
    if gt:
        return Path(gt)
    for d in (src, src.parent):
        if (d / "gt_posture.csv").is_file():
            return d / "gt_posture.csv"
    return None


def _video_frames(src: Path, video: str | None, n: int, width: int = 320) -> list | None:
    import cv2

    from .video import iter_frames

    v = Path(video) if video else None
    if v is None:
        summ = src / "summary.json"
        if summ.is_file():
            try:
                v = Path(json.loads(summ.read_text()).get("video", ""))
            except json.JSONDecodeError:
                v = None
    if v is None or not v.is_file() or n > 3000:
        return None
    out = []
    for _, f in iter_frames(v):
        s = width / f.shape[1]
        out.append(cv2.cvtColor(cv2.resize(f, None, fx=s, fy=s, interpolation=cv2.INTER_AREA),
                                cv2.COLOR_BGR2RGB))
    return out


def is_loopback(host: str) -> bool:
    """Whether ``host`` is reachable from this machine only."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(src: str | Path, host: str = "127.0.0.1", port: int = 8080, gt: str | None = None,
          video: str | None = None, run_seconds: float | None = None):
    """Start the viewer; blocks (until ``run_seconds`` when given), printing its URL."""
    import viser

    src = Path(src)
    if not src.exists():
        raise MocapError(f"{src}: no such folder or posture.csv")
    folder = src if src.is_dir() else src.parent
    m = motion_from_posture(src)
    n = len(m.times)
    if not is_loopback(host):
        print(f"viewer: warning: serving on {host}: anyone who can reach this machine can "
              "open the page (it has no authentication)", file=sys.stderr)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.scene.set_up_direction("+y")
    server.scene.add_grid("/ground", width=30.0, height=30.0, plane="xz", cell_size=0.5,
                          position=(0.0, 0.0, float(m.root[:, 2].mean())))
    avatar = AvatarScene(server, m, "/avatar", confidence=_confidence(folder, n, m.known))
    server.scene.add_label("/avatar/label", "estimate", position=(0.0, 2.0, float(m.root[0, 2])))
    gt_path = _find_gt(folder, gt)
    gt_av = None
    if gt_path is not None and gt_path.resolve() != (folder / "posture.csv").resolve():
        # the ground truth in the tracked body's pixels-to-metres and direction
        gt_m = motion_from_posture(gt_path, summary=folder / "summary.json")
        gt_av = AvatarScene(server, gt_m, "/ground_truth", offset=(0.8, 0, 0))
        server.scene.add_label("/ground_truth/label", "ground truth",
                               position=(0.8, 2.0, float(m.root[0, 2])))
    # trail of the feet over the whole walk
    segs = avatar.segs
    toes = []
    for i in range(0, n, max(1, n // 300)):
        pose = avatar_pose(m, i, segs)
        for s in ("l_foot", "r_foot"):
            p, q = pose[s]
            toes.append(p + _qrot(q, m.shape.foot * np.array(FOOT_REST_AXIS)))
    toes = np.array(toes)
    server.scene.add_point_cloud("/feet_trail", points=toes.astype(np.float32),
                                 colors=np.tile([[250, 200, 40]], (len(toes), 1)).astype(np.uint8),
                                 point_size=0.015)
    strikes = _strike_marks(folder, m, segs)
    if len(strikes[0]):
        server.scene.add_point_cloud("/foot_strikes", points=strikes[0], colors=strikes[1],
                                     point_size=0.05)
    frames = _video_frames(folder, video, n)
    img = None
    sign = 1.0 if m.direction > 0 else -1.0   # the side camera sees the walk as the video does
    if frames:
        from scipy.spatial.transform import Rotation

        h, w = frames[0].shape[:2]
        # image right -> the walking direction on screen, image down -> -y
        ex = np.array([0.0, 0.0, sign])
        ey = np.array([0.0, -1.0, 0.0])
        q = Rotation.from_matrix(np.stack([ex, ey, np.cross(ex, ey)], axis=1)).as_quat()
        img = server.scene.add_image("/video", frames[0], render_width=2.4, render_height=2.4 * h / w,
                                     position=(2.0 * sign, 1.0, float(m.root[:, 2].mean())),
                                     wxyz=(q[3], q[0], q[1], q[2]))
    with server.gui.add_folder("Playback"):
        counter = server.gui.add_number("frame", initial_value=0, disabled=True)
        slider = server.gui.add_slider("timestep", min=0, max=max(n - 1, 1), step=1, initial_value=0)
        playing = server.gui.add_checkbox("play", initial_value=False)
        speed = server.gui.add_slider("speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)
        loop = server.gui.add_checkbox("loop", initial_value=True)
        show = server.gui.add_checkbox("show avatar", initial_value=True)
    with server.gui.add_folder("Camera"):
        presets = {name: server.gui.add_button(name) for name in ("side", "front", "top")}
        orbit = server.gui.add_checkbox("orbit", initial_value=False)

    def centre(i: int) -> np.ndarray:
        return m.root[i] + np.array([0.0, 0.0, 0.0])

    def set_camera(kind: str) -> None:
        c = centre(int(slider.value))
        pos = {"side": c + [-4.0 * sign, 0.2, 0.0], "front": c + [0.0, 0.3, 4.0],
               "top": c + [0.0, 5.0, 0.01]}[kind]
        for client in server.get_clients().values():
            with client.atomic():
                client.camera.position = tuple(pos)
                client.camera.look_at = tuple(c)

    for name, b in presets.items():
        b.on_click(lambda _, name=name: set_camera(name))

    @show.on_update
    def _(_) -> None:
        avatar.set_visible(show.value)

    def draw(i: int) -> None:
        with server.atomic():
            avatar.show(i)
            if gt_av is not None:
                gt_av.show(min(i, len(gt_av.m.times) - 1))
            if img is not None and i < len(frames):
                img.image = frames[i]
            counter.value = i

    @slider.on_update
    def _(_) -> None:
        draw(int(slider.value))

    draw(0)
    port_ = server.get_port()
    print(f"viewer: http://{'127.0.0.1' if host in ('127.0.0.1', 'localhost') else host}:{port_}/ "
          f"({n} frames; Ctrl-C to stop)", flush=True)
    t0 = time.time()
    angle = 0.0
    try:
        while run_seconds is None or time.time() - t0 < run_seconds:
            dt = 1.0 / (m.fps * max(speed.value, 0.1))
            if playing.value:
                i = int(slider.value) + 1
                if i >= n:
                    i = 0 if loop.value else n - 1
                    if not loop.value:
                        playing.value = False
                slider.value = i
            if orbit.value:
                angle += 0.02
                c = centre(int(slider.value))
                for client in server.get_clients().values():
                    client.camera.position = tuple(c + [4 * np.cos(angle), 1.0, 4 * np.sin(angle)])
                    client.camera.look_at = tuple(c)
            time.sleep(dt)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


class LiveViewer:
    """The viewer's avatar, updated while the tracker runs (``track --live``).

    Consumes FrameResults like any writer: each tracked frame's posture becomes the
    avatar's joint rotations; pixels become metres through the tracked body height.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        import viser

        from .avatar import AVATAR_HEIGHT
        from .body import BodyShape

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.scene.set_up_direction("+y")
        self.server.scene.add_grid("/ground", width=30.0, height=30.0, plane="xz", cell_size=0.5)
        self.shape = BodyShape.from_height(AVATAR_HEIGHT)
        self.avatar = None
        self.origin = None
        with self.server.gui.add_folder("Live"):
            self.counter = self.server.gui.add_number("frame", initial_value=0, disabled=True)
            self.status = self.server.gui.add_text("status", initial_value="waiting", disabled=True)
        print(f"viewer (live): http://127.0.0.1:{self.server.get_port()}/", flush=True)

    def add(self, r) -> None:
        self.counter.value = int(r.index)
        self.status.value = r.status
        if r.status == "lost" or not np.all(np.isfinite(r.posture)):
            return
        k = 1.70 / r.body_height
        if self.origin is None:
            self.origin = r.posture[:2].copy()
        root = np.array([[0.0, self.shape.hip_height + (self.origin[1] - r.posture[1]) * k,
                          r.direction * (r.posture[0] - self.origin[0]) * k]])
        m = AvatarMotion(np.zeros(1), r.posture[None, 2:], root, self.shape, 25.0,
                         np.ones(1, bool), r.direction)
        if self.avatar is None:
            self.avatar = AvatarScene(self.server, m, "/avatar")
        self.avatar.m = m
        with self.server.atomic():
            self.avatar.show(0)

    def close(self) -> None:
        pass

    def stop(self) -> None:
        self.server.stop()
