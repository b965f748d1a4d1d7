"""Normative gait curves of Schwartz et al. (2008): a check of a learned model, and a
training source.

The paper claims its model "corresponds very well to Murray's results".  We compare the
model's mean hip, knee and ankle curves (phase 0 = foot strike, as in clinical curves)
with the free-speed normative band ``mean +- 1 SD`` of Schwartz, Rozumalski & Trost (2008):
per joint, the fraction of the cycle inside the band and the RMS distance to its centre.
Note the definitions differ for the hip: Schwartz's hip flexion is measured from the
pelvis (anterior tilt adds ~10 degrees), ours from the vertical.

:func:`read_normative` turns the band centres into one looped gait cycle of the legs
(hip from the vertical: hip flexion minus the pelvic tilt), so that ``learn`` can take
the population's mean walk as a source beside recorded walks: a motion model learned
from one subject's treadmill walk alone has that subject's stance knee (15-25 deg at
mid-stance against the normative 5-10), and a tracker following it draws every new
walker's hidden far leg with it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MocapError
from ..pose import ANGLE_IDX
from .sequence import MotionSequence

_KEYS = {"hip": "HipAngles", "knee": "KneeAngles", "ankle": "AnkleAngles"}


@dataclass
class NormRow:
    joint: str
    inside: float      # fraction of the cycle inside mean +- 1 SD
    rms: float         # RMS distance to the band centre, degrees
    bias: float        # mean (model - centre), degrees


def _curves(path: str | Path, speed: str) -> dict:
    """The file's curves at one walking speed (``{"HipAngles": {"X": rows}, ...}``)."""
    try:
        return json.loads(Path(path).read_text())["Schwartz2008"][speed]
    except (OSError, KeyError, TypeError, ValueError) as e:  # ValueError: bad JSON
        raise MocapError(f"{path}: not a Schwartz2008 normative file ({e})") from None


def load_band(path: str | Path, speed: str = "Free") -> dict:
    """{joint: (T=100, 2) [lo, hi]} for hip, knee, ankle, resampled to 100 phases."""
    d = _curves(path, speed)
    out = {}
    for j, key in _KEYS.items():
        rows = np.asarray(d[key]["X"], dtype=float)
        ph = np.arange(100)
        out[j] = np.stack([np.interp(ph, rows[:, 0], rows[:, 1]),
                           np.interp(ph, rows[:, 0], rows[:, 2])], 1)
    return out


def is_normative(head: bytes) -> bool:
    """Whether a file whose first bytes are ``head`` is a Schwartz 2008 normative JSON
    (an object whose first key is that name)."""
    return head.lstrip()[:1] == b"{" and b'"Schwartz2008"' in head


def read_normative(path: str | Path, speed: str = "Free", period_s: float = 1.1
                   ) -> MotionSequence:
    """The normative mean gait cycle of the legs as a looped one-cycle MotionSequence.

    Per joint the centre of the band (its two columns are mean - SD and mean + SD, every
    2 % of the cycle, 0 = foot strike); the right leg is the left half a cycle later;
    the arms are not covered (NaN).  ``period_s`` only sets the clip's frame rate: a
    looped clip is resampled by its own length.
    """
    d = _curves(path, speed)
    try:
        centre = {k: np.asarray(d[k]["X"], dtype=float) for k in
                  ("HipAngles", "KneeAngles", "AnkleAngles", "PelvisAngles")}
        centre = {k: v[:-1, 1:3].mean(axis=1) for k, v in centre.items()}  # 0..98 %: a loop
    except (KeyError, TypeError, IndexError, ValueError) as e:
        raise MocapError(f"{path}: not a Schwartz2008 normative file ({e})") from None
    legs = {"hip": centre["HipAngles"] - centre["PelvisAngles"],
            "knee": centre["KneeAngles"], "ankle": centre["AnkleAngles"]}
    n = len(legs["hip"])
    if n < 10 or not all(np.isfinite(v).all() and len(v) == n for v in legs.values()):
        raise MocapError(f"{path}: the {speed} curves are incomplete")
    a = np.full((n, 10), np.nan)
    for side, shift in (("l", 0), ("r", n // 2)):
        for j, v in legs.items():
            a[:, ANGLE_IDX[f"{side}_{j}"]] = np.roll(v, shift)
    return MotionSequence(a, n / period_s, f"{Path(path).name} (Schwartz 2008, {speed} mean)",
                          loop=True)


def compare(mean: np.ndarray, band: dict, side: str = "l") -> list[NormRow]:
    """Compare a (100, 10) model mean (phase 0 = ``side`` foot strike) with the band."""
    if mean.shape[0] != 100:
        ph = np.linspace(0, mean.shape[0], 100, endpoint=False)
        mean = np.stack([np.interp(ph, np.arange(mean.shape[0] + 1),
                                   np.append(mean[:, j], mean[0, j])) for j in range(10)], 1)
    rows = []
    for j, b in band.items():
        m = mean[:, ANGLE_IDX[f"{side}_{j}"]]
        c = b.mean(1)
        inside = float(np.mean((m >= b[:, 0]) & (m <= b[:, 1])))
        rows.append(NormRow(j, inside, float(np.sqrt(np.mean((m - c) ** 2))), float(np.mean(m - c))))
    return rows
