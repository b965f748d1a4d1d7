"""Appearance classes of the synthetic walker: what users film, beyond a colourful default.

Our default renderer (``colour``) draws saturated clothes on a colourful background; a
tracker tuned on it alone never sees the cases that break silhouettes and priors in
real videos (issue 12).  Each *look* below changes one family of conditions, from its
own random stream (``numpy.random.default_rng([seed, k])``) so that the default look's
sequences stay bit-identical for a given seed:

``gray``
    the whole video and background in grayscale (every pixel has the background's
    chromaticity, so a chromaticity shadow test cannot tell clothes from shadow).
``dark_on_light``
    grayscale, dark trousers (and often a dark top) on a lighter floor and wall.
``light_on_dark``
    light clothes on a dark floor and wall, grayscale or colour.
``matched``
    the shirt the wall's colour and the trousers the floor's colour.
``low_contrast``
    clothes within a few grey levels of the background behind them.
``low_sun``
    a hard cast shadow from a low sun: the walker's own silhouette sheared along the
    floor from the feet, as dark as 0.35-0.6 of the floor, plus a warm colour cast.
``arms``
    arm behaviour outside the training clips: elbows held bent at 55-95 deg, one arm
    still, hands in pockets, or an asymmetric swing; some walkers carry a bag.
``hats``
    a hat on her head (a cap with its peak ahead, a beanie, a brimmed hat or a wide sun
    hat; :data:`HAT_STYLES`), of the hair's, the wall's or its own colour, in colour
    or grayscale: the top of the blob is no longer the top of her head, and a brim
    makes the head wider than any head the body model draws.
``creases``
    long trousers with folds: dark lines across the legs at the knee, above the ankle
    and below the hip (:data:`FOLD_PLACES`), at 55-125 deg to the leg's axis, 30-60 %
    darker than the cloth, grayscale or colour.  Real trousers have creases and seams
    inside the legs' outline; our smooth shaded cones had none, and the left/right
    decision's crossing edges (``vision/crossing.py``: edges inside the legs' overlap
    run along the near leg) read them: on 240 tuning walks of the other looks that cue
    said the right order in 231, on the real clip and its nine re-encoded copies
    (``scripts/real_variants.py``) in 2 of 10.

Every class but ``colour`` also draws how much darker the far arm and leg are (0.6 to 1,
a fifth of them not darker at all): in the default look they are always 0.75 as bright,
a cue the left/right decision could come to lean on without our evaluation noticing.

All classes keep the ground truth exact: the arm behaviours change the angles that
are written to ``gt_posture.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from ..pose import ANGLE_IDX
from . import LOOKS
from .appearance import Appearance


@dataclass
class Look:
    """How one look changes a sequence (None/False: as the default renderer draws it)."""

    name: str = "colour"
    gray: bool = False
    wall: np.ndarray | None = None        # RGB of the wall / floor (make_background)
    floor: np.ndarray | None = None
    shirt: tuple | None = None
    trousers: tuple | None = None
    shoes: tuple | None = None
    cast: tuple | None = None             # (shear_x, squash_y, darkness): low-sun shadow
    tint: np.ndarray | None = None        # per-channel colour cast of the whole frame
    arms: str | None = None               # bent / still / pockets / asym
    arm_params: dict = field(default_factory=dict)
    bag: bool = False
    hat: tuple | None = None              # (style, RGB): a hat (person.py, HAT_STYLES)
    far_shade: float = 0.75               # brightness of the far arm and leg (person.py)
    folds: tuple = ()                     # (segment, t, angle deg, darkness): creases


HAT_STYLES = ("cap", "beanie", "brim", "sun")
"""The hats look's styles (drawn by :func:`~.person.draw_person`): a cap's crown sits on
the hair with a peak ahead; a beanie covers the top of the head, a little higher; a
brimmed hat's crown stands ~0.7 head radii above the hair (~4 % of her height) over a
brim 1.6 head radii to each side; a sun hat's brim reaches 2.1 head radii."""


FOLD_PLACES = (("thigh", 0.1, 0.35), ("thigh", 0.72, 0.95), ("shank", 0.03, 0.25),
               ("shank", 0.7, 0.95))
"""Where the creases look folds the trousers: (segment, t range along it from its
proximal end): below the hip, above and below the knee, above the ankle."""


def _grey(v: float) -> np.ndarray:
    return np.array([v, v, v], float)


def _near(c: np.ndarray, rng: np.random.Generator, spread: float) -> tuple:
    return tuple(int(v) for v in np.clip(c + rng.uniform(-spread, spread, 3), 0, 255))


def _signed_offset(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi) * (1 if rng.random() < 0.5 else -1))


def draw_look(name: str, seed: int) -> Look:
    """The look ``name`` for one sequence seed (its own random stream).

    Every look but ``colour`` also draws how much darker the far limbs are, from 0.6
    to 1.0 (not darker at all), after its other parameters: a tracker that told the
    near leg from the far one by its shade alone would be right only in our renderer.
    """
    if name not in LOOKS:
        raise ValueError(f"unknown look {name!r}; one of {', '.join(LOOKS)}")
    rng = np.random.default_rng([int(seed), 1000 + LOOKS.index(name)])
    look = _draw(name, rng)
    if name != "colour":
        look = replace(look, far_shade=float(min(1.0, rng.uniform(0.6, 1.1))))
    return look


def _draw(name: str, rng: np.random.Generator) -> Look:
    if name == "colour":
        return Look()
    if name == "gray":
        return Look(name, gray=True)
    if name == "dark_on_light":
        floor = _grey(rng.uniform(140, 200))
        wall = _grey(rng.uniform(130, 210))
        t = rng.uniform(20, 70)
        top = rng.uniform(20, 80) if rng.random() < 0.5 else rng.uniform(90, 200)
        return Look(name, gray=True, wall=wall, floor=floor, trousers=tuple(int(v) for v in _grey(t)),
                    shirt=tuple(int(v) for v in _grey(top)),
                    shoes=tuple(int(v) for v in _grey(rng.uniform(10, 40))))
    if name == "light_on_dark":
        floor = _grey(rng.uniform(35, 80)) * rng.uniform(0.85, 1.15, 3)
        wall = _grey(rng.uniform(35, 90)) * rng.uniform(0.85, 1.15, 3)
        return Look(name, gray=bool(rng.random() < 0.5), wall=wall, floor=floor,
                    trousers=tuple(int(v) for v in _grey(rng.uniform(160, 230)) * rng.uniform(0.9, 1.0, 3)),
                    shirt=tuple(int(v) for v in _grey(rng.uniform(170, 240)) * rng.uniform(0.9, 1.0, 3)),
                    shoes=tuple(int(v) for v in _grey(rng.uniform(170, 230))))
    if name == "matched":
        wall = rng.uniform(70, 200, 3)
        floor = rng.uniform(60, 180, 3)
        return Look(name, wall=wall, floor=floor, shirt=_near(wall, rng, 8),
                    trousers=_near(floor, rng, 8))
    if name == "low_contrast":
        floor = _grey(rng.uniform(70, 170)) * rng.uniform(0.9, 1.1, 3)
        wall = _grey(rng.uniform(70, 170)) * rng.uniform(0.9, 1.1, 3)
        tr = np.clip(floor + _signed_offset(rng, 10, 22), 0, 255)
        sh = np.clip(wall + _signed_offset(rng, 10, 22), 0, 255)
        return Look(name, gray=bool(rng.random() < 0.5), wall=wall, floor=floor,
                    trousers=tuple(int(v) for v in tr), shirt=tuple(int(v) for v in sh))
    if name == "low_sun":
        shear = _signed_offset(rng, 0.6, 1.6)
        squash = float(rng.uniform(0.08, 0.15) if rng.random() < 0.4 else rng.uniform(-0.3, -0.1))
        return Look(name, cast=(shear, squash, float(rng.uniform(0.4, 0.65))),
                    tint=np.array([1.0, rng.uniform(0.9, 0.97), rng.uniform(0.75, 0.9)]),
                    gray=bool(rng.random() < 0.3))
    if name == "hats":
        style = HAT_STYLES[int(rng.integers(len(HAT_STYLES)))]
        u = rng.random()   # of her hair's colour (None), of the wall's, or its own
        wall, colour = None, None
        if u < 0.2:
            wall = rng.uniform(70, 200, 3)
            colour = _near(wall, rng, 10)
        elif u >= 0.45:
            colour = tuple(int(v) for v in rng.uniform(20, 235, 3))
        return Look(name, hat=(style, colour), wall=wall, gray=bool(rng.random() < 0.4))
    if name == "creases":
        folds = []
        for seg, lo, hi in FOLD_PLACES:
            for _ in range(int(rng.integers(1, 3))):
                folds.append((seg, float(rng.uniform(lo, hi)), float(rng.uniform(55, 125)),
                              float(rng.uniform(0.3, 0.6))))
        denim = rng.random() < 0.5
        tr = (rng.uniform([25, 35, 60], [80, 95, 160]) if denim
              else rng.uniform(30, 220, 3))
        return Look(name, folds=tuple(folds), trousers=tuple(int(v) for v in tr),
                    gray=bool(rng.random() < 0.4))
    # arms
    kind = ("bent", "still", "pockets", "asym")[int(rng.integers(4))]
    params = {"elbow": float(rng.uniform(55, 95)), "swing": float(rng.uniform(0.3, 0.8)),
              "forward": float(rng.uniform(0, 15)), "side": "lr"[int(rng.integers(2))],
              "gain_near": float(rng.uniform(1.3, 1.7)), "gain_far": float(rng.uniform(0.2, 0.6))}
    return Look(name, arms=kind, arm_params=params, bag=bool(rng.random() < 0.4))


def dress(app: Appearance, look: Look) -> Appearance:
    """The appearance with the look's clothes."""
    ch = {k: getattr(look, k) for k in ("shirt", "trousers", "shoes") if getattr(look, k) is not None}
    if look.name in ("dark_on_light", "light_on_dark", "low_contrast", "creases") \
            and look.trousers is not None:
        ch["shorts"] = False
    return replace(app, **ch) if ch else app


def arm_behaviour(angles: np.ndarray, look: Look, direction: int) -> np.ndarray:
    """Joint angles (N, 10) with the look's arm behaviour (ground truth follows them).

    ``bent``: elbows held at ``elbow`` deg (+-4 deg with the swing), the shoulder's swing
    scaled by ``swing`` and carried ``forward`` deg ahead; ``still``: one arm hangs
    (shoulder 1 deg, elbow 8 deg, a slight sway); ``pockets``: both hands in the front
    pockets (shoulder -8 deg, elbow 40 deg); ``asym``: the near arm swings ``gain_near``
    times as far, the far arm ``gain_far``.
    """
    if look.arms is None:
        return angles
    a = angles.copy()
    p = look.arm_params
    near = "r" if direction > 0 else "l"
    for s in "lr":
        sh, el = ANGLE_IDX[f"{s}_shoulder"], ANGLE_IDX[f"{s}_elbow"]
        m = np.nanmean(a[:, sh])
        dev = a[:, sh] - m
        if look.arms == "bent":
            a[:, sh] = m + p["forward"] + p["swing"] * dev
            a[:, el] = p["elbow"] + 4.0 * np.tanh(dev / 15.0)
        elif look.arms == "still" and s == p["side"]:
            a[:, sh] = 1.0 + 0.08 * dev
            a[:, el] = 8.0 + 0.05 * dev
        elif look.arms == "pockets":
            a[:, sh] = -8.0 + 0.05 * dev
            a[:, el] = 40.0 + 0.05 * dev
        elif look.arms == "asym":
            g = p["gain_near"] if s == near else p["gain_far"]
            a[:, sh] = m + g * dev
    return a


def cast_shadow(img: np.ndarray, alpha_full: np.ndarray, ground_y: float,
                cast: tuple[float, float, float]) -> None:
    """Darken the floor by the walker's low-sun shadow (in place, float RGB).

    The silhouette is mapped by ``x' = x + shear (g - y)``, ``y' = g + squash (g - y)``:
    a shadow attached to the feet and stretched along the floor (``squash`` < 0 puts it
    behind the walker, above the foot line in the image).
    """
    shear, squash, dark = cast
    g = float(ground_y)
    M = np.array([[1.0, -shear, shear * g], [0.0, -squash, g + squash * g]])
    h, w = alpha_full.shape
    sh = cv2.warpAffine(alpha_full.astype(np.float32), M, (w, h), flags=cv2.INTER_LINEAR)
    sh = cv2.GaussianBlur(sh, (0, 0), 1.0)
    img *= (1.0 - dark * np.clip(sh, 0, 1))[..., None]


def finish(frame: np.ndarray, look: Look) -> np.ndarray:
    """The camera's output in the look: a colour cast, or grayscale (uint8 RGB)."""
    out = frame
    if look.tint is not None:
        out = np.clip(out.astype(np.float32) * look.tint[None, None, :], 0, 255).astype(np.uint8)
    if look.gray:
        out = cv2.cvtColor(cv2.cvtColor(out, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
    return out
