"""Animated glTF 2.0 binary (.glb) of the cone avatar, via pygltflib.

A node per segment in the avatar's hierarchy (:mod:`mocap_bench.avatar`), each carrying a
truncated-cone mesh (trimesh) and, for the joints, a rotation channel with one keyframe
per video frame; the pelvis node carries a translation channel.  Left side blue, right
side red.  Every accessor has its min/max (the validator wants them for positions and
animation inputs).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..avatar import AvatarMotion, avatar_segments, joint_rotation_deg
from .atomic import atomic_path

COLOURS = {"l": (0.2, 0.45, 0.95, 1.0), "r": (0.9, 0.25, 0.2, 1.0), "c": (0.75, 0.75, 0.75, 1.0)}


def cone_mesh(length: float, r0: float, r1: float, axis=(0.0, -1.0, 0.0), sections: int = 16):
    """Vertices (V, 3) float32 and triangle indices (F*3,) uint32 of a truncated cone from
    the origin along ``axis`` (a sphere when ``length`` is 0)."""
    import trimesh

    if length <= 0:
        m = trimesh.creation.icosphere(subdivisions=2, radius=r0)
    else:
        m = trimesh.creation.revolve([[0, 0], [r0, 0], [r1, length], [0, length]], sections=sections)
        a = np.asarray(axis, float)
        a /= np.linalg.norm(a)
        R = trimesh.geometry.align_vectors([0, 0, 1], a)
        m.apply_transform(R)
    return m.vertices.astype(np.float32), m.faces.astype(np.uint32).ravel()


def quat_x(deg: np.ndarray) -> np.ndarray:
    """(N, 4) xyzw quaternions of rotations about x."""
    h = np.radians(deg) / 2
    return np.stack([np.sin(h), np.zeros_like(h), np.zeros_like(h), np.cos(h)], 1).astype(np.float32)


def write_glb(path: str | Path, m: AvatarMotion) -> None:
    import pygltflib as g

    blob = bytearray()
    views, accessors = [], []

    def add(arr: np.ndarray, kind: str, comp: int, target: int | None = None) -> int:
        data = np.ascontiguousarray(arr).tobytes()
        while len(blob) % 4:
            blob.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data), target=target))
        blob.extend(data)
        flat = arr.reshape(len(arr), -1)
        accessors.append(g.Accessor(bufferView=len(views) - 1, componentType=comp, count=len(arr),
                                    type=kind, min=flat.min(axis=0).tolist(), max=flat.max(axis=0).tolist()))
        return len(accessors) - 1

    segs = avatar_segments(m.shape)
    names = [s.name for s in segs]
    materials = {k: g.Material(name=f"side_{k}", pbrMetallicRoughness=g.PbrMetallicRoughness(
        baseColorFactor=list(c), metallicFactor=0.0, roughnessFactor=0.8)) for k, c in COLOURS.items()}
    mat_index = {k: i for i, k in enumerate(materials)}
    meshes, nodes = [], []
    for s in segs:
        node = g.Node(name=s.name, translation=list(map(float, s.offset)))
        if s.length > 0 or s.name == "head":
            v, f = cone_mesh(s.length, s.r0, s.r1, s.axis)  # the head: a sphere on its node
            v = v + np.asarray(s.start, v.dtype)
            pa = add(v, g.VEC3, g.FLOAT, g.ARRAY_BUFFER)
            ia = add(f[:, None], g.SCALAR, g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
            meshes.append(g.Mesh(name=s.name, primitives=[g.Primitive(
                attributes=g.Attributes(POSITION=pa), indices=ia, material=mat_index[s.side])]))
            node.mesh = len(meshes) - 1
        nodes.append(node)
    for i, s in enumerate(segs):
        if s.parent is not None:
            p = names.index(s.parent)
            nodes[p].children = (nodes[p].children or []) + [i]
    t_acc = add(m.times.astype(np.float32)[:, None], g.SCALAR, g.FLOAT)
    samplers, channels = [], []
    root_i = names.index("pelvis")
    samplers.append(g.AnimationSampler(input=t_acc, output=add(m.root.astype(np.float32), g.VEC3, g.FLOAT)))
    channels.append(g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=root_i, path="translation")))
    for i, s in enumerate(segs):
        if s.angle is None:
            continue
        q = quat_x(joint_rotation_deg(m, s))
        samplers.append(g.AnimationSampler(input=t_acc, output=add(q, g.VEC4, g.FLOAT)))
        channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                           target=g.AnimationChannelTarget(node=i, path="rotation")))
    gl = g.GLTF2(asset=g.Asset(generator="mocap-bench", version="2.0"), scene=0,
                 scenes=[g.Scene(nodes=[root_i])], nodes=nodes, meshes=meshes,
                 materials=list(materials.values()), accessors=accessors, bufferViews=views,
                 buffers=[g.Buffer(byteLength=len(blob))],
                 animations=[g.Animation(name="walk", samplers=samplers, channels=channels)])
    gl.set_binary_blob(bytes(blob))
    with atomic_path(path, suffix=".glb") as tmp:
        gl.save_binary(str(tmp))
