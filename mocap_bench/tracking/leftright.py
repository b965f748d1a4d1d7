"""The left/right decision: which half-cycle hypothesis the images support.

A side view cannot tell the left leg forward from the right one by the silhouette: the
tracker runs both hypotheses for a while (``tracker.Tracker._initialize``), each frame
adding to each hypothesis an *evidence* vector (``N_EVIDENCE``,) of sums over frames:

* ``[0:4]`` the occluding contours (:func:`~mocap_bench.vision.pef.occluding_contour_cost`):
  (cost, points) at the hypothesis's own pose, then at its mirror;
* ``[4:7]`` the near arm (``tracker.Tracker._arm_evidence``): the motion model's near arm
  at the hypothesis's phase, its far arm in its place, and 1 (a frame);
* ``[7:10]`` the crossing edges' direction (:func:`~mocap_bench.vision.crossing.crossing_costs`):
  the cost of the pose's own depth order, of its mirror's, and their weight.

Hypothesis A is judged on A's pose and on the mirror of B's (the same silhouette with
A's depth order and A's near arm), and B the other way round, so that the comparison
does not rest on which of the two happened to fit its legs better.  Each source gives a
log-ratio ``log(c_A / c_B)`` (negative: A is better); :func:`log_ratio` adds them.
These are pure functions of the two evidence vectors.
"""

from __future__ import annotations

import numpy as np

from ..pose import mirror_angles
from ..vision.crossing import crossing_log_ratio

N_EVIDENCE = 10
_CROSS = slice(7, 10)


def mirrored(posture: np.ndarray) -> np.ndarray:
    """The same silhouette with left and right exchanged (the other half-cycle)."""
    m = posture.copy()
    m[2:] = mirror_angles(posture[2:])
    return m


def lr_sums(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Each hypothesis's evidence summed with the mirror of the other's: contour costs
    (2,), contour points (2,), near-arm errors (2,), and the frames the arm errors were
    counted on (both hypotheses)."""
    return (np.array([a[0] + b[2], b[0] + a[2]]), np.array([a[1] + b[3], b[1] + a[3]]),
            np.array([a[4] + b[5], b[4] + a[5]]), float(a[6] + b[6]))


def hypothesis_costs(a: np.ndarray, b: np.ndarray, arm_weight: float = 1.0) -> np.ndarray:
    """Cost of each hypothesis (2,): its mean occluding-contour cost plus ``arm_weight``
    times its near arm's mean PEF error (``lr_combine="sum"``)."""
    own, n, arm, k = lr_sums(a, b)
    cost = np.where(n > 0, own / np.maximum(n, 1e-9), 1.0)
    if arm_weight > 0 and k > 0:
        cost = cost + arm_weight * arm / k
    return cost


def lr_parts(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float, float]:
    """The sources as log-ratios ``log(c_A / c_B)`` (negative: A is better): the
    occluding contours', the near arm's, the crossing edges' direction's, and the frames
    counted."""
    own, n, err, k = lr_sums(a, b)
    contour = arm = 0.0
    if (n > 0).all():
        c = np.maximum(own / n, 1e-6)
        contour = float(np.log(c[0] / c[1]))
    if k > 0:
        e = np.maximum(err / k, 1e-6)
        arm = float(np.log(e[0] / e[1]))
    ca, cb = a[_CROSS], b[_CROSS]
    # A's own order with B's mirror (B's far leg is A's near leg), and the other way
    cross = crossing_log_ratio(np.array([ca[0] + cb[1], cb[0] + ca[1], ca[2] + cb[2]]))
    return contour, arm, cross, k / 2


def log_ratio(a: np.ndarray, b: np.ndarray, arm_weight: float = 1.0,
              cross_weight: float = 0.0, cross_tiebreak: bool = False) -> float:
    """The evidence as one log-ratio: the occluding contours' plus ``arm_weight`` times
    the near arm's plus ``cross_weight`` times the crossing edges' (negative: A is
    better).

    Each source is judged by its own ratio, so that the arm error (~0.5 per frame in
    both hypotheses) does not dilute the contour evidence (~0.05 against ~0.12) the way
    a sum does: on the real clip the summed costs were 0.59 against 0.69 (ratio 0.85,
    undecided after 30 frames) while the contours alone said 0.08 against 0.13.

    ``cross_tiebreak``: the crossing edges count only where the contours and the near
    arm disagree (or one of them has nothing to say).  The contours and the arm look at
    outlines; the crossing edges read the texture inside the legs, which real clothes
    fill with creases and seams along either leg: on the real clip re-encoded grey, at
    half size, darker or noisier (``scripts/real_variants.py``) the contours and the arm
    both said the right order while the crossing, at weight 2, outweighed them and the
    walk was tracked mirrored throughout.  When two outline cues agree, a texture cue
    does not overrule them.
    """
    contour, arm, cross, _ = lr_parts(a, b)
    armed = arm_weight * arm if arm_weight > 0 else 0.0
    if cross_tiebreak and contour * armed > 0:
        return contour + armed
    return contour + armed + (cross_weight * cross if cross_weight > 0 else 0.0)


def own_contour_log_ratio(ev: np.ndarray) -> float:
    """One track's occluding-contour evidence (cost, points of its pose, then of its
    mirror; :meth:`~.tracker.Tracker._depth_evidence` summed over frames) as the
    log-ratio of the mean costs (negative: its own depth order is the better; 0 when
    either has no points)."""
    if not (ev[1] > 0 and ev[3] > 0):
        return 0.0
    return float(np.log(max(ev[0] / ev[1], 1e-6) / max(ev[2] / ev[3], 1e-6)))


def decision_undone(cross: np.ndarray, min_ratio: float, min_weight: float,
                    min_z: float = -np.inf) -> bool:
    """Whether the crossing edges read on the decided track say the decision was wrong.

    ``cross``: :func:`~mocap_bench.vision.crossing.crossing_costs` of the tracked pose
    summed over the frames after a decision (cost of its depth order, of its mirror's,
    edge weight).  The decision's own crossing evidence came from poses that had not
    converged yet (two filters each on half the particles, from a phase located on a
    few silhouettes): on the real clip's ten copies it read the wrong order in eight,
    and the decision leaves it out where the outlines agree (:func:`log_ratio`).  On
    the converged track the same test reads her order on all ten (log-ratio -0.21 to
    -0.51 over 30 frames).  On the tuning walks (one plane 221-228 every look, arms
    261-272, through a lens 241-244; 253 walks) the right ones stayed at or under +0.08
    over their first 30 frames after the decision; of the five mirrored ones, one read
    +1.03, two +0.11 to +0.23 (the +0.23 on an edge weight of 11: her legs hidden) and
    two under +0.02.  ``min_weight`` keeps a few crossing pixels from deciding.

    ``min_z``: the log-ratio times the square root of the edge weight must pass it too.
    The log-ratio is a mean over the crossing pixels, whose spread falls as one over the
    root of their number: +0.18 on a weight of 188 (a right track through a lens) is as
    likely by chance as +0.06 on 1819 (another), while +1.5 on 284 is not.  On 157
    tuning walks and the same walks mirrored from the start (``scripts/confirm_check.py``)
    right tracks stay under 1.7 (2.6 through a lens), mirrored ones are over 6.5 in nine
    of ten.
    """
    w = float(cross[2])
    if not (w > 0 and w >= min_weight):
        return False
    ratio = crossing_log_ratio(cross)
    return bool(ratio > min_ratio and ratio * np.sqrt(w) > min_z)
