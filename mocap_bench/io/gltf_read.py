"""Read an exported walk back from its .glb alone: the node hierarchy, the meshes and the
animation's samplers evaluated at one keyframe (for checks and side views, independent
of the avatar code that wrote it)."""

from __future__ import annotations

import numpy as np


def accessor(gl, blob: bytes, i: int) -> np.ndarray:
    a = gl.accessors[i]
    v = gl.bufferViews[a.bufferView]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a.type]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[a.componentType]
    start = (v.byteOffset or 0) + (a.byteOffset or 0)
    return np.frombuffer(blob, dtype, a.count * comps, start).reshape(a.count, comps)


def quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def world_triangles(gl, blob: bytes, frame: int) -> list[tuple[np.ndarray, np.ndarray, int, str]]:
    """(vertices (V, 3) in world metres, faces (F, 3), material, mesh name) of every mesh
    at a keyframe."""
    trs = {i: (np.array(n.translation or [0, 0, 0], float), np.array(n.rotation or [0, 0, 0, 1], float))
           for i, n in enumerate(gl.nodes)}
    for ch in gl.animations[0].channels:
        s = gl.animations[0].samplers[ch.sampler]
        val = accessor(gl, blob, s.output)[frame]
        t, q = trs[ch.target.node]
        trs[ch.target.node] = (val.astype(float), q) if ch.target.path == "translation" else (t, val.astype(float))
    out = []

    def walk(i: int, M: np.ndarray) -> None:
        t, q = trs[i]
        L = np.eye(4)
        L[:3, :3], L[:3, 3] = quat_matrix(q), t
        W = M @ L
        n = gl.nodes[i]
        if n.mesh is not None:
            for p in gl.meshes[n.mesh].primitives:
                v = accessor(gl, blob, p.attributes.POSITION)
                f = accessor(gl, blob, p.indices).reshape(-1, 3)
                out.append(((W[:3, :3] @ v.T).T + W[:3, 3], f, p.material, gl.meshes[n.mesh].name))
        for c in n.children or []:
            walk(c, W)

    for r in gl.scenes[gl.scene].nodes:
        walk(r, np.eye(4))
    return out
