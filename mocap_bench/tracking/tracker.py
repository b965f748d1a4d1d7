"""The per-frame tracking loop (paper §3): global position, then one CONDENSATION filter
per limb, with automatic initialization and recovery from failures.

Per frame:

1. **Evidence** -- :class:`~mocap_bench.vision.pipeline.FramePipeline` gives the walker's
   blob and features on a crop at the working scale.
2. **Phase** -- the gait phase advances by ``dphi`` per frame (its rate from the walking
   period), nudged toward the phase whose mean pose best matches the estimated legs, and
   the rate re-estimated from those nudges as the walk goes on.
3. **Global position** (§3) -- predicted from the silhouette centroid's smoothed motion
   (the blob follower's velocity), then refined by a local search of the whole-body PEF
   over an (x, y) grid.
4. **Limbs** -- legs (hip, knee, ankle; default 100 particles) then arms (shoulder,
   elbow; 300), their contexts built once from the predicted posture, each a
   CONDENSATION filter: resample (systematic) when the ESS falls
   below half, propagate by eq. 6/7, weigh by the PEF with the rest of the body at its
   current estimate, and a second, narrower annealing layer.  The estimate is the
   weighted mean.  The far arm, mostly hidden by the trunk, gets a nearly flat PEF, so
   its estimate follows the motion model's eq. 6 prediction, as in the paper.
5. **Failure test** -- the whole-body error of the estimate (a E_b + (1 - a) E_r) above
   ``fail_error`` for ``fail_frames`` frames (frames where something merges with her do
   not count: the image cannot judge the fit there), the walker's blob lost for longer
   than a brief occlusion (``coast_frames``, coasting at her pace), or her walking out of
   the frame: the tracker stops ``stop_frames`` frames (status ``lost``) and then
   re-initializes (status ``init``) as at the start.  ``fail_error = 0.7`` sits between
   the error of the true pose on the tuning walks (at most 0.48) and that of the pose
   moved half a body width (0.15 H) off her (5th percentile 0.74):
   ``python scripts/calibrate_failure.py``.

Initialization (§3.1): the first ``init_frames`` frames in which a walker is followed
are buffered; their normalized silhouettes are located in the reference cycle V by
correlation (:mod:`.refcycle`), which gives the phase and its rate; body height comes
from the blob heights and direction from the blob's motion; the half-cycle ambiguity is
settled by the PEF.  The buffered frames are then tracked from the prior
``G(u_t, s_t)`` and reported with status ``init``.  Once the L/R decision is made,
the first ``backward_frames`` frames are tracked again backward in time from the chosen
hypothesis's (converged) state, and those estimates are reported instead
(:meth:`Tracker._retrack_backward`; the real clip's legs over frames 59-87, where she
emerges from behind a tree, 10.9 -> 8.9 deg against MediaPipe).

The tracker imports no writer: it yields :class:`FrameResult` objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator

import numpy as np

from ..body import BodyShape, foot_sole, forward_keypoints, near_side
from ..errors import MocapError
from ..motion.events import ankle_forward
from ..motion.model import MotionModel
from ..pinhole import Lens
from ..pose import ANGLE_IDX, LIMBS
from ..vision.bodysize import width_scale
from ..vision.features import working_to_video
from ..vision.pef import (PefParams, body_context, frame_contexts, lean_errors, limb_errors,
                          log_pef, occluding_contour_cost, torso_template)
from ..vision.crossing import crossing_costs, crossing_log_ratio
from ..vision.pipeline import FramePipeline, Observation
from ..vision.silhouette import SilhouetteParams
from .armstyle import grid_peak, held_choice, held_elbow, swing_fit
from .condensation import ess_of, normalize, systematic_resample, weighted_mean
from .dynamics import DynamicsParams, predict_mean, propagate, swung
from .leftright import (N_EVIDENCE, decision_undone, hypothesis_costs, log_ratio, lr_parts,
                        mirrored, own_contour_log_ratio)
from .refcycle import locate_phase, locate_rate, normalized_silhouette, step_frames
from .results import FrameResult, LimbState
from .steps import StepCheck

LEG_ORDER = ("l_leg", "r_leg")
ARM_ORDER = ("l_arm", "r_arm")


@dataclass(frozen=True)
class TrackerSettings:
    """Tracker options (defaults are the paper's particle counts)."""

    arm_particles: int = 300
    leg_particles: int = 100
    seed: int = 0
    init_frames: int = 5
    # frames (init included) both L/R hypotheses run at most, and at least when one of
    # them is clearly better (on tuning walks, seeds 221-223 of every look, 60/30 instead
    # of 30/15 cut the walks tracked mirrored from 7.6 % to 5.3 % of frames; each runs
    # on half the particles, but a frame's costs that do not scale with them are paid
    # twice: see decide_sure)
    decide_frames: int = 60
    decide_early: int = 30
    decide_margin: float = 0.85  # its mean occluding-contour cost below this fraction
    # ... and at decide_min frames already when the evidence is beyond doubt (|log-ratio|
    # >= decide_sure): on the tuning walks (one plane 221-228, through a lens 241-244,
    # every look, 193 decisions) the leader at 15 frames with |log-ratio| >= 0.5 was
    # the 30-60-frame winner in 113 of 114 decisions, and that walk was tracked
    # mirrored (0.4: 136 of 137, the other a lens walk tracked right).  Only when no
    # source reads the other order (a report walk was mirrored by a stop at 15 frames
    # with its crossing against the outlines; rule added after, tuning walks neutral).
    # The loser then stops; the winner runs on alone to decide_early (Tracker._sure)
    decide_min: int = 15
    decide_sure: float = 0.5
    # the model's near arm at each hypothesis's phase against the image, in the L/R
    # decision (0 = occluding contours only; 1 took the same tuning walks 5.3 -> 4.7 %)
    lr_arm_weight: float = 1.0
    # the direction of the edges where the legs cross (vision/crossing.py), in the decision:
    # on tuning walks (221-223 + 227-229, every look) weight 0 / 1 / 2: mirrored frames
    # 5.3 / 1.1 / 0.0 %, legs 3.39 / 2.60 / 2.42 deg; 224-226: 6.9 / 2.4 / 2.4 %
    lr_cross_weight: float = 2.0
    # the crossing edges only break a tie of the contours and the near arm (they do not
    # overrule the two when these agree; leftright.log_ratio): the real clip's grey,
    # half-size, darker, noisier and mirrored copies were tracked mirrored without it
    lr_cross_tiebreak: bool = True
    lr_combine: str = "log"    # "log": the sum of each source's log-ratio; "sum": of the costs
    # frames whose blob is a trunk and shoes joined across a leg-length gap (no legs in
    # the silhouette) give the L/R decision no evidence
    lr_skip_legs_gap: bool = True
    lr_contour_arm: bool = True  # the near arm's outline over the trunk in the contour evidence
    person: int = 1            # several walkers at once: follow the person-th tallest
    # the L/R evidence on every n-th frame of the decision: 2 is ~7 % faster on the
    # re-initializing bench, but took the tuning walks' mirrored frames 4.7 -> 5.3 %
    lr_every: int = 1
    # checks (every other frame) of the mirrored hypothesis while tracking; 0 = off (the
    # default): on the real clip it mirrored a correct track for 40 frames (frames 83-123,
    # legs 23 deg off), on 24 tuning walks it changed nothing; the step check
    # (steps.py) repairs a half-cycle slip instead
    swap_window: int = 0
    # frames (at 25 fps) after a left/right decision over which the crossing edges
    # (vision/crossing.py) are read again on the decided track, whose results are held
    # back meanwhile; when they read the mirror's order by more than confirm_cross
    # (log-ratio) on at least confirm_weight of edge weight, the decision is undone
    # and the held frames mirrored (0 = off; leftright.decision_undone).  During the
    # decision the poses have not converged and the crossing read her jeans' creases
    # the wrong way on 8 of the real clip's 10 copies; on the converged track after it,
    # -0.21 to -0.51 on all ten (right)
    confirm_frames: int = 30
    # the occluding contours (as in the decision) read too on those frames and kept in
    # summary.json lr_confirmations (contour_log_ratio); and an ablation: the decision
    # takes the hypothesis its evidence reads worse, a wrong track to study the test on
    confirm_contour_read: bool = False
    lr_choose_worse: bool = False
    # the threshold.  On 157 tuning walks (one plane 221-228, every look) tracked as
    # usual and mirrored from the start by lr_choose_worse (scripts/confirm_check.py) the
    # right tracks read at most +0.034 (+0.06 through a lens, 241-244) and the mirrored
    # ones are caught 142 times at 0.12, 123 at 0.2.  The real clip's ten variants
    # (scripts/real_variants.py) read -0.17 to -0.54 right and +0.12 to +0.62 mirrored:
    # 10 caught at 0.12, 5 at 0.2.  The cost: on 120 new report walks (seeds 361-373,
    # every look) 0.12 undid a right creases walk (+0.148: the creases read as a
    # crossing) as it righted a gray one (+0.150).  The occluding contours on the
    # converged track part the two less well (right up to +0.39, mirrored down to
    # -0.43) and stay out of the test
    confirm_cross: float = 0.12
    # ... and that log-ratio times the root of the edge weight over confirm_z (its
    # spread falls as one over that root; leftright.decision_undone), instead of a floor
    # of 300 on the weight alone, under which a report walk read +1.5 on 284 and stayed
    # mirrored: right tracks read up to 1.7 (2.6 through a lens), mirrored ones over 6.5
    # in nine of ten.  confirm_weight: a floor of a few frames of crossing edges
    confirm_z: float = 5.0
    confirm_weight: float = 50.0
    # frames (at 25 fps) after an initialization that are tracked again backward in time
    # from the chosen hypothesis's state there (0 = off): the first frames are tracked
    # from a phase located on a few silhouettes and lag the image until it has converged;
    # 60, the longest decision, so that all its frames take the decided body and its lean
    # (30 before: leaning tuning walks 3.04 -> 2.82 deg, upright 2.37 -> 2.36)
    backward_frames: int = 60
    # at the end of a left/right decision the phase rate is located again over its frames'
    # silhouettes (refcycle.locate_rate); when the state's rate differs from it, and from
    # the silhouettes' own step period, by more than this fraction on the same side, the
    # state takes it and its phase (0 = off; see Tracker._relocate_rate)
    rate_tolerance: float = 0.15
    backward_particles: float = 0.25  # of the full particle counts, in that pass
    # that pass runs at her pace over those frames as the forward pass saw it, not at the
    # state's last rate (tuning walk 229_768_right_occ: that rate was 7 % fast, the first
    # 30 frames ran a quarter cycle ahead, cadence +12.5 % -> +3.4 %, legs 7.5 -> 5.1 deg;
    # the other 47 tuning walks within 0.1 deg)
    backward_rate: bool = True
    swap_margin: float = 0.85  # the mirror must cost less than this fraction to win
    stop_frames: int = 4
    # a walker lost while the L/R hypotheses run fails then, as when tracking (before,
    # both coasted to the decision's end: up to 60 frames on a ghost behind a pole)
    decide_fails: bool = True
    fail_error: float = 0.7    # body error (eq. 8's a E_b + (1 - a) E_r) of a failed fit
    fail_frames: int = 3
    coast_frames: int = 6      # frames without her blob before a failure (0.24 s at 25 fps)
    # a whole occlusion (a pole, a panel that hides her for longer than the tracker
    # coasts): when her blob was lost and she is found again within this many seconds,
    # walking the same way at a pace that carries her there, the frames between are
    # filled by the motion model (Tracker._fill_gap) instead of left lost (0 = off).
    # Behind a pole at 30 fps tuning walks were hidden 0.3-0.65 s; a walker gone for a
    # whole second is not filled (something else happened there)
    fill_gap_s: float = 0.8
    search_x: int = 4          # global search half-width, working pixels
    search_y: int = 2
    beta: float = 0.35         # weights = PEF^beta: tempers eq. 8's sharp peak
    # annealing layers per leg (1 = plain CONDENSATION, the paper's): a second layer
    # (resample, shrink, weigh again) changed nothing measurable on the tuning walks
    # (221-223 + 231-233: legs 2.13 -> 2.12 deg; 221-223 quick, every look: 2.71 -> 2.72)
    # and cost 9 % of the bench's time (77.3 -> 84.3 frames/s without it)
    layers: int = 1
    arm_layers: int = 1        # the arms' evidence is weak; a second layer buys little
    phase_gain: float = 0.25
    # the body height measured again over the L/R decision's frames replaces the
    # initialization's 5-frame one when they differ by more than this fraction (0 = off)
    height_update: float = 0.01
    # the percentile of the decision's blob heights taken (50: the median).  With the
    # high-passed shadow test on everywhere (not only on grey), 25 gave tuning walks
    # (eval_heldout --quick, 224-226 six looks / 231-233 every look) |height error| 3.4
    # -> 2.0 % / 2.7 -> 2.1 % and the real clip its height back (453 -> 424 px), but
    # mirrored a default-look tuning walk (treadmill_events@8_229_768_right_occ): the
    # median stays (README, issue 12)
    height_percentile: float = 50.0
    step_check: bool = True    # mirror the legs when the same foot is ahead twice (steps.py)
    # arms: the valid intervals of the walking arm (shoulder, elbow), wider than the
    # training clips' range (elbows held bent, hands in pockets), and an adaptive spread
    arm_limits: tuple = ((-60.0, 70.0), (0.0, 130.0))
    collapse_ess: float = 0.1  # ESS / N below which the arm's weights have collapsed ...
    max_spread: float = 3.0    # ... and eq. 6's std grows by 1.5x per 1/25 s, up to this
    # arm exploration (issue 12: arms held bent): this fraction of extra candidates for
    # the near arm's elbow, drawn over its whole range on tracked shoulders, enter when
    # they beat the tracked set by explore_margin.  On tuning walks (221-223 quick, every
    # look) the arms class went near arm 17.5 -> 6.3 deg, legs 5.6 -> 2.2, swaps 16.7 -> 0
    # %; the other classes' legs +0.03-0.2 deg; on the real clip against MediaPipe arms
    # 8.2 -> 9.5 deg (the near elbow more bent, +5 deg), against the labels' corrected
    # frames the near elbow 9.0-9.9 -> 8.9 deg.  Exploring the shoulder too (as before)
    # let the near arm jump onto the far arm's forward swing on the real clip (frames
    # 75-87, shoulder 10.5 deg against MediaPipe), and the far arm (flat PEF behind the
    # trunk) 14.8 deg: both off.
    arm_explore: float = 0.1
    # the near arm's own mean (Tracker._learn_offset): time constant in s (0 = off), a
    # soft threshold in deg on what eq. 6 centres on, and the far arm's share of it.
    # Tuning walks, near arm, off -> tau 1 s without threshold (eval_heldout --quick
    # --looks all): seeds 221-223 5.01 -> 4.61 deg (the arms class 6.30 -> 5.23), 227-229
    # 5.67 -> 5.14 (arms 11.36 -> 6.88, low_contrast 5.75 -> 6.77: a biased estimate
    # pulls the prior after it); the arms class on 221-226 8.08 -> 5.93 (tau 0.5 s:
    # 6.12).  But on the real clip the near arm's bias against MediaPipe grew (shoulder
    # -8.3 -> -9.5, elbow +5.7 -> +8.1; arms 9.3 -> 10.6 deg, real_video_check.py).  With
    # a threshold of 6 deg and the far arm sharing the offset: real clip arms 8.8 deg
    # (MediaPipe), 6.57 (labels, label_check.py; 7.38 off); the arms class on 221-226
    # near arm 6.17, both arms 12.05 -> 8.73 (10 deg: near arm 7.50, and the real clip
    # as off).
    arm_offset_tau: float = 1.0
    arm_offset_min: float = 6.0
    arm_offset_far: float = 1.0
    # The soft threshold alone keeps a held arm's prior arm_offset_min short of her pose
    # for the whole walk (an elbow held at 75 deg tracked at 60).  arm_offset_full (>
    # arm_offset_min; 0: the soft threshold alone): the whole offset beyond this many deg,
    # none below arm_offset_min, its share a linear ramp between.  12 deg on tuning walks
    # (eval_heldout --quick --looks arms, seeds 221-229 and 231-233, 24 walks): near arm
    # 6.24 -> 5.97 deg, both arms 8.05 -> 7.19, legs 2.19 -> 2.15; default look (221-226)
    # and every look (227-229, 231-233) within 0.03 deg; the real clip within its own
    # spread over tracker seeds 0-3 (real_video_check.py / label_check.py).  With eq. 7's
    # conditional off for a held near arm as well (q = 1): near arm 5.74, but the real
    # clip's arms 9.4 / 7.76 deg (MediaPipe / labels, seed 0), outside that spread.
    arm_offset_full: float = 12.0
    # how she holds her near arm (Tracker._measure_held, tracking/armstyle.py; 0 = off;
    # it reads estimate_arms' grid, so nothing without it): at a left/right decision's
    # end, the one elbow that explains its frames best more
    # than held_elbow_min deg above the model's (held bent), or a swing that explains
    # them better than the model's by more than held_swing_min (log-PEF over the
    # decision's arm_frames: in the pockets, hanging still), starts the near arm's
    # learned offset at her pose (the latter with her swing's gain too).  Both above
    # the most that any of 280 ordinary tuning walks read (one plane 221-232, through a
    # lens 241-248: elbow 36.3 deg, swing 39.5).  Tuning walks (eval_heldout --quick
    # --looks arms --seeds 261 ... 272, 24 walks): near arm 9.01 -> 7.63 deg (at 35 /
    # 30: 6.64, but 4 of 48 ordinary report walks through a lens read 33-42 and were
    # tracked 4-5 deg worse); 221-228 5.60 -> 5.11; the ordinary walks unchanged.
    held_elbow_min: float = 40.0
    held_swing_min: float = 45.0
    explore_margin: float = 1.0  # log-PEF by which one must beat the tracked set to enter
    explore_far: bool = False    # explore the far arm too (its PEF is flat behind the trunk)
    explore_elbow_only: bool = True  # the shoulder stays a tracked particle's
    # her arm's length (issue 12; Tracker._measure_arms): at the end of a left/right
    # decision the near arm's best PEF over a grid of poses (every 10 deg of shoulder and
    # elbow) is summed over arm_frames of its frames at each of arm_scales times the
    # Winter arm, and the best scale (a parabola) is taken for upper arm and forearm.
    # Tuning walks (eval_heldout --quick, every look), off -> on: one plane 221-228 near
    # arm 5.20 -> 5.03 deg (the arms look 6.37 -> 5.60), legs 2.78 -> 2.78; through a
    # lens 241-244 5.65 -> 5.58, legs 2.80 -> 2.82; the real clip (seeds 0-3) arms 8.13
    # -> 8.10 against MediaPipe, 6.62 -> 6.65 against the labels
    estimate_arms: bool = True
    arm_frames: int = 8
    arm_scales: tuple = (0.9, 0.95, 1.0, 1.05, 1.1)
    estimate_width: bool = True  # scale the model's radii to the silhouette's trunk width
    estimate_lean: bool = True   # her trunk's lean (BodyShape.lean), from the trunk and head
    lean_every: int = 2          # frames between the lean's updates
    lean_step: float = 2.0       # deg between its candidates (five, about the estimate)
    lean_tau: float = 0.4        # s: the estimate's exponential average
    lean_max: float = 20.0       # deg either way
    # her two sides at their own depths (pinhole.py): delta, the hips' lateral offset over
    # her distance, measured on the legs every depth_every frames (five candidates
    # depth_step apart about the estimate, a parabola, a depth_tau s average), taken
    # once the left/right decision is made.  Every 4th frame on each leg's 50 heaviest
    # particles instead of every 2nd on 100 (a quarter of its work): pinhole tuning
    # 221-224 legs 2.79 -> 2.76 deg, one plane 241-244 2.79 -> 2.79, the real clip
    # (seeds 0-7) 7.46 -> 7.50 against MediaPipe
    estimate_depth: bool = True
    depth_every: int = 4
    depth_step: float = 0.01
    depth_tau: float = 0.5
    depth_range: tuple = (-0.03, 0.08)
    # each leg's heaviest particles it is scored on, and whether it is measured while both
    # L/R hypotheses run (else from the backward pass on).  8 pinhole tuning walks
    # (colour, gray, seeds 221-222): all and while deciding legs 2.71 deg, the 12
    # heaviest 2.79, and not while deciding 2.82; their cost is within this VM's noise
    # on the bench (two copies pinned to the two cores, -2 to -6 %)
    depth_particles: int = 50
    depth_deciding: bool = True
    # the arms' share of it (0: the arms drawn in her mid-plane).  The real clip (tracker
    # seeds 0-7, real_video_check.py / label_check.py) with the legs' depths: arms 1 ->
    # 8.61 / 7.50 deg, 0.5 -> 8.61 / 7.10, 0 -> 8.25 / 6.74 (one-plane body 8.43 / 7.04),
    # though our pinhole walks draw the shoulders 0.11 H out (8 walks: near arm 5.07 ->
    # 5.54 deg at 0): her arms swing close to her sides and in front of a trunk the
    # model draws in one plane
    depth_arms: float = 0.0
    depth_contexts: bool = True  # the other parts, under each limb's evidence, drawn so too
    depth_search: bool = True    # and the whole body in the global position's search
    dynamics: DynamicsParams = field(default_factory=DynamicsParams)
    pef: PefParams = field(default_factory=PefParams)
    silhouette: SilhouetteParams = field(default_factory=SilhouetteParams)
    no_recovery: bool = False
    model_only: bool = False   # ablation: no sampling, the motion model's mean pose
    linear_weights: bool = False  # ablation: weights 1 - E instead of eq. 8's exp(-E/s^2)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)

    def with_changes(self, pairs: list[str]) -> "TrackerSettings":
        """These settings with ``KEY=VALUE`` changes (``dynamics.g=0.85``, ``pef.s2=...`` and
        ``silhouette.smooth_noise=0`` reach the nested ones), each value of its field's
        type; ValueError names a bad pair.  What the evaluation scripts' ``--set`` /
        ``--track-with`` take."""

        top: dict = {}
        nested: dict = {"dynamics": {}, "pef": {}, "silhouette": {}}
        for kv in pairs:
            k, _, v = kv.partition("=")
            group, _, name = k.rpartition(".")
            obj = getattr(self, group) if group in nested else self
            if (group and group not in nested) or not hasattr(obj, name) or not v:
                raise ValueError(f"{kv}: not KEY=VALUE of a TrackerSettings field")
            kind = type(getattr(obj, name))
            try:
                val = (v.lower() in ("1", "true", "yes")) if kind is bool else kind(v)
            except (TypeError, ValueError):
                raise ValueError(f"{kv}: {name} takes a {kind.__name__}") from None
            (nested[group] if group else top)[name] = val
        return replace(self, dynamics=replace(self.dynamics, **nested["dynamics"]),
                       pef=replace(self.pef, **nested["pef"]),
                       silhouette=replace(self.silhouette, **nested["silhouette"]), **top)


RELOCATE_MIN_S = 1.2
"""The shortest decision (seconds) over which :meth:`Tracker._relocate_rate` locates the
rate again: two steps."""


@dataclass
class _State:
    shape: BodyShape
    direction: int
    phase: float
    dphi: float
    posture: np.ndarray
    filters: dict
    bad: int = 0
    misses: int = 0
    lr: list = field(default_factory=list)   # recent (cost, points, mirrored cost, points)
    spread: dict = field(default_factory=dict)  # per limb: eq. 6 std multiplier
    offset: dict = field(default_factory=dict)  # near arm: her mean deviation from u_t
    swing: dict = field(default_factory=dict)   # near arm: (gain, cycle mean (10,)) of her swing
    steps: StepCheck = field(default_factory=StepCheck)
    swaps: int = 0
    lean: float = 0.0   # the running estimate of her trunk's lean (shape.lean: the one used)
    depth: float = 0.0  # the running estimate of pinhole.py's delta ...
    depth_used: float = 0.0  # ... and the one the limbs are drawn with


@dataclass
class _Reversed:
    """What a backward pass needs of the blob follower: her pace and the occlusion flag."""

    vx: float
    occluded: bool


@dataclass
class _Held:
    """The results after a left/right decision, held while it is read again on the
    converged track (:meth:`Tracker._confirm`): the crossing edges' evidence (3,), the
    frames still to read, and the occluding contours' (4,) of the tracked pose and its
    mirror (read only with ``confirm_contour_read``)."""

    results: list
    left: int
    cross: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contour: np.ndarray = field(default_factory=lambda: np.zeros(4))


def _sides_exchanged(limbs: dict) -> dict:
    """The left and right limbs' particle sets exchanged (each keeps its own angle
    names: the left leg's hip, knee, ankle carry what the right leg's did), for the
    pairs present in ``limbs``."""
    out = {}
    for a_, b_ in (("l_leg", "r_leg"), ("l_arm", "r_arm")):
        if a_ in limbs and b_ in limbs:
            fa, fb = limbs[a_], limbs[b_]
            out[a_] = LimbState(a_, fa.names, fb.particles, fb.logw, fb.ess, fb.estimate)
            out[b_] = LimbState(b_, fb.names, fa.particles, fa.logw, fa.ess, fa.estimate)
    return out


def _lost(o: Observation, fps: float, event: str = "") -> FrameResult:
    """A frame without an estimate (its observation kept for loggers)."""
    r = FrameResult.unknown(o.index, o.time_s, event=event)
    r.obs = o
    return r


def _saw_her(r: FrameResult) -> bool:
    """Whether a result's frame had her blob (not a coasted or lost frame)."""
    return r.obs is not None and r.obs.feats is not None


def _foot_drop(angles: np.ndarray, shape: BodyShape) -> float:
    """How far below the pelvis the lowest foot point is (video px) in a pose."""
    k = forward_keypoints(np.r_[0.0, 0.0, angles][None], shape, 1)
    return float(max(p[0, 1] for s in "lr" for p in foot_sole(k, shape, 1, s)))


class Tracker:
    """Track one walker through a video; :meth:`run` yields a FrameResult per frame."""

    def __init__(self, model: MotionModel, settings: TrackerSettings = TrackerSettings()):
        if "ref_cycle" not in model.extras:
            raise MocapError("the motion model has no reference cycle V for initialization "
                             "(rebuild it with scripts/build_default_model.py)")
        self.model = model
        self.st = settings
        self.rng = np.random.default_rng(settings.seed)
        self.V = np.asarray(model.extras["ref_cycle"], np.float32)
        self.intervals = self._intervals(model, settings)
        self.reinitializations = 0
        self.body_height = float("nan")
        self.width_scale = float("nan")
        self.body_evidence: dict = {}   # what the body height rests on (summary.json)
        self.lr_decisions: list[dict] = []  # each left/right decision's evidence (summary.json)
        self.lr_confirmations: list[dict] = []  # each decision read again after it (summary.json)
        self.rate_relocations: list[dict] = []  # phase rates located again (summary.json)
        self.gaps_filled: list[dict] = []  # whole occlusions filled by the model (summary.json)
        self.direction = 0
        self.pipeline: FramePipeline | None = None
        self._follower = None
        self._k = 1  # frames per 1/25 s (run() sets it from the video)
        self._dyn = settings.dynamics  # eq. 6/7 per frame of this video (run())
        self._leans: dict = {}  # (body, lean) -> its leaning BodyShape (_leaning)

    @staticmethod
    def _intervals(model: MotionModel, st: "TrackerSettings") -> np.ndarray:
        """The model's valid intervals (paper §2.2), the arms' widened to ``arm_limits``.

        The learned arm range is that of one or two clips (elbow 4-35 deg in the default
        model); a walker holding the elbows at 80 deg would be clamped out of reach.
        """
        iv = model.intervals.copy()
        for s_ in "lr":
            for j, n in enumerate(("shoulder", "elbow")):
                i = ANGLE_IDX[f"{s_}_{n}"]
                iv[i, 0] = min(iv[i, 0], st.arm_limits[j][0])
                iv[i, 1] = max(iv[i, 1], st.arm_limits[j][1])
        return iv

    # --- public --------------------------------------------------------------------------
    @property
    def follower(self):
        """The blob follower of the last :meth:`run` (None before)."""
        return self._follower

    def run(self, video: str | Path, background: str | Path | None = None,
            threads: int = 1, keep_frames: bool = True) -> Iterator[FrameResult]:
        """Yield a FrameResult per frame of ``video``, in order.

        ``keep_frames=False``: the results' observations do not keep the video frame
        (``Observation.frame`` None), which only loggers of the image want.  Results are
        held back while a left/right decision runs and is read again (up to 90 frames
        at 25 fps); of an HD video that would be up to half a gigabyte of frames.
        """
        pipe = FramePipeline(video, background, sil_params=self.st.silhouette, threads=threads)
        self.pipeline = pipe
        fps = pipe.info.fps
        # the settings' frame counts are for ~25 fps video: at 60 or 120 fps they mean
        # 2 or 5 times as many frames (the same time; the L/R decision at 120 fps had
        # 0.5 s instead of 2.4 s and chose the mirror)
        self._k = max(1, int(round(fps / 25.0)))
        self._dyn = self.st.dynamics.per_frame(self._k)
        follower = pipe.new_follower(self.st.person)
        self._follower = follower
        state: _State | None = None
        hyps: list[list] | None = None      # [state, results, score] per L/R hypothesis
        held: _Held | None = None  # a decision's results while it is read again
        buffer: list[Observation] = []
        stopped = 0
        initialized_once = False
        # a whole occlusion that may be filled: {"last": the last result before her blob
        # was lost, "pending": the lost results since}, held back until she is found
        gap: dict | None = None
        last_good: FrameResult | None = None   # the last result with her blob in view
        coast: list[FrameResult] = []          # results coasted since (no blob)
        max_gap = int(round(self.st.fill_gap_s * fps))

        def lost_out(rs: list[FrameResult]) -> list[FrameResult]:
            """Lost results to yield now: none while a gap is open and short enough."""
            nonlocal gap
            if gap is None:
                return rs
            gap["pending"].extend(rs)
            if len(gap["pending"]) <= max_gap:
                return []
            out, gap = gap["pending"], None
            return out

        def open_gap(last: FrameResult | None) -> dict | None:
            return {"last": last, "pending": []} if max_gap > 0 and last is not None else None

        for i, frame, frame_scale in pipe.source.frames():
            obs = pipe.observe(i, frame, follower, frame_scale=frame_scale)
            if not keep_frames:
                obs.frame = None
            if stopped:
                stopped -= 1
                yield from lost_out([_lost(obs, fps)])
                continue
            if hyps is not None:  # both half-cycle hypotheses run until one wins
                self._gap_frames += int(self._no_legs(obs))
                for h in hyps:
                    r = self._step(obs, h[0], fps, "tracking", deciding=True)
                    h[1].append(r)
                    if len(hyps) == 2 and len(h[1]) % self.st.lr_every == 0:
                        h[2] += self._lr_score(obs, h[0])  # neighbouring frames agree
                if len(hyps) == 2 and self._sure(hyps):
                    # chosen early: the loser stops, the winner runs on to the usual
                    # length before the conclusion (its rate and backward pass want it)
                    hyps = [self._choose(hyps)]
                if (self._blob_lost(hyps[0][0], follower) and self.st.decide_fails
                        and not self.st.no_recovery):
                    # her blob lost while both ran (found half behind a pole, she came
                    # out of it faster than the set-up's pace): decided on what was
                    # seen, then a failure as when tracking, so that she is found again
                    # where she is instead of both coasting to the decision's end
                    _, results = self._conclude(hyps, fps)
                    hyps = None
                    results[-1] = _lost(obs, fps, "failure (lost blob)")
                    if gap is not None:   # found and lost again: the gap before stays lost
                        yield from gap["pending"]
                    # the last result with her blob in view; the coast after it and
                    # the failure are the gap's first frames
                    seen = [j for j, x in enumerate(results) if _saw_her(x)]
                    gap = (None if follower.out_of_frame or not seen
                           else open_gap(results[seen[-1]]))
                    if gap is not None:
                        gap["pending"].extend(results[seen[-1] + 1:])
                        results = results[:seen[-1] + 1]
                    yield from results
                    stopped = self.st.stop_frames * self._k
                    follower.lose()
                    continue
                if self._decided(hyps):
                    state, results = self._conclude(hyps, fps)
                    self._full_counts(state)
                    hyps = None
                    if gap is not None:   # found again after a whole occlusion
                        yield from self._fill_gap(gap, results, state, fps)
                        gap = None
                    last_good = next((x for x in reversed(results) if _saw_her(x)), None)
                    if self.st.confirm_frames > 0:   # held while the decision is read again
                        held = _Held(results, self.st.confirm_frames * self._k)
                    else:
                        yield from results
                continue
            if state is None:
                if obs.feats is None:
                    yield from lost_out([_lost(b, fps) for b in buffer] + [_lost(obs, fps)])
                    buffer = []
                    continue
                buffer.append(obs)
                if len(buffer) < self.st.init_frames * self._k:
                    continue
                hyps = self._initialize(buffer, follower, fps)
                self._gap_frames = 0
                if initialized_once:
                    self.reinitializations += 1
                    for h in hyps:
                        h[1][0].event = "reinitialized"
                initialized_once = True
                buffer = []
                continue
            r = self._step(obs, state, fps, "tracking")
            if held is not None:
                held.cross += self._crossing_evidence(obs, state)
                if self.st.confirm_contour_read and self._shows_depth_order(obs):
                    held.contour += self._depth_evidence(obs, state)
            turned = follower.turned   # she walks back: a new pass in the other direction
            failed = (state.bad >= self.st.fail_frames * self._k
                      or self._blob_lost(state, follower))
            if turned and not self.st.no_recovery:
                # a turn, or a panel carried past the other way, its blob taken for hers
                # turning (report walk 0walk_forward_422_384_right_occ_matched: lost for
                # 9 frames, then found walking on her way): a gap, filled only if the
                # new pass walks her way, at her pace and phase (_fill_gap)
                if not follower.out_of_frame:   # asked before turn() forgets her
                    gap = open_gap(last_good)
                r = _lost(obs, fps, "she turned back")
                state = None
                follower.turn()   # found again at once, walking the other way
            elif failed and not self.st.no_recovery:
                if not state.bad and not follower.out_of_frame:   # perhaps a whole occlusion
                    gap = open_gap(last_good)
                r = _lost(obs, fps, f"failure ({'error' if state.bad else 'lost blob'})")
                state = None
                stopped = self.st.stop_frames * self._k
                follower.lose()  # re-find her from scratch, at her remembered pace
            elif obs.feats is None and max_gap > 0 and not self.st.no_recovery:
                # coasting: held until her blob is back (out as they are) or the
                # tracker fails (the coast is then part of a gap that may be filled)
                coast.append(r)
                continue
            else:
                last_good = r
            out, coast = coast + [r], []
            if gap is not None and state is None:
                if held is not None:   # the decision read again on what was held so far
                    held.results.extend(out[:-1])
                    yield from self._confirm(held, state)
                    held, out = None, out[-1:]
                gap["pending"].extend(out)   # the coast and the failure: the gap's first
                continue
            if held is not None:   # these frames too are mirrored if the decision is undone
                held.results.extend(out)
                held.left -= len(out)
                if held.left <= 0 or state is None:
                    yield from self._confirm(held, state)
                    held = None
                continue
            yield from out
        if coast:   # the video ended while coasting
            if held is not None:
                held.results.extend(coast)
            else:
                yield from coast
        if hyps is not None:  # the video ended while deciding
            end_state, results = self._conclude(hyps, fps)
            if gap is not None:
                yield from self._fill_gap(gap, results, end_state, fps)
                gap = None
            yield from results
        if gap is not None:   # she was not found again
            yield from gap["pending"]
        if held is not None:  # ... or while a decision was read again
            yield from self._confirm(held, state)

    def _fill_gap(self, gap: dict, results: list[FrameResult], state: _State, fps: float
                  ) -> list[FrameResult]:
        """The lost frames of a whole occlusion, filled by the motion model when she is
        found again as the walker she was; else as they were.

        A pole or a panel can hide her whole for longer than the tracker coasts
        (``coast_frames``; behind a pole at 30 fps, tuning walks were hidden 8-19
        frames), and a pace measured as she went behind it is the slowed pace of the
        part that still showed, so she comes out ahead of the prediction and is found
        again by a new initialization, some frames after she is back in view.
        Between the last result with her blob (``gap["last"]``, a) and the first of the
        new pass (``results``, b), the motion model carries the walk, as it carries the
        limbs the trunk hides (paper §3): her place and phase counted back from b at
        the new pass's own pace and cadence (``state.dphi``; the coasted frames'
        pace was the slowed one), her height on the line between a and b, and the
        angles the model's mean walk at that phase plus each end's own deviation
        from it, blended linearly.  Filled only when the gap lasts at most
        ``fill_gap_s``, the new pass walks her way at her height and ground line, at
        a pace that brings her from a to b within 50 %, and at a cadence that brings
        her phase from a to b within a quarter cycle (not the other leg ahead); the
        frames carry no particles (posture_sd.csv leaves them empty, and a contact
        sheet draws them faint).
        """
        pend, last = gap["pending"], gap["last"]
        ok = [r for r in results if np.isfinite(r.posture).all()]
        if not pend or last is None or len(ok) < 2 or not np.isfinite(last.posture).all():
            return pend
        first = ok[0]
        a, b = last.index, first.index
        H = state.shape.height
        idx = [r.index for r in pend]
        if (idx != list(range(idx[0], b)) or idx[0] <= a
                or b - a > self.st.fill_gap_s * fps + 1
                or last.direction != state.direction
                or abs(first.posture[1] - last.posture[1]) > 0.1 * H
                or not 0.85 < last.body_height / H < 1.15):
            return pend
        vx = (ok[-1].posture[0] - first.posture[0]) / max(ok[-1].index - first.index, 1)
        expected = vx * (b - a)
        dx = first.posture[0] - last.posture[0]
        if expected == 0 or not 0.5 <= dx / expected <= 1.5:
            return pend
        T = self.model.T
        rate = abs(state.dphi)     # phase units a frame, at her cadence
        miss = (first.phase - rate * (b - a) - last.phase + T / 2) % T - T / 2
        if abs(miss) > T / 4:      # the other leg ahead: not the walk she was
            return pend
        u_a, _ = self.model.at_phase(np.array(last.phase))
        u_b, _ = self.model.at_phase(np.array(first.phase))
        dev_a, dev_b = last.posture[2:] - u_a, first.posture[2:] - u_b
        lens = self._lens(state)
        out = []
        for r in pend:
            t = (r.index - a) / (b - a)
            ph = float((first.phase - rate * (b - r.index)) % T)
            u, _ = self.model.at_phase(np.array(ph))
            post = np.r_[first.posture[0] - vx * (b - r.index),
                         last.posture[1] + t * (first.posture[1] - last.posture[1]),
                         self.model.clamp(u + (1.0 - t) * dev_a + t * dev_b)]
            kps = forward_keypoints(post[None], state.shape, state.direction)[0]
            o = r.obs
            out.append(FrameResult(
                r.index, r.time_s, "tracking", post, ph,
                kps if lens is None else lens.keypoints(kps, state.direction), post.copy(),
                {}, None, None, float("nan"), H, state.direction, r.event, None,
                o.scale if o is not None else float("nan"), o, state.shape, lens))
        note = f"filled through an occlusion (the motion model, frames {idx[0]}-{b - 1})"
        out[0].event = f"{out[0].event}; {note}" if out[0].event else note
        self.gaps_filled.append({"first": int(idx[0]), "last": int(b - 1),
                                 "pace_ratio": float(dx / expected),
                                 "phase_miss": float(miss)})
        return out

    def _blob_lost(self, s: _State, follower) -> bool:
        """Her blob has been missing longer than the tracker coasts, or she walked out."""
        return (s.misses > self.st.coast_frames * self._k
                or (s.misses > 0 and follower.out_of_frame))

    def _conclude(self, hyps: list[list], fps: float) -> tuple[_State, list[FrameResult]]:
        """End a left/right decision: the winner's state and its results, its body
        height measured again over them and its first frames tracked again backward."""
        state, results, _ = self._choose(hyps) if len(hyps) == 2 else hyps[0]
        self._settle_lean(state, results)   # estimated while deciding, taken once decided
        state.depth_used = state.depth       # the same for her sides' depths
        self._remeasure_height(results, state)
        self._measure_arms(results, state)
        phases = self._relocate_rate(results, state, fps)
        self._retrack_backward(results, state, fps, phases)
        return state, results

    def _relocate_rate(self, results: list[FrameResult], state: _State, fps: float
                       ) -> np.ndarray | None:
        """The phase rate located again over the decision's frames; the state takes it
        when its own rate is more than ``rate_tolerance`` off.

        The initialization located the phase and its rate on ``init_frames``
        silhouettes (paper §3.1), a sixth of a cycle; the rate adapts only through the
        phase's small nudges toward the best-matching pose (:meth:`_update_phase`), and
        where the legs barely show (trousers of the floor's colour) the legs follow the
        prior, the nudges are near zero, and a rate 35 % fast stays so: the phase runs
        half a cycle ahead in 40 frames and the legs are mirrored.  The decision's
        30-60 frames hold a step or two, enough for the reference cycle to tell the rate
        (:func:`~.refcycle.locate_rate`); it is taken only when the silhouettes' own step
        period (:func:`~.refcycle.step_frames`) also puts the state's rate more than
        ``rate_tolerance`` off, on the same side.  Returns the located phase of each result
        (the half-cycle twin nearest the track's phase over the decision's first third),
        or None when the state kept its own; summary.json ``rate_relocations`` lists each change.
        """
        tol = self.st.rate_tolerance
        if tol <= 0 or len(results) < 2 or self.V is None:
            return None
        first = results[0].index
        n = results[-1].index - first + 1
        images: list = [None] * n
        for r in results:
            o = r.obs
            if o is not None and o.feats is not None and not o.occluded:
                images[r.index - first] = normalized_silhouette(o.feats.sil, state.direction)
        have = sum(im is not None for im in images)
        # two steps at least (1.2 s): on a decision of 23 frames behind the moving panel
        # both estimates said 4.1-4.3 for a walker at 3.5 (default-look tuning walk
        # treadmill_events@8_226_768_right_occ); the runaways fixed had 30 and 35
        if have < max(10, 0.6 * n) or n < RELOCATE_MIN_S * fps:
            return None
        phi0, d, _ = locate_rate(images, self.V, fps)
        cur = abs(state.dphi)
        T = self.model.T
        if cur <= 0 or abs(np.log(d / cur)) <= np.log1p(tol):
            return None
        # the silhouettes' own step period must say so too (the reference cycle alone
        # read two clean treadmill walks 14 % slow)
        L = step_frames(images, fps)
        if L is None:
            return None
        own = np.log(T / 2 / L / cur)   # the self-similarity's rate against the state's
        if own * np.log(d / cur) <= 0 or abs(own) <= np.log1p(tol):
            return None
        k = np.array([r.index - first for r in results], float)
        located = (phi0 + k * d) % T
        # the twin nearest the track where the wrong rate had run least far: its first
        # third (the decision chose left/right there; by the end a rate 35 % off is a
        # quarter cycle away and either twin is as near)
        m = max(5, len(results) // 3)
        ph = np.array([r.phase for r in results[:m]], float)
        off = ((located[:m] - ph + T / 2) % T) - T / 2
        off = off[np.isfinite(off)]
        if off.size and abs(float(np.median(off))) > T / 4:
            located = (located + T / 2) % T
        self.rate_relocations.append({"frame": int(results[-1].index), "from": cur,
                                      "to": float(d)})
        state.filters, state.posture = self._shift_phase(state.filters, state.posture,
                                                         state.phase, float(located[-1]))
        state.phase = float(located[-1])
        state.dphi = float(np.sign(state.dphi) * d)
        return located

    def _shift_phase(self, filters: dict, posture: np.ndarray, old: float, new: float
                     ) -> tuple[dict, np.ndarray]:
        """Filters and posture moved from phase ``old`` to ``new``, each particle keeping
        its deviation from the mean walk (eq. 6's ``q - u``): ``q + u(new) - u(old)``.
        Left where they were, the particles hold the old phase's legs, eq. 6 takes
        several frames to undo that, and the phase's nudges toward those legs meanwhile
        drag the rate back toward the one just corrected."""
        u = self.model.at_phase(np.array([new, old]))[0]
        du = u[0] - u[1]
        out = {}
        for limb, f in filters.items():
            cols = [ANGLE_IDX[n] for n in f.names]
            out[limb] = replace(f, particles=f.particles + du[cols],
                                estimate=f.estimate + du[cols])
        post = posture.copy()
        post[2:] += du
        return out, post

    def _remeasure_height(self, results: list[FrameResult], state: _State) -> None:
        """Her body height again, from every frame of the decision (init frames included).

        The initialization has only ``init_frames`` blobs (0.2 s): a shadow or a passer-by
        merged with her in three of them made the model 9 % too tall for the whole pass
        (tuning walk 222 dark_on_light).  The decision has run 30-60 frames on the same
        blobs; their median (``height_percentile``; frames where something merged with
        her left out) replaces the initial one when it differs by more than
        ``height_update`` -- before the backward pass, which tracks those frames again
        with the new body.  A lower percentile would suit a shadow that joins the blob's
        bottom in some frames and never makes it shorter (on the real clip the blob is
        404-424 px in frames 42-52 and 447-473 px from frame 53, where her shadow on
        the grass joins).  The pelvis keeps its feet on the same ground: its height
        moves by the change in leg length.
        """
        tol = self.st.height_update
        hs = [r.obs.blob.h / r.obs.scale for r in results
              if r.obs is not None and r.obs.blob is not None and not r.obs.occluded]
        if tol <= 0 or len(hs) < self.st.init_frames * self._k:
            return
        q = self.st.height_percentile
        H = float(np.median(hs) if q == 50.0 else np.percentile(hs, q))
        H0 = state.shape.height
        self.body_evidence["decision_frames"] = len(hs)
        self.body_evidence["decision_percentile"] = q
        self.body_evidence["decision_height_px"] = H
        if abs(H / H0 - 1.0) <= tol:
            return
        shape = BodyShape.from_height(H, width=self.width_scale).leaning(state.shape.lean)
        a = state.posture[2:]
        state.posture = state.posture.copy()
        state.posture[1] += _foot_drop(a, state.shape) - _foot_drop(a, shape)
        state.shape = shape
        self.body_height = H

    def _measure_arms(self, results: list[FrameResult], state: _State) -> None:
        """Her arm's length (``estimate_arms``): the scale of the Winter upper arm and
        forearm whose near arm, at its best pose of a grid, explains the decision's
        frames best.  A walker's arm can be 5-10 % off the table's, and a held bent
        forearm that falls short of her hand is fitted by a wrong pose."""
        st = self.st
        if not st.estimate_arms:
            return
        d = state.direction
        near = near_side(d)
        limb = f"{near}_arm"
        cols = 2 + np.array([ANGLE_IDX[f"{near}_shoulder"], ANGLE_IDX[f"{near}_elbow"]])
        rs = [r for r in results if r.obs is not None and r.obs.feats is not None
              and not r.obs.occluded and r.limbs and np.isfinite(r.posture).all()]
        if len(rs) < 4:
            return
        rs = [rs[int(i)] for i in np.unique(np.linspace(0, len(rs) - 1, st.arm_frames).round())]
        # every 10 deg of the arm's valid intervals (``arm_limits`` widened as the filters')
        (s0, s1), (e0, e1) = self.intervals[cols - 2]
        S, E = np.meshgrid(np.arange(s0, s1 + 1e-9, 10.0), np.arange(e0, e1 + 1e-9, 10.0),
                           indexing="ij")
        grid = np.stack([S.ravel(), E.ravel()], 1)
        ks = np.array(st.arm_scales, float)
        shapes = [replace(state.shape, upper_arm=state.shape.upper_arm * k,
                          forearm=state.shape.forearm * k) for k in ks]
        score = np.zeros(len(ks))
        lps = np.zeros((len(ks), len(rs), len(grid)))
        for i, r in enumerate(rs):
            Q = np.tile(r.posture, (len(grid), 1))
            Q[:, cols] = grid
            # the rest of the body, which the near arm's context holds, is the same body
            ctx = frame_contexts(r.obs.feats, r.posture, state.shape, d, (limb,), st.pef)[limb]
            for j, shp in enumerate(shapes):
                lps[j, i] = log_pef(r.obs.feats, ctx, Q, shp, d, st.pef)
                score[j] += float(lps[j, i].max())
        if st.held_elbow_min > 0 or st.held_swing_min > 0:   # at the best scale of the grid
            self._measure_held(rs, state, lps[int(np.argmax(score))].reshape(len(rs), *S.shape),
                               S[:, 0], E[0], limb, cols)
        k = grid_peak(score, ks)
        self.body_evidence["arm_scale"] = k
        state.shape = replace(state.shape, upper_arm=state.shape.upper_arm * k,
                              forearm=state.shape.forearm * k)

    def _measure_held(self, rs: list[FrameResult], state: _State, lp: np.ndarray,
                      shoulders: np.ndarray, elbows: np.ndarray, limb: str,
                      cols: np.ndarray) -> None:
        """How she holds her near arm (``held_elbow_min``, ``held_swing_min``;
        :mod:`.armstyle`), from ``lp`` (frames, shoulders, elbows), the log-PEF grid of
        :meth:`_measure_arms`.  An elbow held beyond any walking arm's bend (its best
        single angle more than ``held_elbow_min`` deg above the model's at those
        frames' phases), or an arm whose best swing explains the frames better than the
        model's own swing by more than ``held_swing_min`` (log-PEF summed over the
        frames: held in the pockets, hanging still), starts the near arm's learned
        offset (:meth:`_learn_offset`) at her pose instead of at the training arm, so
        that eq. 6 and 7 pull toward it from the pass's start; the latter also swings
        eq. 6's mean arm by the fit's gain about the model's cycle mean
        (``_State.swing``, :func:`~.dynamics.propagate`).  A swinging arm's best
        single elbow lay within 37 deg of the model's, its swing's gain over the
        model's below 40, on 280 ordinary tuning walks; it is left alone."""
        st = self.st
        u, _ = self.model.at_phase(np.array([r.phase for r in rs]))
        um, _ = self.model.at_phase(np.arange(self.model.T, dtype=float))
        centre = um.mean(axis=0)   # the model's mean pose over its cycle
        arm = cols - 2
        off = held_elbow(lp, elbows) - float(np.mean(u[:, arm[1]]))
        fit = swing_fit(lp, shoulders, elbows, u[:, arm], centre[arm])
        self.body_evidence["held_elbow_offset"] = off
        self.body_evidence["arm_swing"] = {"gain": fit.gain, "offset": list(fit.offset),
                                           "over_model": fit.over_model,
                                           "per_frame": list(fit.per_frame)}
        choice = held_choice(off, fit, st.held_elbow_min, st.held_swing_min)
        self.body_evidence["held_choice"] = choice
        if choice == "elbow":
            o = state.offset.get(limb, np.zeros(2)).copy()
            o[1] = off
            state.offset[limb] = o
        elif choice == "swing":   # the swing fit: her offset and her swing's gain
            state.offset[limb] = np.array(fit.offset)
            state.swing[limb] = (fit.gain, centre)

    def _retrack_backward(self, results: list[FrameResult], state: _State, fps: float,
                          phases: np.ndarray | None = None) -> None:
        """Track the first frames after an initialization again, backward in time.

        The forward track starts from a phase located on ``init_frames`` silhouettes
        (paper §3.1, the reference cycle V) and needs about a step to converge: on the real
        clip her near leg was drawn lifted five frames before her foot left the ground.
        From the chosen hypothesis's state ``backward_frames`` frames later -- converged,
        and with the L/R decision made -- the same filters run on the same observations
        in reverse order, the phase going backward (eq. 6 with ``u_t`` and ``u_{t-1}``
        exchanged in time), and their estimates replace the forward ones.  Statuses and
        events stay those of the forward pass; nothing is read twice from the video.
        ``phases``: each result's phase as :meth:`_relocate_rate` located it (the pass
        then starts from its phase and runs at its rate), or None.
        """
        n = min(len(results), self.st.backward_frames * self._k)
        if n < 2 or results[n - 1].limbs == {}:
            return
        r0 = results[n - 1]
        filters = {}
        for limb, f in r0.limbs.items():
            full = self.st.arm_particles if limb.endswith("arm") else self.st.leg_particles
            k = max(10, int(round(full * self.st.backward_particles)))
            idx = systematic_resample(normalize(f.logw), self.rng, k) if k != len(f.logw) else None
            filters[limb] = f if idx is None else LimbState(limb, f.names, f.particles[idx],
                                                            np.zeros(k), float(k), f.estimate)
        # her pace over these frames as the forward pass saw it (the step phase, so that
        # a half-cycle L/R repair is no step): the state's rate is that of its last frame
        ph = np.unwrap(np.array([r.phase for r in results[:n]]) % (self.model.T / 2),
                       period=self.model.T / 2)
        dphi = float(ph[-1] - ph[0]) / (n - 1) if self.st.backward_rate else state.dphi
        phase0, post0 = r0.phase, r0.posture.copy()
        if phases is not None:   # the rate located again: its phase, each particle with it
            dphi, phase0 = abs(state.dphi), float(phases[n - 1])
            filters, post0 = self._shift_phase(filters, post0, r0.phase, phase0)
        s = _State(state.shape, state.direction, phase0, -dphi, post0,
                   filters, offset=dict(state.offset), swing=dict(state.swing), lean=state.lean,
                   depth=state.depth, depth_used=state.depth_used)
        live = self._follower
        try:
            for j in range(n - 2, -1, -1):
                o = results[j].obs
                if o is None:
                    break
                # her pace reversed; whether something merged with her, as seen forward
                self._follower = _Reversed(-live.vx, o.occluded)
                fwd = results[j]
                r = self._step(o, s, fps, "tracking", xy=fwd.posture[:2].copy(), backward=True)
                r.status, r.event = fwd.status, fwd.event
                r.xy_logpef, r.xy_offsets, r.error = fwd.xy_logpef, fwd.xy_offsets, fwd.error
                results[j] = r
        finally:
            self._follower = live
        # her sides' depth measured again over these frames: the forward track goes on
        # from it (the estimate is slow to converge from the one-plane start)
        state.depth = state.depth_used = s.depth

    # --- initialization ----------------------------------------------------------------------
    def _initialize(self, buffer: list[Observation], follower, fps: float) -> list[list]:
        direction = follower.direction
        heights = [o.blob.h / o.scale for o in buffer]
        H = float(np.median(heights))
        w = 1.0
        if self.st.estimate_width:
            w = width_scale([o.feats.sil for o in buffer], [o.blob.h for o in buffer])
            w = float(np.clip(w, 0.9, 1.5)) if np.isfinite(w) else 1.0
        self.width_scale = w
        shape = BodyShape.from_height(H, width=w)
        self.body_height, self.direction = H, direction
        # the evidence (issue 12: a body height must not rest on one silhouette alone):
        # the walker's blob heights over the initialization frames, how many of them
        # were stacked parts joined into one person, and the set-up's estimate
        self.body_evidence = {
            "init_frames": len(heights),
            "blob_height_px": {"median": H, "min": float(np.min(heights)),
                               "max": float(np.max(heights))},
            "joined_parts_frames": int(sum(isinstance(o.blob.label, tuple) for o in buffer)),
            "setup_estimate_px": float(self.pipeline.body_height_guess)
            if self.pipeline is not None else float("nan"),
        }
        images = [normalized_silhouette(o.feats.sil, direction) for o in buffer]
        phi, dphi, _ = locate_phase(images, self.V, fps)[0]
        # a silhouette cannot tell the left leg forward from the right one: both
        # half-cycle hypotheses are tracked for a while and the images decide (run())
        hyps = []
        for ph in (phi, (phi + self.model.T / 2) % self.model.T):
            # each hypothesis runs on half the particles, so deciding costs one tracker
            state = self._start(buffer[0], shape, direction, ph, dphi, fraction=0.5)
            results = [self._step(b, state, fps, "init", first=(k == 0), deciding=True)
                       for k, b in enumerate(buffer)]
            score = sum(self._lr_score(b, state) for b in buffer[-1:])
            hyps.append([state, results, score])
        return hyps

    def _choose(self, hyps: list[list]) -> list:
        """The winning L/R hypothesis; its evidence is kept for summary.json
        ``lr_decisions``: how many frames both ran, each source's log-ratio of the
        winner's cost to the loser's (negative), whether the margin was clear, and how
        many frames had no legs in the silhouette (no evidence, see ``_no_legs``)."""
        st = self.st
        ev = (hyps[0][2], hyps[1][2])
        total = self._log_ratio(hyps)
        if st.lr_combine == "log":
            best = hyps[0] if total <= 0 else hyps[1]
            if st.lr_choose_worse:   # ablation: the other one (to study the confirmation)
                best = hyps[1] if best is hyps[0] else hyps[0]
        else:
            best = hyps[int(np.argmin(hypothesis_costs(*ev, st.lr_arm_weight)))]
        contour, arm, cross, frames = lr_parts(*ev)
        sign = 1.0 if best is hyps[0] else -1.0
        self.lr_decisions.append({
            "first_frame": int(hyps[0][1][0].index), "frames": len(hyps[0][1]),
            "evidence_frames": frames, "contour_log_ratio": sign * contour,
            "arm_log_ratio": sign * arm, "crossing_log_ratio": sign * cross,
            "log_ratio": sign * total,
            "clear": self._clear(hyps),
            "side_depth": [float(best[0].depth),
                           float((hyps[1] if best is hyps[0] else hyps[0])[0].depth)],
            "frames_without_legs": int(getattr(self, "_gap_frames", 0))})
        return best

    def _clear(self, hyps: list[list]) -> bool:
        """Whether one hypothesis leads by ``decide_margin`` (by the log-ratio, or by
        the summed costs with ``lr_combine="sum"``)."""
        if self.st.lr_combine == "log":
            return abs(self._log_ratio(hyps)) > -np.log(self.st.decide_margin)
        a, b = sorted(hypothesis_costs(hyps[0][2], hyps[1][2], self.st.lr_arm_weight))
        return bool(a < self.st.decide_margin * b)

    def _decided(self, hyps: list[list]) -> bool:
        """Whether the L/R hypotheses have run long enough for one to be chosen.

        A sequential test: after ``decide_early`` frames, stop as soon as one
        hypothesis's mean occluding-contour cost is below ``decide_margin`` times the
        other's; otherwise run both for ``decide_frames``.  One hypothesis left (chosen
        early, :meth:`_sure`): decided at ``decide_early`` frames.
        """
        n = len(hyps[0][1])
        if n >= self.st.decide_frames * self._k:
            return True
        if self._counted(hyps) < self.st.decide_early * self._k:
            return False
        return len(hyps) == 1 or self._clear(hyps)

    def _counted(self, hyps: list[list]) -> int:
        """The decision's frames that count toward its lengths: frames without her
        legs in the silhouette bring no evidence, so they count toward no stop."""
        return len(hyps[0][1]) - getattr(self, "_gap_frames", 0)

    def _sure(self, hyps: list[list]) -> bool:
        """Whether the left/right evidence is beyond doubt before ``decide_early``
        frames: from ``decide_min`` frames, |log-ratio| >= ``decide_sure``.

        Each hypothesis runs on half the particles, but each frame's costs that do
        not scale with them (the global search, the contexts, the evidence itself) are
        paid twice; on a clear walk the frames after the 15th only confirm the leader.
        Not while one of the sources (occluding contours, near arm, crossing edges)
        reads the other order.  The winner then runs on alone to ``decide_early``
        frames, and the decision's conclusion (:meth:`_conclude`: the height, the rate
        located again over at least 1.2 s, the backward pass from a converged state) is
        as if both had run.  Frames without legs count toward neither length.
        """
        st = self.st
        m = self._counted(hyps)
        if not (st.decide_sure > 0 and st.lr_combine == "log"
                and st.decide_min * self._k <= m < st.decide_early * self._k):
            return False
        lr = self._log_ratio(hyps)
        if abs(lr) < st.decide_sure:
            return False
        # beyond doubt only when no source reads the other order: the log-ratio leaves
        # the crossing out where the outlines agree (leftright.log_ratio), so a sure
        # total can hide a crossing against it, and the decision's later frames are
        # where the three settle
        contour, arm, cross, _ = lr_parts(hyps[0][2], hyps[1][2])
        weights = (1.0, st.lr_arm_weight, st.lr_cross_weight)
        return all(w <= 0 or v * lr >= 0 for v, w in zip((contour, arm, cross), weights))

    def _log_ratio(self, hyps: list[list]) -> float:
        """The decision's evidence so far as one log-ratio (negative: the first
        hypothesis is better; :func:`~.leftright.log_ratio`)."""
        st = self.st
        return log_ratio(hyps[0][2], hyps[1][2], st.lr_arm_weight, st.lr_cross_weight,
                         st.lr_cross_tiebreak)

    def _no_legs(self, o: Observation) -> bool:
        """The frame's blob is a trunk and shoes joined across a leg-length gap."""
        return bool(self.st.lr_skip_legs_gap and o.blob is not None and o.blob.legs_gap)

    def _lr_score(self, o: Observation, s: _State) -> np.ndarray:
        """Evidence about a hypothesis's depth order: (cost, points) on the occluding
        contours of its pose, then of its pose mirrored (left and right exchanged).

        :func:`~mocap_bench.vision.pef.occluding_contour_cost` looks where the near leg
        crosses the far leg and the near arm the trunk -- the only places where the two
        half-cycle hypotheses differ in the image.
        """
        if not self._shows_depth_order(o):
            return np.zeros(N_EVIDENCE)
        arm = self._arm_evidence(o, s) if self.st.lr_arm_weight > 0 else np.zeros(3)
        cross = (crossing_costs(o.feats, s.posture, s.shape, s.direction)
                 if self.st.lr_cross_weight > 0 else np.zeros(3))
        return np.r_[self._depth_evidence(o, s), arm, cross]

    def _arm_evidence(self, o: Observation, s: _State) -> np.ndarray:
        """How well the motion model's near arm at this hypothesis's phase explains the
        image, against the model's far arm in its place; and 1 (a frame).

        The near arm swings against the near leg (arm-leg counter-phase) and is the arm
        the image shows, so the model's arm at the right phase fits it and at the wrong
        phase (half a cycle off: the far arm's swing) does not.  The tracked arm cannot
        serve: in either hypothesis its filter follows the image.  Errors are eq. 8's
        ``a E_b + (1 - a) E_r`` of the near arm, the rest of the body at the estimate.
        """
        near = near_side(s.direction)
        far = "l" if near == "r" else "r"
        u, _ = self.model.at_phase(np.array(s.phase))
        cols = [ANGLE_IDX[f"{near}_{j}"] for j in ("shoulder", "elbow")]
        other = [ANGLE_IDX[f"{far}_{j}"] for j in ("shoulder", "elbow")]
        P = np.stack([s.posture, s.posture])
        P[0, 2 + np.array(cols)] = u[cols]
        P[1, 2 + np.array(cols)] = u[other]
        limb = f"{near}_arm"
        ctx = frame_contexts(o.feats, s.posture, s.shape, s.direction, (limb,), self.st.pef)[limb]
        e_b, e_r = limb_errors(o.feats, ctx, P, s.shape, s.direction, self.st.pef)
        e = ctx.a * e_b + (1.0 - ctx.a) * e_r
        return np.array([e[0], e[1], 1.0])

    def _depth_evidence(self, o: Observation, s: _State) -> np.ndarray:
        """(cost, points) on the occluding contours of the estimate, then of its mirror."""
        arm = self.st.lr_contour_arm
        return np.array(occluding_contour_cost(o.feats, s.posture, s.shape, s.direction,
                                               self.st.pef, arm=arm)
                        + occluding_contour_cost(o.feats, mirrored(s.posture), s.shape,
                                                 s.direction, self.st.pef, arm=arm))

    def _shows_depth_order(self, o: Observation) -> bool:
        """Whether the frame can say which of her sides is near: not when she is not
        seen, when something is in front of her, or when her silhouette is a trunk over
        a pair of shoes (the legs' crossing and contours are not in it, and a decision
        over such frames was wrong: tuning walk 226 low_sun, found there since such
        parts are joined)."""
        return not (o.feats is None or (self._follower is not None and self._follower.occluded)
                    or self._no_legs(o))

    def _crossing_evidence(self, o: Observation, s: _State) -> np.ndarray:
        """The crossing edges of the tracked pose (cost, mirror's cost, weight), where the
        frame shows her depth order."""
        if not self._shows_depth_order(o):
            return np.zeros(3)
        return crossing_costs(o.feats, s.posture, s.shape, s.direction)

    def _confirm(self, held: _Held, state: "_State | None") -> list[FrameResult]:
        """The results held after a decision, mirrored with the state when the crossing
        edges read on them undo the decision (:func:`~.leftright.decision_undone`)."""
        results, cross, contour = held.results, held.cross, held.contour
        undo = decision_undone(cross, self.st.confirm_cross, self.st.confirm_weight,
                               self.st.confirm_z)
        self.lr_confirmations.append({
            "first_frame": int(results[0].index), "frames": len(results),
            "crossing_log_ratio": crossing_log_ratio(cross),
            "crossing_weight": float(cross[2]), "mirrored": undo})
        if self.st.confirm_contour_read:
            self.lr_confirmations[-1]["contour_log_ratio"] = own_contour_log_ratio(contour)
        if undo:
            for r in results:
                self._mirror_result(r)
            results[0].event = (results[0].event + "; " if results[0].event else "") + (
                "left/right decision undone (the crossing edges after it)")
            if state is not None:
                self._mirror_state(state)
                state.steps.mirrored()
        return results

    def _mirror_result(self, r: FrameResult) -> None:
        """A held result with left and right exchanged: posture, phase by half a cycle,
        keypoints, prediction and the limbs' particle sets."""
        if not np.isfinite(r.posture).all() or r.shape is None:
            return
        r.posture = mirrored(r.posture)
        r.phase = float((r.phase + self.model.T / 2) % self.model.T)
        kps = forward_keypoints(r.posture[None], r.shape, r.direction)[0]
        r.keypoints = kps if r.lens is None else r.lens.keypoints(kps, r.direction)
        if r.predicted is not None:
            r.predicted = mirrored(r.predicted)
        r.limbs = {**r.limbs, **_sides_exchanged(r.limbs)}

    def _full_counts(self, s: _State) -> None:
        """Resample every filter of the chosen hypothesis up to the full particle count."""
        for limb, f in s.filters.items():
            n = self.st.arm_particles if limb.endswith("arm") else self.st.leg_particles
            if len(f.particles) != n:
                idx = systematic_resample(normalize(f.logw), self.rng, n)
                s.filters[limb] = LimbState(limb, f.names, f.particles[idx], np.zeros(n),
                                            float(n), f.estimate)

    def _start(self, o: Observation, shape: BodyShape, direction: int, phi: float,
               dphi: float, fraction: float = 1.0) -> _State:
        """A fresh state at phase ``phi``: particles from the prior G(u_t, s_t)."""
        u, s = self.model.at_phase(np.array(phi))
        post = self._place(o, u, shape)
        filters = {}
        for limb, names in LIMBS.items():
            n = self.st.arm_particles if limb.endswith("arm") else self.st.leg_particles
            n = max(10, int(round(n * fraction)))
            cols = [ANGLE_IDX[x] for x in names]
            parts = u[cols] + 2.0 * np.maximum(s[cols], 2.0) * self.rng.standard_normal((n, len(cols)))
            parts = np.clip(parts, self.intervals[cols, 0], self.intervals[cols, 1])
            filters[limb] = LimbState(limb, names, parts, np.zeros(n), float(n), u[cols])
        return _State(shape, direction, phi - dphi, dphi, post, filters)

    def _place(self, o: Observation, angles: np.ndarray, shape: BodyShape) -> np.ndarray:
        """A posture with the given angles standing in the observed blob."""
        x = working_to_video(o.blob.cx, o.scale)
        y = working_to_video(o.blob.y1, o.scale) - _foot_drop(angles, shape)
        return np.r_[x, y, angles]

    # --- global position -----------------------------------------------------------------
    def _global_search(self, o: Observation, post: np.ndarray, shape: BodyShape,
                       direction: int, narrow: bool = False, lens: Lens | None = None
                       ) -> tuple[np.ndarray, float, np.ndarray, tuple]:
        """Refine (x, y) by the whole-body PEF around the prediction, coarse to fine.

        A grid with a 2-working-pixel step over +-search_x, +-search_y, then the 3x3
        one-pixel neighbourhood of its best point.  ``narrow`` (something merged with the
        walker) keeps x within a pixel of the prediction.  Returns the refined posture,
        its log-PEF, and the coarse grid (rows y, columns x) with its offsets in video px.
        """
        sx, sy = (1, 1) if narrow else (self.st.search_x, self.st.search_y)
        step = 1.0 / o.scale
        ctx = self._body_ctx(o, direction)

        def grid(cx: float, cy: float, dx: np.ndarray, dy: np.ndarray):
            DY, DX = np.meshgrid(dy, dx, indexing="ij")
            P = np.tile(post, (DX.size, 1))
            P[:, 0] = cx + DX.ravel()
            P[:, 1] = cy + DY.ravel()
            lp = log_pef(o.feats, ctx, post[None], shape, direction, self.st.pef,
                         shifts=P[:, :2] - post[:2], lens=lens)
            return P, lp, DX.shape

        cs = 1 if narrow else 2
        dx = np.arange(-sx, sx + 1, cs) * step
        dy = np.arange(-sy, sy + 1, cs) * step
        P, lp, shp = grid(post[0], post[1], dx, dy)
        j = int(np.argmax(lp))
        coarse = lp.reshape(shp)
        if cs > 1:
            fine = np.arange(-1, 2) * step
            P2, lp2, _ = grid(P[j, 0], P[j, 1], fine, fine)
            k = int(np.argmax(lp2))
            if lp2[k] > lp[j]:
                P, lp, j = P2, lp2, k
        out = post.copy()
        out[:2] = P[j, :2]
        return out, float(lp[j]), coarse, (dx, dy)

    # --- one frame -----------------------------------------------------------------------------
    def _step(self, o: Observation, s: _State, fps: float, status: str, first: bool = False,
              deciding: bool = False, xy: np.ndarray | None = None,
              backward: bool = False) -> FrameResult:
        """One frame: eq. 6 prediction, the global position, each limb's filter.

        ``xy``: the global position is known (the backward pass reuses the forward
        pass's): no search, and no failure test.  ``backward``: a frame of that pass (no
        step check: the left/right decision stands on the frames it was made on).
        """
        st, model = self.st, self.model
        phase_prev = s.phase
        s.phase = (s.phase + s.dphi) % model.T
        u_t, _ = model.at_phase(np.array(s.phase))
        u_p, _ = model.at_phase(np.array(phase_prev))
        pred_angles = predict_mean(s.posture[2:], u_t, u_p, self._dyn)
        if first:
            pred_angles = u_t.copy()
        if o.feats is None:  # coast through a brief loss of the blob, at her pace
            s.misses += 1
            s.posture = np.r_[s.posture[0] + self._follower.vx / o.scale, s.posture[1],
                              model.clamp(pred_angles)]
            return self._result(o, s, fps, status, pred_angles, None, None, np.nan)
        s.misses = 0
        # her pace from the follower's smoothed velocity: a raw blob centroid jumps when
        # something merges with her (an occluder, a passer-by)
        x_pred = s.posture[0] + self._follower.vx / o.scale
        if first or not np.isfinite(s.posture[1]):
            base = self._place(o, pred_angles, s.shape)
        else:
            base = np.r_[x_pred, s.posture[1], pred_angles]
        occluded = self._follower is not None and self._follower.occluded
        if xy is None:
            base, _, grid, offs = self._global_search(
                o, base, s.shape, s.direction, narrow=occluded,
                lens=self._lens(s) if st.depth_search else None)
        else:
            base[:2], grid, offs = xy, None, None
        if st.model_only:
            s.posture = base
            err = self._body_error(o, base, s)
            return self._result(o, s, fps, status, pred_angles, grid, offs, err)
        # one set of contexts per frame, from the predicted posture: the arms' residual
        # silhouette barely depends on the legs (they overlap only at the hands)
        ctxs = frame_contexts(o.feats, base, s.shape, s.direction, LEG_ORDER + ARM_ORDER, st.pef,
                              lens=self._lens(s) if st.depth_contexts else None)
        for limb in LEG_ORDER + ARM_ORDER:
            base = self._update_limb(o, s, limb, ctxs[limb], base, phase_prev, first)
        s.posture = base
        self._update_phase(s)
        self._update_lean(o, s, fps, apply=not deciding)
        self._update_depth(o, s, fps, ctxs, apply=not deciding)
        # while both L/R hypotheses run, they are compared directly: no mirror test
        event = self._check_swap(o, s) if status == "tracking" and not deciding else ""
        if event:
            s.steps.mirrored()
        # not while the first frames are tracked again backward (_retrack_backward): a
        # mirror there would undo the left/right decision on them unseen (their events
        # stay the forward pass's); it fired on three of 252 walks looked at, each then
        # tracked mirrored from that frame back (10 and 12.5 fps, a noisy low-contrast one)
        if status == "tracking" and not deciding and not backward and self.st.step_check:
            # the feet's signed separation in body heights, from the angles alone (the
            # tracker's body has the Winter thigh and shank that ankle_forward assumes)
            a = s.posture[None, 2:]
            d = ankle_forward(a, "l")[0] - ankle_forward(a, "r")[0]
            if s.steps.update(float(d)):
                self._mirror_state(s)
                event = "step slip repaired (the same foot ahead twice)"
        err = np.nan   # the failure test runs once one hypothesis is being tracked
        if status == "tracking" and not deciding and xy is None:
            err = self._body_error(o, s.posture, s)
            if not occluded:  # something merged with her: the image cannot judge the fit
                s.bad = s.bad + 1 if err > st.fail_error else 0
        r = self._result(o, s, fps, status, pred_angles, grid, offs, err)
        r.event = event
        return r

    def _update_lean(self, o: Observation, s: _State, fps: float, apply: bool = True) -> None:
        """Follow her trunk's lean (``BodyShape.lean``) from the trunk and head.

        The contract's body is upright (DESIGN.md §2), but walkers lean -- the shipped
        clip's ~8 deg back, treadmill walkers a few degrees forward -- and an upright
        model puts her shoulders and head ``sin(lean)`` of the trunk off, which the arms
        and the global position then pay for.  Every ``lean_every`` frames the trunk's
        cone and the head disc alone (eq. 8 on the whole silhouette, the pelvis at the
        estimate) are scored at five leans ``lean_step`` apart about the estimate (in one
        pass, :func:`~mocap_bench.vision.pef.lean_errors`); the
        best (refined by a parabola through its neighbours) enters an exponential
        average of time constant ``lean_tau``.  The legs do not move with the lean, and
        the arms are left out of the score: they were just fitted at the current lean
        and would hold it where it is.

        ``apply=False`` (while both left/right hypotheses run): the estimate follows
        the image but the body stays as it was, so that the decision weighs the same
        evidence as without the lean (on the real clip's mirrored copy the lean taken
        during the decision emptied its contour evidence and the crossing, wrong on
        that clip, then chose the mirror); :meth:`_apply_lean` gives the winner its
        lean once decided.
        """
        st = self.st
        if not st.estimate_lean or o.index % max(1, st.lean_every):
            return
        self._lean_step(o, s, min(1.0, st.lean_every / (st.lean_tau * fps)))
        if apply:
            self._apply_lean(s)

    def _lean_step(self, o: Observation, s: _State, rate: float) -> None:
        """One measurement of the lean (:meth:`_update_lean`) moving the estimate
        ``s.lean`` by ``rate`` of the way to it; none without features or while
        something is in front of her."""
        st = self.st
        if o.feats is None or (self._follower is not None and self._follower.occluded):
            return
        c = float(np.clip(np.round(s.lean), -st.lean_max, st.lean_max))
        cand = c + st.lean_step * np.arange(-2, 3)
        ctx = self._torso_ctx(o, s.direction)
        eb, er = lean_errors(o.feats, ctx, s.posture, self._leaning(s.shape, 0.0), s.direction,
                             cand, st.pef)
        e = ctx.a * eb + (1.0 - ctx.a) * er
        k = int(np.argmin(e))
        best = cand[k]
        if 0 < k < len(cand) - 1:   # the parabola's vertex through the best and its neighbours
            den = e[k - 1] - 2.0 * e[k] + e[k + 1]
            if den > 1e-9:
                best += 0.5 * st.lean_step * (e[k - 1] - e[k + 1]) / den
        s.lean = float(np.clip(s.lean + rate * (best - s.lean), -st.lean_max, st.lean_max))

    def _settle_lean(self, s: _State, results: list[FrameResult]) -> None:
        """The decided hypothesis takes its lean: on the decision's last frame, up to
        three rounds of the global position at the current lean, then the lean at that
        position.  While deciding, the position was fitted on the upright body, her
        head and trunk pulling it, which holds the estimate short of her lean (the
        leaning walks of ``tests/test_tracker.py``, 7.9 deg back and 9.7 deg forward:
        -4.2 -> -5.6 deg and 6.3 -> 6.9 deg over the rounds)."""
        o = results[-1].obs if results else None
        if not self.st.estimate_lean or o is None or o.feats is None:
            self._apply_lean(s)
            return
        post = s.posture.copy()
        for _ in range(3):
            self._apply_lean(s)
            base, _, _, _ = self._global_search(o, post, s.shape, s.direction)
            before = s.lean
            s.posture = base
            self._lean_step(o, s, 1.0)
            if abs(s.lean - before) < 0.25:
                break
        s.posture = post
        self._apply_lean(s)

    def _apply_lean(self, s: _State) -> None:
        """The body takes the lean's estimate, in quarter degrees (the PEF's plans are
        kept per body object)."""
        q = round(s.lean * 4.0) / 4.0
        if q != s.shape.lean:
            s.shape = self._leaning(s.shape, q)

    def _leaning(self, shape: BodyShape, lean: float) -> BodyShape:
        """``shape.leaning(lean)``, one object per (body, lean), so that the PEF's plans,
        cached per body object, are built once for each."""
        key = (shape.height, shape.radii["trunk"], float(lean))
        hit = self._leans.get(key)
        if hit is None:
            if len(self._leans) > 48:
                self._leans.clear()
            hit = self._leans[key] = shape.leaning(lean)
        return hit

    def _lens(self, s: _State, delta: float | np.ndarray | None = None) -> Lens | None:
        """Her sides at their depths as the PEF draws them (pinhole.py): at ``delta``
        (default: the state's ``depth_used``; an array: one per posture), the principal
        point at the frame's centre; None for the one-plane body."""
        d = s.depth_used if delta is None else delta
        info = self.pipeline.info
        centre = (0.5 * info.width, 0.5 * info.height)
        if not (isinstance(d, (float, int, np.floating, np.integer)) or np.ndim(d) == 0):
            return Lens(d, centre, self.st.depth_arms)   # one per posture
        if d == 0.0:
            return None
        d = float(d)
        hit = getattr(self, "_lens_kept", None)   # asked several times a frame
        if hit is None or hit.delta != d or hit.centre != centre:
            hit = self._lens_kept = Lens(d, centre, self.st.depth_arms)
        return hit

    def _update_depth(self, o: Observation, s: _State, fps: float, ctxs: dict,
                      apply: bool = True) -> None:
        """Follow how far apart her sides are in depth (pinhole.py's ``delta``) from the
        legs.

        A camera draws her near leg larger than the far one and both scaled about the
        principal point (``synth --perspective``): the one-plane body then fits the near
        leg with too little flexion and the far one with too much (tuning walks through
        a lens: the near knee's bias -1.4 -> -2.9 deg, the far knee's -1.2 -> +0.1).
        Every ``depth_every`` frames both legs' particle sets are scored at five values
        of ``delta`` ``depth_step`` apart about the estimate, each leg by its best particle (the
        angles fitted with the scale, not held at those the current ``delta`` gave),
        and the best (a parabola's vertex) enters an exponential average of time
        constant ``depth_tau``.  ``apply=False`` (while both left/right hypotheses run):
        the estimate follows the image, the limbs stay as they were drawn; the decided
        hypothesis takes it (:meth:`_conclude`).
        """
        st = self.st
        if (st.estimate_depth and (apply or st.depth_deciding)
                and not o.index % max(1, st.depth_every) and o.feats is not None
                and not (self._follower is not None and self._follower.occluded)):
            self._depth_step(o, s, fps, ctxs)
        if apply:
            s.depth_used = s.depth

    def _depth_step(self, o: Observation, s: _State, fps: float, ctxs: dict) -> None:
        """One measurement of her sides' depth (:meth:`_update_depth`) moving the
        estimate ``s.depth`` toward it."""
        st = self.st
        lo, hi = st.depth_range
        h = st.depth_step
        c = float(np.clip(np.round(s.depth / h) * h, lo + 2 * h, hi - 2 * h))
        cand = c + h * np.arange(-2, 3)
        score = np.zeros(len(cand))
        for limb in LEG_ORDER:
            f = s.filters[limb]
            cols = [2 + ANGLE_IDX[n] for n in f.names]
            top = np.argsort(f.logw)[-st.depth_particles:]   # the heaviest: where the max is
            P = np.tile(s.posture, (len(top) * len(cand), 1))
            P[:, cols] = np.tile(f.particles[top], (len(cand), 1))
            lp = log_pef(o.feats, ctxs[limb], P, s.shape, s.direction, st.pef,
                         lens=self._lens(s, np.repeat(cand, len(top))))
            score += lp.reshape(len(cand), len(top)).max(axis=1)   # all candidates at once
        k = int(np.argmax(score))
        best = float(cand[k])
        if 0 < k < len(cand) - 1:
            den = score[k - 1] - 2.0 * score[k] + score[k + 1]
            if den < -1e-12:
                best += 0.5 * h * (score[k - 1] - score[k + 1]) / den
        rate = min(1.0, st.depth_every / (st.depth_tau * fps))
        s.depth = float(np.clip(s.depth + rate * (best - s.depth), lo, hi))

    def _torso_ctx(self, o: Observation, direction: int):
        """The trunk's cone and the head disc on the whole silhouette (the body context's
        maps, its cones but the trunk left out)."""
        body = self._body_ctx(o, direction)
        cached = getattr(self, "_tctx", None)
        if cached is None or cached[0] is not body:
            self._tctx = (body, replace(body, limb="torso", template=torso_template(self.st.pef)))
        return self._tctx[1]

    def _check_swap(self, o: Observation, s: _State) -> str:
        """Keep testing the other half-cycle hypothesis while tracking.

        Every other frame the occluding-contour cost of the estimate is compared with that
        of its left/right mirror (same silhouette, the other leg and arm in front); when
        the mirror explains the last ``swap_window`` checks clearly better, the filters'
        sides are exchanged and the phase moves half a cycle.
        """
        st = self.st
        if o.index % 2 or st.swap_window <= 0 or self._follower.occluded:
            return ""
        s.lr = (s.lr + [tuple(self._depth_evidence(o, s))])[-st.swap_window:]
        if len(s.lr) < st.swap_window:
            return ""
        h = np.array(s.lr)
        if h[:, 1].sum() == 0 or h[:, 3].sum() == 0:
            return ""
        own, other = h[:, 0].sum() / h[:, 1].sum(), h[:, 2].sum() / h[:, 3].sum()
        if other >= st.swap_margin * own:
            return ""
        self._mirror_state(s)
        s.lr = []
        return "left/right swap corrected"

    def _mirror_state(self, s: _State) -> None:
        """Exchange left and right: the posture, the filters, the phase by half a cycle."""
        s.posture = mirrored(s.posture)
        s.phase = (s.phase + self.model.T / 2) % self.model.T
        s.filters.update(_sides_exchanged(s.filters))
        s.spread = {("r" if k[0] == "l" else "l") + k[1:]: v for k, v in s.spread.items()}
        s.swaps += 1

    def _update_limb(self, o: Observation, s: _State, limb: str, ctx, base: np.ndarray,
                     phase_prev: float, first: bool) -> np.ndarray:
        st = self.st
        f = s.filters[limb]
        cols = [2 + ANGLE_IDX[n] for n in f.names]
        n = len(f.particles)
        parts, logw = f.particles, f.logw
        w = normalize(logw)   # the ESS's weights are those resampled
        if ess_of(w) < 0.5 * n:
            idx = systematic_resample(w, self.rng)
            parts, logw = parts[idx], np.zeros(n)
        arm = limb.endswith("arm")
        near = limb[0] == near_side(s.direction)
        spread = s.spread.get(limb, 1.0) if arm else 1.0
        if not first:
            parts = propagate(parts, f.names, self.model, s.phase, phase_prev, self._dyn,
                              self.rng, scale=spread, intervals=self.intervals,
                              near=near, offset=self._offset(s, limb),
                              swing=s.swing.get(limb) if arm else None)

        lens = self._lens(s)

        def weigh(pp: np.ndarray) -> np.ndarray:
            P = np.empty((len(pp), len(base)))
            P[:] = base
            P[:, cols] = pp
            lp = log_pef(o.feats, ctx, P, s.shape, s.direction, st.pef, lens=lens)
            if st.linear_weights:  # no radial term: the weight falls linearly with the error
                return np.log(np.clip(1.0 + lp * st.pef.s2, 1e-6, 1.0))
            return st.beta * lp

        explore = (arm and not first and st.arm_explore > 0
                   and (st.explore_far or limb[0] == near_side(s.direction)))
        if explore:   # the tracked set and the explorers weighed in one evaluation
            cand = self._explorers(parts, cols)
            both = weigh(np.concatenate([parts, cand]))
            ll, lc = both[:n], both[n:]
        else:
            ll = weigh(parts)
        logw = logw + ll
        if explore:
            parts, logw = self._explore(parts, logw, ll, cand, lc)
        for layer in range(1, st.arm_layers if limb.endswith("arm") else st.layers):
            idx = systematic_resample(normalize(logw), self.rng)
            spread = np.std(parts, axis=0) * 0.5 + 0.5
            parts = parts[idx] + spread * self.rng.standard_normal(parts.shape)
            parts = np.clip(parts, self.intervals[[c - 2 for c in cols], 0],
                            self.intervals[[c - 2 for c in cols], 1])
            logw = weigh(parts)
        w = normalize(logw)
        if arm:  # the image disagrees with the prediction: look further next frame
            collapsed = ess_of(w) < st.collapse_ess * n
            e = 1.0 / self._k   # the same growth and decay per 1/25 s at any frame rate
            s.spread[limb] = (min(st.max_spread, 1.5 ** e * spread) if collapsed
                              else max(1.0, 0.85 ** e * spread))
        est = weighted_mean(parts, w)
        if arm and near and st.arm_offset_tau > 0:
            self._learn_offset(s, limb, [c - 2 for c in cols], est)
        s.filters[limb] = LimbState(limb, f.names, parts, logw - logw.max(), ess_of(w), est)
        out = base.copy()
        out[cols] = est
        return out

    def _offset(self, s: _State, limb: str) -> np.ndarray | None:
        """The learned offset that eq. 6 centres on, less ``arm_offset_min`` deg (a soft
        threshold) and whole beyond ``arm_offset_full``: an estimate the image biases by
        a few degrees where it barely shows the arm (low contrast, a real arm the model's
        cones fit less well) must not pull the prior after it, and an arm held far off
        the training arm must not be pulled short of her pose.  The far arm, which the trunk hides, takes
        ``arm_offset_far`` times the near arm's: arms held bent or in the pockets are
        held so on both sides, and where only one arm is held the far one, unseen, is
        as uncertain either way."""
        o = s.offset.get(limb)
        if o is None and limb.endswith("arm") and self.st.arm_offset_far > 0:
            o = s.offset.get(near_side(s.direction) + "_arm")
            o = None if o is None else self.st.arm_offset_far * o
        if o is None:
            return None
        lo, hi = self.st.arm_offset_min, self.st.arm_offset_full
        if hi > lo:
            return o * np.clip((np.abs(o) - lo) / (hi - lo), 0.0, 1.0)
        return np.sign(o) * np.maximum(np.abs(o) - lo, 0.0)

    def _learn_offset(self, s: _State, limb: str, idx: list[int], est: np.ndarray) -> None:
        """Her near arm's own mean pose: an exponential average (time constant
        ``arm_offset_tau`` s) of the estimate's deviation from the model's mean walk at
        the phase, which eq. 6 and 7 then centre on (``propagate(offset=...)``).

        The learned arm is the mean of one or two training clips; a walker who holds the
        elbows bent, the hands in the pockets or the arm forward deviates from it for
        the whole walk, and eq. 6's decay (``g_arm``) and eq. 7's conditional pull every
        particle back toward the training arm each frame.  Centred on her own mean, the
        prior keeps its swing and its pull toward the mean, but toward hers.
        """
        u, _ = self.model.at_phase(np.array(s.phase))
        sw = s.swing.get(limb)
        if sw is not None:   # her swing about the model's cycle mean
            u = swung(u, sw)
        dev = est - u[idx]
        r = min(1.0, 1.0 / (self.st.arm_offset_tau * self.pipeline.info.fps))
        old = s.offset.get(limb, np.zeros(len(idx)))
        s.offset[limb] = old + r * (dev - old)

    def _explorers(self, parts: np.ndarray, cols: list[int]) -> np.ndarray:
        """The candidates of :meth:`_explore`: ``arm_explore`` of the set drawn
        uniformly over the arm's valid intervals (the elbow only, with
        ``explore_elbow_only``: the shoulder a tracked particle's)."""
        n = len(parts)
        k = max(1, int(round(self.st.arm_explore * n)))
        iv = self.intervals[[c - 2 for c in cols]]
        cand = iv[:, 0] + (iv[:, 1] - iv[:, 0]) * self.rng.random((k, len(cols)))
        if self.st.explore_elbow_only:   # cols: (shoulder, elbow)
            cand[:, 0] = parts[self.rng.integers(0, n, k), 0]
        return cand

    def _explore(self, parts: np.ndarray, logw: np.ndarray, ll: np.ndarray,
                 cand: np.ndarray, lc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Let the image win where it disagrees with the motion model (arms).

        A few particles (``arm_explore`` of the set, :meth:`_explorers`) are drawn
        uniformly over the arm's valid intervals and weighed (``lc``, with the tracked
        set's ``ll``).  Only when the best of them beats the best tracked
        particle's log-PEF by ``explore_margin`` do they replace the lightest particles
        (an arm held bent at 90 deg, far from the prior's 20 deg, is found in a frame or
        two); otherwise they are dropped, so an arm the image cannot see (the far arm
        behind the trunk, a flat PEF) keeps following eq. 6 unbiased.
        """
        k = len(cand)
        if lc.max() <= ll.max() + self.st.beta * self.st.explore_margin:
            return parts, logw
        idx = np.argsort(logw)[:k]
        parts, logw = parts.copy(), logw.copy()
        parts[idx] = cand
        logw[idx] = lc + (logw.max() - ll.max())
        return parts, logw

    def _update_phase(self, s: _State) -> None:
        """Nudge the phase toward the mean pose that best matches the estimated legs."""
        T = self.model.T
        legs = [ANGLE_IDX[n] for n in ("l_hip", "l_knee", "r_hip", "r_knee")]
        cand = (s.phase + np.arange(-8, 9)) % T
        u, sd = self.model.at_phase(cand)
        d = np.sum(((u[:, legs] - s.posture[2:][legs]) / np.maximum(sd[:, legs], 3.0)) ** 2, axis=1)
        j = int(np.argmin(d))
        off = float(j - 8)
        if 0 < j < 16:   # between candidates: a parabola through the best and its neighbours
            den = d[j - 1] - 2 * d[j] + d[j + 1]
            if den > 1e-12:
                off += 0.5 * (d[j - 1] - d[j + 1]) / den
        k = self._k   # the same share of the offset per 1/25 s at any frame rate
        gain = self.st.phase_gain if k == 1 else 1.0 - (1.0 - self.st.phase_gain) ** (1.0 / k)
        s.phase = (s.phase + gain * off) % T
        lo, hi = T / (1.6 * self.pipeline.info.fps), T / (0.7 * self.pipeline.info.fps)
        if s.dphi < 0:  # tracking backward in time: the same pace, the other way
            lo, hi = -hi, -lo
        s.dphi = float(np.clip(s.dphi + 0.02 * off / (k * k), lo, hi))

    def _body_ctx(self, o: Observation, direction: int):
        """The whole-body PEF context of a frame, built once and shared by the global
        search, the failure test and both L/R hypotheses."""
        cached = getattr(self, "_bctx", None)
        if cached is None or cached[0] is not o.feats or cached[1] != direction:
            self._bctx = (o.feats, direction, body_context(o.feats, direction, self.st.pef))
        return self._bctx[2]

    def _body_error(self, o: Observation, post: np.ndarray, s: _State) -> float:
        ctx = self._body_ctx(o, s.direction)
        eb, er = limb_errors(o.feats, ctx, post[None], s.shape, s.direction, self.st.pef,
                             lens=self._lens(s) if self.st.depth_search else None)
        return float(ctx.a * eb[0] + (1 - ctx.a) * er[0])

    def _result(self, o, s, fps, status, pred_angles, grid, offs, err) -> FrameResult:
        post = s.posture.copy()
        pred = np.r_[post[:2], pred_angles]
        lens = self._lens(s)
        kps = forward_keypoints(post[None], s.shape, s.direction)[0]
        return FrameResult(
            o.index, o.time_s, status, post, float(s.phase),
            kps if lens is None else lens.keypoints(kps, s.direction), pred,
            {k: v for k, v in s.filters.items()}, grid, offs, err, s.shape.height,
            s.direction, "", None if o.feats is None else o.feats.origin.copy(), o.scale,
            o, s.shape, lens)
