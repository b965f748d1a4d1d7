"""The dynamic model (paper §3.2): eq. 6 from the learned motion model, eq. 7 mixed state.

Eq. 6:  ``q[i,t] ~ G(a u[i,t] + b u[i,t-1] + g q[i,t-1], l (s[i,t] + s[i,t-1]))``,
``a + b + g = 1``.  Our defaults ``a = 1, b = -g`` read as "the deviation from the mean
walk decays by ``g`` per frame": ``q_t - u_t = g (q_{t-1} - u_{t-1}) + noise``.
Eq. 7: with probability ``q`` a child joint (elbow, knee, ankle) follows eq. 6; with
``1 - q`` it is drawn from the motion constraint given its (new) parent joint.  Every
sample is clamped to the valid intervals (paper §2.2).

**Arms.**  The arm statistics come from one or two training clips, so their stds sit at
the floor and their range is narrow; a walker who holds the elbows bent at 80 deg is
outside it.  With the legs' ``g = 0.75`` the eq. 6 mean pulls a deviation from the mean
walk back by a quarter every frame and the image can never win.  The arms therefore
keep their deviation longer (``g_arm`` = 0.95: a held pose persists for seconds, while a
particle set started at the prior -- the far arm, whose PEF is flat behind the trunk --
still follows the motion model), and the tracker widens the spread of a limb whose
weights collapse (``scale``; tracker._update_limb).  For the near arm the tracker also
learns her own mean deviation from the mean walk (``offset``; tracker._learn_offset) and
eq. 6 and 7 centre on it: the learned swing around her held pose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..motion.model import PAIRS, MotionModel
from ..pose import ANGLE_IDX


@dataclass(frozen=True)
class DynamicsParams:
    """Eq. 6/7 parameters (documented defaults).

    a, b, g : weights of u_t, u_{t-1} and q_{t-1} (a + b + g = 1).
    l : scale of the noise std ``l (s_t + s_{t-1})``.
    min_std : floor of that std in degrees (the learned s can be ~1 deg where few
        training cycles exist; a new walker deviates more than that).
    q : probability of eq. 6 for a child joint (1 - q: the motion constraint).
    conditional : "binned" (paper §2.2) or "phase" (conditioned on the phase too).
    """

    a: float = 1.0
    b: float = -0.75
    g: float = 0.75
    l: float = 0.6
    min_std: float = 2.0
    q: float = 0.8
    conditional: str = "phase"
    random_walk: bool = False   # ablation: q_t ~ G(q_{t-1}, l (s_t + s_{t-1}))
    g_arm: float = 0.95         # eq. 6's g (and b = -g) for shoulders and elbows
    # eq. 7's q for the elbow (the share drawn by eq. 6, the rest from the shoulder's
    # conditional -- the training walks' elbow, whatever the image shows): the far arm's
    # (behind the trunk, a flat PEF: the conditional keeps it a walking arm) and the
    # near arm's, which the image shows (``propagate(..., near=True)``)
    # q_near_arm = 1 (no conditional for the near elbow) on tuning walks (221-223 and
    # 227-229, every look): the arms class's near arm 8.84 -> 7.10 deg, the other
    # classes' +0.1-0.6 deg, and the default look's arms (seeds 301-303) 4.98 -> 5.36
    # deg; so 0.8 (the paper's q) by default, 1 for a walker who holds the arms bent
    q_arm: float = 0.8
    q_near_arm: float = 0.8

    def per_frame(self, k: int) -> "DynamicsParams":
        """These parameters (for ~25 fps video) for a video of ``k`` frames per 1/25 s.

        Eq. 6 and 7 act once a frame: at 60 fps a deviation would decay by ``g`` 60
        times a second instead of 25, the noise add up 2.4 times as fast and eq. 7 draw
        from the constraint 2.4 times as often.  Per frame: ``g ** (1/k)`` (and ``b =
        1 - a - g``), the std's scale and floor ``/ sqrt(k)`` (the same spread per
        second of a random walk), ``q ** (1/k)`` (the same share from the constraint
        per 1/25 s).  ``k = 1``: these parameters unchanged."""
        if k <= 1:
            return self
        e, s = 1.0 / k, 1.0 / float(np.sqrt(k))
        g = self.g ** e
        return replace(self, g=g, b=1.0 - self.a - g, g_arm=self.g_arm ** e,
                       l=self.l * s, min_std=self.min_std * s, q=self.q ** e,
                       q_arm=self.q_arm ** e, q_near_arm=self.q_near_arm ** e)

    def for_limb(self, names: tuple[str, ...], near: bool = False) -> "DynamicsParams":
        """The parameters of one limb: arms keep their deviation from the mean walk, and
        the near arm (``near``) has its own eq. 7 ``q``."""
        if not names[0].endswith("shoulder"):
            return self
        return _arm_params(self, near)


def predict_mean(q_prev: np.ndarray, u_t: np.ndarray, u_prev: np.ndarray,
                 p: DynamicsParams) -> np.ndarray:
    """The eq. 6 mean for (..., d) angles."""
    if p.random_walk:
        return q_prev
    return p.a * u_t + p.b * u_prev + p.g * q_prev


def swung(u: np.ndarray, swing: tuple) -> np.ndarray:
    """The model's mean pose ``u`` with her own swing ``(gain, cycle mean)``: its
    deviation from the mean over the cycle times her gain (an arm in the pockets or
    hanging still barely swings; Tracker._measure_held)."""
    g, c = swing
    return c + g * (u - c)


def propagate(particles: np.ndarray, names: tuple[str, ...], model: MotionModel,
              phase: float, phase_prev: float, p: DynamicsParams, rng: np.random.Generator,
              scale: float = 1.0, intervals: np.ndarray | None = None,
              near: bool = False, offset: np.ndarray | None = None,
              swing: tuple | None = None) -> np.ndarray:
    """Sample new (N, d) particles of one limb's joints ``names`` (eq. 6 and 7).

    ``scale`` multiplies eq. 6's std; ``intervals`` (10, 2) replaces the model's valid
    intervals for the clamp; ``near``: the limb faces the camera (the near arm's ``q``).
    ``offset`` (d,): this walker's own mean deviation from the learned mean walk, added
    to ``u_t`` and ``u_{t-1}`` in eq. 6 and to the parent's and child's means in eq. 7's
    conditional: the same swing, centred on her pose (an arm held bent keeps its bend).
    ``swing`` (gain, cycle mean (10,)): her own swing, the model's ``u_t`` and ``u_{t-1}``
    about their mean over the cycle times the gain before the offset (an arm in the
    pockets or hanging still barely swings; Tracker._measure_held).
    """
    p = p.for_limb(names, near)
    cols = [ANGLE_IDX[n] for n in names]
    u_t, s_t = model.at_phase(np.array(phase))
    u_p, s_p = model.at_phase(np.array(phase_prev))
    if swing is not None:
        u_t, u_p = swung(u_t, swing), swung(u_p, swing)
    if offset is not None:
        u_t, u_p = u_t.copy(), u_p.copy()
        u_t[cols] += offset
        u_p[cols] += offset
    mean = predict_mean(particles, u_t[cols], u_p[cols], p)
    std = np.maximum(p.l * (s_t[cols] + s_p[cols]), p.min_std) * scale
    out = mean + std * rng.standard_normal(particles.shape)
    if not p.random_walk and p.q < 1.0:
        side = 0 if names[0][0] == "l" else 1
        for j in range(1, len(names)):
            use = np.flatnonzero(rng.random(len(out)) >= p.q)
            if not use.size:
                continue
            parent, child = names[j - 1][2:], names[j][2:]
            k = PAIRS.index((parent, child))
            par = out[use, j - 1]
            if p.conditional == "phase":  # one phase for all particles: scalars
                beta, res = model.phase_regression(k, side, phase)
                mu = u_t[cols[j]] + beta * (par - u_t[cols[j - 1]])
                sd = res
            else:
                mu, sd = model.conditionals[f"{parent}->{child}"](par)
            out[use, j] = mu + np.maximum(sd, 1.0) * rng.standard_normal(use.size)
    iv = model.intervals if intervals is None else intervals
    lo = iv[cols, 0]
    hi = iv[cols, 1]
    return np.minimum(np.maximum(out, lo), hi)   # np.clip's values, without its dispatch


@lru_cache(maxsize=64)
def _arm_params(p: DynamicsParams, near: bool) -> DynamicsParams:
    """:meth:`DynamicsParams.for_limb` of an arm (kept: asked for every frame's arms)."""
    q = p.q_near_arm if near else p.q_arm
    if p.g_arm != p.g or q != p.q:
        return replace(p, g=p.g_arm, b=1.0 - p.a - p.g_arm, q=q)
    return p
