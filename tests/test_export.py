import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from bvh import Bvh

from mocap_bench.io.export import export
from mocap_bench.io.tables import read_posture_csv
from mocap_bench.motion.bvh import read_bvh

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def exported(tmp_path_factory, assets):
    """posture.csv written from a DeepMimic walk (arms and legs, no video: fast enough
    for the mutation runs), three frames lost in the middle, then exported.  Per test,
    not per module: mutmut forks each mutant's run from a process that has already set up
    module fixtures, so an export made once would never run the mutated code."""
    from mocap_bench.io.tables import PostureTable, velocities, write_posture_csv
    from mocap_bench.motion.io import load_motion

    d = tmp_path_factory.mktemp("export")
    m = load_motion(assets / "deepmimic/humanoid3d_walk.txt")
    fps = 25.0
    src = np.arange(0.0, len(m.angles) - 1, m.fps / fps)
    angles = np.stack([np.interp(src, np.arange(len(m.angles)), m.angles[:, j])
                       for j in range(10)], 1)
    n = len(angles)
    status = ["tracking"] * n
    angles[n // 2:n // 2 + 3] = np.nan
    for k in range(n // 2, n // 2 + 3):
        status[k] = "lost"
    xy = np.stack([100.0 + 3.0 * np.arange(n), np.full(n, 200.0)], 1)
    xy[np.isnan(angles[:, 0])] = np.nan
    (d / "track").mkdir()
    write_posture_csv(d / "track" / "posture.csv",
                      PostureTable(np.arange(n), np.arange(n) / fps, status, xy,
                                   np.full(n, np.nan), angles, velocities(angles, fps)))
    # in this process, so that the mutation runs see the export code run (the CLI is
    # tested by test_export_bad_input)
    export(d / "track" / "posture.csv", d / "walk.glb", d / "walk.bvh")
    return d


def test_bvh_loads_in_a_standard_reader_and_round_trips(exported):
    text = (exported / "walk.bvh").read_text()
    b = Bvh(text)                                   # the 'bvh' package from PyPI
    t = read_posture_csv(exported / "track" / "posture.csv")
    assert b.nframes == len(t.frame) and abs(b.frame_time - 1 / t.fps) < 1e-6
    names = b.get_joints_names()
    for j in ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightArm", "RightForeArm"):
        assert j in names
    # angles recomputed from the file's forward kinematics match posture.csv
    back = read_bvh(exported / "walk.bvh").angles
    ok = np.isfinite(t.angles).all(axis=1)
    assert np.abs(back[ok] - t.angles[ok]).max() < 0.5


def test_glb_structure(exported):
    g = pygltflib.GLTF2().load(str(exported / "walk.glb"))
    names = {n.name for n in g.nodes}
    assert {"pelvis", "trunk", "head", "l_thigh", "r_shank", "l_foot", "r_forearm"} <= names
    anim = g.animations[0]
    paths = sorted(c.target.path for c in anim.channels)
    assert paths.count("rotation") == 10 and paths.count("translation") == 1
    n = len(read_posture_csv(exported / "track" / "posture.csv").frame)
    assert g.accessors[anim.samplers[0].input].count == n
    for a in g.accessors:
        assert a.min is not None and a.max is not None


def _validator():
    node = shutil.which("node")
    path = os.environ.get("GLTF_VALIDATOR_NODE_PATH", str(ROOT / ".ci" / "node_modules"))
    if node is None or not (Path(path) / "gltf-validator").is_dir():
        pytest.skip("Khronos gltf-validator not installed (.ci/run installs it with npm)")
    return node, path


def test_khronos_validator_reports_no_error(exported):
    node, path = _validator()
    r = subprocess.run([node, str(ROOT / "scripts" / "validate_gltf.js"), str(exported / "walk.glb")],
                       capture_output=True, text=True, env=dict(os.environ, NODE_PATH=path), timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "errors=0" in r.stdout


def test_export_bad_input(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "export", str(tmp_path / "nope.csv"),
                        "--glb", str(tmp_path / "x.glb")], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.glb").exists()


def test_exported_feet_stand_on_the_ground(exported):
    """Read back from the .glb alone, the avatar's lowest point is on the ground (y = 0)
    in every frame: the stance foot neither sinks into the floor nor floats above it
    (the pelvis height comes from the legs, the foot is a heel-to-toe shoe), and the
    lowest point is a foot."""
    from mocap_bench.io.gltf_read import world_triangles

    g = pygltflib.GLTF2().load_binary(str(exported / "walk.glb"))
    blob = g.binary_blob()
    n = len(read_posture_csv(exported / "track" / "posture.csv").frame)
    for frame in range(0, n, 3):
        tris = world_triangles(g, blob, frame)
        low = [float(t[0][:, 1].min()) for t in tris]
        assert abs(min(low)) < 0.002, (frame, min(low))
        assert tris[int(np.argmin(low))][3].endswith("_foot")


def _axis_angle(v: np.ndarray) -> float:
    """A leg cone's sagittal angle from the vertical (deg, forward +), from its own
    vertices: the principal axis in the y-z plane, pointing down (as thighs and shanks
    do in walking)."""
    yz = v[:, 1:] - v[:, 1:].mean(0)
    d = np.linalg.svd(yz, full_matrices=False)[2][0]
    if d[0] > 0:
        d = -d
    return float(np.degrees(np.arctan2(d[1], -d[0])))  # z forward, y up


def test_glb_forward_kinematics_give_the_angles_back(exported):
    """The .glb's own node hierarchy, posed per keyframe, against posture.csv: each
    thigh's angle from the vertical is that side's hip, thigh minus shank its knee, and
    the left limbs are on the walker's left (+x: she faces +z, y up)."""
    from mocap_bench.io.gltf_read import world_triangles

    g = pygltflib.GLTF2().load_binary(str(exported / "walk.glb"))
    blob = g.binary_blob()
    t = read_posture_csv(exported / "track" / "posture.csv")
    from mocap_bench.pose import ANGLE_IDX

    checked = 0
    for k in range(0, len(t.frame), 4):
        if not np.isfinite(t.angles[k]).all():
            continue
        mesh = {name: v for v, _, _, name in world_triangles(g, blob, k)}
        for s in "lr":
            x_mean = np.mean([mesh[f"{s}_{p}"][:, 0].mean() for p in ("thigh", "shank", "foot",
                                                                     "upper_arm", "forearm")])
            assert (x_mean > 0) == (s == "l")
            thigh = _axis_angle(mesh[f"{s}_thigh"])
            shank = _axis_angle(mesh[f"{s}_shank"])
            assert abs(thigh - t.angles[k, ANGLE_IDX[f"{s}_hip"]]) < 2.0, (k, s, thigh)
            assert abs((thigh - shank) - t.angles[k, ANGLE_IDX[f"{s}_knee"]]) < 2.0, (k, s)
        checked += 1
    assert checked >= 5


def test_export_writes_what_it_is_asked_and_the_bvh_root_on_the_avatar_axes(exported, tmp_path):
    """glb only, bvh only, neither (one clear error); the returned counts; the BVH root
    channels in centimetres: X lateral, Y up, Z forward (the avatar's axes; the writer
    takes them as (forward, up, lateral))."""
    from mocap_bench.avatar import motion_from_posture
    from mocap_bench.errors import MocapError

    src = exported / "track" / "posture.csv"
    m = motion_from_posture(src)
    t = read_posture_csv(src)
    r = export(src, glb=tmp_path / "a.glb")
    assert (tmp_path / "a.glb").is_file() and not list(tmp_path.glob("*.bvh"))
    assert r == {"frames": len(t.frame), "fps": t.fps, "known": int(np.isfinite(t.angles).all(1).sum())}
    assert r["known"] == len(t.frame) - 3
    export(src, bvh=tmp_path / "b.bvh")
    assert (tmp_path / "b.bvh").is_file() and not (tmp_path / "b.glb").exists()
    with pytest.raises(MocapError, match="nothing to export"):
        export(src)
    b = Bvh((tmp_path / "b.bvh").read_text())
    for k in (0, len(t.frame) // 3, len(t.frame) - 1):
        got = [b.frame_joint_channel(k, "Hips", c) for c in ("Xposition", "Yposition", "Zposition")]
        want = 100.0 * m.root[k]
        assert np.allclose(got, want, atol=0.01), (k, got, want)
    assert np.ptp([b.frame_joint_channel(k, "Hips", "Zposition") for k in range(b.nframes)]) > 50


def test_glb_buffers_materials_meshes_and_keyframes_hold_the_motion(exported):
    """The .glb read back with pygltflib and a reader of our own (gltf_read): every
    accessor's min/max is its data's and its view 4-byte aligned inside the buffer; the
    left limbs blue, the right red, the trunk grey; each cone mesh as long as its segment
    and as wide as its radii, the head a sphere; the node tree and offsets the avatar's;
    the keyframe times the motion's, the pelvis translation its root, every joint's
    rotation a turn about x by its signed angle (quat_x, checked against the formula)."""
    from mocap_bench.avatar import avatar_segments, joint_rotation_deg, motion_from_posture
    from mocap_bench.io.gltf import COLOURS, cone_mesh, quat_x
    from mocap_bench.io.gltf_read import accessor, quat_matrix, world_triangles

    m = motion_from_posture(exported / "track" / "posture.csv")
    g = pygltflib.GLTF2().load(str(exported / "walk.glb"))
    blob = g.binary_blob()
    assert g.asset.version == "2.0" and g.buffers[0].byteLength == len(blob)
    for i, a in enumerate(g.accessors):
        v = g.bufferViews[a.bufferView]
        assert v.byteOffset % 4 == 0 and v.byteOffset + v.byteLength <= len(blob)
        data = accessor(g, blob, i)
        assert a.count == len(data)
        assert np.allclose(a.min, data.min(0)) and np.allclose(a.max, data.max(0))
    mats = [tuple(mt.pbrMetallicRoughness.baseColorFactor) for mt in g.materials]
    assert mats == [COLOURS["l"], COLOURS["r"], COLOURS["c"]]
    assert COLOURS["l"][2] > COLOURS["l"][0] and COLOURS["r"][0] > COLOURS["r"][2]  # blue, red
    segs = avatar_segments(m.shape)
    names = [n.name for n in g.nodes]
    assert names == [s.name for s in segs] and g.scenes[g.scene].nodes == [names.index("pelvis")]
    side_mat = {"l": 0, "r": 1, "c": 2}
    for i, s in enumerate(segs):
        n = g.nodes[i]
        assert np.allclose(n.translation, s.offset)
        kids = [segs[c].name for c in (n.children or [])]
        assert kids == [t.name for t in segs if t.parent == s.name]
        if s.name == "pelvis":
            assert n.mesh is None
            continue
        prim = g.meshes[n.mesh].primitives[0]
        assert prim.material == side_mat[s.side]
        v = accessor(g, blob, prim.attributes.POSITION).astype(float) - np.array(s.start)
        if s.name == "head":
            assert np.allclose(np.linalg.norm(v, axis=1), s.r0, rtol=0.02)
            continue
        ax = np.array(s.axis, float) / np.linalg.norm(s.axis)
        along = v @ ax
        radial = np.linalg.norm(v - along[:, None] * ax, axis=1)
        assert abs(along.min()) < 1e-5 and abs(along.max() - s.length) < 1e-5
        assert abs(radial[np.abs(along) < 1e-6].max() - s.r0) < 1e-5
        assert abs(radial[np.abs(along - s.length) < 1e-6].max() - s.r1) < 1e-5
    anim = g.animations[0]
    assert anim.name == "walk"
    t = accessor(g, blob, anim.samplers[0].input)[:, 0]
    assert np.allclose(t, m.times)
    by_node = {(c.target.node, c.target.path): anim.samplers[c.sampler] for c in anim.channels}
    assert np.allclose(accessor(g, blob, by_node[(names.index("pelvis"), "translation")].output), m.root, atol=1e-6)
    driven = [s for s in segs if s.angle is not None]
    assert len(anim.channels) == 1 + len(driven) == 11
    k = len(t) // 3
    for s in driven:
        q = accessor(g, blob, by_node[(names.index(s.name), "rotation")].output)
        assert np.allclose(q, quat_x(joint_rotation_deg(m, s)), atol=1e-6)
        a = np.radians(joint_rotation_deg(m, s)[k])
        Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        assert np.allclose(quat_matrix(q[k].astype(float)), Rx, atol=1e-5)
    # the reader's world meshes: the thighs hang from the pelvis, ±hip width at keyframe k
    tri = {name: v for v, f, mat, name in world_triangles(g, blob, k)}
    assert set(tri) == {s.name for s in segs if s.name != "pelvis"}
    assert tri["l_thigh"][:, 0].mean() > 0 > tri["r_thigh"][:, 0].mean()
    v, f = cone_mesh(0.5, 0.1, 0.05, axis=(0.0, 0.0, 2.0), sections=8)
    assert v.dtype == np.float32 and f.dtype == np.uint32 and f.ndim == 1 and len(f) % 3 == 0
    assert np.allclose([v[:, 2].min(), v[:, 2].max()], [0.0, 0.5], atol=1e-6)
    assert len(np.unique(np.round(v[np.abs(v[:, 2]) < 1e-6, :2], 6), axis=0)) >= 8
