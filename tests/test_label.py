"""The labeller (issue 17): labelling folders saved, resumed and refused, angles from the
keypoints by DESIGN.md §2, and the page in a real browser (a joint placed and dragged,
then Save)."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mocap_bench.body import keypoints_to_posture
from mocap_bench.io.tables import read_joints_csv, read_posture_csv
from mocap_bench.labels import fill_between, load_labelling, open_labelling, save_labelling
from mocap_bench.pose import ANGLE_IDX, KP
from conftest import chromium, serve_and_wait, tracked_walk, until

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    return tracked_walk(tmp_path_factory.mktemp("label"), seed=17, frames=90)


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mocap_bench.cli", *map(str, args)],
                          capture_output=True, text=True)


def test_new_labelling_is_the_track_every_kth_frame(walk, tmp_path):
    out = tmp_path / "lab"
    r = _cli("label", walk / "seq/video.mp4", "--out", out, "--track", walk / "track",
             "--every", "5", "--no-serve")
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "meta.json").read_text())
    tf, tk = read_joints_csv(walk / "track/joints2d.csv")
    ok = np.all(np.isfinite(tk.reshape(len(tk), -1)), axis=1)
    assert meta["frames"] == list(range(int(tf[ok][0]), int(tf[ok][-1]) + 1, 5))
    assert meta["corrections"] == 0 and meta["kind"] == "mocap-bench labels"
    lf, lk = read_joints_csv(out / "gt_joints2d.csv")
    assert lf.tolist() == meta["frames"]
    np.testing.assert_allclose(lk, tk[np.searchsorted(tf, lf)], atol=0.006)
    t = read_posture_csv(out / "gt_posture.csv")
    assert set(t.status) == {"gt"}
    # angles by DESIGN.md §2 from the keypoints; no velocity from frames 5 apart
    np.testing.assert_allclose(t.angles, keypoints_to_posture(lk, meta["direction"])[:, 2:],
                               atol=0.01)
    assert np.all(np.isnan(t.velocities))


def test_filled_frames_interpolate_in_angle_space(walk, tmp_path):
    lab, _ = open_labelling(walk / "seq/video.mp4", tmp_path / "lab", walk / "track", every=4)
    frames, labelled, post, kps = fill_between(lab, use_track=False)
    a, b = lab.frames[0], lab.frames[1]
    mid = np.searchsorted(frames, (a + b) // 2)
    pa, pb = (keypoints_to_posture(lab.kps[f][None], lab.direction)[0] for f in (a, b))
    w = ((a + b) // 2 - a) / (b - a)
    knee = ANGLE_IDX["l_knee"] + 2
    assert abs(post[mid, knee] - ((1 - w) * pa[knee] + w * pb[knee])) < 1e-6
    assert labelled.sum() == len(lab.frames)
    np.testing.assert_allclose(kps[np.searchsorted(frames, a)], lab.kps[a])
    t = read_posture_csv(tmp_path / "lab/filled_posture.csv")
    assert t.status[0] == "gt" and t.status[1] == "init" and len(t.frame) == len(frames)
    # with the track: the arms stay interpolated
    _, _, post_t, _ = fill_between(lab)
    elbow = ANGLE_IDX["l_elbow"] + 2
    np.testing.assert_allclose(post_t[:, elbow], post[:, elbow])


def test_the_track_held_to_the_labels_fills_the_legs_better(walk, tmp_path):
    """Labels = the truth's keypoints on every 5th frame: between them, the track held to
    the labels is closer to the truth's legs than interpolation in angle space."""
    from mocap_bench.evaluate import LEG
    from mocap_bench.labels import Labelling

    meta = json.loads((walk / "seq/meta.json").read_text())
    gf, gk = read_joints_csv(walk / "seq/gt_joints2d.csv")
    gt = read_posture_csv(walk / "seq/gt_posture.csv")
    tr = read_posture_csv(walk / "track/posture.csv")
    ok = np.flatnonzero(np.all(np.isfinite(tr.angles), axis=1))
    frames = list(range(int(ok[0]), int(ok[-1]) + 1, 5))
    lab = Labelling("v", meta["fps"], tuple(meta["size"]), meta["frames"], meta["direction"],
                    frames, {f: gk[f].copy() for f in frames}, {}, str(walk / "track"))
    err = {}
    for use in (False, True):
        fr, lbl, post, _ = fill_between(lab, use_track=use)
        d = np.abs((post[~lbl, 2:] - gt.angles[fr[~lbl]] + 180) % 360 - 180)
        err[use] = d[:, LEG].mean()
    assert err[True] < 0.8 * err[False], err


def test_moves_are_saved_counted_and_resumed(walk, tmp_path):
    out = tmp_path / "lab"
    lab, resumed = open_labelling(walk / "seq/video.mp4", out, walk / "track", every=5)
    assert not resumed
    f = lab.frames[2]
    lab.move(f, "r_wrist", (10.0, 20.0))
    lab.move(f, "r_elbow", (11.0, 21.0))
    assert lab.copy_previous(lab.frames[3])
    save_labelling(lab, out)
    back, resumed = open_labelling(walk / "seq/video.mp4", out)
    assert resumed
    assert back.touched[f] == {"r_wrist", "r_elbow"} and len(back.touched[lab.frames[3]]) == 17
    np.testing.assert_allclose(back.kps[f][KP["r_wrist"]], (10.0, 20.0))
    np.testing.assert_allclose(back.kps[lab.frames[3]], lab.kps[lab.frames[2]], atol=0.006)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["corrections"] == 19 and meta["frames_corrected"] == 2


def test_bad_folders_and_other_videos_are_refused(walk, tmp_path, assets):
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("my notes")
    r = _cli("label", walk / "seq/video.mp4", "--out", other, "--track", walk / "track", "--no-serve")
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "not a labelling folder" in r.stderr
    assert (other / "mine.txt").read_text() == "my notes" and len(list(other.iterdir())) == 1
    out = tmp_path / "lab"
    assert _cli("label", walk / "seq/video.mp4", "--out", out, "--track", walk / "track",
                "--no-serve").returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = _cli("label", assets / "sports2d_demo.mp4", "--out", out, "--no-serve")
    assert r.returncode != 0 and "labels of another video" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before   # nothing lost
    (out / "meta.json").write_text("{ not json")
    with pytest.raises(Exception, match="not a labelling folder"):
        load_labelling(out)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_labeller_in_headless_chromium(walk, tmp_path):
    """Select a joint, click the middle of the view (the camera looks at her pelvis), then
    right of her, drag the joint right and down; pick another and type its x and y;
    Save: the CSVs hold both moves and meta.json counts them."""
    from playwright.sync_api import sync_playwright

    out = tmp_path / "lab"
    p, url = serve_and_wait(["label", walk / "seq/video.mp4", "--out", out, "--track",
                             walk / "track", "--port", "0", "--seconds", "120"], "label")
    try:
        assert url, "the labeller printed no URL on 127.0.0.1"
        f0, k0 = read_joints_csv(out / "gt_joints2d.csv")
        with sync_playwright() as pw:
            b = chromium(pw, CHROMIUM)
            pg = b.new_page(viewport={"width": 1000, "height": 700})
            pg.goto(url)
            pg.wait_for_timeout(5000)

            def xy() -> tuple[float, float]:
                return (float(pg.get_by_label("x", exact=True).input_value()),
                        float(pg.get_by_label("y", exact=True).input_value()))

            pg.get_by_role("combobox", name="joint").click()
            pg.get_by_role("option", name="l_wrist", exact=True).click()
            wrist = tuple(k0[0, KP["l_wrist"]])
            assert until(pg, lambda: np.allclose(xy(), wrist, atol=0.11), 20)
            pg.mouse.click(500, 350)                       # click-to-place: her pelvis
            pelvis = k0[0, KP["pelvis"]]
            assert until(pg, lambda: np.hypot(*(np.array(xy()) - pelvis)) < 3.0, 20), (xy(), pelvis)
            W = json.loads((out / "meta.json").read_text())["size"][0]
            side = 1 if pelvis[0] < W / 2 else -1          # beside her, toward the middle
            sx = 500 + side * 90
            pg.mouse.click(sx, 350)
            assert until(pg, lambda: side * (xy()[0] - pelvis[0]) > 10
                         and abs(xy()[1] - pelvis[1]) < 3, 20), xy()
            placed = np.array(xy())
            pg.mouse.move(sx, 350)                         # drag it right and down
            pg.mouse.down()
            for k in range(1, 11):
                pg.mouse.move(sx + 5 * k, 350 + 4 * k)
                pg.wait_for_timeout(50)
            pg.mouse.up()
            assert until(pg, lambda: xy()[0] > placed[0] + 5 and xy()[1] > placed[1] + 4, 20), xy()
            pg.wait_for_timeout(1500)                      # the drag's last updates
            dragged = np.array(xy())
            # typed entry: pick r_knee, type x and y (Enter): it goes exactly there
            pg.get_by_role("combobox", name="joint").click()
            pg.get_by_role("option", name="r_knee", exact=True).click()
            knee = tuple(k0[0, KP["r_knee"]])
            assert until(pg, lambda: np.allclose(xy(), knee, atol=0.11), 20)
            typed = (round(knee[0] + 7.3, 1), round(knee[1] - 4.2, 1))
            for name, v in zip("xy", typed):
                box = pg.get_by_label(name, exact=True)
                box.fill(f"{v:.1f}")
                box.press("Enter")
                assert until(pg, lambda: abs(float(box.input_value()) - v) < 0.06, 20)
            pg.get_by_role("button", name="Save", exact=True).click()
            assert until(pg, lambda: json.loads((out / "meta.json").read_text())["corrections"] == 2, 20)
            pg.screenshot(path=str(tmp_path / "label.png"))
            b.close()
        f1, k1 = read_joints_csv(out / "gt_joints2d.csv")
        assert f1.tolist() == f0.tolist()
        np.testing.assert_allclose(k1[0, KP["l_wrist"]], dragged, atol=0.11)
        np.testing.assert_allclose(k1[0, KP["r_knee"]], typed, atol=0.06)
        moved = np.zeros(k0.shape[:2], bool)
        moved[0, [KP["l_wrist"], KP["r_knee"]]] = True
        np.testing.assert_allclose(k1[~moved], k0[~moved])        # nothing else moved
        meta = json.loads((out / "meta.json").read_text())
        assert meta["touched"] == {str(int(f0[0])): ["l_wrist", "r_knee"]}
        t = read_posture_csv(out / "gt_posture.csv")
        want = keypoints_to_posture(k1[:1], meta["direction"])[0, 2:]
        np.testing.assert_allclose(t.angles[0], want, atol=0.01)
    finally:
        p.terminate()
        p.wait(timeout=20)


def test_learn_takes_a_labelling_folder(tmp_path, assets):
    """A labelling folder is a motion source: its filled frames (every frame of the span).

    On a walker smaller in the frame than the other tests' (she is in view ~2.7 gait
    cycles, not ~2): learning needs one whole cycle after the phase alignment, which a
    2-cycle span has or not by where its cycle starts."""
    from mocap_bench.motion.io import load_motion
    from mocap_bench.motion.model import MotionModel

    walk = tracked_walk(tmp_path / "w", seed=17, frames=150, height_frac=0.42)
    out = tmp_path / "lab"
    open_labelling(walk / "seq/video.mp4", out, walk / "track", every=3)
    m = load_motion(out)
    assert "filled_posture" in m.source and np.all(np.isfinite(m.angles))
    model = tmp_path / "m.npz"
    r = _cli("learn", assets / "deepmimic/0walk_forward.txt", out, "--out", model)
    assert r.returncode == 0, r.stderr
    assert MotionModel.load(model).T > 0


def test_the_example_labelling_of_the_real_clip(assets):
    """assets/labels/sports2d_demo: every 5th frame of 59..184, its record honest --
    the joints meta.json says were moved are exactly those that differ from the
    pre-filling track (all but two by more than the 12 px used as "visibly wrong"), the
    others are the track's; the posture table is the keypoints' angles (DESIGN.md §2)."""
    from mocap_bench.labels import is_labelling, plan_frames
    from mocap_bench.pose import KEYPOINT_NAMES
    from mocap_bench.video import open_video

    out = assets / "labels/sports2d_demo"
    cap, info = open_video(assets / "sports2d_demo.mp4")
    cap.release()
    assert is_labelling(out)
    lab = load_labelling(out, info)
    meta = json.loads((out / "meta.json").read_text())
    assert lab.frames == plan_frames(59, 185, 5) == meta["frames"]
    assert meta["corrections"] == sum(len(v) for v in meta["touched"].values()) == lab.corrections
    f, k = read_joints_csv(out / "gt_joints2d.csv")
    tf, tk = read_joints_csv(out / "track/joints2d.csv")
    tk = tk[np.searchsorted(tf, f)]
    moved = np.hypot(*(k - tk).transpose(2, 0, 1))
    for i, fr in enumerate(f):
        touched = set(meta["touched"].get(str(int(fr)), []))
        for j, n in enumerate(KEYPOINT_NAMES):
            assert (moved[i, j] > 5.0) if n in touched else (moved[i, j] < 0.01), (fr, n)
    t = read_posture_csv(out / "gt_posture.csv")
    assert set(t.status) == {"gt"}
    np.testing.assert_allclose(t.angles, keypoints_to_posture(k, meta["direction"])[:, 2:],
                               atol=0.01)
