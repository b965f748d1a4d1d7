import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from mocap_bench.io.tables import JOINTS_HEADER, POSTURE_HEADER, read_joints_csv, read_posture_csv
from mocap_bench.pose import KEYPOINT_NAMES
from mocap_bench.video import iter_frames

FILES = ("video.mp4", "background.png", "gt_posture.csv", "gt_joints2d.csv", "meta.json")


@pytest.mark.parametrize("which", ["synth_right", "synth_left"])
def test_folder_has_the_contract_files(request, which):
    d = request.getfixturevalue(which)
    for f in FILES:
        assert (d / f).is_file(), f
    assert (d / "gt_posture.csv").read_text().splitlines()[0] == ",".join(POSTURE_HEADER)
    assert (d / "gt_joints2d.csv").read_text().splitlines()[0] == ",".join(JOINTS_HEADER)
    meta = json.loads((d / "meta.json").read_text())
    for k in ("fps", "size", "direction", "body_height_px", "source_motion"):
        assert k in meta
    post = read_posture_csv(d / "gt_posture.csv")
    assert set(post.status) == {"gt"} and len(post.frame) == meta["frames"]
    n_video = sum(1 for _ in iter_frames(d / "video.mp4"))
    assert n_video == meta["frames"] >= 40
    assert np.nanmin(post.phase) >= 0 and np.nanmax(post.phase) < 100
    assert not np.isnan(post.angles).any()
    x = post.xy[:, 0]
    assert np.sign(x[-1] - x[0]) == meta["direction"]


def _foreground(frame, bg):
    diff = np.abs(cv2.GaussianBlur(frame, (5, 5), 0).astype(int)
                  - cv2.GaussianBlur(bg, (5, 5), 0).astype(int)).max(axis=2)
    return diff > 25


@pytest.mark.parametrize("which", ["synth_right", "synth_left"])
def test_gt_keypoints_lie_on_the_drawn_body(request, which):
    d = request.getfixturevalue(which)
    meta = json.loads((d / "meta.json").read_text())
    bg = cv2.imread(str(d / "background.png"))
    frames, kps = read_joints_csv(d / "gt_joints2d.csv")
    occ = meta["occluder_frames"]
    occluded = set(range(occ[0] - 10, occ[-1] + 11)) if occ else set()  # the panel nearby
    on, off, total = np.zeros(len(KEYPOINT_NAMES)), 0, 0
    n = 0
    for i, img in iter_frames(d / "video.mp4"):
        if i in occluded or i % 3:
            continue
        fg = _foreground(img, bg)
        n += 1
        for j, (x, y) in enumerate(kps[i]):
            xi, yi = int(round(x)), int(round(y))
            on[j] += fg[yi - 1:yi + 2, xi - 1:xi + 2].mean() > 0.5
        # control: points half a body height in front of the head are background
        h = meta["body_height_px"]
        cx = int(kps[i, 0, 0] + meta["direction"] * 0.5 * h)
        cy = int(kps[i, 0, 1])
        if 0 <= cx < fg.shape[1]:
            off += fg[cy - 1:cy + 2, cx - 1:cx + 2].mean() > 0.5
            total += 1
    frac = on / n
    # 0.8: the far limbs are drawn darker, and where the far sleeve nearly matches the
    # wall (seed 3: 3 of 20 sampled frames, 9-14 grey levels) a fixed diff threshold
    # misses them even with the keypoint on the drawn arm
    assert frac.min() >= 0.8, dict(zip(KEYPOINT_NAMES, frac.round(2)))
    assert off <= 0.1 * max(total, 1)


def test_occluder_frames_are_recorded(synth_left):
    meta = json.loads((synth_left / "meta.json").read_text())
    occ = meta["occluder_frames"]
    assert 3 <= len(occ) <= 15 and occ == list(range(occ[0], occ[-1] + 1))


def test_a_pole_stands_still_in_the_scene_and_changes_nothing_else(tmp_path, assets):
    """``pole``: a static occluder in front of her path -- in every frame at the same
    place, in background.png too (it is part of the scene), hiding her for a stretch of
    the walk; the walk itself (truth, the rest of the image) is the one without it."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    src = assets / "deepmimic/0walk_forward.txt"
    a = synthesize(src, tmp_path / "a", SynthSettings(seed=221))
    b = synthesize(src, tmp_path / "b", SynthSettings(seed=221, pole=True))
    assert a["occluder_frames"] == [] and 3 <= len(b["occluder_frames"]) < b["frames"]
    occ = b["occluder_frames"]
    assert occ == list(range(occ[0], occ[-1] + 1))          # she passes behind it once
    assert (tmp_path / "a/gt_posture.csv").read_text() == (tmp_path / "b/gt_posture.csv").read_text()
    fa = [f.astype(int) for _, f in iter_frames(tmp_path / "a/video.mp4")]
    fb = [f.astype(int) for _, f in iter_frames(tmp_path / "b/video.mp4")]
    diff = [np.abs(x - y).max(axis=2) > 40 for x, y in zip(fa, fb)]
    cols = [np.flatnonzero(d.any(axis=0)) for d in diff]
    lo, hi = cols[0].min(), cols[0].max()
    H = b["body_height_px"]
    assert 0.1 * H * 0.8 <= hi - lo <= 0.3 * H * 1.25         # 0.1-0.3 body heights wide
    for c in cols:                                           # the same columns every frame
        assert abs(c.min() - lo) <= 3 and abs(c.max() - hi) <= 3
    bga = cv2.imread(str(tmp_path / "a/background.png")).astype(int)
    bgb = cv2.imread(str(tmp_path / "b/background.png")).astype(int)
    bcols = np.flatnonzero((np.abs(bga - bgb).max(axis=2) > 40).any(axis=0))
    assert abs(bcols.min() - lo) <= 3 and abs(bcols.max() - hi) <= 3


def test_proportions_differ_per_seed(tmp_path, assets):
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    a = synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "a", SynthSettings(seed=1, max_frames=12))
    b = synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "b", SynthSettings(seed=2, max_frames=12))
    sa, sb = a["appearance"]["scales"], b["appearance"]["scales"]
    assert sa != sb and all(0.9 <= v <= 1.1 for v in list(sa.values()) + list(sb.values()))


def test_size_and_fps_options(tmp_path, assets):
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    m = synthesize(assets / "deepmimic/humanoid3d_walk.txt", tmp_path / "big",
                   SynthSettings(seed=5, size=(768, 576), fps=30, max_frames=15))
    img = next(iter_frames(tmp_path / "big" / "video.mp4"))[1]
    assert img.shape == (576, 768, 3) and m["fps"] == 30
    assert 0.45 * 576 < m["body_height_px"] < 0.65 * 576


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "mocap_bench.cli", *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_help_and_synth(tmp_path, assets):
    r = run_cli("--help")
    assert r.returncode == 0 and "synth" in r.stdout
    r = run_cli("synth", str(assets / "deepmimic/0walk_forward.txt"), "--out", str(tmp_path / "s"),
                "--frames", "10", "--direction", "left")
    assert r.returncode == 0, r.stderr
    assert all((tmp_path / "s" / f).is_file() for f in FILES)


@pytest.mark.parametrize("args", [
    ["synth", "missing.c3d", "--out", "X"],
    ["synth", "{assets}/deepmimic/0walk_forward.txt", "--out", "X", "--size", "10x10"],
    ["synth", "{assets}/treadmill_events.c3d", "--out", "X", "--cycles", "3"],
])
def test_cli_bad_input_one_line_no_traceback(tmp_path, assets, args):
    args = [a.replace("{assets}", str(assets)).replace("X", str(tmp_path / "out")) for a in args]
    r = run_cli(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()
    assert not list(tmp_path.glob(".synth-*"))


def test_looks_change_what_they_say(tmp_path, assets):
    """synth --look: gray output is grayscale; arms change the ground-truth elbows; the
    default look still writes its ground truth, gait events included; each look draws
    its far limbs' shade."""
    from mocap_bench.pose import ANGLE_IDX
    from mocap_bench.synth.looks import draw_look
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    m = assets / "deepmimic/0walk_forward.txt"
    gray = synthesize(m, tmp_path / "g", SynthSettings(seed=5, look="gray", max_frames=12))
    cap = cv2.VideoCapture(str(tmp_path / "g" / "video.mp4"))
    ok, fr = cap.read()
    assert ok and np.abs(fr.astype(int) - fr[..., :1].astype(int)).max() <= 6  # mp4v chroma
    assert gray["look"] == "gray"
    seed = next(s for s in range(100) if draw_look("arms", s).arms == "bent")
    synthesize(m, tmp_path / "a", SynthSettings(seed=seed, look="arms", max_frames=12))
    el = read_posture_csv(tmp_path / "a" / "gt_posture.csv").angles[:, ANGLE_IDX["l_elbow"]]
    assert el.min() > 45
    # meta.json says what the arms do, and eval_heldout's table groups the walk by it
    import json

    from conftest import load_script
    ev = load_script("eval_heldout")
    meta = json.loads((tmp_path / "a" / "meta.json").read_text())
    look = draw_look("arms", seed)
    assert meta["arms"]["behaviour"] == "bent" and meta["arms"]["bag"] == look.bag
    assert abs(meta["arms"]["elbow"] - look.arm_params["elbow"]) < 0.01
    assert ev.arms_group(meta, "l") == ("bent+bag" if look.bag else "bent")
    still = {"arms": {"behaviour": "still", "bag": False, "still_side": "r"}}
    assert ev.arms_group(still, "r") == "still-near" and ev.arms_group(still, "l") == "still-far"
    assert "arms" not in gray
    a = synthesize(m, tmp_path / "c1", SynthSettings(seed=5, max_frames=12))
    assert a["look"] == "colour"
    # the far limbs' shade: the default look's 0.75 (its sequences unchanged), every other
    # look its own draw from 0.6 to 1 (a fifth of them not darker at all), as meta.json says
    assert a["far_shade"] == 0.75 and gray["far_shade"] == draw_look("gray", 5).far_shade
    shades = np.array([draw_look(k, s).far_shade for k in ("gray", "matched", "arms")
                       for s in range(200)])
    assert shades.min() >= 0.6 and shades.max() == 1.0
    assert 0.1 < np.mean(shades == 1.0) < 0.3 and np.ptp(shades[shades < 1]) > 0.3
    assert (tmp_path / "c1" / "gt_gait_events.csv").read_text().startswith("frame,time_s,side,event")


def test_gait_events_per_pass_in_its_own_direction(synth_right):
    """A walk right, a gap, then the same walk mirrored (walking left): the per-frame
    direction reads each pass its own way, so the second pass has the first one's events
    (shifted), the passes list both, and the speed does not cancel out."""
    from mocap_bench.io.tables import read_joints_csv
    from mocap_bench.motion.gait import events_from_keypoints, gait_parameters, passes

    meta = json.loads((synth_right / "meta.json").read_text())
    fps, H = meta["fps"], meta["body_height_px"]
    _, k = read_joints_csv(synth_right / "gt_joints2d.csv")
    n, gap = len(k), 10
    back = k.copy()
    back[..., 0] = 1000.0 - back[..., 0]          # the same steps, walking the other way
    both = np.concatenate([k, np.full((gap, 17, 2), np.nan), back])
    d = np.r_[np.ones(n, int), np.zeros(gap, int), -np.ones(n, int)]
    assert passes(d) == [{"first": 0, "last": n - 1, "direction": 1},
                         {"first": n + gap, "last": 2 * n + gap - 1, "direction": -1}]
    one = events_from_keypoints(k, 1, fps)
    ev = events_from_keypoints(both, d, fps)
    assert len(one) >= 4
    assert sorted((e.frame, e.side, e.event) for e in ev) == sorted(
        [(e.frame, e.side, e.event) for e in one]
        + [(e.frame + n + gap, e.side, e.event) for e in one])
    g1, g2 = gait_parameters(one, k, 1, fps, H), gait_parameters(ev, both, d, fps, H)
    assert np.isclose(g2["speed_h_per_s"], g1["speed_h_per_s"])
    assert np.isclose(g2["cadence_spm"], g1["cadence_spm"])   # no "step" across the gap


def test_a_pinhole_camera_sees_her_far_side_smaller_and_nearer_the_centre():
    """``synth.perspective.project``: each side's joints scale about the principal point
    by ``Z / (Z + dz)`` -- the mid-plane (head, neck, pelvis) stays, the far side (her
    left walking toward +x) moves toward the centre, the near side away from it, and a
    limb keeps its angle (a plane parallel to the image is scaled, not sheared)."""
    from mocap_bench.body import BodyShape, forward_keypoints
    from mocap_bench.pose import KP
    from mocap_bench.synth.perspective import WALKER_HEIGHT_M, Camera, project

    shape = BodyShape.from_height(170.0)
    post = np.r_[300.0, 150.0, np.array([10, 20, 25, 5, 0, -10, 15, -5, 30, 5], float)]
    kps = forward_keypoints(post[None], shape, 1)[0]
    cam = Camera(focal_px=300.0, cx=192.0, horizon_y=140.0, depth_m=3.0, height_m=1.2,
                 hfov_deg=65.0)
    p = project(kps, cam, 1)
    for k in ("head", "neck", "pelvis"):
        assert np.allclose(p[KP[k]], kps[KP[k]])
    c = np.array([cam.cx, cam.horizon_y])
    far = np.linalg.norm(p[KP["l_ankle"]] - c) / np.linalg.norm(kps[KP["l_ankle"]] - c)
    near = np.linalg.norm(p[KP["r_ankle"]] - c) / np.linalg.norm(kps[KP["r_ankle"]] - c)
    assert far == pytest.approx(3.0 / (3.0 + 0.053 * WALKER_HEIGHT_M))
    assert near == pytest.approx(3.0 / (3.0 - 0.053 * WALKER_HEIGHT_M))
    assert p[KP["l_ankle"], 0] < kps[KP["l_ankle"], 0]      # right of centre: toward it
    assert p[KP["r_ankle"], 0] > kps[KP["r_ankle"], 0]
    for a, b in (("l_knee", "l_ankle"), ("r_shoulder", "r_elbow")):
        u, v = kps[KP[b]] - kps[KP[a]], p[KP[b]] - p[KP[a]]
        assert np.arctan2(u[1], u[0]) == pytest.approx(np.arctan2(v[1], v[0]), abs=1e-9)
    walking_left = project(kps, cam, -1)                     # now her left side is near
    assert walking_left[KP["l_ankle"], 0] > kps[KP["l_ankle"], 0]


def test_a_perspective_walk_is_the_same_walk_through_another_lens(tmp_path, assets):
    """``SynthSettings(perspective=True)``: the same walk (angles, events, pelvis) seen by
    a pinhole camera drawn from the seed: its keypoints are the projected ones, the
    camera is in meta.json, and its events are her own feet's contacts."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    src = assets / "deepmimic/0walk_forward.txt"
    a = synthesize(src, tmp_path / "a", SynthSettings(seed=221))
    b = synthesize(src, tmp_path / "b", SynthSettings(seed=221, perspective=True))
    assert "camera" not in a and 45 <= b["camera"]["hfov_deg"] <= 75
    for f in ("gt_posture.csv", "gt_gait_events.csv"):
        assert (tmp_path / "a" / f).read_text() == (tmp_path / "b" / f).read_text()
    ka = read_joints_csv(tmp_path / "a/gt_joints2d.csv")[1]
    kb = read_joints_csv(tmp_path / "b/gt_joints2d.csv")[1]
    i = KEYPOINT_NAMES.index
    assert np.allclose(ka[:, i("pelvis")], kb[:, i("pelvis")])
    moved = np.abs(ka[:, i("l_toe")] - kb[:, i("l_toe")]).max()
    assert 0.2 < moved < 0.05 * b["body_height_px"]


def test_a_leaning_walk_is_the_same_walk_with_her_trunk_turned(tmp_path, assets):
    """``SynthSettings(lean=True)``: the same angles and events; her neck, head and
    shoulders turned about the pelvis by the seed's lean (pitching with the step), her
    arms moved with the shoulders at the same angles, her legs where they were."""
    from mocap_bench.synth.lean import LEAN_RANGE, draw_lean
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    src = assets / "deepmimic/0walk_forward.txt"
    a = synthesize(src, tmp_path / "a", SynthSettings(seed=221, direction="left"))
    b = synthesize(src, tmp_path / "b", SynthSettings(seed=221, direction="left", lean=True))
    lean = draw_lean(221)
    assert "lean" not in a and b["lean"]["mean_deg"] == round(lean.mean, 2)
    assert LEAN_RANGE[0] <= lean.mean <= LEAN_RANGE[1]
    for f in ("gt_posture.csv", "gt_gait_events.csv"):
        assert (tmp_path / "a" / f).read_text() == (tmp_path / "b" / f).read_text()
    ka = read_joints_csv(tmp_path / "a/gt_joints2d.csv")[1]
    kb = read_joints_csv(tmp_path / "b/gt_joints2d.csv")[1]
    i = KEYPOINT_NAMES.index
    for n in ("pelvis", "l_knee", "r_ankle", "l_toe"):
        assert np.allclose(ka[:, i(n)], kb[:, i(n)], atol=0.01)
    trunk = kb[:, i("neck")] - kb[:, i("pelvis")]
    up = np.degrees(np.arctan2(-trunk[:, 0], -trunk[:, 1]))   # from the upward vertical, dir -1
    assert abs(up.mean() - lean.mean) < 0.3 and 0.4 < np.ptp(up) < 2 * 2.5 + 0.1
    for s in "lr":   # the arm moved as a whole: the same upper arm and forearm vectors
        for p, q in (("shoulder", "elbow"), ("elbow", "wrist")):
            va = ka[:, i(f"{s}_{q}")] - ka[:, i(f"{s}_{p}")]
            vb = kb[:, i(f"{s}_{q}")] - kb[:, i(f"{s}_{p}")]
            assert np.allclose(va, vb, atol=0.01)
    assert np.abs(kb[:, i("head")] - ka[:, i("head")]).max() > 0.05 * b["body_height_px"]


def test_a_hat_stands_above_her_head_and_changes_no_truth(tmp_path, assets):
    """synth --look hats: a brimmed hat's crown stands above the top of her head (the
    blob is taller than she is), meta.json says which hat, and the ground truth is the
    same walk's as in the default look (same seed: same person, motion and scene)."""
    from mocap_bench.synth.looks import HAT_STYLES, draw_look
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    m = assets / "deepmimic/0walk_forward.txt"
    seed = next(s for s in range(100) if draw_look("hats", s).hat[0] == "brim"
                and draw_look("hats", s).wall is None)
    assert {draw_look("hats", s).hat[0] for s in range(40)} == set(HAT_STYLES)
    tops = {}
    for look in ("colour", "hats"):
        meta = synthesize(m, tmp_path / look, SynthSettings(seed=seed, look=look, max_frames=12))
        fr = next(iter_frames(tmp_path / look / "video.mp4"))[1]
        bg = cv2.imread(str(tmp_path / look / "background.png"))
        fg = np.abs(fr.astype(int) - bg.astype(int)).max(axis=2) > 40
        hx = read_joints_csv(tmp_path / look / "gt_joints2d.csv")[1][0, KEYPOINT_NAMES.index("head"), 0]
        r = int(0.15 * meta["body_height_px"])   # the columns over her head
        tops[look] = int(np.flatnonzero(fg[:, int(hx) - r:int(hx) + r].any(axis=1))[0])
    hat = json.loads((tmp_path / "hats" / "meta.json").read_text())["hat"]
    assert hat["style"] == "brim" and "hat" not in json.loads(
        (tmp_path / "colour" / "meta.json").read_text())
    assert tops["colour"] - tops["hats"] > 0.03 * meta["body_height_px"]
    a = read_posture_csv(tmp_path / "colour" / "gt_posture.csv").angles
    b = read_posture_csv(tmp_path / "hats" / "gt_posture.csv").angles
    assert np.array_equal(a, b)


def test_creases_fold_the_trousers_inside_their_outline(tmp_path, assets):
    """synth --look creases: dark lines across the trouser legs (what real trousers show
    inside the legs and the crossing edges read), inside the legs' outline -- the
    silhouette is the one the same body draws without them -- and the ground truth is
    the same walk's as in the default look; meta.json lists the folds."""
    from mocap_bench.synth.appearance import random_appearance
    from mocap_bench.synth.looks import FOLD_PLACES, draw_look, dress
    from mocap_bench.synth.person import draw_person
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    looks = [draw_look("creases", s) for s in range(40)]
    for lk in looks:
        assert 4 <= len(lk.folds) <= 8
        for seg, t, ang, dark in lk.folds:
            assert any(seg == g and lo <= t <= hi for g, lo, hi in FOLD_PLACES)
            assert 55 <= ang <= 125 and 0.3 <= dark <= 0.6
    assert 0.2 < np.mean([lk.gray for lk in looks]) < 0.6
    m = assets / "deepmimic/0walk_forward.txt"
    meta = synthesize(m, tmp_path / "c", SynthSettings(seed=3, look="creases", max_frames=12))
    synthesize(m, tmp_path / "d", SynthSettings(seed=3, max_frames=12))
    assert len(meta["folds"]) == len(draw_look("creases", 3).folds)
    a = read_posture_csv(tmp_path / "c" / "gt_posture.csv").angles
    b = read_posture_csv(tmp_path / "d" / "gt_posture.csv").angles
    assert np.array_equal(a, b)
    # the same body drawn with and without the folds: same outline, darker lines inside
    kps = read_joints_csv(tmp_path / "c" / "gt_joints2d.csv")[1][4]
    lk = draw_look("creases", 3)
    app = dress(random_appearance(np.random.default_rng(0)), lk)
    assert not app.shorts
    plain = draw_person(kps, meta["body_height_px"], 1, app, (384, 288))
    folded = draw_person(kps, meta["body_height_px"], 1, app, (384, 288), folds=lk.folds)
    assert plain[2] == folded[2] and np.allclose(plain[1], folded[1], atol=1e-6)
    d = folded[0].sum(axis=2) - plain[0].sum(axis=2)
    assert d.max() <= 1e-6 and (d < -30).sum() > 20           # only darker, and visibly
    inside = plain[1] > 0.99
    assert np.all(inside[d < -30])                             # within the outline
