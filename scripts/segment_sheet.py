#!/usr/bin/env python
"""Overlay of the walker's segmentation on a video: silhouette, chosen blob box, edges.

    python scripts/segment_sheet.py [VIDEO] [--first 60] [--last 195] [--n 12] [--out F.png]

Streams the video through the frame pipeline (median background, blob following) and
draws, on evenly spaced frames, the whole foreground in yellow, the followed walker's
silhouette in green with its box, and her edge map in red.  Prints, per drawn frame,
the walker's box in video pixels.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mocap_bench.draw import contact_sheet  # noqa: E402
from mocap_bench.vision.pipeline import FramePipeline  # noqa: E402


def overlay(obs, width: int = 442) -> np.ndarray:
    s = obs.scale
    img = cv2.resize(obs.frame, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    if obs.mask is not None:
        img[obs.mask > 0] = (0.5 * img[obs.mask > 0] + [0, 110, 110]).astype(np.uint8)
    if obs.feats is not None:
        f = obs.feats
        x0, y0 = f.origin.astype(int)
        h, w = f.shape
        roi = img[y0:y0 + h, x0:x0 + w]
        roi[f.sil > 0] = (0.5 * roi[f.sil > 0] + [0, 120, 0]).astype(np.uint8)
        roi[f.edges > 0] = (0, 0, 255)
        b = obs.blob
        cv2.rectangle(img, (b.x0, b.y0), (b.x1, b.y1), (0, 255, 0), 1)
    k = width / img.shape[1]
    return cv2.resize(img, None, fx=k, fy=k, interpolation=cv2.INTER_AREA)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("video", nargs="?", default=str(ROOT / "assets/sports2d_demo.mp4"))
    ap.add_argument("--first", type=int, default=60)
    ap.add_argument("--last", type=int, default=195)
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--out", default="segmentation_sheet.png")
    a = ap.parse_args()
    fp = FramePipeline(a.video, keep_mask=True)
    pick = set(np.linspace(a.first, a.last, a.n).round().astype(int).tolist())
    tiles, labels = [], []
    for obs in fp.frames():
        if obs.index in pick:
            tiles.append(overlay(obs))
            labels.append(f"frame {obs.index}")
            box = obs.blob_video()
            print(f"frame {obs.index}: walker box "
                  + ("none" if box is None else " ".join(f"{v:.0f}" for v in box)))
    cv2.imwrite(a.out, contact_sheet(tiles, 4, labels))
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
