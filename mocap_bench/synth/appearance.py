"""Random appearance of a synthetic walker: proportions, clothes, colours, hair.

Every draw is from a seeded ``numpy.random.Generator`` so that a seed fixes a sequence.
Proportions vary per segment within +-10 % of the Winter (2009) averages (DESIGN.md §6),
and the limb radii differ from the tracker's cones on purpose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SKIN_TONES = [(224, 189, 160), (198, 152, 120), (160, 110, 80), (112, 76, 56), (240, 205, 180)]
HAIR_COLOURS = [(30, 25, 20), (70, 45, 30), (120, 85, 50), (200, 170, 110), (90, 90, 90)]
HAIR_STYLES = ("short", "long", "bun", "curly")


@dataclass
class Appearance:
    """How one synthetic person looks (colours are RGB 0-255)."""

    scales: dict
    skin: tuple
    shirt: tuple
    trousers: tuple
    shoes: tuple
    hair: tuple
    hair_style: str
    long_sleeves: bool
    shorts: bool
    radius_scale: float
    extra: dict = field(default_factory=dict)


def _colour(rng: np.random.Generator, dark: bool = False) -> tuple:
    hsv = np.array([[[rng.uniform(0, 180), rng.uniform(40, 220),
                      rng.uniform(40, 120) if dark else rng.uniform(60, 230)]]], dtype=np.uint8)
    import cv2
    return tuple(int(v) for v in cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0])


def random_appearance(rng: np.random.Generator) -> Appearance:
    """Draw a person: per-segment proportions within +-10 %, clothes and hair."""
    seg = ["trunk", "thigh", "shank", "foot", "upper_arm", "forearm", "head_radius", "neck"]
    scales = {k: float(rng.uniform(0.9, 1.1)) for k in seg}
    return Appearance(
        scales=scales,
        skin=SKIN_TONES[rng.integers(len(SKIN_TONES))],
        shirt=_colour(rng),
        trousers=_colour(rng, dark=bool(rng.random() < 0.6)),
        shoes=tuple(int(v) for v in rng.integers(10, 90, 3)),
        hair=HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))],
        hair_style=HAIR_STYLES[rng.integers(len(HAIR_STYLES))],
        long_sleeves=bool(rng.random() < 0.5),
        shorts=bool(rng.random() < 0.2),
        radius_scale=float(rng.uniform(0.85, 1.2)),
    )
