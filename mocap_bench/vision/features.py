"""Per-frame image features on a crop around the walker, at a fixed working scale.

All work happens at the *working scale* ``s = WORK_HEIGHT / body_height`` (never above
1), so a 160-pixel walker in a 384x288 video and a 350-pixel walker in a 1768x994 video
produce features of the same size and the same cost.  A point ``p`` in input-video
pixels maps to crop pixels as ``p * s - origin``.

Features: the walker's silhouette (its blob only), Sobel edges thinned by non-maximum
suppression with hysteresis (OpenCV's Canny on our Sobel gradients) in a band around
the silhouette (clutter far from the walker cannot be the walker's edges), plus
the silhouette's own boundary, plus beyond that band the edges of the difference from
the background (a limb the silhouette lost: issue 12), and the distance transform of
that edge map for chamfer matching (paper §3.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .silhouette import difference

WORK_HEIGHT = 128.0
"""Body height in working-scale pixels."""


def working_scale(body_height_px: float) -> float:
    return float(min(1.0, WORK_HEIGHT / max(body_height_px, 1.0)))


@dataclass
class FrameFeatures:
    """Evidence for one frame on a crop at working scale.

    sil : (h, w) float32 0/1 silhouette of the walker; edges : (h, w) uint8 0/1;
    dt : (h, w) float32 distance (working pixels) to the nearest edge;
    c2, s2 : (h, w) float32 cos and sin of twice the gradient orientation of the edges
        nearby (orientation is defined modulo 180 degrees, hence the doubled angle);
    origin : (2,) crop's top-left in working-scale frame pixels; scale : input -> working.
    """

    sil: np.ndarray
    edges: np.ndarray
    dt: np.ndarray
    c2: np.ndarray
    s2: np.ndarray
    origin: np.ndarray
    scale: float
    grad: np.ndarray | None = None  # (h, w, 2) float32 image gradient (Sobel x, y), /255

    @property
    def shape(self) -> tuple[int, int]:
        return self.sil.shape

    def to_crop(self, pts: np.ndarray) -> np.ndarray:
        """Input-video pixels -> crop pixels (works on any (..., 2) array)."""
        return video_to_working(pts, self.scale) - self.origin

    def to_video(self, pts: np.ndarray) -> np.ndarray:
        return working_to_video(pts + self.origin, self.scale)


def video_to_working(v: np.ndarray | float, scale: float) -> np.ndarray | float:
    """Input-video coordinates -> working-scale frame coordinates.

    Pixel centres sit at integer coordinates in both images, as in OpenCV, whose
    ``resize`` maps a centre ``X`` to ``(X + 0.5) s - 0.5``: without the half-pixel terms
    a 768-pixel video (s ~ 0.44) would be read 0.6 px off.
    """
    return (v + 0.5) * scale - 0.5


def working_to_video(w: np.ndarray | float, scale: float) -> np.ndarray | float:
    """Working-scale frame coordinates -> input-video coordinates (inverse of the above)."""
    return (w + 0.5) / scale - 0.5


def crop_box(bbox: tuple[int, int, int, int], size: tuple[int, int], margin: float
             ) -> tuple[int, int, int, int]:
    """Expand (x0, y0, x1, y1) by ``margin`` times its height, clipped to (w, h)."""
    x0, y0, x1, y1 = bbox
    m = int(round(margin * (y1 - y0)))
    W, H = size
    return max(0, x0 - m), max(0, y0 - m), min(W, x1 + m), min(H, y1 + m)


def extract_features(frame_w: np.ndarray, sil: np.ndarray,
                     box: tuple[int, int, int, int], scale: float,
                     band_px: int = 4, edge_frac: float = 0.4, min_edge: float = 40.0,
                     bg_w: np.ndarray | None = None, diff_lo: float = 20.0,
                     diff_hi: float = 50.0) -> FrameFeatures:
    """Features of a working-scale frame inside ``box`` (working-scale pixels).

    ``sil`` is the 0/1 mask of the walker's blob only, already cropped to ``box``.
    ``bg_w``: the working-scale background (the whole frame's); with it, Canny edges
    (thresholds ``diff_lo``, ``diff_hi`` on the Sobel gradient) of the difference image
    join the edge map outside the silhouette's band.
    """
    x0, y0, x1, y1 = box
    gray = cv2.cvtColor(frame_w[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
    gray = cv2.GaussianBlur(gray, (3, 3), 0)
    gx = cv2.Sobel(gray, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_16S, 0, 1, ksize=3)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band_px + 1, 2 * band_px + 1))
    band = cv2.dilate(sil, k)
    mag = np.abs(gx[band > 0]).astype(np.int32) + np.abs(gy[band > 0])
    if mag.size:  # 95th percentile by histogram (np.percentile's partition is slower)
        cum = np.cumsum(np.bincount(np.minimum(mag, 2047), minlength=2048))
        hi = max(min_edge, edge_frac * float(np.searchsorted(cum, 0.95 * cum[-1])))
    else:
        hi = min_edge
    # Sobel gradients, thinned by non-maximum suppression with hysteresis (Canny)
    canny = (cv2.Canny(gx, gy, 0.4 * hi, hi, L2gradient=False) > 0) & (band > 0)
    if bg_w is not None:
        # the foreground's own edges beyond the band: Canny on the difference image
        # (largest channel difference from the background, blurred like the grey
        # image).  A forearm held out, 2-3 px wide and a few grey levels off the wall,
        # falls apart in the silhouette (and the band follows the silhouette), but its
        # difference from the background is one coherent ridge; the static background's
        # own texture is not in the difference image at all.  Inside the band the
        # image's edges and the silhouette's boundary stand as before.
        d = cv2.GaussianBlur(difference(frame_w[y0:y1, x0:x1], bg_w[y0:y1, x0:x1]), (3, 3), 0)
        dx = cv2.Sobel(d, cv2.CV_16S, 1, 0, ksize=3)
        dy = cv2.Sobel(d, cv2.CV_16S, 0, 1, ksize=3)
        de = (cv2.Canny(dx, dy, diff_lo, diff_hi, L2gradient=False) > 0) & (band == 0)
        canny |= de
        ox, oy = np.where(de, dx, gx), np.where(de, dy, gy)   # orientation of either
    else:
        ox, oy = gx, gy
    boundary = sil - cv2.erode(sil, np.ones((3, 3), np.uint8))
    edges = (canny | (boundary > 0)).astype(np.uint8)
    dt = cv2.distanceTransform((1 - edges).astype(np.uint8), cv2.DIST_L2, 3)
    # orientation near every edge: the doubled-angle gradient vectors of the edge pixels
    # (image gradient on Canny edges, the silhouette's gradient on its boundary),
    # spread by a Gaussian and normalized -- a smooth field, cheap to build
    sb = cv2.GaussianBlur(sil.astype(np.float32), (5, 5), 0)
    ex = np.where(canny, ox.astype(np.float32), cv2.Sobel(sb, cv2.CV_32F, 1, 0, ksize=3))
    ey = np.where(canny, oy.astype(np.float32), cv2.Sobel(sb, cv2.CV_32F, 0, 1, ksize=3))
    on = edges.astype(np.float32)
    n2 = ex * ex + ey * ey + 1e-9
    c = cv2.GaussianBlur(on * (ex * ex - ey * ey) / n2, (0, 0), 1.5)
    s = cv2.GaussianBlur(on * (2 * ex * ey) / n2, (0, 0), 1.5)
    norm = np.sqrt(c * c + s * s) + 1e-6
    grad = np.dstack([gx, gy]).astype(np.float32) / 255.0
    return FrameFeatures(sil.astype(np.float32), edges, dt, c / norm, s / norm,
                         np.array([x0, y0], float), scale, grad)
