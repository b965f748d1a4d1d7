"""A walker who is not upright: the trunk's lean, drawn per seed (``synth --lean``).

The tracker's contract has no trunk angle (DESIGN.md §2: trunk upright, no trunk DoF),
and our renderer drew every walker upright, so neither could see what a leaning trunk
does to the fit.  Real walkers lean: the shipped clip's walker ~8 deg back by
MediaPipe's shoulders and hips, and motion capture of walking shows the thorax a few
degrees forward, pitching twice a stride.  Here a walker leans by ``mean`` degrees (+
forward in the walking direction), plus ``amp`` degrees at twice the stride frequency;
the lean moves her neck, head and shoulders (:func:`body.apply_lean`), never the ten
angles, so the ground truth's angles are the same walk's.

The draw has its own random stream (``default_rng([seed, 5151])``), so every other
draw of a seed -- look, motion, background, camera -- stays what it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEAN_RANGE = (-8.0, 10.0)   # deg: from leaning back to leaning forward
PITCH_RANGE = (0.5, 2.5)    # deg: the trunk's pitch at twice the stride frequency


@dataclass(frozen=True)
class Lean:
    """One walker's trunk: ``mean`` and ``amp`` in degrees, ``phase`` in radians."""

    mean: float
    amp: float
    phase: float

    def per_frame(self, n: int, stride_frames: float | None) -> np.ndarray:
        """(n,) lean in degrees: the mean, pitching twice a stride (none without a
        stride period)."""
        t = np.arange(n, dtype=float)
        if not stride_frames or not np.isfinite(stride_frames) or stride_frames <= 0:
            return np.full(n, self.mean)
        return self.mean + self.amp * np.cos(4.0 * np.pi * t / stride_frames + self.phase)


def draw_lean(seed: int) -> Lean:
    """The seed's walker's lean, from its own random stream."""
    rng = np.random.default_rng([seed, 5151])
    return Lean(float(rng.uniform(*LEAN_RANGE)), float(rng.uniform(*PITCH_RANGE)),
                float(rng.uniform(0.0, 2.0 * np.pi)))
