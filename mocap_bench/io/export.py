"""``mocap-bench export``: posture.csv to an animated glTF binary and/or a BVH file."""

from __future__ import annotations

from pathlib import Path

from ..avatar import motion_from_posture
from ..errors import MocapError
from .bvh import write_bvh
from .gltf import write_glb


def export(posture: str | Path, glb: str | Path | None = None, bvh: str | Path | None = None) -> dict:
    if not glb and not bvh:
        raise MocapError("nothing to export: give --glb and/or --bvh")
    m = motion_from_posture(posture)
    if glb:
        write_glb(glb, m)
    if bvh:
        # BVH root as (forward, up, lateral) metres, the writer's convention
        root = m.root[:, [2, 1, 0]]
        write_bvh(bvh, m.angles, root, m.fps, m.shape)
    return {"frames": len(m.times), "fps": m.fps, "known": int(m.known.sum())}
