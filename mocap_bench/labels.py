"""Labelling folders (paper §2.1: walks "labelled semi-automatically"): what
``mocap-bench label`` edits, saves and resumes.

A labelling folder holds

* ``gt_joints2d.csv`` -- the 17 keypoints of every labelled frame (every ``every``-th
  frame of the chosen span), DESIGN.md §3's joints2d form;
* ``gt_posture.csv`` -- the same frames as postures, status ``gt``, angles from the
  keypoints by DESIGN.md §2 (:func:`~mocap_bench.body.keypoints_to_posture`), velocities
  only where two consecutive frames are labelled (a finite difference over more than one
  frame is no velocity of that frame);
* ``filled_joints2d.csv`` / ``filled_posture.csv`` -- every frame of the span: the labelled
  frames and, between them, the pose interpolated in angle space (x, y and the ten
  angles linearly between the two labelled neighbours, keypoints by the body model's
  forward kinematics with the segment lengths measured on the labels); status ``init``
  on the filled frames, ``gt`` on the labelled ones -- what ``learn`` reads;
* ``meta.json`` -- ``kind: "mocap-bench labels"``, the video (path, frame count, size,
  fps), the walking direction, the labelled frames, the joints the user moved per frame
  (``touched``), the number of corrections, who and when.

Every file is written atomically (temp file, then rename), meta.json last: a folder is
never half-saved, and reopening it resumes where the user left off.
"""

from __future__ import annotations

import getpass
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .body import BodyShape, forward_keypoints, keypoints_to_posture, wrap180
from .errors import MocapError
from .io.atomic import write_text
from .io.tables import (PostureTable, read_joints_csv, velocities, write_joints_csv,
                        write_posture_csv)
from .pose import ANGLE_IDX, KEYPOINT_NAMES, KP

KIND = "mocap-bench labels"
FILES = ("gt_joints2d.csv", "gt_posture.csv", "filled_joints2d.csv", "filled_posture.csv",
         "meta.json")


@dataclass
class Labelling:
    """The state of one labelling: keypoints per labelled frame and what was touched."""

    video: str
    fps: float
    size: tuple[int, int]
    n_frames: int
    direction: int
    frames: list[int]                         # the frames to label, ascending
    kps: dict[int, np.ndarray]                # frame -> (17, 2) video pixels
    touched: dict[int, set[str]] = field(default_factory=dict)
    prefill: str = ""
    created: str = ""

    @property
    def corrections(self) -> int:
        """Joints moved by the user, over all frames."""
        return sum(len(v) for v in self.touched.values())

    def move(self, frame: int, joint: str, xy: tuple[float, float]) -> None:
        """Put ``joint`` of ``frame`` at ``xy`` (video pixels); marks it touched."""
        if frame not in self.kps:
            raise KeyError(f"frame {frame} is not one to label")
        self.kps[frame][KP[joint]] = xy
        self.touched.setdefault(frame, set()).add(joint)

    def copy_previous(self, frame: int) -> bool:
        """This frame's keypoints := the previous labelled frame's (all marked touched)."""
        i = self.frames.index(frame)
        if i == 0:
            return False
        self.kps[frame] = self.kps[self.frames[i - 1]].copy()
        self.touched[frame] = set(KEYPOINT_NAMES)
        return True


def plan_frames(first: int, last: int, every: int) -> list[int]:
    """Every ``every``-th frame from ``first`` to ``last`` (both included when on the grid)."""
    if every < 1:
        raise MocapError(f"--every must be at least 1, got {every}")
    if last < first:
        raise MocapError(f"nothing to label: last frame {last} is before the first {first}")
    return list(range(first, last + 1, every))


def new_labelling(video: str | Path, info, frames: list[int], track_frames: np.ndarray,
                  track_kps: np.ndarray, direction: int, prefill: str) -> Labelling:
    """A labelling pre-filled from a track's keypoints: each frame to label takes the
    track's keypoints there, or the nearest tracked frame's where the track has none."""
    ok = np.all(np.isfinite(track_kps.reshape(len(track_kps), -1)), axis=1)
    if not ok.any():
        raise MocapError(f"{prefill}: the track has no frame with all keypoints to start from")
    tf, tk = track_frames[ok], track_kps[ok]
    kps = {f: tk[int(np.argmin(np.abs(tf - f)))].astype(float).copy() for f in frames}
    return Labelling(str(Path(video)), float(info.fps), (int(info.width), int(info.height)),
                     int(info.frames), int(direction), list(frames), kps, {}, prefill,
                     time.strftime("%Y-%m-%dT%H:%M:%S"))


def measured_shape(kps: np.ndarray) -> BodyShape:
    """A body whose segment lengths are the labels' medians (for the filled frames)."""
    d = lambda a, b: float(np.nanmedian(np.linalg.norm(kps[:, KP[a]] - kps[:, KP[b]], axis=1)))  # noqa: E731
    h = np.nanmedian(np.nanmax(kps[..., 1], axis=1) - np.nanmin(kps[..., 1], axis=1)) / 0.9
    s = BodyShape.from_height(float(h) if np.isfinite(h) and h > 0 else 100.0)
    seg = {"thigh": np.nanmedian([d("l_hip", "l_knee"), d("r_hip", "r_knee")]),
           "shank": np.nanmedian([d("l_knee", "l_ankle"), d("r_knee", "r_ankle")]),
           "upper_arm": np.nanmedian([d("l_shoulder", "l_elbow"), d("r_shoulder", "r_elbow")]),
           "forearm": np.nanmedian([d("l_elbow", "l_wrist"), d("r_elbow", "r_wrist")])}
    return replace(s, **{k: float(v) for k, v in seg.items() if np.isfinite(v) and v > 0})


TRACK_COLUMNS = [0, 1] + [2 + ANGLE_IDX[f"{s}_{j}"] for s in "lr" for j in ("hip", "knee", "ankle")]
"""Posture columns the filled frames take from the track held to the labels: x, y and
the legs.  With the truth's keypoints as labels on every 5th frame of 24 tuning walks
(seeds 221-233), the frames between had legs 3.12 deg off by angle-space interpolation
and 1.46 deg by the anchored track (better in 23 of 24 walks), arms 1.08 and 1.25 deg:
an arm swings smoothly enough to interpolate, and the track's arms are noisier."""


def _track_postures(lab: Labelling, frames: np.ndarray) -> np.ndarray | None:
    """The pre-filling track's (N, 12) postures at ``frames`` (NaN where it has none), or
    None when its posture.csv is not there any more."""
    from .io.tables import read_posture_csv

    p = Path(lab.prefill) / "posture.csv" if lab.prefill else None
    if p is None or not p.is_file():
        return None
    try:
        t = read_posture_csv(p)
    except MocapError:
        return None
    out = np.full((len(frames), 12), np.nan)
    idx = {int(f): i for i, f in enumerate(t.frame)}
    for k, f in enumerate(frames):
        if int(f) in idx:
            out[k] = t.posture[idx[int(f)]]
    return out


def anchor_track(frames: np.ndarray, lf: np.ndarray, lp: np.ndarray, track: np.ndarray,
                 fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The track's motion between labelled frames, held to the labels at both ends.

    For each pair of consecutive labelled frames a < b where the track has every frame,
    the frames between are the track plus the label-minus-track difference, blended
    linearly from its value at a to its value at b: ``P_t = T_t + (1 - w) D_a + w D_b``,
    ``w = (t - a) / (b - a)``.  What the track saw between the labels (a knee's flexion
    peak that linear interpolation over 5 frames flattens) is kept; where it was off, the
    labels pull it back.  A stretch where the track has the legs the other way round than
    the labels (its mirror is closer at both ends) uses the mirrored track.  Elsewhere
    ``fallback`` (the angle-space interpolation).  Returns the postures and a mask of
    the frames filled from the track.  Only the position and the legs come from the
    track (:data:`TRACK_COLUMNS`); the arms stay interpolated.
    """
    from .pose import mirror_angles

    post = fallback.copy()
    used = np.zeros(len(frames), bool)
    pos = {int(f): i for i, f in enumerate(frames)}
    for k in range(len(lf) - 1):
        ia, ib = pos[int(lf[k])], pos[int(lf[k + 1])]
        seg = track[ia:ib + 1].copy()
        if ib - ia < 2 or not np.all(np.isfinite(seg)):
            continue
        mir = seg.copy()
        mir[:, 2:] = mirror_angles(seg[:, 2:])
        ends = lambda t: float(np.abs(wrap180(lp[[k, k + 1], 2:] - t[[0, -1], 2:])).sum())  # noqa: E731
        if ends(mir) < ends(seg):
            seg = mir
        da, db = lp[k] - seg[0], lp[k + 1] - seg[-1]
        da[2:], db[2:] = wrap180(da[2:]), wrap180(db[2:])
        w = (np.arange(ib - ia + 1) / (ib - ia))[:, None]
        filled = seg + (1 - w) * da + w * db
        filled[:, 2:] = wrap180(filled[:, 2:])
        post[ia + 1:ib, TRACK_COLUMNS] = filled[1:-1, TRACK_COLUMNS]
        used[ia + 1:ib] = True
    return post, used


def fill_between(lab: Labelling, use_track: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every frame from the first to the last labelled one: (frames, labelled mask,
    (N, 12) postures, (N, 17, 2) keypoints) -- the labels where labelled; between them
    the pre-filling track held to the labels (:func:`anchor_track`) where the track has
    those frames, else the pose interpolated in angle space (angles unwrapped, so
    179 -> -179 passes through 180, not 0)."""
    lf = np.array(lab.frames)
    lk = np.stack([lab.kps[f] for f in lab.frames])
    lp = keypoints_to_posture(lk, lab.direction)
    frames = np.arange(lf[0], lf[-1] + 1)
    post = np.empty((len(frames), 12))
    un = lp.copy()
    un[:, 2:] = np.degrees(np.unwrap(np.radians(lp[:, 2:]), axis=0))
    for j in range(12):
        post[:, j] = np.interp(frames, lf, un[:, j])
    post[:, 2:] = wrap180(post[:, 2:])
    track = _track_postures(lab, frames) if use_track else None
    if track is not None:
        post, _ = anchor_track(frames, lf, lp, track, post)
    kps = forward_keypoints(post, measured_shape(lk), lab.direction)
    labelled = np.isin(frames, lf)
    kps[np.searchsorted(frames, lf)] = lk
    post[np.searchsorted(frames, lf)] = lp
    return frames, labelled, post, kps


def _table(frames: np.ndarray, fps: float, status: list[str], post: np.ndarray) -> PostureTable:
    """A posture table of these frames; velocities over runs of consecutive frames only
    (computed on the whole span with the frames between left unknown)."""
    span = np.arange(frames[0], frames[-1] + 1)
    full = np.full((len(span), 10), np.nan)
    full[frames - frames[0]] = post[:, 2:]
    vel = velocities(full, fps)[frames - frames[0]]
    return PostureTable(frames, frames / fps, status, post[:, :2], np.full(len(frames), np.nan),
                        post[:, 2:], vel)


def save_labelling(lab: Labelling, out: str | Path) -> dict:
    """Write the folder (each file atomically, meta.json last); returns the meta dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lf = np.array(lab.frames)
    lk = np.stack([lab.kps[f] for f in lab.frames])
    lp = keypoints_to_posture(lk, lab.direction)
    write_joints_csv(out / "gt_joints2d.csv", lf, lk)
    write_posture_csv(out / "gt_posture.csv", _table(lf, lab.fps, ["gt"] * len(lf), lp))
    frames, labelled, post, kps = fill_between(lab)
    write_joints_csv(out / "filled_joints2d.csv", frames, kps)
    write_posture_csv(out / "filled_posture.csv",
                      _table(frames, lab.fps, ["gt" if x else "init" for x in labelled], post))
    try:
        who = getpass.getuser()
    except (KeyError, OSError):
        who = "unknown"
    meta = {"kind": KIND, "video": lab.video, "video_frames": lab.n_frames,
            "fps": lab.fps, "size": list(lab.size), "direction": lab.direction,
            "frames": [int(f) for f in lab.frames], "every": int(np.median(np.diff(lf))) if len(lf) > 1 else 1,
            "touched": {str(f): sorted(v) for f, v in sorted(lab.touched.items()) if v},
            "corrections": lab.corrections, "frames_corrected": sum(1 for v in lab.touched.values() if v),
            "prefill": lab.prefill, "labeller": who, "created": lab.created,
            "saved": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "filled": ("the track held to the labels between labelled frames, angle-space "
                       "interpolation where the track has no frames (filled_*.csv)")}
    write_text(out / "meta.json", json.dumps(meta, indent=1))
    return meta


def is_labelling(folder: str | Path) -> bool:
    p = Path(folder) / "meta.json"
    if not p.is_file():
        return False
    try:
        return json.loads(p.read_text()).get("kind") == KIND
    except (ValueError, AttributeError):
        return False


def load_labelling(out: str | Path, info=None) -> Labelling:
    """Reopen a labelling folder; with ``info`` (the video's), check that it is the same
    video (frame count and size) -- a folder of another video is refused, not mixed."""
    out = Path(out)
    meta_p = out / "meta.json"
    try:
        meta = json.loads(meta_p.read_text())
    except (OSError, ValueError):
        raise MocapError(f"{out}: not a labelling folder (no readable meta.json)") from None
    if not isinstance(meta, dict) or meta.get("kind") != KIND:
        raise MocapError(f"{out}: not a labelling folder (meta.json is not mocap-bench labels')")
    try:
        frames, kps = read_joints_csv(out / "gt_joints2d.csv")
        lab = Labelling(str(meta["video"]), float(meta["fps"]), tuple(int(v) for v in meta["size"]),
                        int(meta["video_frames"]), int(meta["direction"]),
                        [int(f) for f in meta["frames"]], {}, {}, str(meta.get("prefill", "")),
                        str(meta.get("created", "")))
        touched = {int(f): set(v) for f, v in meta.get("touched", {}).items()}
    except (KeyError, TypeError, ValueError) as e:
        raise MocapError(f"{out}: meta.json is incomplete ({e})") from None
    if sorted(frames.tolist()) != lab.frames:
        raise MocapError(f"{out}: gt_joints2d.csv does not hold the frames meta.json lists")
    if not np.all(np.isfinite(kps)):
        raise MocapError(f"{out}: gt_joints2d.csv has empty keypoints")
    lab.kps = {int(f): k.copy() for f, k in zip(frames, kps)}
    lab.touched = touched
    if info is not None and (int(info.frames) != lab.n_frames
                             or (int(info.width), int(info.height)) != tuple(lab.size)):
        raise MocapError(f"{out}: labels of another video ({lab.n_frames} frames of "
                         f"{lab.size[0]}x{lab.size[1]}; this one has {info.frames} of "
                         f"{info.width}x{info.height})")
    return lab


def open_labelling(video: str | Path, out: str | Path, track: str | Path | None = None,
                   every: int = 5, first: int | None = None, last: int | None = None,
                   progress: bool = True) -> tuple[Labelling, bool]:
    """The labelling of ``out`` (resumed when it is one, checked against ``video``), or a
    new one pre-filled from ``track`` (a track folder; a fresh track into ``out/track``
    when None), saved at once so that reopening resumes.  Returns it and whether it was
    resumed.  A non-empty ``out`` that is not a labelling folder is refused (nothing of
    the user's is overwritten)."""
    from .video import open_video

    cap, info = open_video(video)
    cap.release()
    out = Path(out)
    if out.is_dir() and is_labelling(out):
        lab = load_labelling(out, info)
        lab.video = str(video)   # where the video is now (the folder may have moved)
        return lab, True
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise MocapError(f"{out}: exists and is not a labelling folder (choose a new --out)")
    if track is None:
        from .tracking.run import track_video

        track = out / "track"
        track_video(video, track, progress=progress)
    track = Path(track)
    try:
        summ = json.loads((track / "summary.json").read_text())
        direction = int(summ["direction"])
    except (OSError, ValueError, KeyError, TypeError):
        raise MocapError(f"{track}: not a track folder (no summary.json with a direction)") from None
    tf, tk = read_joints_csv(track / "joints2d.csv")
    ok = np.all(np.isfinite(tk.reshape(len(tk), -1)), axis=1)
    if not ok.any():
        raise MocapError(f"{track}: the track has no frame with all keypoints to start from")
    lo = int(tf[ok][0]) if first is None else int(first)
    hi = int(tf[ok][-1]) if last is None else int(last)
    if not (0 <= lo and hi < max(info.frames, hi + 1)):
        raise MocapError(f"--first/--last {lo}..{hi} outside the video's {info.frames} frames")
    lab = new_labelling(video, info, plan_frames(lo, hi, every), tf, tk, direction, str(track))
    save_labelling(lab, out)
    return lab, False
