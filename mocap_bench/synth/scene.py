"""Procedural scene for the synthetic walker: a cluttered textured background, the
walker's soft shadow, a moving occluder, and the camera's blur, noise and vignetting.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


def fractal_noise(rng: np.random.Generator, h: int, w: int, octaves: int = 5,
                  base: int = 4) -> np.ndarray:
    """Zero-mean, unit-ish fractal noise (sum of upsampled random grids), (h, w)."""
    out = np.zeros((h, w))
    amp = 1.0
    for o in range(octaves):
        n = base * 2 ** o
        g = rng.standard_normal((max(2, n * h // max(h, w)), max(2, n * w // max(h, w))))
        out += amp * cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)
        amp *= 0.55
    return out / (np.std(out) + 1e-9)


def _texture(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    kind = rng.integers(4)
    yy, xx = np.mgrid[0:h, 0:w]
    if kind == 0:  # stripes
        p = rng.uniform(4, 14)
        ang = rng.uniform(0, np.pi)
        return np.sin((xx * np.cos(ang) + yy * np.sin(ang)) * 2 * np.pi / p)
    if kind == 1:  # checker
        p = int(rng.integers(5, 16))
        return (((xx // p) + (yy // p)) % 2) * 2.0 - 1.0
    if kind == 2:  # bricks
        bh = int(rng.integers(5, 10))
        bw = 3 * bh
        off = ((yy // bh) % 2) * (bw // 2)
        mortar = ((yy % bh) == 0) | (((xx + off) % bw) == 0)
        return np.where(mortar, -1.0, 0.3)
    return fractal_noise(rng, h, w, octaves=4, base=8)


def make_background(rng: np.random.Generator, w: int, h: int, ground_y: float,
                    wall: np.ndarray | None = None, floor: np.ndarray | None = None
                    ) -> np.ndarray:
    """A cluttered indoor/outdoor-like background, float RGB (h, w, 3) in 0..255.

    A shaded wall with posters, windows, poles and plants, a textured floor below the
    horizon with perspective tile lines, and a skirting line -- enough edges and colours
    to mislead an edge-only or colour-only tracker.  ``wall`` / ``floor`` (RGB) replace
    the random base colours (the random draws are made all the same, so the rest of
    the scene does not change).
    """
    wall_drawn = np.asarray(rng.uniform(90, 200, 3))
    wall = wall_drawn if wall is None else np.asarray(wall, float)
    img = np.ones((h, w, 3)) * wall
    img *= (1.0 + 0.12 * fractal_noise(rng, h, w)[..., None])
    img *= np.linspace(1.1, 0.9, h)[:, None, None]
    horizon = int(ground_y - rng.uniform(0.12, 0.22) * h)
    for _ in range(int(rng.integers(8, 18))):
        rw = int(rng.uniform(0.04, 0.25) * w)
        rh = int(rng.uniform(0.05, 0.4) * h)
        x0 = int(rng.uniform(-0.05, 1.0) * w)
        y0 = int(rng.uniform(0.0, max(0.05, horizon / h - 0.1)) * h)
        x1, y1 = min(w, x0 + rw), min(horizon, y0 + rh)
        x0, y0 = max(0, x0), max(0, y0)
        if x1 - x0 < 2 or y1 - y0 < 2:
            continue
        col = rng.uniform(20, 235, 3)
        tex = _texture(rng, y1 - y0, x1 - x0)
        img[y0:y1, x0:x1] = col * (1.0 + rng.uniform(0.05, 0.3) * tex[..., None])
        cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), tuple(float(v) for v in col * 0.5), 1)
    for _ in range(int(rng.integers(1, 4))):  # poles
        x = int(rng.uniform(0, w))
        pw = int(rng.integers(2, 7))
        img[:horizon, max(0, x):x + pw] = rng.uniform(30, 120, 3)
    for _ in range(int(rng.integers(1, 4))):  # plants / bushes
        c = (int(rng.uniform(0, w)), int(horizon - rng.uniform(0, 0.1) * h))
        ax = (int(rng.uniform(0.03, 0.08) * w), int(rng.uniform(0.05, 0.12) * h))
        green = np.array([rng.uniform(20, 80), rng.uniform(80, 160), rng.uniform(20, 70)])
        m = np.zeros((h, w), np.uint8)
        cv2.ellipse(m, c, ax, 0, 0, 360, 1, -1)
        n = fractal_noise(rng, h, w, 4, 16)
        img[m > 0] = green * (1 + 0.3 * n[m > 0, None])
    floor_drawn = np.asarray(rng.uniform(60, 190, 3))
    floor = floor_drawn if floor is None else np.asarray(floor, float)
    fh = h - horizon
    ft = floor * (1 + 0.15 * fractal_noise(rng, fh, w, 4, 16)[..., None])
    ft *= np.linspace(0.85, 1.1, fh)[:, None, None]
    img[horizon:] = ft
    line = tuple(float(v) for v in floor * 0.6)
    y = horizon + 3.0
    step = 4.0
    while y < h:
        cv2.line(img, (0, int(y)), (w, int(y)), line, 1)
        step *= 1.5
        y += step
    vx = rng.uniform(0.3, 0.7) * w
    for xb in np.linspace(-w, 2 * w, 14):
        cv2.line(img, (int(vx + (xb - vx) * 0.15), horizon), (int(xb), h), line, 1)
    cv2.line(img, (0, horizon), (w, horizon), tuple(float(v) for v in wall * 0.45), 2)
    return np.clip(img, 0, 255)


def apply_shadow(img: np.ndarray, feet_x: tuple[float, float], ground_y: float,
                 height: float, strength: float = 0.45) -> None:
    """Darken a soft elliptical shadow on the floor under the feet (in place)."""
    h, w = img.shape[:2]
    cx = 0.5 * (feet_x[0] + feet_x[1])
    ax = 0.5 * abs(feet_x[1] - feet_x[0]) + 0.12 * height
    ay = 0.025 * height
    x0, x1 = int(max(0, cx - 2 * ax)), int(min(w, cx + 2 * ax))
    y0, y1 = int(max(0, ground_y - 4 * ay)), int(min(h, ground_y + 4 * ay))
    if x1 <= x0 or y1 <= y0:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    q = ((xx - cx) / ax) ** 2 + ((yy - ground_y - 0.3 * ay) / ay) ** 2
    m = strength * np.exp(-q * 1.5)
    img[y0:y1, x0:x1] *= (1.0 - m)[..., None]


@dataclass
class Occluder:
    """A textured panel that passes in front of the walker (e.g. a pillar carried past)."""

    x_start: float
    speed: float       # pixels per frame (signed)
    width: float
    top: float
    bottom: float
    colour: np.ndarray
    texture: np.ndarray

    def span(self, frame: int) -> tuple[float, float]:
        x = self.x_start + self.speed * frame
        return x, x + self.width

    def draw(self, img: np.ndarray, frame: int) -> None:
        h, w = img.shape[:2]
        x0, x1 = self.span(frame)
        a, b = int(max(0, round(x0))), int(min(w, round(x1)))
        t, bt = int(max(0, self.top)), int(min(h, self.bottom))
        if b <= a or bt <= t:
            return
        tex = self.texture[: bt - t, : b - a]
        img[t:bt, a:b] = self.colour * (1 + 0.25 * tex[..., None])
        img[t:bt, a:b] *= np.linspace(0.8, 1.15, b - a)[None, :, None]


def make_occluder(rng: np.random.Generator, w: int, h: int, walker_x: np.ndarray,
                  height: float, ground_y: float, direction: int) -> Occluder:
    """An occluder that crosses the walker near the middle of the walk for a few frames."""
    mid = len(walker_x) // 2
    width = float(rng.uniform(0.25, 0.35) * height)
    rel = float(rng.uniform(10.0, 14.0))  # px/frame relative to the walker
    speed = -direction * rel + (walker_x[-1] - walker_x[0]) / max(1, len(walker_x) - 1)
    # centred on the walker at frame `mid`
    x_start = walker_x[mid] - 0.5 * width - speed * mid
    top = ground_y - float(rng.uniform(1.0, 1.15)) * height
    tex = _texture(rng, h, int(width) + 2)
    return Occluder(x_start, speed, width, top, ground_y + 0.02 * height,
                    rng.uniform(40, 220, 3), tex)


def make_pole(seed: int, w: int, h: int, walker_x: np.ndarray, height: float,
              ground_y: float) -> Occluder:
    """A pole or tree trunk that stands still in front of the walker's path.

    Real walks pass behind static things (the shipped clip starts with her coming out
    from behind a tree); a static occluder is part of the background the tracker
    estimates, so her silhouette is cut where she is behind it and nothing moves there.
    It stands where she is between 15 % and 75 % of her walk, 0.1-0.3 body heights
    wide, from the frame's top (a tree) or from a little above her head (a post), down
    below her feet.  Drawn from its own random stream (``seed``, 7777), so a walk with a
    pole is the same walk as without it.
    """
    rng = np.random.default_rng([int(seed), 7777])
    at = walker_x[int(rng.uniform(0.15, 0.75) * (len(walker_x) - 1))]
    width = float(rng.uniform(0.1, 0.3) * height)
    top = 0.0 if rng.random() < 0.5 else ground_y - float(rng.uniform(1.05, 1.3)) * height
    tex = _texture(rng, h, int(width) + 2)
    return Occluder(float(at - 0.5 * width), 0.0, width, max(0.0, top), ground_y + 0.03 * height,
                    rng.uniform(40, 200, 3), tex)


def camera(img: np.ndarray, rng: np.random.Generator, blur_sigma: float,
           noise_sigma: float, vignette: np.ndarray) -> np.ndarray:
    """Optics blur, vignetting and sensor noise; returns uint8 RGB."""
    out = cv2.GaussianBlur(img, (0, 0), blur_sigma) if blur_sigma > 0 else img
    out = out * vignette[..., None]
    out = out + rng.normal(0.0, noise_sigma, out.shape)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def vignette_map(w: int, h: int, strength: float) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
    return 1.0 - strength * r2 / 2.0
