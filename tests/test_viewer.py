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
