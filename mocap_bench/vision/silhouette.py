"""Foreground silhouette by background subtraction, with shadow suppression.

A pixel is foreground when it differs from the background by more than a threshold
that adapts to the noise: a multiple of the *pixel's own* temporal spread (when the
background was estimated from sampled frames, :func:`background.temporal_spread`) and
of the frame's robust difference spread, never below ``min_thr`` grey levels.  One
global threshold (as before, with a floor of 22 levels) loses clothes a few grey levels
from the wall; a per-pixel one keeps them where the background is steady and stays
strict where it flickers (foliage, compression noise on texture).

A candidate is a **shadow** only when it has what makes a shadow (Cucchiara et al.
2003; Sanin, Sanderson & Lovell 2012, "Shadow detection: a survey and comparative
evaluation of recent methods"):

* it is darker than the background by a factor in ``[shadow_lo, shadow_hi]``;
* its chromaticity is that of the background (normalized RGB) -- a test that says
  nothing in a grayscale video, where every pixel has the background's chromaticity,
  so it is never used alone;
* the background's **texture survives** inside it: the local normalized
  cross-correlation between frame and background (a ``ncc_win`` window) is above
  ``shadow_ncc``.  A shadow dims the floor's tiles and grain; dark trousers replace
  them.  Where the background is flat (local spread below ``flat_std`` or ``k_flat``
  times the pixel's noise: texture drowned in noise correlates with nothing) there is no
  texture to judge, and the pixel is called a shadow only when the background is
  coloured enough for the chromaticity test to mean something.

**Hysteresis**: clothes a few grey levels from the background behind them are below
any threshold that rejects noise.  As in Canny's edge linking, pixels above a weak
threshold (``k_weak`` times the noise, at least ``weak_thr``) are kept when they are
connected to a strong pixel, so a low-contrast shirt joined to the legs and head
survives while isolated weak noise does not; thin weak rims (a strong region's blurred
edge, partly covered pixels) are opened away first so the outline does not grow.  Holes enclosed by the silhouette are
filled (a person has none in profile).

A small opening removes speckle; a closing fills thin gaps between limbs and clothes.

**Noisy video** (a dark scene, a cheap sensor): every threshold above is a multiple of
the noise, so at a temporal spread of 15 grey levels dark trousers ~50 levels off the
floor fall apart into speckle and the body ends at the shirt.  Where the background's
median spread exceeds ``smooth_noise``, the pipeline smooths the frames and the
background by :func:`smoothing_sigma` before the difference (and measures the noise
on the smoothed frames); the edges are read on the frame as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SilhouetteParams:
    k_noise: float = 4.0        # threshold = max(min_thr, k_noise * sigma) ...
    k_pixel: float = 4.0        # ... and k_pixel * the pixel's temporal spread
    min_thr: float = 12.0
    shadow_lo: float = 0.35     # brightness ratio range of a shadow
    shadow_hi: float = 0.95
    shadow_chroma: float = 0.045
    shadow_ncc: float = 0.55    # texture correlation a shadow keeps
    # a second texture test, on high-passed images (sigma px, 0 = off), with its own
    # threshold: a soft contact shadow's ramp passes it (issue 12; README).  Either test
    # calls a shadow (a hard shadow's edge fails the high-passed one), and only where the
    # background is grey (sat <= colour_sat: the chromaticity test says nothing there).
    # Tuning walks (eval_heldout --quick, every look): 231-233 legs 3.49 -> 2.69 deg,
    # swapped 4.0 -> 0.0 %; 227-229 2.46 -> 2.46; default look 221-226 2.15 -> 2.15
    ncc_highpass: float = 1.5
    shadow_ncc_hp: float = 0.4
    ncc_win: int = 7
    flat_std: float = 2.0       # background spread (grey levels) below which it is flat ...
    k_flat: float = 2.0         # ... or below this many times the pixel's noise
    colour_sat: float = 0.06    # background chromaticity away from grey for a colour test
    k_weak: float = 2.5         # hysteresis: weak pixels joined to strong ones
    weak_thr: float = 6.0
    fill_holes: bool = True
    open_px: int = 2
    close_px: int = 3
    # a noisy video (a dark scene, a cheap sensor): where the median temporal spread of
    # the background exceeds smooth_noise grey levels, frames and background are
    # smoothed (a Gaussian of sigma noise / smooth_noise working pixels, at most
    # smooth_max) before the difference, so that clothes ~50 grey levels off the floor
    # are not lost under thresholds of 4x a noise of 15 (0 = never; see smoothing_sigma).
    # Tuning walks at --noise 12 (eval_heldout.py --quick --seeds 401-406, looks colour
    # gray dark_on_light low_contrast low_sun, 60 walks), none / the silhouette's frames
    # smoothed (smooth_noise 6; 5) / the edges' too (smooth_edges, at 6): legs 7.68 /
    # 3.09; 3.35 / 5.19 deg, swapped frames 19.4 / 1.5; 3.3 / 13.2 %, |height error|
    # 18.1 / 2.7; 3.0 / 2.6 % -- smoothed edges blur the legs' crossing, whose
    # confirmation then undid 9 of 60 decisions.  The
    # spread is 1.4826 x a whole grey level (the median of integer differences): the
    # most of 276 walks of our renderer's own noise and the shipped real clip's is 4.45,
    # its noisier copy's (real_variants.py noise) 5.93, and smoothed there (at 5) its legs
    # against MediaPipe went 7.3 -> 7.6-7.9 deg over tracker seeds 0-3 (arms 7.9-10.0 ->
    # 7.8-8.0): mild noise is left alone.  At --noise 8 (the walks above) 6 / 5: legs
    # 3.65 / 3.24 deg, swapped 4.9 / 3.3 % (none: 4.13, 6.7 %)
    smooth_noise: float = 6.0
    smooth_max: float = 3.0
    smooth_edges: bool = False


def difference(frame: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Per-pixel largest channel difference (uint8)."""
    diff = cv2.absdiff(frame, bg)
    if diff.ndim == 2:
        return diff
    b_, g_, r_ = cv2.split(diff)
    return cv2.max(cv2.max(b_, g_), r_)


def exposure_gain(frame: np.ndarray, bg: np.ndarray, step: int = 4) -> float:
    """The frame's brightness over the background's: the median ratio of their grey
    levels over a grid of pixels (every ``step``-th row and column).

    A cloud or the camera's auto-exposure scales the whole scene; the walker covers well
    under half of the pixels, so the median ratio is the scene's gain.  Dark pixels (< 16
    in the background) say little and are left out.
    """
    def grey(img: np.ndarray) -> np.ndarray:  # channel sum per grid pixel, flat
        g = img[::step, ::step]
        if g.ndim == 3:  # integer sums (exact), added channel by channel: 3x faster
            g = g.astype(np.uint16)
            g = g[..., 0] + g[..., 1] + g[..., 2]
        return g.astype(np.float32).ravel()

    f, b = grey(frame), grey(bg)
    ok = b > 16.0 * (bg.shape[-1] if bg.ndim == 3 else 1)
    if ok.sum() < 50:
        return 1.0
    return median32(f[ok] / b[ok])


def median32(x: np.ndarray) -> float:
    """``float(np.median(x))`` of a flat float32 array without NaN, from a partition (the
    same middle values and the same float32 mean of the two; a fifth of the time)."""
    n = x.size
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    part = np.partition(x, [k - 1, k])
    return float((part[k - 1] + part[k]) / np.float32(2.0))


def compensate_exposure(frame: np.ndarray, bg: np.ndarray, tol: float = 0.03) -> np.ndarray:
    """``frame`` scaled back to the background's exposure when they differ by > ``tol``."""
    g = exposure_gain(frame, bg)
    if abs(g - 1.0) <= tol or g <= 0.05:
        return frame
    return cv2.convertScaleAbs(frame, alpha=1.0 / g)


def _robust_sigma(d: np.ndarray) -> float:
    hist = cv2.calcHist([d], [0], None, [256], [0, 256]).ravel()
    med = float(np.searchsorted(np.cumsum(hist), 0.5 * hist.sum()))
    return 1.4826 * med  # most pixels are background: the median difference is noise


def texture_correlation(frame: np.ndarray, bg: np.ndarray, win: int = 7,
                        highpass: float = 0.0, with_sd: bool = True
                        ) -> tuple[np.ndarray, np.ndarray | None]:
    """Local normalized cross-correlation of frame and background luminance, and the
    background's local standard deviation (both float32, the frame's size).

    Box-filtered moments (five ``cv2.boxFilter`` calls): ``ncc = cov(f, b) /
    sqrt(var f var b)`` over a ``win`` x ``win`` window.  ``highpass`` > 0: the
    correlation of both images less their Gaussian blur of that sigma -- a soft shadow's
    brightness ramp (linear over a few pixels: a Gaussian keeps it, so the difference
    drops it) no longer dominates the window, the floor's grain under it still
    correlates; the standard deviation stays the plain background's.  ``with_sd=False``
    (with ``highpass``): no standard deviation (None), for a caller that has it.
    """
    f = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float32) if frame.ndim == 3 else frame.astype(np.float32)
    b = cv2.cvtColor(bg, cv2.COLOR_BGR2GRAY).astype(np.float32) if bg.ndim == 3 else bg.astype(np.float32)
    k = (win, win)
    sd = None
    if with_sd or highpass <= 0:
        mb = cv2.boxFilter(b, -1, k)
        vb = np.maximum(cv2.boxFilter(b * b, -1, k) - mb * mb, 0.0)
        sd = np.sqrt(vb)
    if highpass > 0:   # the moments of the high-passed background (sd stays the plain one's)
        f = f - cv2.GaussianBlur(f, (0, 0), highpass)
        b = b - cv2.GaussianBlur(b, (0, 0), highpass)
        mb = cv2.boxFilter(b, -1, k)
        vb = np.maximum(cv2.boxFilter(b * b, -1, k) - mb * mb, 0.0)
    mf = cv2.boxFilter(f, -1, k)
    vf = cv2.boxFilter(f * f, -1, k) - mf * mf
    cov = cv2.boxFilter(f * b, -1, k) - mf * mb
    ncc = cov / np.sqrt(np.maximum(vf, 1e-3) * np.maximum(vb, 1e-3))
    return ncc, sd


def noise_floors(noise: np.ndarray, p: SilhouetteParams = SilhouetteParams()) -> np.ndarray:
    """The per-pixel parts of :func:`foreground_mask`'s two thresholds as whole grey
    levels, (h, w, 2) uint8: ``floor(k_pixel * noise)`` and ``floor(k_weak * noise)``
    (float32 products, as the mask forms them), at most 255.

    A difference ``d`` (an integer) exceeds a threshold ``t >= 0`` exactly when it exceeds
    ``floor(t)``, and ``floor(max(a, b)) = max(floor a, floor b)``: so the mask compares
    uint8 with uint8 -- the same pixels as the float32 comparison, in a quarter of its
    time -- and the video's noise map is turned into these once, not every frame."""
    out = np.empty(noise.shape + (2,), np.uint8)
    for j, k in enumerate((p.k_pixel, p.k_weak)):
        out[..., j] = np.minimum(np.floor(k * noise), 255.0)
    return out


def _floor8(t: float) -> np.uint8:
    """A frame's threshold as the whole grey level the comparison with it turns on (the
    float32 value the float comparison would use), at most 255."""
    return np.uint8(min(np.floor(np.float32(t)), 255.0))


def foreground_mask(frame: np.ndarray, bg: np.ndarray,
                    p: SilhouetteParams = SilhouetteParams(),
                    noise: np.ndarray | None = None,
                    floors: np.ndarray | None = None) -> np.ndarray:
    """Binary foreground (uint8 0/1) of a BGR frame against a BGR background.

    ``noise``: the background's per-pixel temporal spread (grey levels, float32, the
    frame's size), from :func:`~mocap_bench.vision.background.temporal_spread`;
    ``floors``: :func:`noise_floors` of it, when the caller keeps them (a video's
    frames share one noise map).
    """
    d = difference(frame, bg)
    sigma = _robust_sigma(d)
    thr = max(p.min_thr, p.k_noise * sigma)
    weak_thr = max(p.weak_thr, p.k_weak * sigma)
    if noise is not None:
        if floors is None:
            floors = noise_floors(noise, p)
        fg = d > np.maximum(floors[..., 0], _floor8(thr))
        weak = d > np.maximum(floors[..., 1], _floor8(weak_thr))
    else:
        fg = d > thr
        weak = d > weak_thr
    if p.k_weak > 0:
        # weak-only pixels in thin rims are the blurred edge of a strong region (partial
        # cover): an opening drops them, so that only whole low-contrast regions join
        rim_free = cv2.morphologyEx((weak & ~fg).astype(np.uint8), cv2.MORPH_OPEN, _disc(2))
        if rim_free.any():   # (none left: every weak pixel is a strong one, fg stands)
            fg = _hysteresis(fg, fg | (rim_free > 0))
    idx = np.flatnonzero(fg)
    if idx.size:
        f = frame.reshape(-1, 3)[idx].astype(np.float32)
        b = bg.reshape(-1, 3)[idx].astype(np.float32)
        fs = _sum3(f) + 1.0
        bs = _sum3(b) + 1.0
        ratio = fs / bs
        cand = (ratio > p.shadow_lo) & (ratio < p.shadow_hi)
        if cand.any():
            # only the candidates' chromaticity (the same float32 sums, element by element)
            ci = np.flatnonzero(cand)
            chroma = _sum3(np.abs(f[ci] / fs[ci, None] - b[ci] / bs[ci, None]))
            cand[ci[chroma >= p.shadow_chroma]] = False
            ci = ci[chroma < p.shadow_chroma]      # the candidates left
        if cand.any():
            # the texture test only where shadow candidates are: their bounding box,
            # padded by the window (a shadow is a small part of the frame)
            W = frame.shape[1]
            cy, cx = np.divmod(idx[cand], W)
            r = p.ncc_win // 2 + 1
            y0, y1 = max(int(cy.min()) - r, 0), min(int(cy.max()) + r + 1, frame.shape[0])
            x0, x1 = max(int(cx.min()) - r, 0), min(int(cx.max()) + r + 1, W)
            nc, bs_ = texture_correlation(frame[y0:y1, x0:x1], bg[y0:y1, x0:x1], p.ncc_win)
            iy, ix = np.divmod(idx, W)
            inside = (iy >= y0) & (iy < y1) & (ix >= x0) & (ix < x1)
            ncc = np.zeros(idx.size, np.float32)
            bstd = np.zeros(idx.size, np.float32)
            ncc[inside] = nc[iy[inside] - y0, ix[inside] - x0]
            bstd[inside] = bs_[iy[inside] - y0, ix[inside] - x0]
            sat = np.zeros(idx.size, np.float32)   # read only where cand
            sat[ci] = _sum3(np.abs(b[ci] / bs[ci, None] - 1.0 / 3.0))
            floor = p.flat_std if noise is None else np.maximum(p.flat_std,
                                                                p.k_flat * noise.ravel()[idx])
            textured = bstd >= floor
            if p.ncc_highpass > 0:
                # either test, where the background is grey (the chromaticity test says
                # nothing there): a soft shadow's ramp fails the plain one, a hard
                # shadow's edge the high-passed one.  Asked only where it can change the
                # call (a textured grey candidate the plain test keeps), on their box
                # padded by the filters' reach (box window + Gaussian, 4 sigma): the
                # values there are those of the whole box
                need = cand & textured & inside & (sat <= p.colour_sat) & (ncc <= p.shadow_ncc)
                if need.any():
                    ny, nx = iy[need], ix[need]
                    pad = p.ncc_win // 2 + int(np.ceil(4 * p.ncc_highpass)) + 1
                    sy0, sy1 = max(int(ny.min()) - pad, y0), min(int(ny.max()) + pad + 1, y1)
                    sx0, sx1 = max(int(nx.min()) - pad, x0), min(int(nx.max()) + pad + 1, x1)
                    nh, _ = texture_correlation(frame[sy0:sy1, sx0:sx1], bg[sy0:sy1, sx0:sx1],
                                                p.ncc_win, p.ncc_highpass, with_sd=False)
                    ncc[need] = np.maximum(ncc[need], nh[ny - sy0, nx - sx0]
                                           + (p.shadow_ncc - p.shadow_ncc_hp))
            shadow = cand & np.where(textured, ncc > p.shadow_ncc, sat > p.colour_sat)
            fg.ravel()[idx[shadow]] = False
    m = fg.astype(np.uint8)
    if p.open_px:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disc(p.open_px))
    if p.close_px:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _disc(p.close_px))
    if p.fill_holes:
        m = _fill_holes(m)
    return m


def smoothing_sigma(noise: float, p: SilhouetteParams = SilhouetteParams()) -> float:
    """The Gaussian sigma (working pixels) that frames and background are smoothed by
    before :func:`foreground_mask`, for a video whose background's median temporal
    spread is ``noise`` grey levels; 0 (no smoothing) up to ``p.smooth_noise``.

    The mask's thresholds are multiples of the noise (``k_noise``, ``k_pixel``): at a
    spread of 15 they are 60 grey levels, and dark trousers on a mid-grey floor (~50
    off) fall apart into speckle that the opening removes -- the body then ends at the
    shirt.  Averaging over a few pixels (white noise falls as ``1 / (2 sqrt(pi) sigma)``)
    brings the noise back under the clothes' contrast; a limb (~10 working pixels wide)
    keeps its outline at these sigmas.  Clean and mildly noisy video (our renderer's own
    1.5-4.5 grey levels, the shipped real clip's 4.45 and its noisier copy's 5.93) is
    left as it is: a smoothed silhouette rounds her legs' outline, which cost the real
    clip's noisy copy ~0.4 deg of legs.
    """
    if p.smooth_noise <= 0 or not noise > p.smooth_noise:
        return 0.0
    return float(min(p.smooth_max, noise / p.smooth_noise))


def smoothed(img: np.ndarray, sigma: float) -> np.ndarray:
    """``img`` smoothed by a Gaussian of ``sigma`` pixels (itself when 0)."""
    return cv2.GaussianBlur(img, (0, 0), sigma) if sigma > 0 else img


def _sum3(a: np.ndarray) -> np.ndarray:
    """Row sums of an (n, 3) array, ``(a0 + a1) + a2`` as ``a.sum(axis=1)`` adds them
    (NumPy's reduction over a short last axis costs several times as much)."""
    return a[:, 0] + a[:, 1] + a[:, 2]


def _hysteresis(strong: np.ndarray, weak: np.ndarray) -> np.ndarray:
    """Weak pixels connected (8-neighbourhood) to a strong one, and the strong ones."""
    n, lab = cv2.connectedComponents(weak.astype(np.uint8), connectivity=8)
    if n <= 1:
        return strong
    keep = np.zeros(n, bool)
    keep[lab[strong]] = True   # fancy assignment: duplicates are fine, no sort needed
    keep[0] = False
    return keep[lab]


def _fill_holes(m: np.ndarray) -> np.ndarray:
    """Fill background regions of a 0/1 mask that do not touch the border.

    One flood fill (4-connected) from a background ring around the mask reaches every
    background region that touches the border; what it does not reach is a hole.
    (The labelling of every background region and a lookup per pixel took twice as
    long, with the same result.)"""
    h, w = m.shape
    ring = np.zeros((h + 2, w + 2), np.uint8)
    ring[1:-1, 1:-1] = m
    cv2.floodFill(ring, None, (0, 0), 1, flags=4)
    return m | (ring[1:-1, 1:-1] ^ 1)


_DISCS: dict[int, np.ndarray] = {}


def _disc(r: int) -> np.ndarray:
    if r not in _DISCS:
        _DISCS[r] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return _DISCS[r]
