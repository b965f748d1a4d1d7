import json

import cv2
import numpy as np
import pytest

from mocap_bench.body import forward_keypoints
from mocap_bench.io.tables import read_posture_csv
from mocap_bench.pinhole import Lens
from mocap_bench.synth.sequence import SynthSettings, synthesize
from mocap_bench.synth.truth import true_shape
from mocap_bench.vision.background import median_background
from mocap_bench.vision.blobs import Blob, BlobFollower, find_blobs
from mocap_bench.vision.pef import LIMB_SEGMENTS, limb_context, log_pef
from mocap_bench.vision.pipeline import FramePipeline
from mocap_bench.vision.silhouette import SilhouetteParams, foreground_mask, smoothed, smoothing_sigma


@pytest.fixture(scope="module")
def walks(tmp_path_factory, assets):
    out = []
    for motion, seed, direction in (("deepmimic/0walk_forward.txt", 21, "left"),
                                    ("treadmill_events.c3d", 22, "right")):
        d = tmp_path_factory.mktemp("vision") / f"{seed}"
        synthesize(assets / motion, d, SynthSettings(seed=seed, direction=direction))
        out.append(d)
    return out


@pytest.mark.slow
def test_pef_peaks_at_the_true_pose(walks):
    """Over many frames and both directions, each observable limb's PEF maximum (searched
    on a 1-degree grid of +-6 degrees per joint, the rest of the body at the truth) sits
    at the ground truth: median error within 3 degrees per joint, every keypoint of the
    limb within 2 px in most frames.

    Measured by ``python scripts/pef_peaks.py`` (5 sequences, +-8 deg grid; observable
    frames): median error 1-2 deg per joint; keypoints within 2 px in 96 % (near legs),
    99 % (far legs), 92 % (near arms); within 3 deg per joint: hip 100 %, knee 80 %,
    ankle 82-96 %, shoulder 92 %, elbow 78 %.  The thresholds below sit a little under
    that.  The far arm behind the trunk is observable in almost no frame (2 of 107) and
    is left to the motion model, as in the paper.  On these two walks, every 2nd frame
    (the foot a heel-to-toe shoe, body.foot_cone): legs median 1/2/1 deg, within 3 deg
    99/78/90 %; near arms 1/3 deg, within 3 deg 97/56 % (39 frames; every 4th frame
    gave 19, too few for a stable median).
    """
    from mocap_bench.vision.pef_check import limb_peaks, summarize

    peaks = [p for d in walks for p in limb_peaks(d, every=2, half_width=6.0)]
    assert {p.near for p in peaks} == {True, False}
    groups = {
        "legs": ([p for p in peaks if p.limb.endswith("leg") and p.observable], (0.9, 0.6, 0.7)),
        "near arms": ([p for p in peaks if p.limb.endswith("arm") and p.near and p.observable],
                      (0.75, 0.55)),
    }
    for name, (ps, floors) in groups.items():
        s = summarize(ps)
        assert s["frames"] >= 15, name
        assert np.all(s["median_deg"] <= 3.0), (name, s)
        assert s["within2_px"] >= 0.85, (name, s)
        assert np.all(s["within3_deg"] >= floors), (name, s)


@pytest.mark.slow
def test_pef_is_vectorized_consistently(walks):
    d = walks[0]
    meta = json.loads((d / "meta.json").read_text())
    gt = read_posture_csv(d / "gt_posture.csv").posture
    o = [o for o in FramePipeline(d / "video.mp4").frames(0, 25)][-1]
    shape = true_shape(d)
    ctx = limb_context(o.feats, gt[24], shape, meta["direction"], "l_arm")
    P = np.tile(gt[24], (50, 1))
    P[:, 2:4] += np.random.default_rng(0).normal(0, 8, (50, 2))
    batch = log_pef(o.feats, ctx, P, shape, meta["direction"])
    one = np.array([log_pef(o.feats, ctx, p[None], shape, meta["direction"])[0] for p in P])
    assert batch.shape == (50,) and np.allclose(batch, one, atol=1e-5)
    assert np.argmax(batch) == np.argmax(one)


@pytest.mark.slow
def test_pef_fast_paths_agree_with_the_reference(walks):
    """limb_errors' fast paths (a limb's chain, the whole body with its head, by shifts)
    give the reference evaluation's errors (pef._generic_errors, from the keypoints and
    body.cone_ends) to float32 rounding: every limb of both walks (both directions),
    postures scattered +-25 deg and +-4 px about the truth, with the orientation term
    and without, with an occlusion map and without; and the body at 15 shifts -- upright
    and leaning (``BodyShape.lean``: the shoulders, trunk and head turned), and through a
    lens (``pinhole.Lens``: each side's limbs scaled about a principal point)."""
    rng = np.random.default_rng(8)
    for d in walks:
        meta = json.loads((d / "meta.json").read_text())
        gt = read_posture_csv(d / "gt_posture.csv").posture
        o = [o for o in FramePipeline(d / "video.mp4").frames(0, 30)][-1]
        shape, dr = true_shape(d), meta["direction"]
        W, H = meta["size"]
        for sh in (shape, shape.leaning(-9.0 if dr > 0 else 7.0)):
            _fast_paths_agree(o, gt[29], sh, dr, rng)
        # her sides at their depths (pinhole.Lens): the limbs through a lens, the arms
        # with the legs' share and without
        for share in (1.0, 0.0):
            _fast_paths_agree(o, gt[29], shape, dr, rng, Lens(0.03, (0.3 * W, 0.6 * H), share))


def _fast_paths_agree(o, truth: np.ndarray, shape, dr: int, rng, lens=None) -> None:
    from dataclasses import replace

    from mocap_bench.vision.pef import (PefParams, _generic_errors, body_context, lean_errors,
                                        limb_errors, torso_template)

    P = np.tile(truth, (40, 1))
    P[:, :2] += rng.normal(0, 4, (40, 2))
    P[:, 2:] += rng.normal(0, 25, (40, 10))
    sh = rng.normal(0, 6, (15, 2))
    for p in (PefParams(), PefParams(orient=0.0)):
        occl = (rng.random((o.feats.shape[0] + 2, o.feats.shape[1] + 2, 1)) > 0.6)
        body = body_context(o.feats, dr, p)
        ctxs = [limb_context(o.feats, truth, shape, dr, limb, p) for limb in LIMB_SEGMENTS]
        for ctx in ctxs + [body, replace(body, omap=occl.astype(np.float32))]:
            fast = limb_errors(o.feats, ctx, P, shape, dr, p, lens=lens)
            ref = _generic_errors(o.feats, ctx, P, shape, dr, p, lens=lens)
            # (remap reads at 1/32 pixel: a point 1e-5 px off can cross a step of it)
            assert np.allclose(fast, ref, atol=5e-4), ctx.limb
            assert np.ptp(ref[0]) > 0.05 and np.ptp(ref[1]) > 0.02   # not a flat case
            if lens is not None and (lens.arm_share or not ctx.limb.endswith("arm")):
                assert not np.allclose(fast, limb_errors(o.feats, ctx, P, shape, dr, p))
        fast = limb_errors(o.feats, body, P[:1], shape, dr, p, shifts=sh, lens=lens)
        ref = _generic_errors(o.feats, body, P[:1], shape, dr, p, shifts=sh, lens=lens)
        assert fast[0].shape == (15,) and np.allclose(fast, ref, atol=5e-4)
        if lens is not None:
            # a delta per posture (the tracker's five candidates in one call) is each
            # posture at its own delta
            ds = np.linspace(0.0, 0.05, len(P))
            many = replace(lens, delta=ds)
            for ctx in ctxs:
                fast = np.array(limb_errors(o.feats, ctx, P, shape, dr, p, lens=many))
                ref = np.array([limb_errors(o.feats, ctx, P[i:i + 1], shape, dr, p,
                                            lens=replace(lens, delta=float(d)))
                                for i, d in enumerate(ds)])[..., 0].T
                assert np.allclose(fast, ref, atol=5e-4), ctx.limb
                assert np.allclose(fast, _generic_errors(o.feats, ctx, P, shape, dr, p,
                                                         lens=many), atol=5e-4), ctx.limb
            continue   # the lean's one pass is the trunk's and head's: on her mid-plane
        # the trunk and head at five leans in one pass (the tracker's lean estimate)
        leans = np.array([-9.0, -3.0, 0.0, 2.5, 8.0])
        for ctx in (replace(body, limb="torso", template=torso_template(p)),
                    replace(body, limb="torso", template=torso_template(p),
                            omap=occl.astype(np.float32))):
            fast = lean_errors(o.feats, ctx, P[:1], shape, dr, leans, p)
            ref = np.array([_generic_errors(o.feats, ctx, P[:1], shape.leaning(v), dr, p)
                            for v in leans])[..., 0].T
            assert fast[0].shape == (5,) and np.allclose(fast, ref, atol=5e-4)
            assert np.ptp(ref[0]) > 0.01


@pytest.mark.slow
def test_median_background_ignores_the_walker(walks):
    d = walks[1]
    bg = median_background(d / "video.mp4")
    ref = cv2.imread(str(d / "background.png"))
    diff = np.abs(bg.astype(int) - ref.astype(int)).max(axis=2)
    assert np.mean(diff > 30) < 0.005  # the walker leaves no ghost


def test_shadow_suppressed_object_kept():
    rng = np.random.default_rng(0)
    bg = np.clip(rng.normal(140, 4, (120, 160, 3)), 0, 255).astype(np.uint8)
    f = bg.copy()
    f[20:80, 40:60] = (30, 160, 40)                         # an object
    f[80:90, 30:110] = (f[80:90, 30:110] * 0.6).astype(np.uint8)  # its shadow
    m = foreground_mask(f, bg)
    assert m[25:75, 45:55].mean() > 0.95
    assert m[82:88, 65:105].mean() < 0.05


def test_fragments_join_and_follower_prefers_the_walker():
    H, W = 200, 300
    follower = BlobFollower((W, H))
    chosen = None
    for t in range(20):
        m = np.zeros((H, W), np.uint8)
        x = 40 + 4 * t                                     # walker: steady sideways
        m[40:60, x:x + 14] = 1                             # head, split from the body
        m[63:120, x - 6:x + 20] = 1                        # trunk
        m[120:170, x - 10 - t % 5:x] = 1                   # legs apart
        m[120:170, x + 14:x + 24 + t % 5] = 1
        j = 230 + (3 if t % 2 else -3)                     # jumper: on the spot, bobbing
        m[50 + (t % 3) * 8:150 + (t % 3) * 8, j:j + 30] = 1
        m[60 + (t % 3) * 8:150 + (t % 3) * 8, j + 8:j + 22] = 0  # a person, not a panel
        blobs, _ = find_blobs(m, 50)
        assert len(blobs) == 2                             # head joined to its body
        b = follower.update(blobs)
        if b is not None:
            chosen = b
    assert chosen is not None and chosen.cx < 200 and follower.direction == 1


def test_a_trunk_and_shoes_a_leg_apart_are_one_person_of_the_expected_height():
    """Trousers of the wall's and the floor's grey leave a trunk and a pair of shoes 45 px
    apart (tuning walk 226 low_contrast: nobody was ever tracked).  With the expected
    height (150 px) they are one blob of the union's height, and the follower takes it;
    without it, or when the union would be taller than 1.2 x the expected height, or
    when the parts stand side by side, they stay apart."""
    H, W = 220, 400

    def frame(x: int, dx_shoes: int = 0, stride: int = 0) -> np.ndarray:
        m = np.zeros((H, W), np.uint8)
        m[30:48, x + 2:x + 16] = 1                       # head
        m[50:140, x - 2:x + 20] = 1                      # trunk and arms
        m[185:196, x - 12 + dx_shoes - stride:x + 34 + dx_shoes + stride] = 1  # the shoes
        return m

    blobs, _ = find_blobs(frame(100), 50)
    assert len(blobs) == 2                               # the old gap rule: apart
    blobs, _ = find_blobs(frame(100), 50, person_h=150.0)
    assert len(blobs) == 1 and blobs[0].y0 == 30 and blobs[0].y1 == 196
    assert blobs[0].legs_gap                             # her legs are not in it
    assert not find_blobs(frame(100)[:150], 50, person_h=150.0)[0][0].legs_gap
    assert len(find_blobs(frame(100), 50, person_h=120.0)[0]) == 2   # 166 px > 1.2 x 120
    assert len(find_blobs(frame(100, dx_shoes=70), 50, person_h=150.0)[0]) == 2  # beside
    follower = BlobFollower((W, H))
    chosen = [follower.update(find_blobs(frame(60 + 4 * t, stride=2 * (t % 5)), 50,
                                         person_h=150.0)[0])
              for t in range(20)]
    assert any(b is not None and b.h >= 160 for b in chosen) and follower.direction == 1
    follower = BlobFollower((W, H))
    assert all(follower.update(find_blobs(frame(60 + 4 * t, stride=2 * (t % 5)), 50)[0]) is None
               for t in range(20))


def test_growing_steadily_is_walking_toward_the_camera():
    """A blob 1 % taller every frame (or shorter: walking away) trends along a line of
    log height; a side-view walker's height swings by 2 % over a step, or jumps where
    her shoes join and leave the blob, and does not."""
    from mocap_bench.vision.blobs import _grows_steadily

    k = np.arange(15)
    assert _grows_steadily(120.0 * 1.01 ** k) and _grows_steadily(140.0 * 0.99 ** k)
    assert not _grows_steadily(120.0 * 1.003 ** k)                 # under 0.5 % a frame
    assert not _grows_steadily(128.0 * (1 + 0.02 * np.sin(2 * np.pi * k / 18)))
    jumps = np.where(np.random.default_rng(3).random(15) < 0.5, 110.0, 130.0)
    assert not _grows_steadily(jumps)
    assert not _grows_steadily(120.0 * 1.01 ** k[:9])             # too few frames


def test_a_walker_lost_soon_after_she_was_found_is_refound_at_her_real_pace():
    """Found half behind a pole, the part of her that shows moves at a fraction of her
    pace; lost soon after, she must be re-found when she walks on at her own pace (a
    static-pole tuning walk was lost for 26 frames).  A pace measured over a long clean
    follow still rules out a candidate three times as fast."""
    H, W = 200, 400

    def person(x: int) -> np.ndarray:
        m = np.zeros((H, W), np.uint8)
        s = _stride(x)
        m[40:60, x:x + 14] = 1                             # head
        m[63:120, x - 6:x + 20] = 1                        # trunk
        m[120:170, x - 10 - s:x] = 1                       # legs apart
        m[120:170, x + 14:x + 24 + s] = 1
        return m

    def refound_after(slow_frames: int) -> int | None:
        f = BlobFollower((W, H))
        x = 40
        for _ in range(slow_frames):                       # 2 px a frame: found
            x += 2
            f.update(find_blobs(person(x), 50)[0])
        assert f.walker is not None
        for _ in range(10):                                # hidden: lost
            f.update([])
        assert f.walker is None and f.memory is not None
        for t in range(12):                                # 6 px a frame, her own pace
            x += 6
            if f.update(find_blobs(person(x), 50)[0]) is not None:
                return t
        return None

    t = refound_after(8)
    assert t is not None and t <= 8
    assert refound_after(30) is None


def test_a_walker_clear_of_what_merged_with_her_is_followed_at_her_own_pace():
    """A pace dragged down while something merged with her (a panel and a pole cut her
    on a tuning walk: 2.2 -> 1.2 px a frame for her 3) flags every later frame as a
    merge, and the box drifts off her.  Her own blob walking steadily her way for a
    confirmation span clears it: the follower takes her own pace again."""
    H, W = 200, 400

    def person(x: int) -> np.ndarray:
        m = np.zeros((H, W), np.uint8)
        s = _stride(x)
        m[40:60, x:x + 14] = 1
        m[63:120, x - 6:x + 20] = 1
        m[120:170, x - 10 - s:x] = 1
        m[120:170, x + 14:x + 24 + s] = 1
        return m

    f = BlobFollower((W, H))
    x = 40
    for _ in range(10):
        x += 4
        f.update(find_blobs(person(x), 50)[0])
    assert f.walker is not None and abs(f.vx - 4) < 0.5
    f.vx = 1.0                                        # dragged down by a merge
    seen = []
    for _ in range(14):
        x += 4
        seen.append((f.update(find_blobs(person(x), 50)[0]) is not None, f.occluded))
    assert all(ok for ok, _ in seen)
    assert seen[0][1]                                 # at first: a jump, so a merge
    assert not f.occluded and abs(f.vx - 4) < 0.5     # then her own pace again
    assert abs(f.predicted()[0] - (x + 4 + 7)) < 8    # the box on her


def test_a_panel_carried_past_is_not_the_walker():
    """A tall striped panel moving steadily (the renderer's occluder in grey) passes
    every other test of a walker; its top is as wide as the rest of it."""
    H, W = 200, 400
    follower = BlobFollower((W, H))
    chosen = []
    for t in range(25):
        m = np.zeros((H, W), np.uint8)
        p = 20 + 5 * t                                     # panel: faster, striped
        m[30:170, p:p + 36] = 1
        for yy in range(36, 160, 12):                      # texture of the background's
            m[yy:yy + 8, p + 4:p + 16] = 0                 # grey: it fills ~70 % of its
            m[yy:yy + 8, p + 20:p + 32] = 0                # box, as a person does
        x = 360 - 3 * t                                    # walker, the other way
        m[40:58, x:x + 12] = 1                             # head
        m[60:118, x - 6:x + 18] = 1                        # trunk
        m[118:170, x - 10 - t % 7:x] = 1                   # legs apart
        m[118:170, x + 12:x + 22 + t % 7] = 1
        blobs, _ = find_blobs(m, 50)
        b = follower.update(blobs)
        if b is not None:
            chosen.append(b)
    # (the panel is faster and taller: without the head test it would be chosen)
    assert chosen and all(b.cx > 200 for b in chosen) and follower.direction == -1


def test_a_walker_is_chosen_over_a_rigid_candidate_of_her_height():
    """A panel of her height whose top matched the wall reads as shaped like a person
    (head fraction 0.3-0.5) and walks steadily sideways; it is as wide in every frame
    (42 px, dark_on_light seed 284 at 854x480, where it was chosen over her: as tall,
    the first in the list).  A walker's stride widens and narrows her: she is chosen.
    Alone, the rigid one is still chosen -- a strip of her beside a wide pole is as
    steady -- and with ``rigid=1.0`` the panel, listed first, is chosen again."""
    H, W = 200, 400

    def shape(m: np.ndarray, x: int, s: int) -> None:
        m[40:60, x:x + 14] = 1
        m[63:120, x - 6:x + 20] = 1
        m[120:170, x - 10 - s:x] = 1
        m[120:170, x + 14:x + 24 + s] = 1

    def chosen(walker: bool, **kw) -> float | None:
        f = BlobFollower((W, H), **kw)
        for t in range(30):
            m = np.zeros((H, W), np.uint8)
            shape(m, 40 + 4 * t, 4)                          # rigid, walking right
            if walker:
                x = 340 - 4 * t
                shape(m, x, _stride(x))                      # her, walking left
            b = f.update(find_blobs(m, 50)[0])
            if b is not None:
                return b.cx
        return None

    assert chosen(True) > 200 and chosen(False) < 200 and chosen(True, rigid=1.0) < 200


def test_a_merge_ends_only_on_a_blob_of_her_shape():
    """While a panel carried past is merged with her, a frame whose blob is the panel
    alone (her height, where she is predicted, its top as wide as its bottom) passed the
    merge tests now and then: the anchor jumped onto the panel and her pace became its
    pace (HD occluder walks: the skeleton on the panel for 60 frames).  The merge goes
    on through such a frame, and ends on her own blob."""
    blob = _walker_blob
    f = BlobFollower((640, 240))
    x = 500
    for t in range(14):                        # followed clean, 4 px a frame leftward
        x -= 4
        s = _stride(x) // 2
        f.update([blob(x - s, x + 36 + s)])
    assert f.walker is not None and not f.occluded
    for t in range(6):                         # the panel joins her: one wide group
        x -= 4
        f.update([blob(x - 20, x + 60)])
        assert f.occluded
    anchor = f.anchor
    x -= 4
    panel = Blob(x, 40, x + 36, 200, 36 * 160, x + 18.0, 120.0, 1, 0.95)
    assert f.update([panel]) is panel and f.occluded and f.anchor is anchor
    x -= 4
    f.update([blob(x, x + 36)])                # she steps out of it, whole
    assert not f.occluded and f.anchor is not anchor


def test_her_centroid_going_down_behind_something_is_not_extrapolated_through_a_merge():
    """As her top goes behind something her centroid moves down, 4 px a frame on a tuning
    walk (creases 223, an occluder).  Carried on through the merge after it, the
    predicted box left her and she was lost when she came out; a side-view walker does
    not move up or down, so her vertical pace is extrapolated for one frame at most."""
    f = BlobFollower((640, 240))
    x = 500
    for t in range(14):
        x -= 4
        s = _stride(x) // 2
        f.update([_walker_blob(x - s, x + 36 + s)])
    for top in (52, 64, 76):                   # her top hidden, more and more
        x -= 4
        f.update([Blob(x, top, x + 36, 200, 36 * (200 - top) // 2, x + 18.0,
                       0.5 * (top + 200) + 10, 1, 0.5)])
    for t in range(18):                        # merged with what hides her
        x -= 4
        f.update([Blob(x - 30, 30, x + 60, 200, 90 * 170 // 2, x + 15.0, 115.0, 1, 0.5)])
        assert f.walker is not None
    x -= 4
    assert f.update([_walker_blob(x, x + 36)]) is not None     # she comes out: still hers
    assert abs(f.predicted()[1] - 120.0) < 20


def test_head_fraction_person_against_panel():
    from mocap_bench.vision.blobs import head_fraction

    person = np.zeros((100, 60), bool)
    person[0:13, 25:37] = True       # head
    person[13:55, 20:42] = True      # trunk
    person[55:100, 8:20] = True      # legs in stride
    person[55:100, 40:55] = True
    panel = np.zeros((100, 30), bool)
    panel[:, :] = True
    panel[::9] = False               # stripes of the background's grey
    assert head_fraction(person) < 0.5
    assert head_fraction(panel) > 0.95


@pytest.mark.slow
@pytest.mark.parametrize("size", [(384, 288), (768, 576)])
def test_working_scale_makes_features_size_independent(tmp_path, assets, size):
    d = tmp_path / "seq"
    synthesize(assets / "deepmimic/humanoid3d_walk.txt", d,
               SynthSettings(seed=9, size=size, max_frames=20, height_frac=0.55))
    fp = FramePipeline(d / "video.mp4")
    o = [o for o in fp.frames()][-1]
    assert o.feats is not None
    h = o.blob.h
    assert 110 <= h <= 150  # ~WORK_HEIGHT whatever the video size


@pytest.mark.slow
def test_real_video_walker_followed_and_not_hijacked(assets):
    fp = FramePipeline(assets / "sports2d_demo.mp4")
    boxes = {}
    for o in fp.frames(0, 200):
        boxes[o.index] = o.blob_video()
    seen = [i for i in range(60, 181) if boxes[i] is not None]
    assert len(seen) >= 0.9 * 121  # measured 113 of 121: a few fragmented frames are coasted
    cx = np.array([0.5 * (boxes[i][0] + boxes[i][2]) for i in seen])
    assert cx[0] > 1200 and cx[-1] < 500                    # right to left across the frame
    assert np.all(np.diff(cx[::10]) < 0)                     # steadily leftward
    heights = np.array([boxes[i][3] - boxes[i][1] for i in seen])
    assert np.median(heights) > 330                          # a whole person, ~350-450 px
    late = [boxes[i] for i in range(186, 199) if boxes[i] is not None]
    assert late and all(0.5 * (b[0] + b[2]) < 500 for b in late)  # still her, not the man (x > 600)


def test_limb_chain_matches_the_full_kinematics():
    from mocap_bench.body import BodyShape
    from mocap_bench.body import cone_ends
    from mocap_bench.vision.pef import _template, limb_chain, PefParams

    rng = np.random.default_rng(5)
    shape = BodyShape.from_height(130.0)
    P = np.c_[rng.uniform(50, 150, (20, 2)), rng.uniform(-40, 40, (20, 10))]
    for direction in (1, -1):
        k = forward_keypoints(P, shape, direction)
        for limb, segs in LIMB_SEGMENTS.items():
            t = _template(segs, PefParams())
            p0, d = limb_chain(P, shape, direction, limb)
            a, b = cone_ends(k, shape, direction, t.seg)
            assert np.allclose(p0, a, atol=1e-3)
            assert np.allclose(d, b - a, atol=1e-3)


def test_temporal_median_is_the_per_pixel_median():
    from mocap_bench.vision.background import temporal_median

    rng = np.random.default_rng(3)
    for n, shape in ((5, (7, 9, 3)), (8, (6, 4)), (41, (5, 5, 3))):
        frames = [rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(n)]
        a = np.stack(frames)
        want = np.sort(a, axis=0)[n // 2]   # upper median for an even count
        got = temporal_median(frames)
        assert got.dtype == np.uint8 and got.shape == shape
        assert np.array_equal(got, want)


def test_width_scale_measures_the_trunk():
    """The radii scale recovered from model silhouettes drawn wider or thinner: within
    8 % with the arms hanging, within 15 % with them swung 15 degrees (their elbows then
    stick out of the trunk's outline in some of the measured rows)."""
    from mocap_bench.body import BodyShape, SEGMENT_NAMES
    from mocap_bench.vision.bodysize import width_scale
    from mocap_bench.vision.pef import _raster

    H = 128.0
    hanging = np.array([0, 5, 20, 5, 0, 0, 5, -10, 10, 5], float)
    swung = np.array([15, 20, 20, 5, 0, -15, 20, -10, 10, 5], float)
    for w, angles, tol in ((0.85, hanging, 0.08), (1.0, hanging, 0.08), (1.3, hanging, 0.08),
                           (0.85, swung, 0.15), (1.3, swung, 0.15)):
        pose = np.r_[60.0, 0.0, angles]
        shape = BodyShape.from_height(H, width=w)
        post = pose.copy()
        post[1] = 10 + shape.trunk + shape.neck + 2 * shape.head_radius  # head top at y ~ 10
        k = forward_keypoints(post[None], shape, 1)[0]
        sil = _raster((170, 120), k, shape, 1, list(SEGMENT_NAMES) + ["head"])
        rows = np.flatnonzero(sil.any(1))
        est = width_scale([sil], [float(rows[-1] - rows[0] + 1)])
        assert abs(est - w) < tol * w, (w, est)
    assert np.isnan(width_scale([np.zeros((10, 10))], [10.0]))


def test_dark_trousers_on_a_light_textured_floor_are_not_shadow():
    """Grayscale: dark clothes have the background's chromaticity and a shadow-like
    brightness ratio; they replace the floor's texture, a shadow keeps it."""
    rng = np.random.default_rng(1)
    tex = cv2.GaussianBlur(rng.normal(0, 25, (120, 160)), (0, 0), 1.0)
    g = np.clip(170 + tex, 0, 255)
    bg = np.repeat(g[..., None], 3, 2).astype(np.uint8)
    f = bg.astype(float)
    f[20:100, 40:60] = 60.0 + rng.normal(0, 1.5, (80, 20, 1))      # dark trousers, smooth
    f[90:100, 70:140] *= 0.55                                       # a shadow, texture kept
    f = np.clip(f, 0, 255).astype(np.uint8)
    m = foreground_mask(f, bg)
    assert m[25:95, 44:56].mean() > 0.95
    assert m[92:98, 80:135].mean() < 0.1


def test_low_contrast_shirt_joined_to_strong_parts_is_kept():
    """Hysteresis: a shirt 9 grey levels off the wall survives where it joins the
    high-contrast legs; isolated weak noise of the same size does not."""
    bg = np.full((120, 160, 3), 120, np.uint8)
    f = bg.copy()
    f[10:60, 40:60] = 129          # shirt, weak
    f[60:110, 42:58] = 40          # trousers, strong
    f[20:40, 110:130] = 129        # something weak on its own
    m = foreground_mask(f, bg)
    assert m[15:55, 44:56].mean() > 0.9 and m[65:105, 45:55].mean() > 0.95
    assert m[22:38, 112:128].mean() < 0.05
    # any positive k_weak joins them (a weak threshold of max(6, k_weak sigma))
    m = foreground_mask(f, bg, SilhouetteParams(k_weak=0.8))
    assert m[15:55, 44:56].mean() > 0.9
    m = foreground_mask(f, bg, SilhouetteParams(k_weak=0.0))     # off: the shirt is lost
    assert m[15:55, 44:56].mean() < 0.05


def test_a_forearm_the_silhouette_lost_is_in_the_edges():
    """A forearm held out, 3 px wide and 18 grey levels off a plain wall, outside the
    walker's silhouette (it fell apart there): with the background its outline is in
    the edge map (the difference image's edges beyond the band), without it not; the
    wall's own texture, in the background, gives no edges; inside the band the edges
    are the image's alone."""
    from mocap_bench.vision.features import extract_features

    rng = np.random.default_rng(3)
    wall = np.clip(150 + cv2.GaussianBlur(rng.normal(0, 30, (120, 160)), (0, 0), 1.2), 0, 255)
    bg = np.repeat(wall[..., None], 3, 2).astype(np.uint8)
    f = bg.copy()
    f[20:110, 40:60] = 60                                # the body
    f[50:53, 66:90] = np.clip(bg[50:53, 66:90].astype(int) + 18, 0, 255)   # the forearm
    sil = np.zeros((120, 160), np.uint8)
    sil[20:110, 40:60] = 1                               # the silhouette: the body only
    box = (0, 0, 160, 120)
    with_bg = extract_features(f, sil, box, 1.0, bg_w=bg)
    plain = extract_features(f, sil, box, 1.0)
    rows = with_bg.edges[46:57, 70:88]                   # the forearm: rows 50-52
    assert rows[:2].sum() + rows[-2:].sum() == 0         # nothing off the forearm
    assert rows[3:5].any(0).mean() > 0.9 and rows[6:8].any(0).mean() > 0.9   # its two sides
    assert plain.edges[47:56, 70:88].sum() == 0
    assert with_bg.dt[51, 70:88].max() <= 2.0 and plain.dt[51, 70:88].min() > 5.0
    far = np.ones((120, 160), bool)
    far[10:120, 30:100] = False                          # away from the walker and arm
    assert with_bg.edges[far].sum() == 0
    band = cv2.dilate(sil, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))) > 0
    assert np.array_equal(with_bg.edges[band], plain.edges[band])


def test_the_box_follows_her_own_blob_when_she_turns():
    """She walks left, turns on the spot and walks right, her stride wide (a blob 1.4 times
    her median width).  While her own blob walks back the follower must look where it
    goes, not where her old pace from the last clean blob would have taken her (that box
    drifts off her at twice her pace a frame).  The turn is seen at her fifth frame back
    (measured: t = 24; within 6 frames asserted) and she is never lost."""
    H, W = 240, 400
    follower = BlobFollower((W, H))
    turned_at, x = None, 300.0
    for t in range(40):
        v = -5.0 if t < 20 else 6.0
        x += v
        m = np.zeros((H, W), np.uint8)
        xi = int(round(x))
        m[40:62, xi - 7:xi + 7] = 1                        # head
        m[64:130, xi - 11:xi + 11] = 1                     # trunk
        spread = 20 if t >= 20 else 8 + (t % 4) * 4        # the legs wide apart after it
        for s in (-1, 1):                                  # a leg from the hip to the foot
            cv2.line(m, (xi + 4 * s, 128), (xi + spread * s, 198), 1, 7)
        blobs, _ = find_blobs(m, 50)
        follower.update(blobs)
        if t >= 20:
            assert not follower.lost, t
        if follower.turned and turned_at is None:
            turned_at = t
    assert turned_at is not None and turned_at - 20 <= 6, turned_at


def _stride(x: int) -> int:
    """Pixels her stride adds to a synthetic walker's width at position ``x`` (0-8, up and
    down every 32 px): a walker's width changes with her step, a panel's does not
    (``BlobFollower.rigid``)."""
    return 2 * abs((x // 4) % 8 - 4)


def _walker_blob(x0: int, x1: int) -> Blob:
    """A 160-px walker's blob spanning ``x0..x1``, half of its box filled (person-like)."""
    return Blob(x0, 40, x1, 200, (x1 - x0) * 160 // 2, 0.5 * (x0 + x1), 120.0, 1, 0.5)


def test_her_own_halves_either_side_of_a_pole_are_not_a_merge():
    """Found half behind a pole, her clean blobs are a part of her (0.22 of her height
    across); when she shows on both sides of it, the two groups' union (0.47 of her
    height) is wider than 1.6 times those -- but a walker in stride is that wide, and
    two groups side by side are her pieces, not something merged with her: after the
    first frames' jump of the centroid she is followed clean again, at her pace (tuning
    walk 224 grey with a pole: seven frames at the hidden part's pace).  One group that
    wide stays a merge (a panel carried past her); ``min_wide=0`` flags the pieces too."""
    blob = _walker_blob

    def follow(split: bool, **kw) -> tuple[BlobFollower, list[bool]]:
        f = BlobFollower((640, 240), **kw)
        x, flags = 500, []
        for t in range(30):
            x -= 4
            s = _stride(x) // 2                            # either side: her pace stays
            bl = [blob(x - s, x + 36 + s)]
            if t >= 16:
                bl = bl + [blob(x - 40, x - 14)] if split else [blob(x - 40, x + 36 + s)]
            f.update(bl)
            if t >= 16:
                flags.append(bool(f.occluded))
        return f, flags

    f, flags = follow(True)
    assert f.walker is not None and not any(flags[-8:]) and abs(f.vx + 4) < 0.2
    assert all(follow(True, min_wide=0.0)[1])
    assert all(follow(False)[1])


def test_a_walker_going_behind_a_pole_keeps_her_pace():
    """The part of her a pole leaves shows shrinks and slows; once it is under 0.6 of
    her clean blobs' upper-quartile area it is a part of her, and her pace is no longer
    measured on it (tuning walk 222 right low_sun with a pole: 3.5 -> 1.35 px a frame,
    and she was lost where she came out).  ``min_part=0``: the pace follows the part."""
    blob = _walker_blob

    def follow(**kw) -> tuple[BlobFollower, list[float], list[bool]]:
        f = BlobFollower((640, 240), **kw)
        x, vx, occ = 100, [], []
        for t in range(30):
            x += 4
            s = _stride(x) // 2
            x1 = x + 70 + s if t < 16 else min(x + 70, 240)   # a pole's edge at x = 240
            f.update([blob(x - s, x1)])
            vx.append(f.vx)
            occ.append(bool(f.occluded))
        return f, vx, occ

    f, vx, occ = follow()
    assert f.walker is not None and all(occ[-5:]) and vx[-1] == vx[-5]
    _, vx0, occ0 = follow(min_part=0.0)
    assert not any(occ0) and vx0[-1] < vx[-1] - 0.1


def test_median32_and_exposure_gain_are_numpy_s_median_and_channel_sums():
    """The silhouette's fast median (a partition) and channel sums give NumPy's values
    exactly: odd and even lengths, ties, a frame of another exposure."""
    from mocap_bench.vision.silhouette import exposure_gain, median32

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 50, 51, 6912):
        x = (rng.random(n) * 3).astype(np.float32)
        assert median32(x) == float(np.median(x))
        x = rng.integers(0, 4, n).astype(np.float32)   # ties
        assert median32(x) == float(np.median(x))
    bg = rng.integers(20, 230, (96, 128, 3)).astype(np.uint8)
    frame = cv2.convertScaleAbs(bg, alpha=0.8)
    g = bg[::4, ::4].astype(np.float32).sum(axis=-1).ravel()
    f = frame[::4, ::4].astype(np.float32).sum(axis=-1).ravel()
    ok = g > 48
    assert exposure_gain(frame, bg) == float(np.median(f[ok] / g[ok]))
    assert abs(exposure_gain(frame, bg) - 0.8) < 0.01


def test_the_silhouettes_uint8_thresholds_are_its_float_ones():
    """silhouette.noise_floors and _floor8: comparing the uint8 difference with whole grey
    levels picks exactly the pixels the float32 comparison picks, thresholds that fall
    on whole levels, past 255 and the frame's own included."""
    from mocap_bench.vision.silhouette import SilhouetteParams, _floor8, noise_floors

    rng = np.random.default_rng(3)
    p = SilhouetteParams()
    d = rng.integers(0, 256, (60, 70), dtype=np.uint8)
    noise = np.concatenate([rng.random((60, 50), dtype=np.float32) * 12,
                            rng.integers(0, 8, (60, 15)).astype(np.float32),   # k * n whole
                            np.full((60, 5), 90.0, np.float32)], axis=1)       # past 255
    fl = noise_floors(noise, p)
    for thr in (12.0, 13.5, 20.0, 254.9, 300.0, float(np.nextafter(np.float32(14), 0))):
        for j, k in enumerate((p.k_pixel, p.k_weak)):
            want = d.astype(np.float32) > np.maximum(thr, k * noise)
            got = d > np.maximum(fl[..., j], _floor8(thr))
            assert np.array_equal(want, got), (thr, k)


def test_the_high_passed_texture_test_needs_no_plain_spread():
    """texture_correlation(..., with_sd=False): the high-passed correlation as with the
    plain spread computed beside it (the spread's moments are not the high-pass's)."""
    from mocap_bench.vision.silhouette import texture_correlation

    rng = np.random.default_rng(4)
    bg = rng.integers(40, 200, (40, 50, 3), dtype=np.uint8)
    fr = np.clip(bg.astype(int) * 0.6 + rng.integers(-5, 6, bg.shape), 0, 255).astype(np.uint8)
    n1, sd = texture_correlation(fr, bg, 7, 1.5)
    n2, none = texture_correlation(fr, bg, 7, 1.5, with_sd=False)
    assert none is None and sd is not None and np.array_equal(n1, n2)
    assert not np.array_equal(n1, texture_correlation(fr, bg, 7, 0.0)[0])


@pytest.mark.parametrize("gap", [0, 2, 5, 12])
def test_a_blob_near_the_frames_edge_is_as_tall_as_its_pixels(gap):
    """The groups are found on a dilated mask; a box the frame's edge clipped was taken
    to the edge: a walker whose soles were within the kernel of the bottom row was
    given that row as her soles (6 % too tall).  The box is the pixels' own, at any
    distance from the bottom (and the top), to the half-resolution grid's pixel."""
    m = np.zeros((240, 320), np.uint8)
    m[240 - gap - 150:240 - gap, 100:130] = 1      # a person-sized block, gap rows above the bottom
    m[gap:gap + 20, 200:215] = 1                   # and a small one near the top
    blobs, _ = find_blobs(m, 50)
    tall = max(blobs, key=lambda b: b.h)
    assert abs(tall.y1 - (240 - gap)) <= 1 and abs(tall.y0 - (240 - gap - 150)) <= 1
    assert abs(tall.h - 150) <= 2 and abs(tall.x0 - 100) <= 1 and abs(tall.x1 - 130) <= 1
    top = min(blobs, key=lambda b: b.h)
    assert abs(top.y0 - gap) <= 1 and abs(top.y1 - (gap + 20)) <= 1


def test_smoothing_starts_above_the_noise_it_is_set_for():
    """No smoothing of clean video (our renderer's 2-4 grey levels, the real clip's 4);
    above ``smooth_noise`` a sigma growing with the noise, up to ``smooth_max``."""
    p = SilhouetteParams(smooth_noise=6.0, smooth_max=3.0)
    assert smoothing_sigma(4.2, p) == 0.0 and smoothing_sigma(6.0, p) == 0.0
    assert abs(smoothing_sigma(9.0, p) - 1.5) < 1e-9
    assert smoothing_sigma(40.0, p) == 3.0
    assert smoothing_sigma(30.0, SilhouetteParams(smooth_noise=0.0)) == 0.0
    # the defaults leave the noise our renderer draws, the real clip's and its noisier
    # copy's (1.4826 x a whole grey level: 4.45, 5.93) alone, and smooth the next level
    assert smoothing_sigma(1.4826 * 4) == 0.0 < smoothing_sigma(1.4826 * 5)
    assert smoothing_sigma(float("nan"), p) == 0.0
    img = np.zeros((9, 9), np.uint8)
    img[4, 4] = 255
    assert smoothed(img, 0.0) is img
    s = smoothed(img, 1.0)
    assert s[4, 4] < 255 and s[4, 5] > 0 and s.sum() > 0.9 * 255


@pytest.mark.slow
def test_a_noisy_video_keeps_the_walkers_legs_and_height(tmp_path, assets):
    """Sensor noise of 14 grey levels (a dark scene): thresholds of 4x the noise lose
    her dark trousers and the set-up measures a shirt; smoothed frames find her whole."""
    d = tmp_path / "noisy"
    meta = synthesize(assets / "deepmimic/humanoid3d_walk.txt", d,
                      SynthSettings(seed=5, max_frames=30, noise=14.0))
    assert meta["sensor_noise"] == 14.0
    fp = FramePipeline(d / "video.mp4")
    assert fp.smooth > 0 and fp.noise_level > 10
    assert abs(fp.body_height_guess / meta["body_height_px"] - 1) < 0.06
    raw = FramePipeline(d / "video.mp4", sil_params=SilhouetteParams(smooth_noise=0.0))
    assert raw.smooth == 0 and raw.body_height_guess < 0.8 * meta["body_height_px"]
