#!/usr/bin/env python
"""Contact sheet of a sequence folder or a video: evenly spaced frames in a grid.

    python scripts/contact_sheet.py DIR_OR_VIDEO [--out sheet.png] [--n 12] [--cols 4]
        [--skeleton gt|est|none] [--crop]

With a synthetic sequence folder, ``--skeleton gt`` draws gt_joints2d.csv over the
frames; with a track output folder beside a video (``--video``), ``--skeleton est``
draws joints2d.csv, and ``--skeleton model`` the tracked body model itself (its cones,
the feet as shoes on their soles) from posture.csv and summary.json, each limb faded by
its particle spread in posture_sd.csv (a limb the tracker is unsure of is drawn faint).  ``--crop`` cuts each tile to a box around the drawn skeleton (the
frame's middle when there is none), so that the body fills it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mocap_bench.draw import contact_sheet, draw_model, draw_skeleton, limb_confidence  # noqa: E402
from mocap_bench.errors import MocapError  # noqa: E402
from mocap_bench.io.tables import read_joints_csv  # noqa: E402
from mocap_bench.video import iter_frames, open_video  # noqa: E402


def _crop(img: np.ndarray, k: np.ndarray | None, aspect: float = 0.75) -> np.ndarray:
    """A (height x 0.75 height) box around keypoints ``k`` (17, 2) with a margin."""
    H, W = img.shape[:2]
    if k is None or not np.isfinite(k).all():
        c, h = np.array([W / 2, H / 2]), H / 2
    else:
        lo, hi = k.min(0), k.max(0)
        c, h = (lo + hi) / 2, 1.35 * max(hi[1] - lo[1], (hi[0] - lo[0]) / aspect, 8)
    h = min(h, H)
    w = min(aspect * h, W)
    x0 = int(np.clip(c[0] - w / 2, 0, W - w))
    y0 = int(np.clip(c[1] - h / 2, 0, H - h))
    return img[y0:y0 + int(h), x0:x0 + int(w)]


def _track_model(track: Path):
    """The tracked body, direction, postures and spreads of a track folder."""
    import json

    from mocap_bench.body import BodyShape
    from mocap_bench.io.tables import read_posture_csv, read_sd_csv
    from mocap_bench.pinhole import Lens

    try:
        summ = json.loads((track / "summary.json").read_text())
        shape = BodyShape.from_height(float(summ["body_height_px"]),
                                      width=float(summ.get("body_width_scale", 1.0)))
        shape = shape.leaning(float(summ.get("trunk_lean_deg") or 0.0))   # its trunk's lean
        direction = int(summ["direction"])
        lens = None
        if summ.get("side_depth"):   # her sides at their depths (pinhole.py)
            W, H = summ["video_size"]
            lens = Lens(float(summ["side_depth"]), (0.5 * W, 0.5 * H),
                        float(summ.get("settings", {}).get("depth_arms", 0.0)))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise MocapError(f"{track / 'summary.json'}: unreadable track summary ({e})") from None
    t = read_posture_csv(track / "posture.csv")
    post = {int(f): p for f, p in zip(t.frame, t.posture)}
    sd = {}
    if (track / "posture_sd.csv").is_file():
        f, s, _ = read_sd_csv(track / "posture_sd.csv")
        sd = {int(a): b for a, b in zip(f, s)}
    return shape, direction, post, sd, lens


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("--out", default=None)
    ap.add_argument("--video", default=None, help="video when SRC is a track output folder")
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--cols", type=int, default=4)
    ap.add_argument("--skeleton", choices=["gt", "est", "model", "none"], default="none")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--last", type=int, default=None)
    ap.add_argument("--width", type=int, default=384, help="tile width in pixels")
    ap.add_argument("--crop", action="store_true", help="tiles cut around the skeleton")
    a = ap.parse_args(argv)
    try:
        src = Path(a.src)
        video = Path(a.video) if a.video else (src / "video.mp4" if src.is_dir() else src)
        _, info = open_video(video)
        last = a.last if a.last is not None else max(info.frames - 1, a.first)
        pick = np.unique(np.linspace(a.first, last, a.n).round().astype(int))
        kps = None
        if a.skeleton != "none":
            f = src / ("gt_joints2d.csv" if a.skeleton == "gt" else "joints2d.csv")
            frames, k = read_joints_csv(f)
            kps = dict(zip(frames.tolist(), k))
        model = _track_model(src) if a.skeleton == "model" else None
        tiles, labels = [], []
        want = set(pick.tolist())
        for i, img in iter_frames(video, int(pick[0]), int(pick[-1]) + 1):
            if i not in want:
                continue
            k = kps.get(i) if kps is not None else None
            if model is not None:
                shape, direction, post, sd, lens = model
                if i in post and np.isfinite(post[i]).all():
                    draw_model(img, post[i], shape, direction,
                               limb_confidence(sd.get(i, np.full(10, np.nan))),
                               thickness=max(1, info.height // 300), lens=lens)
            elif k is not None and np.isfinite(k).all():
                draw_skeleton(img, k, thickness=max(1, info.height // 250))
            if a.crop:  # every tile the same size, whatever the box's rounding
                tiles.append(cv2.resize(_crop(img, k), (a.width, int(round(a.width / 0.75))),
                                        interpolation=cv2.INTER_AREA))
            else:
                s = a.width / img.shape[1]
                tiles.append(cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_AREA))
            labels.append(f"frame {i}")
        out = Path(a.out) if a.out else (src if src.is_dir() else src.parent) / "contact_sheet.png"
        cv2.imwrite(str(out), contact_sheet(tiles, a.cols, labels))
        print(out)
        return 0
    except MocapError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
