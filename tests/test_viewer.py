"""The viser viewer in a real browser: headless Chromium driven by Playwright."""

import shutil

import numpy as np
import pytest

from conftest import chromium, serve_and_wait, tracked_walk, until
from mocap_bench.viewer import avatar_pose
from mocap_bench.avatar import avatar_segments, motion_from_posture

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def track(tmp_path_factory):
    return tracked_walk(tmp_path_factory.mktemp("view"), seed=91, frames=45)


def test_avatar_pose_follows_the_angles(track):
    m = motion_from_posture(track / "track" / "posture.csv")
    segs = avatar_segments(m.shape)
    i = int(np.flatnonzero(m.known)[5])
    pose = avatar_pose(m, i, segs)
    # the knee sits one thigh length from the hip joint, ahead when the hip is flexed
    knee = pose["l_shank"][0] - pose["l_thigh"][0]
    assert abs(np.linalg.norm(knee) - m.shape.thigh) < 1e-6
    hip = m.angles[i, 2]
    assert np.sign(knee[2]) == np.sign(hip) or abs(hip) < 1


def test_a_tracked_frame_without_particles_is_drawn_faint(track, tmp_path):
    """A frame filled by the motion model through an occlusion has a posture but no
    particle spread (posture_sd.csv empty there): the viewer draws it at the floor
    opacity, as the contact sheet does; a lost frame (no posture) keeps 1."""
    from mocap_bench.draw import limb_confidence
    from mocap_bench.io.tables import read_sd_csv, write_sd_csv
    from mocap_bench.viewer import _confidence

    folder = tmp_path / "t"
    shutil.copytree(track / "track", folder)
    m = motion_from_posture(folder / "posture.csv")
    frames, sd, ess = read_sd_csv(folder / "posture_sd.csv")
    i = int(np.flatnonzero(m.known)[10])
    sd[frames == i] = np.nan   # as Tracker._fill_gap leaves it
    ess[frames == i] = np.nan
    write_sd_csv(folder / "posture_sd.csv", frames, sd, ess)
    n = len(m.times)
    floor = limb_confidence(np.full(10, np.nan))["l_leg"]
    assert floor < 0.5
    conf = _confidence(folder, n, m.known)
    assert all(conf[limb][i] == floor for limb in conf)
    j = int(np.flatnonzero(m.known)[11])   # its neighbour keeps its spread's opacity
    assert conf["l_leg"][j] > floor
    plain = _confidence(folder, n)          # without the known frames: unknown is 1
    assert all(plain[limb][i] == 1.0 for limb in plain)
    lost = np.flatnonzero(~m.known)
    if lost.size:
        assert all(conf[limb][lost[0]] == 1.0 for limb in conf)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_viewer_in_headless_chromium(track, tmp_path):
    from playwright.sync_api import sync_playwright

    p, url = serve_and_wait(["view", track / "track", "--port", "0", "--gt",
                             track / "seq" / "gt_posture.csv", "--seconds", "90"], "viewer")
    try:
        assert url, "the viewer printed no URL on 127.0.0.1"
        with sync_playwright() as pw:
            b = chromium(pw, CHROMIUM)
            pg = b.new_page(viewport={"width": 1000, "height": 700})
            pg.goto(url)
            pg.wait_for_timeout(5000)
            pg.get_by_role("button", name="side").click()
            pg.wait_for_timeout(1500)
            with_avatar = pg.screenshot(path=str(tmp_path / "on.png"))
            pg.get_by_label("show avatar").click()
            pg.wait_for_timeout(1500)
            pg.screenshot(path=str(tmp_path / "off.png"))
            import cv2

            a = cv2.imread(str(tmp_path / "on.png")).astype(int)
            o = cv2.imread(str(tmp_path / "off.png")).astype(int)
            h, w = a.shape[:2]
            centre = (np.abs(a - o).max(axis=2) > 40)[h // 4:3 * h // 4, w // 4:3 * w // 4]
            assert centre.mean() > 0.005, "no avatar pixels where the avatar should be"
            assert with_avatar
            frame = pg.get_by_label("frame")
            assert frame.input_value() == "0"
            pg.get_by_label("play").click()

            def value() -> int:
                return int(float(frame.input_value()))

            assert until(pg, lambda: value() > 0, 20), "playback did not start"
            v1 = value()
            assert until(pg, lambda: value() != v1, 20), "playback did not advance"
            v2 = value()
            assert v2 > v1 or v2 < v1 / 2                    # advancing (or looped)
            play = pg.get_by_label("play")
            play.click()                                     # pause
            pg.wait_for_timeout(500)
            if play.is_checked():
                play.click()
            pg.wait_for_timeout(1000)
            assert not play.is_checked()
            slider = pg.get_by_role("slider").first           # the timestep slider
            slider.focus()
            slider.press("Home")
            for _ in range(7):
                slider.press("ArrowRight")
            for _ in range(30):                              # the server echoes the value
                if int(float(frame.input_value())) == 7:
                    break
                pg.wait_for_timeout(100)
            assert int(float(frame.input_value())) == 7
            b.close()
    finally:
        p.terminate()
        p.wait(timeout=20)


def test_only_loopback_hosts_are_quiet():
    from mocap_bench.viewer import is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")
    assert not is_loopback("my-laptop.example")  # a name: treated as reachable from outside
