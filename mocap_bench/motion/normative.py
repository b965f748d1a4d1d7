"""Normative check of a learned model against Schwartz et al. (2008) free-speed gait curves.

The paper claims its model "corresponds very well to Murray's results".  We compare the
model's mean hip, knee and ankle curves (phase 0 = foot strike, as in clinical curves)
with the free-speed normative band ``mean +- 1 SD`` of Schwartz, Rozumalski & Trost (2008):
per joint, the fraction of the cycle inside the band and the RMS distance to its centre.
Note the definitions differ for the hip: Schwartz's hip flexion is measured from the
pelvis (anterior tilt adds ~10 degrees), ours from the vertical.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MocapError
from ..pose import ANGLE_IDX

_KEYS = {"hip": "HipAngles", "knee": "KneeAngles", "ankle": "AnkleAngles"}


@dataclass
class NormRow:
    joint: str
    inside: float      # fraction of the cycle inside mean +- 1 SD
    rms: float         # RMS distance to the band centre, degrees
    bias: float        # mean (model - centre), degrees


def load_band(path: str | Path, speed: str = "Free") -> dict:
    """{joint: (T=100, 2) [lo, hi]} for hip, knee, ankle, resampled to 100 phases."""
    try:
        d = json.loads(Path(path).read_text())["Schwartz2008"][speed]
    except (OSError, KeyError, json.JSONDecodeError) as e:
        raise MocapError(f"{path}: not a Schwartz2008 normative file ({e})") from None
    out = {}
    for j, key in _KEYS.items():
        rows = np.asarray(d[key]["X"], dtype=float)
        ph = np.arange(100)
        out[j] = np.stack([np.interp(ph, rows[:, 0], rows[:, 1]),
                           np.interp(ph, rows[:, 0], rows[:, 2])], 1)
    return out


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
