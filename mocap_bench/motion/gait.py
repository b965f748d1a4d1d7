"""Gait events and parameters from 2D keypoints (DESIGN.md §3 ``gait_events.csv``, ``gait``).

**Events from a track** -- Zeni, Richards & Higginson (2008, Gait & Posture 27:710):
foot strike is when the foot is farthest *ahead* of the pelvis, foot off when the toe is
farthest *behind* it, both along the walking direction.  In a side view the pelvis and
the feet are keypoints, so both are peaks of ``dir * (x_foot - x_pelvis)``; the strike
instant takes the ankle's peak plus :data:`~mocap_bench.motion.events.ZENI_LAG` of the
stride (measured on the shipped C3D against its own force-plate-free events).  Peaks are
found per contiguous run of tracked frames and never at a run's ends.

**Events from ground truth** -- the synthetic walker's feet touch a known ground line,
so its contacts are known: the walker is placed so that its lowest sole point lies on
the ground in every frame, and a foot is in contact while a sole point (heel or toe) is
within ``tol`` body heights of the ground (1 %) *and* has stopped sliding along it
(slower than half the walking speed, :func:`sole_sliding`).  Height alone cannot tell:
late in swing the heel skims the floor by ~1 cm while still moving forward fast (0.6 %
alone called strikes 2-3 frames early), and during double support only one foot is
exactly on the line, so a tight tolerance (0.15 % was tried) puts "contact" wherever the
kinematics hand the lowest point over.  On tuning walks (seeds 221-223, every look) the
true keypoints' Zeni strikes fell within +-2 frames of these contacts for all 192
strikes (mean offset -0.1 frame; ``python scripts/check_contacts.py --seeds 221 222 223
--looks all``).  Strike = the first frame of a contact run, off = the
last.

**Parameters** -- cadence (steps per minute) from the intervals between consecutive
strikes of alternate feet; stride time from same-side strikes; step length at each
strike as the distance between the two ankles along the walking direction, in body
heights; stance % per side from strike -> off over the stride; speed from the pelvis's
progression (body heights per second, and metres per second when the height in metres
is known).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pose import KP
from .events import ZENI_LAG, foot_strikes, refined_peaks


@dataclass(frozen=True)
class GaitEvent:
    """One foot strike or foot off.  ``frame`` is the nearest frame; ``time_s`` the
    instant in seconds, between frames when the detector has it (a parabola through the
    peak) -- both are ``gait_events.csv`` columns.  Cadence and stride times use the
    instant: whole frames quantize a 15-frame step to 1/15 of itself."""

    frame: int
    side: str    # "l" / "r"
    event: str   # "foot_strike" / "foot_off"
    time_s: float | None = None

    def seconds(self, fps: float) -> float:
        """The instant in seconds: ``time_s`` if known, else the frame's time."""
        return float(self.frame / fps if self.time_s is None else self.time_s)


def _runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of True."""
    d = np.diff(np.r_[0, ok.astype(int), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _directed_runs(ok: np.ndarray, direction) -> list[tuple[int, int, int]]:
    """[start, stop) and walking direction of the runs of True, split where the per-frame
    ``direction`` ((N,) array, or one int for all) changes: a walker who turns back is two
    passes (DESIGN.md §3 ``passes``), each read in its own direction."""
    d = np.broadcast_to(np.asarray(direction, int), ok.shape)
    out = []
    for a, b in _runs(ok):
        cuts = [a] + [int(i) for i in np.flatnonzero(np.diff(d[a:b]) != 0) + a + 1] + [b]
        out += [(x, y, int(d[x]) or 1) for x, y in zip(cuts[:-1], cuts[1:])]
    return out


def passes(directions: np.ndarray) -> list[dict]:
    """summary.json ``passes`` (DESIGN.md §3): ``{first, last, direction}`` (row indices) of
    each run of tracked frames (``directions`` (N,): +1/-1, 0 where not tracked) with one
    walking direction."""
    d = np.asarray(directions, int)
    return [{"first": a, "last": b - 1, "direction": di}
            for a, b, di in _directed_runs(d != 0, d)]


def events_from_keypoints(kps: np.ndarray, direction, fps: float,
                          min_stride_s: float = 0.6) -> list[GaitEvent]:
    """Foot strikes and foot offs of a track's (N, 17, 2) keypoints (NaN = untracked);
    ``direction`` one int, or (N,) per frame (a track with passes both ways)."""
    ok = np.all(np.isfinite(kps.reshape(len(kps), -1)), axis=1)
    dist = int(min_stride_s * fps)
    out: list[GaitEvent] = []
    for a, b, direction in _directed_runs(ok, direction):
        k = kps[a:b]
        pel = k[:, KP["pelvis"], 0]
        for s in "lr":
            ahead = direction * (k[:, KP[f"{s}_ankle"], 0] - pel)
            behind = -direction * (k[:, KP[f"{s}_toe"], 0] - pel)
            st = refined_peaks(ahead, dist)
            period = float(np.median(np.diff(st))) if len(st) > 1 else 1.1 * fps
            st = st + ZENI_LAG * period
            out += [GaitEvent(a + int(round(t)), s, "foot_strike", (a + float(t)) / fps)
                    for t in st if a + round(t) < b]
            out += [GaitEvent(a + int(round(t)), s, "foot_off", (a + float(t)) / fps)
                    for t in refined_peaks(behind, dist)]
    return sorted(out, key=lambda e: (e.frame, e.side, e.event))


def events_from_contacts(sole_y: np.ndarray, ground_y: float, height: float,
                         fps: float, tol: float = 0.01, min_s: float = 0.12,
                         sliding: np.ndarray | None = None) -> list[GaitEvent]:
    """Exact events of a walker whose lowest sole point per side is ``sole_y`` (N, 2)
    (image y, down), on a ground line at ``ground_y``: contact within ``tol`` heights.

    A contact run touching the first or last frame has no strike / off there (its start
    or end is not seen).  Gaps and runs shorter than ``min_s`` seconds are flicker of a
    sole grazing the tolerance band (a toe rolling off, a heel landing over two frames):
    gaps are closed, then short runs dropped.  ``sliding`` (N, 2) bool: frames where that
    foot still moves along the ground too fast to bear weight (:func:`sole_sliding`).
    """
    out: list[GaitEvent] = []
    n = len(sole_y)
    k = max(1, int(round(min_s * fps)))
    for j, s in enumerate("lr"):
        contact = sole_y[:, j] >= ground_y - tol * height
        if sliding is not None:
            contact &= ~sliding[:, j]
        for a, b in _runs(~contact):
            if a > 0 and b < n and b - a <= k:
                contact[a:b] = True
        for a, b in _runs(contact):
            if b - a <= k and a > 0 and b < n:
                contact[a:b] = False
        for a, b in _runs(contact):
            if a > 0:
                out.append(GaitEvent(int(a), s, "foot_strike"))
            if b < n:
                out.append(GaitEvent(int(b - 1), s, "foot_off"))
    return sorted(out, key=lambda e: (e.frame, e.side, e.event))


def sole_sliding(points: np.ndarray, fps: float, speed: float, frac: float = 0.5
                 ) -> np.ndarray:
    """(N, 2) bool per side: the foot's sole points (N, 4, 2: heel and toe, l then r, image
    pixels) all move along the ground faster than ``frac`` of the walking ``speed``
    (px/s) -- a foot still swinging, not yet planted, even if it skims the floor."""
    x = points[..., 0]
    vx = np.zeros_like(x)
    if len(x) > 2:   # central differences only: a one-sided one at the ends is no speed
        vx[1:-1] = np.abs(x[2:] - x[:-2]) * 0.5 * fps
        vx[0], vx[-1] = vx[1], vx[-2]
    slow = vx < frac * max(speed, 1e-9)
    return ~np.stack([slow[:, 0] | slow[:, 1], slow[:, 2] | slow[:, 3]], 1)


THEIL_SEN_FRAMES = 400
"""At most this many frames of a pass (evenly spread) enter the slope's pairs."""


def cadence_from_phase(phase: np.ndarray, ok: np.ndarray, direction, fps: float,
                       min_s: float = 1.0, time_s: np.ndarray | None = None) -> float | None:
    """Cadence (steps/min) from the tracker's gait phase (0-100 per cycle): the slope of
    the *step* phase (phase mod 50, unwrapped) over every tracked frame, by Theil-Sen --
    the median of the slopes between every pair of frames of a pass, all passes pooled.

    Why: a short walk has 3-5 strikes, and the cadence of strikes rests on the timing of
    the first and the last alone (one frame off over a 45-frame span is 2.2 %); the phase
    is estimated at every frame by the motion model's filter (paper eq. 6) and its slope
    averages them all.  The median of pairwise slopes, not one least-squares line: a
    stretch where the phase lags (behind an occluder) or catches up (a nudge toward the
    legs' best-matching pose) pulls a least-squares line by its length times its lag, and
    a median hardly at all.  Chosen on tuning walks 221-226 (`scripts/cadence_reference.py`,
    71 walks): within 2 % of the walker's own cadence in 69 against the line's 66.
    Modulo a step, a left/right swap repair (a half-cycle jump of the phase) does not
    count as a step.  None when the passes span less than ``min_s``.  ``time_s`` (N,):
    the frames' own times (a phone's variable frame rate, a container whose frame rate
    is not its clock's); else frame / ``fps``.  A pass longer than
    :data:`THEIL_SEN_FRAMES` frames gives pairs of that many frames spread over it.
    """
    ph = np.asarray(phase, float)
    ok = np.asarray(ok, bool) & np.isfinite(ph)
    slopes = []
    span = 0.0
    for a, b, _ in _directed_runs(ok, direction):
        if b - a < 3:
            continue
        y = np.unwrap(ph[a:b] % 50.0, period=50.0)
        t = (np.arange(b - a, dtype=float) / fps if time_s is None
             else np.asarray(time_s[a:b], float) - float(time_s[a]))
        span += float(t[-1] - t[0])
        k = np.unique(np.linspace(0, b - a - 1, min(b - a, THEIL_SEN_FRAMES)).round().astype(int))
        i, j = np.triu_indices(len(k), 1)
        dt = t[k[j]] - t[k[i]]
        good = dt > 0
        slopes.append((y[k[j]] - y[k[i]])[good] / dt[good])
    slopes = np.concatenate(slopes) if slopes else np.empty(0)
    if span < min_s * (1.0 - 1e-9) or slopes.size == 0:
        return None
    slope = float(np.median(slopes))   # step-phase units (50 a step) per second
    return 60.0 * slope / 50.0 if slope > 0 else None


def _segments(y: np.ndarray, ok: np.ndarray, direction, fps: float,
              time_s: np.ndarray | None, min_s: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(t, y) of each pass (:func:`_directed_runs` of the tracked frames ``ok``), its
    frames where ``y`` is finite, spanning at least ``min_s``; t in seconds on the
    frames' own clock.  A pass is one segment across the frames ``y`` lacks: the
    walker's rhythm runs on through them."""
    y = np.asarray(y, float)
    T = (np.arange(len(y), dtype=float) / fps if time_s is None else np.asarray(time_s, float))
    out = []
    for a, b, _ in _directed_runs(np.asarray(ok, bool), direction):
        k = np.flatnonzero(np.isfinite(y[a:b])) + a
        if len(k) >= 3 and T[k[-1]] - T[k[0]] >= min_s:
            out.append((T[k], y[k]))
    return out


def harmonic_rate(segments: list[tuple[np.ndarray, np.ndarray]], lo_hz: float, hi_hz: float,
                  harmonics: int = 3, steps: int = 600) -> tuple[float, float] | None:
    """The repetition rate (Hz) in [lo_hz, hi_hz] of a periodic signal seen in several
    segments, and the share of its variance that rate explains.

    At each trial rate f (a geometric grid of ``steps`` rates, then a parabola through
    the best three) every segment is fitted by least squares with a line plus
    ``harmonics`` harmonics of f (cos and sin of 2 pi h f t); the rate kept explains the
    most variance, pooled over the segments.  Why not the spacing of peaks or the phase's
    slope: a short walk has two or three periods, and every frame of them takes part in a
    fit of the whole waveform, whatever its shape (the harmonics) and however the
    segments are placed (each has its own line and amplitudes; only the rate is shared).
    The share is of the variance a line (each segment's own) leaves.  None when no
    segment has variance or the bounds are not a range.
    """
    if not (0 < lo_hz < hi_hz) or not segments:
        return None
    fs = np.geomspace(lo_hz, hi_hz, steps)
    score = np.zeros(steps)
    total = base = 0.0
    for t, y in segments:
        t = np.asarray(t, float) - float(np.mean(t))
        y = np.asarray(y, float) - float(np.mean(y))
        yy = float(y @ y)
        if yy <= 0 or len(y) < 2 * harmonics + 3:
            continue
        tn = t / max(float(np.abs(t).max()), 1e-9)
        line = float((tn @ y) ** 2 / max(float(tn @ tn), 1e-12))   # what a line explains
        total += yy - line
        base += line
        chunk = max(1, 200_000 // len(t))
        for c0 in range(0, steps, chunk):
            w = 2.0 * np.pi * fs[c0:c0 + chunk, None, None] * t[None, :, None] * \
                np.arange(1, harmonics + 1)[None, None, :]                     # (F, N, H)
            F = len(w)
            A = np.concatenate([np.ones((F, len(t), 1)), np.broadcast_to(tn[None, :, None], (F, len(t), 1)),
                                np.cos(w), np.sin(w)], axis=2)                   # (F, N, P)
            G = A.transpose(0, 2, 1) @ A
            b = A.transpose(0, 2, 1) @ y
            coef = np.linalg.solve(G + 1e-9 * np.eye(G.shape[1]), b[..., None])[..., 0]
            score[c0:c0 + chunk] += np.einsum("fp,fp->f", coef, b)          # explained
    if total <= 0:
        return None
    j = int(np.argmax(score))
    f = float(fs[j])
    if 0 < j < steps - 1:
        den = score[j - 1] - 2 * score[j] + score[j + 1]
        if den < 0:
            step = np.log(fs[1] / fs[0])
            f = float(np.exp(np.log(f) + step * 0.5 * (score[j - 1] - score[j + 1]) / den))
    return f, float((score[j] - base) / total)


LEGS_AROUND = 0.25
""":func:`cadence_from_legs` looks within this fraction of the phase's cadence."""

CADENCE_AGREE = 0.15
"""The phase's cadence stands where it is within this fraction of the strikes' (else the
strikes' own, :func:`gait_parameters`)."""


def cadence_from_legs(hip_diff: np.ndarray, ok: np.ndarray, direction, fps: float,
                      around_spm: float, time_s: np.ndarray | None = None,
                      min_s: float = 0.4) -> float | None:
    """Cadence (steps/min) from the tracked thighs: the stride rate of the difference of
    the two hip angles (left minus right, one stride per period and only odd harmonics,
    since each side repeats the other half a stride later) by :func:`harmonic_rate`,
    within :data:`LEGS_AROUND` of ``around_spm`` (the phase's cadence).

    Why beside the phase: the phase advances by the motion model's step (paper eq. 6)
    plus nudges toward the best-matching pose, and its slope counts every nudge; the
    hips are what the image pinned down at each frame, and their repetition rate comes
    from the waveform as a whole.  The two err differently; their mean is closer than
    either (tuning walks, :func:`choose_cadence`).
    """
    if not (around_spm and around_spm > 0):
        return None
    seg = _segments(hip_diff, ok, direction, fps, time_s, min_s)
    f0 = around_spm / 120.0
    r = harmonic_rate(seg, f0 * (1 - LEGS_AROUND), f0 * (1 + LEGS_AROUND), harmonics=3)
    return None if r is None else 120.0 * r[0]


def _alternate_steps(strikes: list[GaitEvent], fps: float, keep) -> list[float]:
    """Durations (s) of the steps between consecutive strikes (sorted by instant) of
    alternate feet that ``keep(a, b)`` accepts (one pass, a later instant): the steps
    whose sum over their count is a cadence."""
    return [b.seconds(fps) - a.seconds(fps) for a, b in zip(strikes[:-1], strikes[1:])
            if a.side != b.side and keep(a, b)]


def _strides(strikes: list[GaitEvent], fps: float, keep) -> list[float]:
    """Durations (s) of the strides between each foot's consecutive strikes (sorted by
    instant) that ``keep(a, b)`` accepts: one step of each foot in every stride."""
    out = []
    for s in "lr":
        own = [e for e in strikes if e.side == s]
        out += [b.seconds(fps) - a.seconds(fps) for a, b in zip(own[:-1], own[1:]) if keep(a, b)]
    return out


def cadence_estimates(phase: np.ndarray, ok: np.ndarray, direction, fps: float,
                      time_s: np.ndarray | None = None, hip_diff: np.ndarray | None = None
                      ) -> dict:
    """Each cadence estimate the track allows (steps/min; see :func:`gait_parameters`):
    ``phase`` and, with ``hip_diff``, ``legs``; a key is absent when its estimate is
    not possible (no phase: no key at all)."""
    out: dict = {}
    c = cadence_from_phase(phase, ok, direction, fps, time_s=time_s)
    if c is None:
        return out
    out["phase"] = c
    if hip_diff is not None:
        legs = cadence_from_legs(hip_diff, ok, direction, fps, c, time_s)
        if legs is not None:
            out["legs"] = legs
    return out


CADENCE_LEGS_WEIGHT = 0.9
""":func:`choose_cadence`'s weight of the legs' cadence against the phase's."""


def choose_cadence(est: dict) -> tuple[float, str]:
    """(cadence, source) from :func:`cadence_estimates`' dict (which has ``phase``): the
    legs' and the phase's weighted :data:`CADENCE_LEGS_WEIGHT` to the rest where both
    are known ("phase+legs"), else the phase's.

    The even mean was chosen on one-plane tuning walks (seeds 221-229, every look, 144
    walks: within 2 % of the walker's own cadence in 141 against the phase's 138).
    Through a lens (``synth --perspective``, as a real camera draws her) every slope of
    the phase runs slow (tuning 241-244, 64 walks, ``scripts/cadence_reference.py``:
    Theil-Sen within 2 % in 44, mean error -1.0 %) and the legs do not (61).  Over both
    cameras' tuning walks (one plane 221-228 and the lens, 191) the weights 0.5 / 0.7 /
    0.8 / 0.9 / 1 on the legs give 180 / 181 / 183 / 184 / 184 within 2 %, mean
    |error| 0.77 / 0.71 / 0.70 / 0.69 / 0.70 %; 0.9 keeps a tenth of the phase, whose
    step phase a half-cycle slip of the legs does not move."""
    if est.get("legs") is not None:
        w = CADENCE_LEGS_WEIGHT
        return w * est["legs"] + (1.0 - w) * est["phase"], "phase+legs"
    return est["phase"], "phase"


def gait_parameters(events: list[GaitEvent], kps: np.ndarray, direction, fps: float,
                    body_height_px: float, height_m: float | None = None,
                    phase: np.ndarray | None = None, time_s: np.ndarray | None = None,
                    hip_diff: np.ndarray | None = None) -> dict:
    """Cadence, stride time, step length, stance % and speed (DESIGN.md §3 ``gait``).

    The cadence: the strikes' steps over the time they took (``cadence_source``
    "strikes"); with the track's ``phase`` (N,), :func:`cadence_from_phase` over the
    tracked frames ("phase"), and with ``hip_diff`` (N,; left minus right hip angle)
    too, the mean of that and :func:`cadence_from_legs` ("phase+legs",
    :func:`choose_cadence`) -- unless that is more than :data:`CADENCE_AGREE` off
    the strikes' own, which then stand.  summary.json ``gait.cadence_estimates`` keeps
    each (``strikes`` too).  Empty dict when there are fewer than two strikes.
    ``time_s`` (N,): the rows' own times (a variable frame rate; the events' ``time_s``
    then on the same clock); else frame / ``fps``.
    """
    T = (np.arange(len(kps), dtype=float) / fps if time_s is None
         else np.asarray(time_s, float))
    strikes = [e for e in events if e.event == "foot_strike"]
    if len(strikes) < 2:
        return {}
    # intervals only between strikes of one pass: across a gap (she left, turned, came
    # back) the time between two strikes is no step
    run = np.full(len(kps), -1)
    ok = np.all(np.isfinite(kps[:, KP["pelvis"]]), axis=1)
    for j, (a, b, _) in enumerate(_directed_runs(ok, direction)):
        run[a:b] = j
    same = lambda a, b: run[a] >= 0 and run[a] == run[b]  # noqa: E731
    strikes = sorted(strikes, key=lambda e: e.seconds(fps))
    # (both feet "striking" in one frame is no step either)
    alt = _alternate_steps(strikes, fps,
                           lambda a, b: same(a.frame, b.frame) and b.frame > a.frame)
    stride = _strides(strikes, fps, lambda a, b: same(a.frame, b.frame))
    out: dict = {}
    if alt:
        # steps over the time they took, at sub-frame instants where the detector has
        # them (not the median step of whole frames: one step is quantized to 1/15 of
        # itself at 25 fps)
        step_s = float(np.sum(alt)) / len(alt)
        out["cadence_spm"] = 60.0 / step_s
        out["cadence_source"] = "strikes"
    if phase is not None:
        est = cadence_estimates(phase, ok, direction, fps, time_s, hip_diff)
        if est.get("phase") is not None:
            c, src = choose_cadence(est)
            by_strikes = out.get("cadence_spm")
            if by_strikes is not None:
                est["strikes"] = by_strikes
            # the phase's rate is a model's: where it disagrees with the strikes by more
            # than a quantized step can (one frame in a two-step span is ~3 %), it drifted
            # (tuning walk 229, occluded, low contrast: phase 65, strikes 96 steps/min)
            if (by_strikes is None or not np.isfinite(by_strikes)
                    or abs(c / by_strikes - 1.0) < CADENCE_AGREE):
                out["cadence_spm"], out["cadence_source"] = c, src
            out["cadence_estimates"] = est
    if stride:
        st = np.array(stride, float)
        out["stride_time_s"] = {"mean": float(st.mean()), "sd": float(st.std())}
    elif "cadence_spm" in out:
        out["stride_time_s"] = {"mean": 120.0 / out["cadence_spm"], "sd": float("nan")}
    steps = []
    for e in strikes:
        k = kps[e.frame]
        if np.all(np.isfinite(k)):
            steps.append(abs(k[KP["l_ankle"], 0] - k[KP["r_ankle"], 0]) / body_height_px)
    if steps:
        out["step_length_h"] = {"mean": float(np.mean(steps)), "sd": float(np.std(steps))}
    stance = {}
    for s in "lr":
        ev = sorted((e.frame, e.event) for e in events if e.side == s)
        fs = [f for f, k in ev if k == "foot_strike"]
        pct = []
        for a, b in zip(fs[:-1], fs[1:]):
            if not same(a, b):
                continue
            offs = [f for f, k in ev if k == "foot_off" and a < f < b]
            if offs:
                pct.append(100.0 * (T[offs[0]] - T[a]) / (T[b] - T[a]))
        if pct:
            stance[s] = float(np.mean(pct))
    if stance:
        out["stance_pct"] = stance
    speeds = []
    for a, b, direction in _directed_runs(ok, direction):   # direction: int or (N,)
        if b - a >= max(3, int(0.5 * fps)):
            x = kps[a:b, KP["pelvis"], 0]
            speeds.append((direction * (x[-1] - x[0]), T[b - 1] - T[a]))
    if speeds:
        dist = sum(d for d, _ in speeds)
        seconds = sum(t for _, t in speeds)
        out["speed_h_per_s"] = float(dist / body_height_px / seconds)
    if height_m:
        if "step_length_h" in out:
            out["step_length_m"] = {k: v * height_m for k, v in out["step_length_h"].items()}
        if "speed_h_per_s" in out:
            out["speed_m_per_s"] = out["speed_h_per_s"] * height_m
    return out


def strikes_from_angles(angles: np.ndarray, fps: float) -> list[GaitEvent]:
    """Foot strikes of both sides from joint angles alone (Zeni on the body model's ankle,
    :func:`~mocap_bench.motion.events.foot_strikes`), at sub-frame instants: the walker's
    true step timing when the angles are a ground truth's (single pass, no gaps)."""
    out = [GaitEvent(int(round(t)), s, "foot_strike", float(t) / fps)
           for s in "lr" for t in foot_strikes(angles, fps, s) if 0 <= round(t) < len(angles)]
    return sorted(out, key=lambda e: e.time_s)


def cadence_between(events: list[GaitEvent], lo: float, hi: float, fps: float) -> float | None:
    """Cadence (steps/min) of the strikes whose instants lie in [lo, hi] (seconds): two
    steps per stride over the strides' time (each foot's strike to its next), or, with
    no stride there, the alternate-foot steps over the time they took.  None with fewer
    than two strikes.

    Why strides: a walker's left and right steps are seldom equal (the DeepMimic walk's
    are 14.8 and 15.9 frames at 25 fps), and the steps between the first and the last
    strike of a short walk hold an odd number of steps -- two of one kind and one of the
    other -- so a cadence of steps is off by a sixth of their difference (1.2 % there);
    a stride holds one step of each, whichever foot it starts from.
    """
    st = sorted((e for e in events if e.event == "foot_strike" and lo <= e.seconds(fps) <= hi),
                key=lambda e: e.seconds(fps))
    later = lambda a, b: b.seconds(fps) > a.seconds(fps)  # noqa: E731
    strides = _strides(st, fps, later)
    if strides:
        return 120.0 * len(strides) / float(np.sum(strides))
    alt = _alternate_steps(st, fps, later)
    return 60.0 * len(alt) / float(np.sum(alt)) if alt else None


def match_events(gt: list[GaitEvent], est: list[GaitEvent], tol: int = 2) -> dict:
    """Score estimated events against ground truth, per kind: the offset (est - gt,
    frames) of each ground-truth event's nearest same-side, same-kind estimate and the
    recall within ``tol`` frames.  Ground-truth events outside the estimated span do
    not count."""
    out = {}
    if not est:
        return out
    lo, hi = min(e.frame for e in est) - tol, max(e.frame for e in est) + tol
    for kind in ("foot_strike", "foot_off"):
        offs = []
        for g in gt:
            if g.event != kind or not (lo <= g.frame <= hi):
                continue
            cands = [e.frame - g.frame for e in est if e.event == kind and e.side == g.side]
            if cands:
                offs.append(min(cands, key=abs))
        if offs:
            o = np.array(offs, float)
            out[kind] = {"n": len(o), "mean_offset": float(o.mean()),
                         "mean_abs_offset": float(np.abs(o).mean()),
                         "recall": float(np.mean(np.abs(o) <= tol))}
    return out
