#!/usr/bin/env python
"""The real clip as other cameras would give it, each against the same reference.

    python scripts/real_variants.py [--out DIR] [--only copy mirror gray half quarter fps15 dim
        noise noise16 noise24 blur tilt] [--set KEY=VALUE ...]

A tracker judged on real clips it has never seen should not hang on this clip's
direction, colour, size, frame rate or exposure.  Each variant of
``assets/sports2d_demo.mp4`` is written with OpenCV (``mp4v``), tracked with the
defaults, and checked by ``scripts/real_video_check.py`` against the MediaPipe
reference transformed the same way (mirrored: x flipped and the sides' labels swapped,
since her left leg becomes the mirror walker's right; half or quarter size: coordinates
scaled; tilted 3 degrees: rotated about the frame's centre; 15 fps: every other frame,
the frame numbers halved).  ``copy`` is the clip re-encoded unchanged, the yardstick for
the others (re-encoding alone moves pixels).  One block of real_video_check output per
variant, headed by its name.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "assets/sports2d_demo.mp4"
REF = ROOT / "docs/reference/sports2d_mediapipe_joints2d.csv"
VARIANTS = ("copy", "mirror", "gray", "half", "quarter", "fps15", "dim", "noise", "noise16",
            "noise24", "blur", "tilt")
TILT_DEG = 3.0
SCALE = {"half": 2, "quarter": 4}   # the smaller copies' size divisor


def frame_fn(name: str):
    """The per-frame transform of one variant (BGR uint8 in, BGR uint8 out)."""
    rng = np.random.default_rng(7)
    if name == "mirror":
        return lambda f: cv2.flip(f, 1)
    if name == "gray":
        return lambda f: cv2.cvtColor(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    if name in SCALE:
        k = SCALE[name]
        return lambda f: cv2.resize(f, (f.shape[1] // k, f.shape[0] // k), interpolation=cv2.INTER_AREA)
    if name == "blur":  # out of focus
        return lambda f: cv2.GaussianBlur(f, (0, 0), 2.5)
    if name == "tilt":  # a camera not quite level
        return lambda f: cv2.warpAffine(f, tilt_matrix(f.shape[1], f.shape[0]), (f.shape[1], f.shape[0]),
                                        flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    if name == "dim":  # underexposed and flat: 45 % of the light, lifted blacks
        return lambda f: np.clip(f.astype(np.float32) * 0.45 + 12, 0, 255).astype(np.uint8)
    if name.startswith("noise"):  # sensor noise, sigma 8 (or 16, 24) grey levels, new every frame
        sd = float(name[5:] or 8)
        return lambda f: np.clip(f + rng.normal(0, sd, f.shape), 0, 255).astype(np.uint8)
    return lambda f: f


def tilt_matrix(w: int, h: int) -> np.ndarray:
    """The tilt variant's rotation about the frame centre (2x3, pixels)."""
    return cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), TILT_DEG, 1.0)


def write_variant(name: str, dst: Path) -> None:
    cap = cv2.VideoCapture(str(CLIP))
    fps = cap.get(cv2.CAP_PROP_FPS)
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    fn = frame_fn(name)
    k = SCALE.get(name, 1)
    size = (w // k, h // k)
    vw = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"mp4v"), fps / 2 if name == "fps15" else fps, size)
    i = 0
    while True:
        ok, f = cap.read()
        if not ok:
            break
        if name != "fps15" or i % 2 == 0:
            vw.write(fn(f))
        i += 1
    vw.release()
    cap.release()


def write_reference(name: str, dst: Path, width: int, height: int) -> None:
    """The reference keypoints as the variant's camera would see them."""
    with open(REF) as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    if name == "mirror":  # her left is the mirror walker's right
        sw = {"l_": "r_", "r_": "l_"}
        head = [sw.get(c[:2], c[:2]) + c[2:] if c[:2] in sw else c for c in head]
    cols = rows[0][1:]
    M = tilt_matrix(width, height)
    out = []
    for r in body:
        f = int(r[0])
        if name == "fps15":
            if f % 2:
                continue
            f //= 2
        v = np.array([float(x) if x != "" else np.nan for x in r[1:]])
        if name == "mirror":
            xs = [i for i, c in enumerate(cols) if c.endswith("_x")]
            v[xs] = width - 1 - v[xs]
        if name in SCALE:
            v = (v + 0.5) / SCALE[name] - 0.5
        if name == "tilt":  # columns come in (x, y) pairs
            xy = v.reshape(-1, 2)
            v = (xy @ M[:, :2].T + M[:, 2]).reshape(-1)
        vals = ["" if not np.isfinite(x) else f"{x:.2f}" for x in v]
        out.append([str(f)] + vals)
    with open(dst, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(head)
        wr.writerows(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="keep the variants and tracks here")
    ap.add_argument("--only", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="tracker settings to change (TrackerSettings fields)")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from mocap_bench.errors import MocapError
    from mocap_bench.tracking.run import track_video
    from mocap_bench.tracking.tracker import TrackerSettings

    try:
        settings = TrackerSettings().with_changes(a.set)
    except ValueError as e:
        ap.error(f"--set {e}")
    base = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="real_variants_"))
    base.mkdir(parents=True, exist_ok=True)
    cap = cv2.VideoCapture(str(CLIP))
    width, height = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    cap.release()
    for name in a.only:
        vid, ref, td = base / f"{name}.mp4", base / f"{name}_ref.csv", base / f"{name}_track"
        write_variant(name, vid)
        write_reference(name, ref, width, height)
        print(f"== {name}", flush=True)
        try:
            track_video(vid, td, settings=settings, progress=False)
        except MocapError as e:
            print(f"track failed: {e}")
            continue
        span = ["--first", "30", "--last", "92", "--split", "44", "63"] if name == "fps15" else []
        chk = subprocess.run([sys.executable, str(ROOT / "scripts/real_video_check.py"), str(td),
                              "--ref", str(ref)] + span, capture_output=True, text=True, cwd=ROOT)
        print(chk.stdout.rstrip() or chk.stderr.strip().splitlines()[-1], flush=True)
    print(f"variants and tracks in {base}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
