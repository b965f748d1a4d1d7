"""Anti-aliased, shaded primitives rasterized analytically in NumPy.

A limb is a tapered capsule: the set of points within ``r(t) = r0 + t (r1 - r0)`` of
the segment ``p0 + t (p1 - p0)``.  Shading treats it as a lit cylinder: brightness
follows ``sqrt(1 - (d/r)^2)`` (the surface normal's z) plus a side light, which gives
clothes a rounded look that the tracker's flat cone outline does not have.
"""

from __future__ import annotations

import numpy as np


class Canvas:
    """An RGBA float canvas covering a pixel window, painted far to near."""

    def __init__(self, x0: float, y0: float, w: int, h: int, scale: float):
        self.x0, self.y0, self.scale = x0, y0, scale
        self.rgb = np.zeros((h, w, 3))
        self.alpha = np.zeros((h, w))

    def _window(self, lo: np.ndarray, hi: np.ndarray):
        h, w = self.alpha.shape
        c0 = int(max(0, np.floor((lo[0] - self.x0) * self.scale) - 1))
        r0 = int(max(0, np.floor((lo[1] - self.y0) * self.scale) - 1))
        c1 = int(min(w, np.ceil((hi[0] - self.x0) * self.scale) + 2))
        r1 = int(min(h, np.ceil((hi[1] - self.y0) * self.scale) + 2))
        if c1 <= c0 or r1 <= r0:
            return None
        ys, xs = np.mgrid[r0:r1, c0:c1]
        # sub-pixel centres: averaging ``scale`` x ``scale`` of them (cv2 INTER_AREA) puts
        # the output pixel's centre at the integer coordinate, as in OpenCV
        px = (xs + 0.5) / self.scale - 0.5 + self.x0
        py = (ys + 0.5) / self.scale - 0.5 + self.y0
        return (slice(r0, r1), slice(c0, c1)), px, py

    def paint(self, sl, cover: np.ndarray, colour: np.ndarray) -> None:
        a = cover[..., None]
        self.rgb[sl] = self.rgb[sl] * (1 - a) + colour * a
        self.alpha[sl] = self.alpha[sl] + cover * (1 - self.alpha[sl])

    def capsule(self, p0, p1, r0: float, r1: float, colour, shade: float = 0.45,
                light: float = 0.12) -> None:
        """Paint a shaded tapered capsule from ``p0`` (radius r0) to ``p1`` (radius r1)."""
        p0 = np.asarray(p0, float)
        p1 = np.asarray(p1, float)
        rmax = max(r0, r1)
        win = self._window(np.minimum(p0, p1) - rmax, np.maximum(p0, p1) + rmax)
        if win is None:
            return
        sl, px, py = win
        v = p1 - p0
        L2 = float(v @ v)
        if L2 < 1e-12:
            t = np.zeros_like(px)
        else:
            t = np.clip(((px - p0[0]) * v[0] + (py - p0[1]) * v[1]) / L2, 0.0, 1.0)
        cx = p0[0] + t * v[0]
        cy = p0[1] + t * v[1]
        dx, dy = px - cx, py - cy
        d = np.hypot(dx, dy)
        r = r0 + t * (r1 - r0)
        cover = np.clip((r - d) * self.scale + 0.5, 0.0, 1.0)
        if not cover.any():
            return
        rel = np.clip(d / np.maximum(r, 1e-9), 0.0, 1.0)
        nz = np.sqrt(1.0 - rel ** 2)
        # side light from the upper left: the component of the offset along (-1, -1)
        side = -(dx + dy) / np.maximum(d, 1e-9) * rel * 0.7071
        bright = (1.0 - shade) + shade * nz + light * side
        col = np.clip(np.asarray(colour, float)[None, None, :] * bright[..., None], 0, 255)
        self.paint(sl, cover, col)

    def disc(self, c, r: float, colour, shade: float = 0.35) -> None:
        self.capsule(c, c, r, r, colour, shade=shade)

    def ellipse(self, c, rx: float, ry: float, colour, shade: float = 0.3,
                above: float | None = None) -> None:
        """Paint a shaded axis-aligned ellipse (``above``: only its part above that image
        row, anti-aliased along it -- a dome, such as a hat's crown)."""
        c = np.asarray(c, float)
        lo, hi = c - [rx, ry], c + [rx, ry]
        if above is not None:
            hi[1] = min(hi[1], above + 1.0)
        win = self._window(lo, hi)
        if win is None:
            return
        sl, px, py = win
        q = np.hypot((px - c[0]) / rx, (py - c[1]) / ry)
        cover = np.clip((1.0 - q) * min(rx, ry) * self.scale + 0.5, 0.0, 1.0)
        if above is not None:
            cover = cover * np.clip((above - py) * self.scale + 0.5, 0.0, 1.0)
        bright = (1 - shade) + shade * np.sqrt(np.clip(1 - q ** 2, 0, 1))
        col = np.clip(np.asarray(colour, float)[None, None, :] * bright[..., None], 0, 255)
        self.paint(sl, cover, col)
