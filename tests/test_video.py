"""Frame sources and resampling: one decoding pass, and a crop that equals the whole."""

import json

import cv2
import numpy as np
import pytest

from mocap_bench.errors import MocapError
from mocap_bench.video import FrameSource, iter_frames
from mocap_bench.vision.resample import halvings, scale_frame, scale_region


def _textured(h: int, w: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.integers(0, 256, (h, w, 3), dtype=np.uint8), (0, 0), 1.0)
    cv2.rectangle(img, (w // 3, h // 4), (w // 2, 3 * h // 4), (250, 20, 20), -1)
    return img


@pytest.mark.parametrize("shape,scale", [((994, 1768), 128 / 411), ((993, 1765), 0.45),
                                         ((1080, 1920), 0.2), ((288, 384), 0.8)])
def test_a_region_equals_the_same_window_of_the_whole_frame(shape, scale):
    f = _textured(*shape)
    whole = scale_frame(f, scale)
    size = (whole.shape[1], whole.shape[0])
    W, H = size
    for box in [(7, 11, W // 2, H // 2), (0, 0, W, H), (W - 33, H - 21, W, H)]:
        r = scale_region(f, size, box)
        ref = scale_frame(f, scale, size)[box[1]:box[3], box[0]:box[2]]
        assert r.shape == ref.shape
        assert np.abs(r.astype(int) - ref).max() <= 1  # sub-pixel table rounding only


def test_halving_averages_like_area_and_small_factors_stay_bilinear(assets):
    from mocap_bench.video import read_frame

    f = read_frame(assets / "sports2d_demo.mp4", 100)  # a real HD frame
    s = 0.3
    ours = scale_frame(f, s).astype(float)
    area = cv2.resize(f, None, fx=s, fy=s, interpolation=cv2.INTER_AREA).astype(float)
    assert halvings(f.shape, (ours.shape[1], ours.shape[0])) == 1
    # the same image, aligned: differences are in the finest texture only (a 2x2 box and
    # a bilinear step keep a little more of it than a 3.3x3.3 box)
    blur = lambda x: cv2.GaussianBlur(x.astype(np.float32), (0, 0), 1.0)  # noqa: E731
    d = [np.abs(blur(ours)[5:-5, 5 + dx:ours.shape[1] - 5 + dx] - blur(area)[5:-5, 5:-5]).mean()
         for dx in (-1, 0, 1)]
    assert d[1] < 2.0 and d[1] < min(d[0], d[2]) / 2
    g = f[:288, :384]
    assert np.array_equal(scale_frame(g, 0.8),
                          cv2.resize(g, None, fx=0.8, fy=0.8, interpolation=cv2.INTER_LINEAR))


@pytest.mark.parametrize("threads", [1, 2])
def test_frame_source_decodes_once_head_first(synth_right, threads):
    video = synth_right / "video.mp4"
    ref = [f for _, f in iter_frames(video)]
    src = FrameSource(video, threads)
    head = src.read_head(10, lambda f: f[::2, ::2].copy(), 0.5)
    assert len(head) == 10
    got = list(src.frames())
    assert [i for i, _, _ in got] == list(range(len(ref)))
    for i, f, fs in got:
        if i < 10:
            assert fs == 0.5 and np.array_equal(f, ref[i][::2, ::2])
            assert src.head[i] is None  # released once yielded
        else:
            assert fs == 1.0 and np.array_equal(f, ref[i])


def test_frame_source_head_longer_than_the_video(synth_right):
    src = FrameSource(synth_right / "video.mp4", threads=2)
    n = len(src.read_head(10_000, lambda f: f, 1.0))
    assert len(list(src.frames())) == n  # ends, no wait on a finished reader


def test_frame_source_bad_file(tmp_path):
    bad = tmp_path / "x.mp4"
    bad.write_bytes(b"not a video")
    with pytest.raises(MocapError):
        FrameSource(bad)


def test_tracking_is_the_same_with_the_decoding_thread(synth_right, tmp_path):
    from mocap_bench.tracking.run import track_video

    for t in (1, 2):
        track_video(synth_right / "video.mp4", tmp_path / f"t{t}", progress=False, threads=t)
    assert ((tmp_path / "t1/posture.csv").read_bytes()
            == (tmp_path / "t2/posture.csv").read_bytes())


def test_tiny_and_large_videos_track_alike(tmp_path, assets):
    """Issue 15's sizes: a 160x120 walk, and one walk at 384x288 and upscaled to
    1536x1152 (two exact halvings to the working scale): the same angles either way."""
    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "tiny",
               SynthSettings(seed=44, size=(160, 120)))
    track_video(tmp_path / "tiny/video.mp4", tmp_path / "tiny_t", progress=False)
    r = evaluate_files(tmp_path / "tiny/gt_posture.csv", tmp_path / "tiny_t/posture.csv")
    assert r.legs < 4.0 and r.coverage > 0.95 and r.swap_rate == 0.0   # measured 2.70

    synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "base",
               SynthSettings(seed=45, size=(384, 288)))
    big = tmp_path / "big.mp4"
    vw = cv2.VideoWriter(str(big), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (1536, 1152))
    for _, f in iter_frames(tmp_path / "base/video.mp4"):
        vw.write(cv2.resize(f, (1536, 1152), interpolation=cv2.INTER_CUBIC))
    vw.release()
    s = track_video(big, tmp_path / "big_t", progress=False, threads=2)
    track_video(tmp_path / "base/video.mp4", tmp_path / "base_t", progress=False)
    rb = evaluate_files(tmp_path / "base/gt_posture.csv", tmp_path / "big_t/posture.csv")
    r0 = evaluate_files(tmp_path / "base/gt_posture.csv", tmp_path / "base_t/posture.csv")
    assert rb.coverage > 0.95 and rb.swap_rate == 0.0
    assert rb.legs < r0.legs + 1.0 and rb.legs < 4.0
    assert abs(s["body_height_px"] / 4.0 - json.loads(
        (tmp_path / "base_t/summary.json").read_text())["body_height_px"]) < 8.0


def test_a_120_fps_walk_tracks(tmp_path, assets):
    """Phone slow-motion: at 120 fps a walker moves a fraction of a pixel per frame. The
    walker search judges her on 1/25 s steps and the tracker's frame counts (init, the
    L/R decision, failure) are scaled to the same time; before, nobody was found, and with
    only the search fixed the L/R decision (0.5 s instead of 2.4) chose the mirror."""
    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "seq",
               SynthSettings(seed=46, fps=120.0))
    track_video(tmp_path / "seq/video.mp4", tmp_path / "t", progress=False, threads=2)
    r = evaluate_files(tmp_path / "seq/gt_posture.csv", tmp_path / "t/posture.csv")
    assert r.coverage > 0.95 and r.swap_rate == 0.0 and r.legs < 4.0  # measured 2.17


@pytest.mark.parametrize("gain", [0.7, 1.3])
def test_light_that_changes_during_the_walk(tmp_path, assets, gain):
    """A cloud or auto-exposure: the whole scene 30 % darker (or brighter) within 1 s in
    mid-walk. Before, the darker walk was not tracked at all and the brighter one lost
    (coverage 41 %); each frame is now brought back to the background's exposure."""
    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "seq",
               SynthSettings(seed=48, size=(768, 288)))
    n = json.loads((tmp_path / "seq/meta.json").read_text())["frames"]
    video = tmp_path / "light.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (768, 288))
    for i, f in iter_frames(tmp_path / "seq/video.mp4"):
        g = 1.0 + (gain - 1.0) * np.clip((i - 0.4 * n) / 25.0, 0.0, 1.0)
        vw.write(np.clip(f.astype(np.float32) * g, 0, 255).astype(np.uint8))
    vw.release()
    track_video(video, tmp_path / "t", progress=False)
    r = evaluate_files(tmp_path / "seq/gt_posture.csv", tmp_path / "t/posture.csv")
    assert r.coverage > 0.95 and r.swap_rate == 0.0 and r.legs < 3.5  # measured 1.88, 1.99


def test_a_walker_coming_toward_the_camera_is_told_it_is_not_a_side_view(tmp_path, assets):
    """The walker of a synthetic walk cut out and pasted on the spot, growing from 0.6 to
    1.2 of her size over 3 s after 2 s of the empty scene, as someone walking toward the
    camera: one clear line saying why nothing was tracked, and no output folder."""
    import subprocess
    import sys

    from mocap_bench.synth.sequence import SynthSettings, synthesize

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq,
               SynthSettings(seed=12, direction="right", size=(384, 288)))
    bg = cv2.imread(str(seq / "background.png"))
    frames = [f for _, f in iter_frames(seq / "video.mp4")]
    H, W = bg.shape[:2]
    ground = int(json.loads((seq / "meta.json").read_text())["ground_y"])
    video = tmp_path / "toward.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (W, H))
    sprites = []
    for f in frames:
        m = (np.abs(f.astype(int) - bg.astype(int)).max(axis=2) > 25).astype(np.uint8)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
        n_, lab, st, _ = cv2.connectedComponentsWithStats(m)
        if n_ < 2:
            continue
        j = 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))   # the walker: the largest part
        x, y, w, h, area = st[j]
        if area < 300 or x < 2 or x + w > W - 3:
            continue
        sl = (slice(y, y + h), slice(x, x + w))
        sprites.append((f[sl], (lab[sl] == j).astype(np.uint8)))
    assert len(sprites) >= 20
    for _ in range(50):     # the empty scene first (she comes into view from afar)
        vw.write(bg)
    n = 75
    for k in range(n):
        img, m = sprites[k % len(sprites)]
        s = 0.6 + 0.6 * k / (n - 1)
        img = cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_LINEAR)
        m = cv2.resize(m, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
        out = bg.copy()
        h, w = m.shape
        y1 = min(H, ground + int(10 * k / n))
        x0 = W // 2 - w // 2
        roi = out[y1 - h:y1, x0:x0 + w]
        roi[m > 0] = img[m > 0]
        vw.write(out)
    vw.release()
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(video), "--out",
                        str(tmp_path / "t")], capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip() and "tracking frame" not in x]
    assert len(lines) == 1 and "toward or away from the camera" in lines[0], r.stderr
    assert not (tmp_path / "t").exists()


def _two_walkers(tmp_path, assets, scale: float = 0.6):
    """Walker A (tall, walking right) and walker B (another motion and body, walking
    left, pasted at ``scale`` farther back: A hides B where they cross)."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    a, b = tmp_path / "a", tmp_path / "b"
    synthesize(assets / "deepmimic/0walk_forward.txt", a,
               SynthSettings(seed=61, direction="right", height_frac=0.6))
    synthesize(assets / "treadmill_events.c3d", b,
               SynthSettings(seed=62, direction="left", height_frac=0.6))
    bga = cv2.imread(str(a / "background.png")).astype(int)
    bgb = cv2.imread(str(b / "background.png")).astype(int)
    fa = [f for _, f in iter_frames(a / "video.mp4")]
    fb = [f for _, f in iter_frames(b / "video.mp4")]
    n = min(len(fa), len(fb))
    H, W = fa[0].shape[:2]
    video = tmp_path / "two.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (W, H))
    small_h, small_w = int(round(H * scale)), int(round(W * scale))
    ys, xs = H - small_h - int(0.12 * H), (W - small_w) // 2
    for i in range(n):
        out = fa[i].copy()
        mb = (np.abs(fb[i].astype(int) - bgb).max(axis=2) > 30).astype(np.uint8)
        mb = cv2.morphologyEx(mb, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        small = cv2.resize(fb[i], (small_w, small_h), interpolation=cv2.INTER_AREA)
        ms = cv2.resize(mb, (small_w, small_h), interpolation=cv2.INTER_NEAREST) > 0
        ma = (np.abs(fa[i].astype(int) - bga).max(axis=2) > 30)[ys:ys + small_h, xs:xs + small_w]
        roi = out[ys:ys + small_h, xs:xs + small_w]
        roi[ms & ~ma] = small[ms & ~ma]
        vw.write(out)
    vw.release()
    # B's pelvis in the composite's pixels
    from mocap_bench.io.tables import read_posture_csv

    gb = read_posture_csv(b / "gt_posture.csv")
    b_xy = gb.xy[:n] * np.array([small_w / W, small_h / H]) + np.array([xs, ys])
    return video, a, b, b_xy


@pytest.mark.slow
def test_two_walkers_the_tallest_by_default_the_other_with_person(tmp_path, assets):
    """Two people cross, one in front of the other: the tallest is tracked by default,
    ``--person 2`` tracks the other, and neither track jumps to the other walker; a
    third person that is not there is one clear line."""
    import subprocess
    import sys

    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.io.tables import read_posture_csv

    video, a, b, b_xy = _two_walkers(tmp_path, assets)
    runs = {}
    for person in (1, 2, 3):
        out = tmp_path / f"t{person}"
        r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(video), "--out",
                            str(out), "--person", str(person)], capture_output=True, text=True)
        runs[person] = (r, out)
    r1, t1 = runs[1]
    r2, t2 = runs[2]
    assert r1.returncode == 0 and r2.returncode == 0, (r1.stderr, r2.stderr)
    a_xy = read_posture_csv(a / "gt_posture.csv").xy
    ha = json.loads((a / "meta.json").read_text())["body_height_px"]
    for t, want, h, gt in ((t1, a_xy, ha, a), (t2, b_xy, 0.6 * ha, b)):
        p = read_posture_csv(t / "posture.csv")
        ok = np.all(np.isfinite(p.xy), axis=1)
        n = min(len(want), len(p.xy))
        err = np.abs(p.xy[:n, 0][ok[:n]] - want[:n, 0][ok[:n]])
        assert ok.mean() > 0.8 and err.max() < 0.15 * h, (t, err.max(), h)   # never the other
    # A's angles are hers (B, small and hidden behind A half the time, is followed but
    # its left/right is a harder call: legs 3.5-11 deg depending on the compositing)
    assert evaluate_files(a / "gt_posture.csv", t1 / "posture.csv").legs < 5.0
    s1 = json.loads((t1 / "summary.json").read_text())
    s2 = json.loads((t2 / "summary.json").read_text())
    assert s1["direction"] == 1 and s2["direction"] == -1
    assert s2["body_height_px"] < 0.75 * s1["body_height_px"]
    r3, t3 = runs[3]
    assert r3.returncode == 2 and "Traceback" not in r3.stderr and not t3.exists()
    assert r3.stderr.strip().count("\n") == 0 and "--person 3" in r3.stderr


@pytest.mark.slow
def test_a_walker_who_turns_back_is_a_new_pass_at_once(tmp_path, assets):
    """She walks right to the far side and straight back (one seed rendered both ways:
    the same scene and walker, the second walk starting where the first ends): the
    first pass ends within a few frames of the turn and the second, in its own
    direction, starts soon after -- not a walker coasting on the other way for a second."""
    from mocap_bench.io.tables import read_posture_csv
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    for d in ("right", "left"):
        synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / d,
                   SynthSettings(seed=77, direction=d))
    a = [f for _, f in iter_frames(tmp_path / "right/video.mp4")]
    b = [f for _, f in iter_frames(tmp_path / "left/video.mp4")]
    ga = read_posture_csv(tmp_path / "right/gt_posture.csv")
    gb = read_posture_csv(tmp_path / "left/gt_posture.csv")
    assert abs(ga.xy[-1, 0] - gb.xy[0, 0]) < 15          # she turns on the spot
    H, W = a[0].shape[:2]
    video = tmp_path / "turn.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (W, H))
    for f in a + b:
        vw.write(f)
    vw.release()
    s = track_video(video, tmp_path / "t", progress=False)
    turn = len(a)
    assert [p["direction"] for p in s["passes"]] == [1, -1]
    assert turn - 2 <= s["passes"][0]["last"] <= turn + 8
    assert s["passes"][1]["first"] <= turn + 15
    t = read_posture_csv(tmp_path / "t/posture.csv")
    gt = np.vstack([ga.angles, gb.angles])
    legs = [2, 3, 4, 7, 8, 9]
    for lo, hi in ((0, turn), (turn, len(gt))):
        e, g = t.angles[lo:hi], gt[lo:hi]
        ok = np.all(np.isfinite(e), axis=1)
        assert ok.sum() > 0.75 * (hi - lo) - 15
        assert np.abs((e[ok] - g[ok] + 180) % 360 - 180)[:, legs].mean() < 4.0


@pytest.mark.slow
def test_a_shaking_camera_is_said_to_move(tmp_path, assets):
    """Each frame shifted at random by up to 3 px (hand-held): tracked, with a warning and
    summary.json camera_shift_px; by up to 6 px: one line saying the camera moves (not
    "nobody was tracked"); the still walk: no warning, a shift of ~0."""
    import subprocess
    import sys

    from mocap_bench.synth.sequence import SynthSettings, synthesize

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=77, direction="right"))
    frames = [f for _, f in iter_frames(seq / "video.mp4")]
    H, W = frames[0].shape[:2]
    rng = np.random.default_rng(0)
    out = {}
    for amp in (0, 3, 6):
        v = tmp_path / f"shake{amp}.mp4"
        vw = cv2.VideoWriter(str(v), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (W, H))
        for f in frames:
            dx, dy = rng.uniform(-amp, amp, 2) if amp else (0.0, 0.0)
            m = np.float32([[1, 0, dx], [0, 1, dy]])
            vw.write(cv2.warpAffine(f, m, (W, H), borderMode=cv2.BORDER_REFLECT))
        vw.release()
        out[amp] = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(v), "--out",
                                   str(tmp_path / f"t{amp}")], capture_output=True, text=True)
    assert out[0].returncode == 0 and "camera moves" not in out[0].stderr
    assert json.loads((tmp_path / "t0/summary.json").read_text())["camera_shift_px"] < 0.5
    assert out[3].returncode == 0 and "warning: the camera moves" in out[3].stderr
    assert json.loads((tmp_path / "t3/summary.json").read_text())["camera_shift_px"] > 1.44
    r = out[6]
    lines = [x for x in r.stderr.replace("\r", "\n").splitlines() if x.strip()
             and "tracking frame" not in x]
    assert r.returncode == 2 and "Traceback" not in r.stderr and not (tmp_path / "t6").exists()
    assert len(lines) == 1 and "the camera moves" in lines[0], r.stderr


def _write_vfr(src: str, dst, keep: list[int], fps: float) -> list[float]:
    """Re-encode frames ``keep`` of ``src`` into ``dst`` (MPEG-4 in .mp4) with each
    frame's own timestamp ``index / fps`` -- a phone's variable frame rate, frames
    dropped where it was busy.  Returns the timestamps (s)."""
    import fractions

    av = pytest.importorskip("av")
    kept = set(keep)
    frames = [f for i, f in iter_frames(src) if i in kept]
    out = av.open(str(dst), "w")
    tb = fractions.Fraction(1, 1000)
    st = out.add_stream("mpeg4", rate=int(round(fps)))
    st.width, st.height, st.pix_fmt = frames[0].shape[1], frames[0].shape[0], "yuv420p"
    st.codec_context.time_base = st.time_base = tb
    st.codec_context.bit_rate = 4_000_000
    for i, f in zip(keep, frames):
        vf = av.VideoFrame.from_ndarray(f, format="bgr24")
        vf.pts, vf.time_base = int(round(1000 * i / fps)), tb
        for p in st.encode(vf):
            out.mux(p)
    for p in st.encode():
        out.mux(p)
    out.close()
    return [i / fps for i in keep]


@pytest.mark.slow
def test_variable_frame_rate_trusts_the_timestamps(tmp_path, assets):
    """A walk rendered at 50 fps of which every 2nd frame is kept in its first half and
    every 3rd in its second (25 then 16.7 frames/s, as a phone drops its rate in the
    shade): posture.csv's time_s is each frame's timestamp, not its index over the
    average rate, and the velocities are derivatives over those times -- checked against
    the walker's own angular velocity at the same instants, and against the same angles
    differentiated over index / average rate."""
    from mocap_bench.io.tables import read_posture_csv, velocities
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    synthesize(assets / "deepmimic/0walk_forward.txt", tmp_path / "seq",
               SynthSettings(seed=47, fps=50.0))
    gt = read_posture_csv(tmp_path / "seq/gt_posture.csv")
    n = len(gt.frame)
    keep = list(range(0, n // 2, 2)) + list(range(n // 2 + (n // 2) % 2, n, 3))
    times = _write_vfr(str(tmp_path / "seq/video.mp4"), tmp_path / "vfr.mp4", keep, 50.0)
    track_video(tmp_path / "vfr.mp4", tmp_path / "t", progress=False)
    t = read_posture_csv(tmp_path / "t/posture.csv")
    assert len(t.frame) == len(keep)
    assert np.allclose(t.time_s, np.array(times) - times[0], atol=1e-3)
    s = json.loads((tmp_path / "t/summary.json").read_text())
    assert s["passes"] and s["frames"] == len(keep)
    ok = np.isfinite(t.velocities).all(axis=1) & np.isfinite(t.angles).all(axis=1)
    ok[:3] = ok[-3:] = False
    # posture.csv's velocities are the angles' derivative over those timestamps (the
    # derivative itself: tests/test_motion_io.py), not over index / the average rate
    legs = [2, 3, 7, 8]          # hips and knees
    over_t = velocities(t.angles, s["video_fps"], time_s=t.time_s)
    naive = velocities(t.angles, s["video_fps"])
    assert np.allclose(t.velocities[ok], over_t[ok], atol=0.02)
    half = np.array(keep) < n // 2
    for part, rate in ((ok & half, 25.0), (ok & ~half, 50.0 / 3)):
        ratio = np.median(naive[part][:, legs] / over_t[part][:, legs])
        assert ratio == pytest.approx(s["video_fps"] / rate, rel=0.05)
    lr = np.abs(t.angles[ok][:, legs] - gt.angles[np.array(keep)[ok]][:, legs]).mean()
    assert lr < 6.0
