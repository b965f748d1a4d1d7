"""The labeller's web page (``mocap-bench label``): a viser scene with the video frame as
an image plane and the 17 keypoints on it, edited with the mouse alone.

* the frame, flat in the z = 0 plane (image right = +x, image down = -y, ``SCALE``
  world units per video pixel), seen by a camera on +z looking at the walker's pelvis
  (so the middle of the view is her pelvis in the first labelled frame);
* the keypoints as spheres (left blue, right red, the midline green; a joint the user
  moved is drawn paler) with the skeleton's segments between them;
* **drag** a joint's sphere: it follows the pointer on the camera-facing plane, i.e. in
  the image plane (viser's node drag events); or **click-to-place**: a click on the
  image puts the selected joint (the "joint" dropdown) there, where the click's ray
  meets the image plane;
* "previous" / "next" labelled frame, a slider over the labelled frames, "copy from
  previous frame", and **Save** (the folder, atomically: :mod:`mocap_bench.labels`).

The page keeps one :class:`~mocap_bench.labels.Labelling`; nothing is written until
Save, and Save writes every file whole.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np

from .labels import Labelling, fill_between, save_labelling
from .pose import KEYPOINT_NAMES, KP

SCALE = 0.01
"""World units per video pixel on the image plane (display frames are resampled, the
plane keeps the video's pixel geometry)."""

BONES = [("head", "neck"), ("neck", "pelvis"), ("neck", "l_shoulder"), ("l_shoulder", "l_elbow"),
         ("l_elbow", "l_wrist"), ("neck", "r_shoulder"), ("r_shoulder", "r_elbow"),
         ("r_elbow", "r_wrist"), ("pelvis", "l_hip"), ("l_hip", "l_knee"), ("l_knee", "l_ankle"),
         ("l_ankle", "l_toe"), ("pelvis", "r_hip"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"),
         ("r_ankle", "r_toe")]


def _colour(name: str) -> tuple[int, int, int]:
    return (40, 110, 255) if name.startswith("l_") else (235, 50, 40) if name.startswith("r_") \
        else (40, 200, 80)


def to_world(xy: np.ndarray) -> np.ndarray:
    """Video pixels (..., 2) -> points on the image plane (..., 3)."""
    xy = np.asarray(xy, float)
    return np.stack([xy[..., 0] * SCALE, -xy[..., 1] * SCALE, np.full(xy.shape[:-1], 0.01)], -1)


def ray_to_pixel(origin, direction) -> tuple[float, float] | None:
    """Where a click's ray meets the image plane z = 0, in video pixels (None: parallel
    to it, or pointing away)."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    if abs(d[2]) < 1e-9:
        return None
    t = -o[2] / d[2]
    if t <= 0:
        return None
    p = o + t * d
    return float(p[0] / SCALE), float(-p[1] / SCALE)


def read_frames(video: str | Path, frames: list[int], width: int = 960) -> dict[int, np.ndarray]:
    """RGB copies (at most ``width`` wide) of the frames to label, in one decoding pass."""
    want = set(frames)
    out: dict[int, np.ndarray] = {}
    cap = cv2.VideoCapture(str(video))
    i = 0
    try:
        while len(out) < len(want):
            ok = cap.grab()
            if not ok:
                break
            if i in want:
                ok, f = cap.retrieve()
                if ok:
                    s = min(1.0, width / f.shape[1])
                    if s < 1.0:
                        f = cv2.resize(f, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
                    out[i] = cv2.cvtColor(f, cv2.COLOR_BGR2RGB)
            i += 1
    finally:
        cap.release()
    return out


def serve_labeller(lab: Labelling, out: str | Path, host: str = "127.0.0.1", port: int = 8080,
                   run_seconds: float | None = None) -> None:
    """Serve the page until interrupted (or ``run_seconds``); prints its URL first."""
    import viser

    out = Path(out)
    images = read_frames(lab.video, lab.frames)
    missing = [f for f in lab.frames if f not in images]
    if missing:
        from .errors import MocapError
        raise MocapError(f"{lab.video}: frames {missing[:3]}... do not decode")
    W, H = lab.size
    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.scene.set_up_direction("+y")
    lock = threading.RLock()
    state = {"i": 0, "saved": True}
    centre = (W / 2 * SCALE, -H / 2 * SCALE)

    k0 = lab.kps[lab.frames[0]]
    body_h = float(np.ptp(k0[:, 1])) / 0.9 if np.all(np.isfinite(k0)) else H / 2

    @server.on_client_connect
    def _(client) -> None:
        """The camera on the walker's pelvis in the first labelled frame, her height
        filling about half the view (the whole frame is a scroll away)."""
        at = to_world(k0[KP["pelvis"]])
        client.camera.up_direction = (0.0, 1.0, 0.0)
        client.camera.position = (float(at[0]), float(at[1]), 2.4 * body_h * SCALE)
        client.camera.look_at = (float(at[0]), float(at[1]), 0.0)

    # image right -> +x, image down -> -y (viser's image plane: local x right, y down)
    img = server.scene.add_image("/frame", images[lab.frames[0]], render_width=W * SCALE,
                                 render_height=H * SCALE, position=(centre[0], centre[1], 0.0),
                                 wxyz=(0.0, 1.0, 0.0, 0.0))
    r = 0.008 * H * SCALE
    joints: dict = {}
    bones = None
    filled = server.scene.add_point_cloud("/filled", points=np.zeros((1, 3), np.float32),
                                          colors=np.zeros((1, 3), np.uint8), point_size=r)

    def make_joint(n: str, touched: bool):
        """The joint's sphere (re-made to change its colour), draggable in the plane."""
        c = np.array(_colour(n), float)
        c = tuple(int(v) for v in (0.45 * c + 0.55 * 255 if touched else c))
        h = server.scene.add_icosphere(f"/joints/{n}", radius=r, color=c)

        @h.on_drag
        def _(ev, n=n) -> None:
            if ev.phase in ("update", "end"):
                x, y, _z = ev.end_position
                place((x / SCALE, -y / SCALE), n)
        joints[n] = (h, touched)

    with server.gui.add_folder("Frame"):
        shown = server.gui.add_number("frame", initial_value=lab.frames[0], disabled=True)
        slider = server.gui.add_slider("labelled frame", min=0, max=max(len(lab.frames) - 1, 1),
                                       step=1, initial_value=0)
        prev_b = server.gui.add_button("previous")
        next_b = server.gui.add_button("next")
        copy_b = server.gui.add_button("copy from previous frame")
    with server.gui.add_folder("Joint"):
        pick = server.gui.add_dropdown("joint", options=list(KEYPOINT_NAMES), initial_value="l_ankle")
        # the selected joint's position, video pixels; typing a value places it there
        px = server.gui.add_number("x", initial_value=0.0, step=0.1)
        py = server.gui.add_number("y", initial_value=0.0, step=0.1)
    save_b = server.gui.add_button("Save")
    status = server.gui.add_text("status", initial_value="", disabled=True)

    def frame() -> int:
        return lab.frames[state["i"]]

    def draw() -> None:
        nonlocal bones
        f = frame()
        k = lab.kps[f]
        touched = lab.touched.get(f, set())
        for n in KEYPOINT_NAMES:
            if n not in joints or joints[n][1] != (n in touched):
                make_joint(n, n in touched)
            joints[n][0].position = tuple(to_world(k[KP[n]]))
        seg = np.stack([[to_world(k[KP[a]]), to_world(k[KP[b]])] for a, b in BONES]).astype(np.float32)
        col = np.array([[_colour(b)] * 2 for _, b in BONES], np.uint8)
        if bones is None:
            bones = server.scene.add_line_segments("/bones", points=seg, colors=col, line_width=3.0)
        else:
            bones.points = seg
        state["drawing"] = True   # the fields follow the joint: no move (typed())
        try:
            px.value = round(float(k[KP[pick.value], 0]), 1)
            py.value = round(float(k[KP[pick.value], 1]), 1)
        finally:
            state["drawing"] = False
        shown.value = f
        n_t = sum(1 for v in lab.touched.values() if v)
        status.value = (f"{state['i'] + 1} of {len(lab.frames)}; {lab.corrections} joints moved "
                        f"in {n_t} frames; {'saved' if state['saved'] else 'not saved'}")

    def show(i: int) -> None:
        with lock:
            state["i"] = int(np.clip(i, 0, len(lab.frames) - 1))
            with server.atomic():
                img.image = images[frame()]
                draw()
                # the frames between this one and the next, as filled (angle space)
                fr, lbl, _, kp = fill_between(lab)
                a = np.searchsorted(fr, frame())
                b = np.searchsorted(fr, lab.frames[min(state["i"] + 1, len(lab.frames) - 1)])
                mid = kp[a + 1:b][:, [KP["l_ankle"], KP["r_ankle"], KP["l_wrist"], KP["r_wrist"]]]
                pts = to_world(mid.reshape(-1, 2)) if len(mid) else np.zeros((1, 3))
                filled.points = pts.astype(np.float32)
                filled.colors = np.tile([[250, 200, 40]], (len(pts), 1)).astype(np.uint8)

    def place(xy: tuple[float, float], joint: str | None = None) -> None:
        with lock:
            x = float(np.clip(xy[0], 0, W - 1))
            y = float(np.clip(xy[1], 0, H - 1))
            lab.move(frame(), joint or pick.value, (x, y))
            state["saved"] = False
            with server.atomic():
                draw()

    @server.scene.on_click()
    def _(ev) -> None:
        p = ray_to_pixel(ev.ray_origin, ev.ray_direction)
        if p is not None and 0 <= p[0] < W and 0 <= p[1] < H:
            place(p)

    def typed(_) -> None:
        """A value typed into x or y: the selected joint goes there (drawing the frame
        sets the same fields; a value equal to the joint's position is no move)."""
        with lock:
            if state.get("drawing"):
                return
            k = lab.kps[frame()][KP[pick.value]]
            xy = (float(px.value), float(py.value))
            if abs(xy[0] - round(float(k[0]), 1)) < 0.05 and abs(xy[1] - round(float(k[1]), 1)) < 0.05:
                return
            place(xy)

    px.on_update(typed)
    py.on_update(typed)

    @pick.on_update
    def _(_) -> None:
        with lock, server.atomic():
            draw()

    @slider.on_update
    def _(_) -> None:
        if int(slider.value) != state["i"]:
            show(int(slider.value))

    @prev_b.on_click
    def _(_) -> None:
        slider.value = max(0, state["i"] - 1)

    @next_b.on_click
    def _(_) -> None:
        slider.value = min(len(lab.frames) - 1, state["i"] + 1)

    @copy_b.on_click
    def _(_) -> None:
        with lock:
            if lab.copy_previous(frame()):
                state["saved"] = False
                with server.atomic():
                    draw()

    @save_b.on_click
    def _(_) -> None:
        with lock:
            meta = save_labelling(lab, out)
            state["saved"] = True
            draw()
        print(f"label: saved {len(meta['frames'])} frames, {meta['corrections']} corrections "
              f"to {out}", flush=True)

    show(0)
    print(f"label: http://{host}:{server.get_port()}/", flush=True)
    t0 = time.time()
    try:
        while run_seconds is None or time.time() - t0 < run_seconds:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
        if not state["saved"]:
            print("label: closed with unsaved changes (they were not written)", file=sys.stderr)
