"""``mocap-bench synth``: render a walk into a sequence folder (DESIGN.md §3).

The folder holds ``video.mp4``, ``background.png``, ``gt_posture.csv``,
``gt_joints2d.csv`` and ``meta.json``.  Everything is written to a temporary folder
first and moved in at the end, so an interrupted run leaves no half-written sequence.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from ..body import BodyShape, apply_lean, forward_keypoints
from ..errors import MocapError
from ..io.tables import (PostureTable, velocities, write_events_csv, write_joints_csv,
                         write_posture_csv)
from ..motion.gait import events_from_contacts, sole_sliding
from ..motion.cycles import estimate_period
from ..motion.events import foot_strikes, phase_from_strikes
from ..motion.stepclock import clock_to_json, shifted, step_clock
from ..motion.io import load_motion
from ..motion.sequence import MotionSequence
from ..motion.variation import add_arm_swing, loop_cycles
from ..pose import KP
from .appearance import random_appearance
from .looks import LOOKS, arm_behaviour, cast_shadow, draw_look, dress, finish
from .person import draw_person
from .lean import draw_lean
from .perspective import draw_camera, project
from .scene import apply_shadow, camera, make_background, make_occluder, make_pole, vignette_map
from .trajectory import contact_points, walk_trajectory


@dataclass
class SynthSettings:
    """Options of one synthetic sequence (the ``synth`` command's flags)."""

    seed: int = 0
    direction: str = "right"          # "right": toward +x (dir = +1); "left": dir = -1
    size: tuple[int, int] = (384, 288)
    fps: float = 25.0
    occluder: bool = False            # a panel carried past in front of her
    pole: bool = False                # a pole or tree standing in front of her path
    cycles: int | None = None          # loops of a one-cycle clip (default: enough to cross)
    height_frac: float | None = None   # body height / image height (default U(0.5, 0.6))
    max_frames: int | None = None
    far_shade: float | None = None     # brightness of the far limbs (1.0: no darkening;
    #                                    None: the look's, synth/looks.py)
    radius_scale: float | None = None  # limb and trunk widths (default: U(0.85, 1.2) per seed)
    look: str = "colour"               # appearance class (synth/looks.py)
    perspective: bool = False          # a pinhole camera: her sides at their own depths
    #                                    (synth/perspective.py; default: orthographic)
    lean: bool = False                 # her trunk leans per seed, pitching with the step
    #                                    (synth/lean.py; default: upright)
    noise: float | None = None         # sensor noise, grey levels (sd per channel and frame;
    #                                    default: U(2, 5) per seed; a dark scene's ~10-20)


def standing_height(shape: BodyShape) -> float:
    """Sole-to-crown height of the synthetic body (its shoes included)."""
    return shape.hip_height + shape.trunk + shape.neck + 2 * shape.head_radius


def _prepare_motion(seq: MotionSequence, st: SynthSettings, rng: np.random.Generator,
                    need_s: float) -> MotionSequence:
    if not seq.covered[[2, 3, 4, 7, 8, 9]].all():
        raise MocapError(f"{seq.source}: the walker needs both legs (hip, knee, ankle)")
    if np.isnan(seq.angles[:, seq.covered]).any():
        raise MocapError(f"{seq.source}: motion has missing (NaN) frames")
    seq = add_arm_swing(seq)
    if seq.loop:
        cycles = st.cycles or int(np.ceil(need_s / seq.duration)) + 1
        seq = loop_cycles(seq, max(1, cycles), rng)
    elif st.cycles:
        raise MocapError("--cycles loops a one-cycle clip; this motion is not a looping clip")
    return seq.resampled(st.fps)


def synthesize(motion: str | Path | MotionSequence, out: str | Path,
               st: SynthSettings = SynthSettings()) -> dict:
    """Render a synthetic walking sequence; returns its meta dictionary."""
    seq = motion if isinstance(motion, MotionSequence) else load_motion(motion)
    W, Himg = st.size
    if W < 64 or Himg < 64:
        raise MocapError(f"--size {W}x{Himg} is too small (at least 64x64)")
    if not (1.0 <= st.fps <= 240.0):
        raise MocapError(f"--fps {st.fps} out of range (1 to 240)")
    if st.far_shade is not None and not (0.3 <= st.far_shade <= 1.0):
        raise MocapError(f"--far-shade {st.far_shade} out of range (0.3 to 1)")
    direction = {"right": 1, "left": -1}.get(st.direction)
    if direction is None:
        raise MocapError(f"--direction must be left or right, got {st.direction}")
    if st.noise is not None and not (0.0 <= st.noise <= 40.0):
        raise MocapError(f"--noise {st.noise} out of range (0 to 40 grey levels)")
    if st.look not in LOOKS:
        raise MocapError(f"--look must be one of {', '.join(LOOKS)}, got {st.look}")
    rng = np.random.default_rng(st.seed)
    look = draw_look(st.look, st.seed)
    far_shade = st.far_shade if st.far_shade is not None else look.far_shade
    app = dress(random_appearance(rng), look)
    if st.radius_scale is not None:
        if not (0.5 <= st.radius_scale <= 2.0):
            raise MocapError(f"--radius-scale {st.radius_scale} out of range (0.5 to 2)")
        app = replace(app, radius_scale=float(st.radius_scale))
    frac = st.height_frac or float(rng.uniform(0.5, 0.6))
    nominal = frac * Himg / 0.99
    shape = BodyShape.from_height(nominal, scales=app.scales)
    body_h = standing_height(shape)
    ground_y = float(Himg * rng.uniform(0.9, 0.95))
    margin = 0.04 * W
    half_w = 0.33 * body_h
    cross_px = W - 2 * margin - 2 * half_w
    if cross_px <= 0:
        raise MocapError(f"--size {W}x{Himg}: the person does not fit across the frame")
    need_s = cross_px / (0.55 * body_h) + 1.0  # generous: at least ~0.55 heights per second
    seq = _prepare_motion(seq, st, rng, need_s)
    travel, pel_h, speed = walk_trajectory(seq.angles, shape, st.fps)
    n_cross = int(cross_px / speed * st.fps)
    if st.max_frames:
        n_cross = min(n_cross, st.max_frames)
    start = int(rng.integers(0, max(1, seq.n_frames - n_cross)))
    n = min(n_cross, seq.n_frames - start)
    if n < 10:
        raise MocapError(f"{seq.source}: motion too short to render a walk ({n} frames)")
    angles = arm_behaviour(seq.angles[start:start + n], look, direction)
    travel = travel[start:start + n] - travel[start]
    pel_h = pel_h[start:start + n]
    x0 = margin + half_w if direction > 0 else W - margin - half_w
    xy = np.c_[x0 + direction * travel, ground_y - pel_h]
    post = np.hstack([xy, angles])
    strikes = foot_strikes(angles, st.fps, "l")
    try:
        period = estimate_period(seq.angles, st.fps) * st.fps
    except MocapError:
        period = None
    kps = forward_keypoints(post, shape, direction)
    kps_true = kps   # her own joints in her mid-plane: where her feet touch the ground
    lean = draw_lean(st.seed) if st.lean else None
    if lean is not None:   # the trunk moves the neck, head and arms; the feet stay
        kps = apply_lean(kps, shape, lean.per_frame(n, period), direction)
    cam = draw_camera(st.seed, W, body_h, ground_y) if st.perspective else None
    if cam is not None:
        kps = project(kps, cam, direction)
    phase = phase_from_strikes(n, strikes, period)
    clock = shifted(step_clock(seq.events), start / st.fps)   # her exact steps, this walk's time
    bg = make_background(rng, W, Himg, ground_y, look.wall, look.floor)
    occ = make_occluder(rng, W, Himg, xy[:, 0], body_h, ground_y, direction) if st.occluder else None
    pole = make_pole(st.seed, W, Himg, xy[:, 0], body_h, ground_y) if st.pole else None
    blur = float(rng.uniform(0.4, 0.9))
    noise = float(rng.uniform(2.0, 5.0))   # drawn either way: the seed's walk stays the same
    if st.noise is not None:
        noise = float(st.noise)
    vig = vignette_map(W, Himg, float(rng.uniform(0.0, 0.25)))
    occluded = []
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise MocapError(f"{out}: exists and is not a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".synth-", dir=out.parent))
    try:
        vw = cv2.VideoWriter(str(tmp / "video.mp4"), cv2.VideoWriter_fourcc(*"mp4v"),
                             st.fps, (W, Himg))
        if not vw.isOpened():
            raise MocapError("OpenCV cannot write mp4v video on this machine")
        for i in range(n):
            img = bg.copy()
            feet = kps[i, [KP["l_toe"], KP["r_toe"], KP["l_ankle"], KP["r_ankle"]], 0]
            apply_shadow(img, (feet.min(), feet.max()), ground_y, body_h)
            rgb, alpha, (ox, oy) = draw_person(kps[i], shape.height, direction, app, (W, Himg),
                                               far_shade=far_shade,
                                               bag=app.shoes if look.bag else None,
                                               hat=look.hat, folds=look.folds)
            h, w = alpha.shape
            if look.cast is not None:
                full = np.zeros((Himg, W), np.float32)
                full[oy:oy + h, ox:ox + w] = alpha
                cast_shadow(img, full, ground_y, look.cast)
            roi = img[oy:oy + h, ox:ox + w]
            roi[:] = roi * (1 - alpha[..., None]) + rgb
            hidden = False
            px = kps[i, :, 0]
            for o in (occ, pole):
                if o is not None:
                    o.draw(img, i)
                    a, b = o.span(i)
                    hidden |= bool(b > px.min() and a < px.max())
            if hidden:
                occluded.append(i)
            frame = finish(camera(img, rng, blur, noise, vig), look)
            vw.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        vw.release()
        clean_img = bg.copy()
        if pole is not None:   # the pole is part of the scene: in the background too
            pole.draw(clean_img, 0)
        clean = finish(camera(clean_img, rng, blur, noise * 0.5, vig), look)
        cv2.imwrite(str(tmp / "background.png"), cv2.cvtColor(clean, cv2.COLOR_RGB2BGR))
        frames = np.arange(n)
        table = PostureTable(frames, frames / st.fps, ["gt"] * n, xy, phase, angles,
                             velocities(angles, st.fps))
        write_posture_csv(tmp / "gt_posture.csv", table)
        write_joints_csv(tmp / "gt_joints2d.csv", frames, kps)
        cp = contact_points(kps_true, direction)   # heel, toe per side
        sole = np.stack([cp[:, :2, 1].max(1), cp[:, 2:, 1].max(1)], 1)
        write_events_csv(tmp / "gt_gait_events.csv",
                         events_from_contacts(sole, ground_y, body_h, st.fps,
                                              sliding=sole_sliding(cp, st.fps, speed)), st.fps)
        meta = {
            "fps": st.fps, "size": [W, Himg], "direction": direction,
            "body_height_px": round(body_h, 2), "frames": n, "seed": st.seed,
            "nominal_height_px": round(shape.height, 4),
            "source_motion": seq.source, "source_start_frame": start,
            "ground_y": round(ground_y, 2), "speed_px_s": round(speed, 2),
            "occluder_frames": occluded, "look": st.look, "far_shade": far_shade,
            "appearance": {k: v for k, v in asdict(app).items() if k != "extra"},
            "generator": "mocap-bench synth", "sensor_noise": round(noise, 3),
        }
        if look.arms is not None:   # what the arms look drew (eval_heldout groups by it)
            held = look.arm_params.get("side")
            meta["arms"] = {"behaviour": look.arms, "bag": bool(look.bag),
                            "still_side": held if look.arms == "still" else None,
                            **{k: round(v, 2) for k, v in look.arm_params.items()
                               if isinstance(v, float)}}
        if look.folds:   # what the creases look drew
            meta["folds"] = [{"segment": g, "t": round(t, 3), "angle_deg": round(a, 1),
                              "darkness": round(d, 3)} for g, t, a, d in look.folds]
        if look.hat is not None:   # what the hats look drew
            meta["hat"] = {"style": look.hat[0],
                           "rgb": None if look.hat[1] is None else [int(v) for v in look.hat[1]]}
        if cam is not None:
            meta["camera"] = {"hfov_deg": round(cam.hfov_deg, 2), "height_m": round(cam.height_m, 3),
                              "depth_m": round(cam.depth_m, 3), "focal_px": round(cam.focal_px, 2),
                              "horizon_y": round(cam.horizon_y, 2)}
        if lean is not None:
            meta["lean"] = {"mean_deg": round(lean.mean, 2), "pitch_deg": round(lean.amp, 2)}
        if clock is not None:   # the cadence's truth for `eval` (motion/stepclock.py)
            meta["step_clock"] = clock_to_json(clock)
        (tmp / "meta.json").write_text(json.dumps(meta, indent=1))
        out.mkdir(parents=True, exist_ok=True)
        for f in ("video.mp4", "background.png", "gt_posture.csv", "gt_joints2d.csv",
                  "gt_gait_events.csv", "meta.json"):
            os.replace(tmp / f, out / f)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return meta
