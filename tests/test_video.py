"""Frame sources and resampling: one decoding pass, and a crop that equals the whole."""

import json

import cv2
import numpy as np
import pytest

from mocap_bench.errors import MocapError
from mocap_bench.video import FrameSource, iter_frames
from mocap_bench.vision.resample import halvings, scale_frame, scale_region


def _message_lines(stderr: str) -> list[str]:
    """The non-empty lines of a command's stderr other than its progress line (printed
    and cleared with carriage returns when tracking takes over a second)."""
    return [x for x in stderr.replace("\r", "\n").splitlines() if x.strip()
            and "tracking frame" not in x]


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
@pytest.mark.parametrize("copy", [True, False])
def test_frame_source_decodes_once_head_first(synth_right, threads, copy):
    # a reduced copy may be a view of the decoded frame: that frame is then never
    # decoded into again (the others' memory is reused for later frames)
    video = synth_right / "video.mp4"
    ref = [f for _, f in iter_frames(video)]
    src = FrameSource(video, threads)
    head = src.read_head(10, lambda f: f[::2, ::2].copy() if copy else f[::2, ::2], 0.5)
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
    assert r.coverage > 0.95 and r.swap_rate == 0.0 and r.legs < 4.0  # measured 1.64 (2.17 before eq. 6/7 per 1/25 s)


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
    lines = _message_lines(r.stderr)
    assert len(lines) == 1 and "toward or away from the camera" in lines[0], r.stderr
    assert not (tmp_path / "t").exists()


def _two_walkers(tmp_path, assets, scale: float = 0.6, b_direction: str = "left",
                 b_lead: int = 0):
    """Walker A (tall, walking right) and walker B (another motion and body, walking
    ``b_direction``, pasted at ``scale`` farther back: A hides B where they cross); B
    ``b_lead`` frames further into its walk than A (ahead of A in the same direction)."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    a, b = tmp_path / "a", tmp_path / "b"
    synthesize(assets / "deepmimic/0walk_forward.txt", a,
               SynthSettings(seed=61, direction="right", height_frac=0.6))
    synthesize(assets / "treadmill_events.c3d", b,
               SynthSettings(seed=62, direction=b_direction, height_frac=0.6))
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
    fb = fb[b_lead:] + [fb[-1]] * b_lead   # B's last frame: she has left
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
    bxy = np.concatenate([gb.xy[b_lead:], np.full((b_lead, 2), np.nan)])
    b_xy = bxy[:n] * np.array([small_w / W, small_h / H]) + np.array([xs, ys])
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
    # one line, once the progress line (shown when the set-up takes over a second on a
    # loaded machine, and cleared) is left out
    lines = _message_lines(r3.stderr)
    assert len(lines) == 1 and "--person 3" in lines[0], r3.stderr


@pytest.mark.slow
@pytest.mark.parametrize("pause", [0, 25])
def test_a_walker_who_turns_back_is_a_new_pass_at_once(tmp_path, assets, pause):
    """She walks right to the far side and straight back (one seed rendered both ways:
    the same scene and walker, the second walk starting where the first ends), at once
    or after standing still for ``pause`` frames: the first pass ends within a few
    frames of the turn and the second, in its own direction, starts soon after -- not a
    walker coasting on the other way for a second."""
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
    for f in a + [a[-1]] * pause + b:
        vw.write(f)
    vw.release()
    s = track_video(video, tmp_path / "t", progress=False)
    turn = len(a)
    assert [p["direction"] for p in s["passes"]] == [1, -1]
    assert turn - 2 <= s["passes"][0]["last"] <= turn + pause + 8
    assert s["passes"][1]["first"] <= turn + pause + 15
    t = read_posture_csv(tmp_path / "t/posture.csv")
    keep = np.r_[0:turn, turn + pause:len(t.frame)]   # the walking frames
    t.angles = t.angles[keep]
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
    lines = _message_lines(r.stderr)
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
    # (recomputed from the 2-decimal angles: the 5-frame Savitzky-Golay derivative's
    # coefficients (-2 -1 0 1 2) / 10 carry their +-0.005 rounding as up to 0.003 deg per
    # frame, over 0.04 s or more per frame here: 0.08 deg/s at most; the index-based
    # derivative differs from it by a factor of 1.5 to 2)
    assert np.allclose(t.velocities[ok], over_t[ok], atol=0.08)
    half = np.array(keep) < n // 2
    for part, rate in ((ok & half, 25.0), (ok & ~half, 50.0 / 3)):
        ratio = np.median(naive[part][:, legs] / over_t[part][:, legs])
        assert ratio == pytest.approx(s["video_fps"] / rate, rel=0.05)
    lr = np.abs(t.angles[ok][:, legs] - gt.angles[np.array(keep)[ok]][:, legs]).mean()
    assert lr < 6.0


def _rotate_mp4(path, degrees: int = 90) -> None:
    """Set an mp4's display rotation as a phone does: the track header's matrix (ISO
    14496-12 ``tkhd``), 90 degrees clockwise (the stored frames are shown turned)."""
    import struct

    b = bytearray(path.read_bytes())
    i = b.find(b"tkhd")
    assert i > 0
    # version/flags, then times, id, reserved, duration (20 bytes, 32 in version 1),
    # reserved (8), layer, alternate group, volume, reserved (8): the 3x3 matrix
    off = i + 8 + (32 if b[i + 4] == 1 else 20) + 16
    one, minus = 0x10000, 0xFFFF0000
    m = {90: (0, one, 0, minus, 0, 0, 0, 0, 0x40000000),
         270: (0, minus, 0, one, 0, 0, 0, 0, 0x40000000)}[degrees]
    b[off:off + 36] = struct.pack(">9I", *m)
    path.write_bytes(bytes(b))


@pytest.mark.slow
def test_a_rotated_portrait_phone_video_tracks_upright(tmp_path, assets):
    """A portrait phone video stored sideways with rotation metadata (the frames turned
    90 degrees, the mp4's display matrix turning them back): it is read upright
    (OpenCV applies the rotation), sized as shown, and tracks like the same walk stored
    upright."""
    from mocap_bench.evaluate import evaluate_files
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=48, size=(360, 480)))
    stored = tmp_path / "phone.mp4"
    vw = cv2.VideoWriter(str(stored), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (480, 360))
    for _, f in iter_frames(seq / "video.mp4"):
        vw.write(cv2.rotate(f, cv2.ROTATE_90_COUNTERCLOCKWISE))   # how the sensor stores it
    vw.release()
    _rotate_mp4(stored, 90)
    first = next(iter_frames(stored))[1]
    assert first.shape[:2] == (480, 360)                           # upright, portrait
    s = track_video(stored, tmp_path / "t", progress=False)
    assert s["video_size"] == [360, 480]
    r = evaluate_files(seq / "gt_posture.csv", tmp_path / "t/posture.csv")
    s0 = track_video(seq / "video.mp4", tmp_path / "t0", progress=False)
    r0 = evaluate_files(seq / "gt_posture.csv", tmp_path / "t0/posture.csv")
    assert s["direction"] == s0["direction"] == json.loads((seq / "meta.json").read_text())["direction"]
    assert r.coverage > 0.9 and r.swap_rate < 0.05 and r.legs < 5.0   # measured 3.76
    assert abs(r.legs - r0.legs) < 1.0                                 # upright: 4.07
    assert abs(s["body_height_px"] - s0["body_height_px"]) < 0.03 * s0["body_height_px"]


@pytest.mark.slow
def test_a_walker_cut_by_the_top_or_bottom_of_the_frame(tmp_path, assets):
    """The same walk with the frame's top cut through her head: one line saying so (was
    "nobody was tracked"), nothing written; cut through her shins: tracked, with a
    warning and summary.json cut_by_frame; uncut: cut_by_frame 0."""
    import subprocess
    import sys

    from mocap_bench.io.tables import read_posture_csv
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    seq = tmp_path / "seq"
    synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=49))
    meta = json.loads((seq / "meta.json").read_text())
    gt = read_posture_csv(seq / "gt_posture.csv")
    H = meta["body_height_px"]
    feet = float(np.nanmedian(gt.xy[:, 1])) + 0.53 * H      # her soles, roughly
    frames = [f for _, f in iter_frames(seq / "video.mp4")]
    cuts = {"top": (int(feet - 0.93 * H), None), "bottom": (0, int(feet - 0.12 * H)),
            "none": (0, None)}
    out = {}
    for name, (y0, y1) in cuts.items():
        v = tmp_path / f"{name}.mp4"
        part = [np.ascontiguousarray(f[y0:y1]) for f in frames]
        vw = cv2.VideoWriter(str(v), cv2.VideoWriter_fourcc(*"mp4v"), 25.0,
                             (part[0].shape[1], part[0].shape[0]))
        for f in part:
            vw.write(f)
        vw.release()
        out[name] = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "track", str(v),
                                    "--out", str(tmp_path / f"t_{name}")],
                                   capture_output=True, text=True)
    r = out["top"]
    lines = _message_lines(r.stderr)
    assert r.returncode == 2 and "Traceback" not in r.stderr and not (tmp_path / "t_top").exists()
    assert len(lines) == 1 and "cut off by the frame's top edge" in lines[0], lines
    r = out["bottom"]
    assert r.returncode == 0 and "feet left the frame's bottom edge" in r.stderr
    s = json.loads((tmp_path / "t_bottom/summary.json").read_text())
    assert s["cut_by_frame"]["bottom"] > 0.8 and s["cut_by_frame"]["top"] == 0
    r = out["none"]
    assert r.returncode == 0 and "warning" not in r.stderr
    s = json.loads((tmp_path / "t_none/summary.json").read_text())
    assert s["cut_by_frame"] == {"top": 0.0, "bottom": 0.0}


@pytest.mark.slow
def test_walks_in_out_and_in_again(tmp_path, assets):
    """She crosses right to left, leaves, and comes back left to right: two passes in
    summary.json, each in its own direction, each tracked (legs against her own
    angles).  She comes back in where she went out, the first pass ending as a turn-back
    within 0.3 s."""
    from mocap_bench.io.tables import read_posture_csv
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    clips, gts = [], []
    for k, d in enumerate(("left", "right")):
        seq = tmp_path / f"c{k}"
        synthesize(assets / "deepmimic/0walk_forward.txt", seq, SynthSettings(seed=500, direction=d))
        clips.append([f for _, f in iter_frames(seq / "video.mp4")])
        gts.append(read_posture_csv(seq / "gt_posture.csv"))
    v = tmp_path / "both.mp4"
    H, W = clips[0][0].shape[:2]
    vw = cv2.VideoWriter(str(v), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (W, H))
    for f in clips[0] + clips[1]:
        vw.write(f)
    vw.release()
    s = track_video(v, tmp_path / "t", progress=False)
    assert [p["direction"] for p in s["passes"]] == [-1, 1]
    n0 = len(clips[0])
    # where she left is where she comes back: the turn-back test ends the first pass
    # within 0.3 s of her return
    assert n0 - 5 < s["passes"][0]["last"] < n0 + 8 < s["passes"][1]["first"] + 8
    t = read_posture_csv(tmp_path / "t/posture.csv")
    legs = [2, 3, 7, 8]
    for k, (a, b) in enumerate(((0, n0), (n0, len(t.frame)))):
        est = t.angles[a:b]
        ok = np.isfinite(est).all(axis=1)
        assert ok.mean() > 0.8, k
        err = np.abs(est[ok][:, legs] - gts[k].angles[ok][:, legs]).mean()
        assert err < 5.0, (k, err)


@pytest.mark.slow
def test_two_walkers_in_the_same_direction(tmp_path, assets):
    """Both walk right, the small one farther back at its own pace (A passes B): the
    default track stays on A, ``--person 2`` on B, neither jumps to the other."""
    from mocap_bench.io.tables import read_posture_csv
    from mocap_bench.tracking.run import track_video
    from mocap_bench.tracking.tracker import TrackerSettings

    video, a, b, b_xy = _two_walkers(tmp_path, assets, b_direction="right", b_lead=20)
    ha = json.loads((a / "meta.json").read_text())["body_height_px"]
    a_xy = read_posture_csv(a / "gt_posture.csv").xy
    for person, want, h in ((1, a_xy, ha), (2, b_xy, 0.6 * ha)):
        out = tmp_path / f"t{person}"
        s = track_video(video, out, progress=False, settings=TrackerSettings(person=person))
        p = read_posture_csv(out / "posture.csv")
        n = min(len(want), len(p.xy))
        there = np.isfinite(want[:n, 0])               # B has left at the end
        ok = np.isfinite(p.xy[:n, 0]) & there
        err = np.abs(p.xy[:n, 0][ok] - want[:n, 0][ok])
        assert ok.sum() > 0.6 * there.sum() and err.max() < 0.15 * h, (person, ok.sum(), err.max(), h)
        assert s["direction"] == 1
