#!/usr/bin/env python
"""Side views of an exported walk, read back from the .glb file alone.

    python scripts/glb_side_view.py WALK.glb --frames 90 100 110 --out sheet.png

Parses the glTF binary with pygltflib (not our avatar code): the node hierarchy, the
meshes and the animation's samplers, evaluated at the given frames (keyframe times in
order), and draws every triangle orthographically from the side (z forward to the
right, y up) with the ground line y = 0, so that one can see whether the feet stand on
the ground in stance.  Prints each frame's lowest vertex height (metres).
"""

from __future__ import annotations

import argparse
import sys

import cv2
import numpy as np

sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[1]))
from mocap_bench.io.gltf_read import world_triangles  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("glb")
    ap.add_argument("--frames", type=int, nargs="+", default=[0])
    ap.add_argument("--out", default="glb_side.png")
    a = ap.parse_args()
    try:
        import pygltflib
    except ImportError:
        print("error: needs pygltflib", file=sys.stderr)
        return 2
    try:
        gl = pygltflib.GLTF2().load_binary(a.glb)
        blob = gl.binary_blob()
        if blob is None or not gl.animations or gl.scene is None:
            raise ValueError("no binary buffer, animation or scene")
    except (OSError, ValueError, KeyError, IndexError, __import__("struct").error) as e:
        print(f"error: {a.glb}: not a walk exported by mocap-bench ({e})", file=sys.stderr)
        return 2
    n = gl.accessors[gl.animations[0].samplers[0].input].count
    bad = [f for f in a.frames if not 0 <= f < n]
    if bad:
        print(f"error: {a.glb}: frames {bad} outside the walk's 0..{n - 1}", file=sys.stderr)
        return 2
    colours = {0: (230, 110, 40), 1: (50, 60, 220), 2: (190, 190, 190)}   # l, r, c (BGR)
    tiles = []
    for fr in a.frames:
        tris = world_triangles(gl, blob, fr)
        allv = np.concatenate([t[0] for t in tris])
        zc = float(np.median(allv[:, 2]))
        px = 300.0                                   # pixels per metre
        img = np.full((700, 500, 3), 255, np.uint8)
        to_img = lambda v: np.c_[250 + (v[:, 2] - zc) * px, 640 - v[:, 1] * px]  # noqa: E731
        cv2.line(img, (0, 640), (499, 640), (0, 0, 0), 1)
        # far side first: the left side is +x, seen from -x ... draw by x, farthest first
        order = sorted(range(len(tris)), key=lambda k: -tris[k][0][:, 0].mean())
        for k in order:
            v, f, mat, _ = tris[k]
            p = to_img(v)
            for tri in f:
                cv2.fillPoly(img, [np.round(p[tri] * 4).astype(np.int32)], colours.get(mat, (0, 0, 0)),
                             lineType=cv2.LINE_AA, shift=2)
        low = float(allv[:, 1].min())
        cv2.putText(img, f"frame {fr}: lowest point {100 * low:+.1f} cm", (10, 25),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
        print(f"frame {fr}: lowest vertex {low:+.4f} m")
        tiles.append(img)
    cv2.imwrite(a.out, np.hstack(tiles))
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
