"""The Pose Evaluation Function (paper §3.3, eq. 8), vectorized over particles.

    PEF = v * exp(-(a * E_b + (1 - a) * E_r) / s^2)

evaluated for a whole particle set of one limb at once, (N, 12) postures in and (N,)
log-PEF out, the rest of the body held at its current estimate.

* **Region error E_r** (model region vs silhouette, both directions).  Points sampled
  inside each of the limb's cones (a fixed (u, v) grid in the cone's own coordinates)
  look up the silhouette and the *residual* silhouette -- the part that the rest of
  the body's model does not already explain.  ``outside`` = model area off the
  silhouette, ``covered`` = residual area the limb explains; with ``R`` the residual
  area within the limb's reach and ``A`` the limb's area,
  ``E_r = (outside + R - covered) / (A + R)`` in [0, 1].
* **Boundary error E_b** (model contour vs Sobel edges).  Points sampled on the cones'
  long sides and distal cap look up the distance transform of the edge map (a chamfer
  distance), truncated at ``tau``, and compare the model's normal with the gradient
  orientation of the nearest edge (oriented chamfer matching); ``E_b`` = mean cost over
  the *visible* contour points.  Self-occlusion: a contour point covered by a body part
  drawn in front of the limb (trunk, head and the near limbs for a far limb, per
  ``body.depth_order``) is not visible and does not count.
* The radial term ``exp(-E / s^2)`` is returned as its log, ``-E / s^2`` (``v`` only
  scales every weight alike).  ``a`` is larger for the arms, whose thin silhouettes
  overlap the trunk and carry less region evidence.

All lookups are bilinear (OpenCV remap over all particles' points at once): no Python
loop over particles.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..body import (SEGMENTS, SEGMENT_NAMES, BodyShape, cone_ends, depth_order, foot_cone,
                    forward_keypoints, near_side, segment_angles)
from ..pose import ANGLE_IDX, KP, LIMBS
from .features import FrameFeatures


LIMB_SEGMENTS: dict[str, tuple[str, ...]] = {
    "l_arm": ("l_upper_arm", "l_forearm"), "r_arm": ("r_upper_arm", "r_forearm"),
    "l_leg": ("l_thigh", "l_shank", "l_foot"), "r_leg": ("r_thigh", "r_shank", "r_foot"),
}


@dataclass(frozen=True)
class PefParams:
    """Weights of eq. 8.  ``a``: boundary weight per limb kind; ``s2``: the radial width."""

    a_arm: float = 0.7
    a_leg: float = 0.5
    a_body: float = 0.4
    s2: float = 0.02
    tau_frac: float = 0.035      # chamfer truncation as a fraction of body height
    ku: int = 6                  # interior samples along a cone
    kv: int = 4                  # interior samples across a cone
    kc: int = 7                  # contour samples along each side
    orient: float = 0.6          # weight of edge-orientation agreement in the contour cost
    arm_ku: int = 5              # arms are thin: fewer samples across and along
    arm_kv: int = 2
    arm_kc: int = 5

    def a_for(self, limb: str) -> float:
        return self.a_arm if limb.endswith("arm") else self.a_leg if limb.endswith("leg") else self.a_body


@dataclass
class Template:
    """Where the sample points sit, in each cone's (u along, v across) coordinates."""

    seg: np.ndarray          # (S,) indices into SEGMENTS of the region/contour segments
    iu: np.ndarray           # (Ki,) interior u
    iv: np.ndarray           # (Ki,) interior v (fraction of the local radius)
    cu: np.ndarray           # (Kc,) contour u
    cv: np.ndarray           # (Kc,) contour v (+-1 sides)
    cap: np.ndarray          # (Kc,) contour points on the distal cap: angle, NaN for sides


_TEMPLATES: dict = {}


def _template(segments: tuple[str, ...], p: PefParams, dense: bool = False) -> Template:
    """The (cached) sample template of some cones; arms get the sparser arm sampling
    unless ``dense``."""
    arm = not dense and all(s.endswith(("upper_arm", "forearm")) for s in segments)
    ku, kv, kc = (p.arm_ku, p.arm_kv, p.arm_kc) if arm else (p.ku, p.kv, p.kc)
    key = (segments, ku, kv, kc)
    if key not in _TEMPLATES:
        _TEMPLATES[key] = make_template(segments, ku, kv, kc)
    return _TEMPLATES[key]


def make_template(segments: tuple[str, ...], ku: int, kv: int, kc: int) -> Template:
    """Sample points of the named cones: a ku x kv interior grid, kc points per side and
    three on the distal cap."""
    seg = np.array([SEGMENT_NAMES.index(s) for s in segments])
    u = (np.arange(ku) + 0.5) / ku
    v = np.linspace(-0.75, 0.75, kv) if kv > 1 else np.zeros(1)
    iu, iv = (a.ravel() for a in np.meshgrid(u, v, indexing="ij"))
    su = np.linspace(0.08, 0.92, kc)
    cu = np.concatenate([su, su, np.ones(3)])
    cv = np.concatenate([np.ones(kc), -np.ones(kc), np.zeros(3)])
    cap = np.concatenate([np.full(2 * kc, np.nan), np.radians([-50.0, 0.0, 50.0])])
    return Template(seg, iu, iv, cu, cv, cap)


@dataclass
class LimbContext:
    """What one limb's PEF needs from the rest of the body in this frame.

    ``imaps`` stacks the silhouette and the residual silhouette (the part the rest of
    the model leaves unexplained); ``cmaps`` are the frame's edge distance and doubled-
    angle orientation (cos, sin), shared by every context of the frame; ``omap`` the
    occlusion by parts in front of the limb (None: nothing in front).  All are padded
    by one pixel holding the values of "outside the crop".
    """

    limb: str
    template: Template
    imaps: np.ndarray        # (h + 2, w + 2, 2) float32: sil, residual
    cmaps: np.ndarray        # (h + 2, w + 2, 3) float32: dt, cos 2t, sin 2t (shared)
    omap: np.ndarray | None  # (h + 2, w + 2, 1) float32: occlusion
    R: float                 # residual area within the limb's reach (working px^2)
    a: float
    head: bool = False       # evaluate the head disc too (whole-body PEF)

    @property
    def residual(self) -> np.ndarray:
        return self.imaps[1:-1, 1:-1, 1]

    @property
    def occlusion(self) -> np.ndarray:
        if self.omap is None:
            return np.zeros(self.imaps.shape[:2], np.float32)[1:-1, 1:-1]
        return self.omap[1:-1, 1:-1, 0]


_FAR = 1.0e3  # edge distance outside the crop


def _edge_maps(feats: FrameFeatures) -> np.ndarray:
    """Padded (h + 2, w + 2, 3) edge distance and orientation of a frame, built once."""
    cm = getattr(feats, "_edge_pad", None)
    if cm is None:
        h, w = feats.shape
        cm = np.zeros((h + 2, w + 2, 3), np.float32)
        cm[..., 0] = _FAR
        cm[1:-1, 1:-1, 0] = feats.dt
        cm[1:-1, 1:-1, 1] = feats.c2
        cm[1:-1, 1:-1, 2] = feats.s2
        feats._edge_pad = cm
    return cm


def _stack(feats: FrameFeatures, residual: np.ndarray, occlusion: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """Padded (sil, residual) of a context, and its padded occlusion (None if empty)."""
    h, w = feats.shape
    im = np.zeros((h + 2, w + 2, 2), np.float32)
    im[1:-1, 1:-1, 0] = feats.sil
    im[1:-1, 1:-1, 1] = residual
    om = None
    if occlusion is not None and occlusion.any():
        om = np.zeros((h + 2, w + 2, 1), np.float32)
        om[1:-1, 1:-1, 0] = occlusion
    return im, om


def _raster(shape_hw: tuple[int, int], kps: np.ndarray, shape_w: BodyShape, direction: int,
            segments: list[str] | tuple[str, ...], bits: bool = False) -> np.ndarray:
    """Fill the model's cones (with their distal joint discs) and the head of the named
    segments.

    ``bits=False``: their union, uint8 0/1.  ``bits=True``: a uint16 label image whose
    bit ``i`` is set where segment ``i`` covers, so that any union of them is one
    bitwise AND away (:func:`frame_contexts` needs one union per limb).  The geometry of
    all cones is computed at once; OpenCV fills each (1/16-pixel precision).
    """
    names = list(segments)
    cones = [n for n in names if n != "head"]
    idx = np.array([SEGMENT_NAMES.index(n) for n in cones], int)
    if len(idx):
        p0, p1 = cone_ends(kps, shape_w, direction, idx)
        r = np.array([shape_w.radii[SEGMENTS[i][3]] for i in idx])
        d = p1 - p0
        L = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-6)[:, None]
        nrm = np.stack([-d[:, 1], d[:, 0]], 1) / L
        quads = np.stack([p0 + nrm * r[:, :1], p1 + nrm * r[:, 1:], p1 - nrm * r[:, 1:],
                          p0 - nrm * r[:, :1]], 1)
        quads = np.round(quads * 16).astype(np.int32)
        discs = np.round(np.concatenate([p1, r[:, 1:]], 1) * 16).astype(int).tolist()
        ok = (L[:, 0] > 1e-5).tolist()
    out = np.zeros(shape_hw, np.uint16 if bits else np.uint8)
    tmp = np.zeros(shape_hw, np.uint16) if bits else out
    j = 0
    for i, name in enumerate(names):
        colour = (1 << i) if bits else 1
        if bits:
            tmp.fill(0)
        if name == "head":
            c = kps[KP["head"]]
            cv2.circle(tmp, (int(round(c[0] * 16)), int(round(c[1] * 16))),
                       int(round(shape_w.head_radius * 16)), colour, -1, cv2.LINE_8, 4)
        else:
            if ok[j]:
                cv2.fillConvexPoly(tmp, quads[j], colour, cv2.LINE_8, 4)
                cx, cy, rr = discs[j]
                cv2.circle(tmp, (cx, cy), rr, colour, -1, cv2.LINE_8, 4)
            j += 1
        if bits:
            np.bitwise_or(out, tmp, out=out)
    return out


def to_working(postures: np.ndarray, feats: FrameFeatures) -> np.ndarray:
    """Postures in video pixels -> postures whose (x, y) are crop pixels."""
    p = np.array(postures, dtype=float, copy=True)
    p[..., :2] = feats.to_crop(p[..., :2])
    return p


def limb_context(feats: FrameFeatures, base: np.ndarray, shape: BodyShape, direction: int,
                 limb: str, p: PefParams = PefParams()) -> LimbContext:
    """Context of ``limb`` with the rest of the body at posture ``base`` (video pixels)."""
    return frame_contexts(feats, base, shape, direction, (limb,), p)[limb]


def frame_contexts(feats: FrameFeatures, base: np.ndarray, shape: BodyShape, direction: int,
                   limbs: tuple[str, ...] = tuple(LIMB_SEGMENTS), p: PefParams = PefParams()
                   ) -> dict[str, LimbContext]:
    """Contexts of several limbs for one frame, sharing the kinematics and the rasters.

    For each limb: the residual silhouette (silhouette minus the model of every other
    part), the occlusion mask (the parts drawn in front of it, ``body.depth_order``), and
    the residual area within its reach.
    """
    shape_w = _scaled(shape, feats.scale)
    kps = forward_keypoints(to_working(base[None], feats), shape_w, direction)[0]
    order = depth_order(direction)
    labels = _raster(feats.shape, kps, shape_w, direction, order, bits=True)
    h, w = feats.shape
    out = {}
    for limb in limbs:
        own = LIMB_SEGMENTS[limb]
        rest_bits = sum(1 << i for i, s in enumerate(order) if s not in own)
        front = max(order.index(s) for s in own) + 1
        front_bits = sum(1 << i for i in range(front, len(order)))
        occl = (labels & front_bits) != 0
        residual = feats.sil * ((labels & rest_bits) == 0)
        root = kps[KP[LIMBS[limb][0]]]
        reach = 1.1 * {"arm": shape_w.upper_arm + shape_w.forearm,
                       "leg": shape_w.thigh + shape_w.shank + shape_w.foot}[limb[2:]]
        x0, x1 = int(max(0, root[0] - reach)), int(min(w, root[0] + reach + 1))
        y0, y1 = int(max(0, root[1] - reach)), int(min(h, root[1] + reach + 1))
        R = float(residual[y0:y1, x0:x1].sum()) if x1 > x0 and y1 > y0 else 0.0
        im, om = _stack(feats, residual, occl)
        out[limb] = LimbContext(limb, _template(own, p), im, _edge_maps(feats), om, R,
                                p.a_for(limb))
    return out


def body_context(feats: FrameFeatures, direction: int, p: PefParams = PefParams()
                 ) -> LimbContext:
    """Context of the whole body for the global-position search: all cones and the head."""
    near = "r" if direction > 0 else "l"
    segs = tuple(s for s in SEGMENT_NAMES if s == "trunk" or s.startswith(near)
                 or s.endswith(("thigh", "shank", "foot")))
    im, om = _stack(feats, feats.sil, None)
    return LimbContext("body", _template(segs, p), im, _edge_maps(feats), om,
                       float(feats.sil.sum()), p.a_body, head=True)


def _gather_xy(maps: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear values of padded (h + 2, w + 2, C) ``maps`` at crop points (x, y) (..., K).

    Points outside the crop land on the padding (replicated outward), which holds the
    "outside" values.  Sub-pixel lookups keep the PEF smooth: a one-degree turn of a
    thigh moves the knee about half a working pixel, which nearest-pixel lookups would
    not see.  OpenCV's ``remap`` does the interpolation (1/32-pixel precision).
    """
    lead = x.shape
    k = lead[-1]
    mx = (x.reshape(-1, k) + 1.0).astype(np.float32, copy=False)
    my = (y.reshape(-1, k) + 1.0).astype(np.float32, copy=False)
    out = cv2.remap(maps, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(lead + (maps.shape[2],))


def _contour_cost(g: np.ndarray, nx: np.ndarray, ny: np.ndarray, tau: float, orient: float
                  ) -> np.ndarray:
    """Oriented truncated chamfer cost in [0, 1] of contour points with unit normals.

    ``1 - (1 - min(d, tau) / tau) * ((1 - orient) + orient * cos^2(normal, gradient))``:
    a point costs nothing only on an edge whose gradient is parallel to the model's
    normal; clutter and internal edges at the wrong angle attract it less.
    """
    d = np.minimum(g[..., 0], tau) / tau
    if orient <= 0:
        return d
    c2, s2 = g[..., 1], g[..., 2]
    align = 0.5 * (1.0 + c2 * (nx * nx - ny * ny) + s2 * (2.0 * nx * ny))
    return 1.0 - (1.0 - d) * ((1.0 - orient) + orient * align)


_LENGTHS = {"arm": ("upper_arm", "forearm"), "leg": ("thigh", "shank", "foot")}


def _chain_axes(post_w: np.ndarray, shape_w: BodyShape, direction: int, limb: str
                ) -> tuple[np.ndarray, ...]:
    """One limb's cones: proximal points (x0, y0), unit axes (ex, ey), all (N, S) float32,
    and their lengths L (S,).

    The same kinematics as :func:`body.forward_keypoints` (DESIGN.md §2), for one chain
    only: the absolute angles from :func:`body.segment_angles`, and each cone starting
    where the previous one ends.
    """
    kind = limb[2:]
    r = segment_angles(post_w, [ANGLE_IDX[n] for n in LIMBS[limb]]).astype(np.float32)
    ex, ey = direction * np.sin(r), np.cos(r)
    L = np.array([getattr(shape_w, n) for n in _LENGTHS[kind]], np.float32)
    rx, ry = post_w[:, 0], post_w[:, 1]
    if kind == "arm":
        ry = ry - shape_w.trunk + shape_w.shoulder_drop
    x0 = np.empty_like(ex)
    y0 = np.empty_like(ey)
    x0[:, 0], y0[:, 0] = rx, ry
    for j in range(1, len(L)):
        x0[:, j] = x0[:, j - 1] + L[j - 1] * ex[:, j - 1]
        y0[:, j] = y0[:, j - 1] + L[j - 1] * ey[:, j - 1]
    if kind == "leg":   # the foot's cone runs heel -> toe, not from the ankle (body.foot_cone)
        ank = np.stack([x0[:, 2], y0[:, 2]], -1)
        a, b = foot_cone(ank, ank + L[2] * np.stack([ex[:, 2], ey[:, 2]], -1), shape_w, direction)
        d = (b - a).astype(np.float32)
        L = L.copy()
        L[2] = np.hypot(d[0, 0], d[0, 1]) if len(d) else L[2]
        x0[:, 2], y0[:, 2] = a[:, 0], a[:, 1]
        ex[:, 2], ey[:, 2] = d[:, 0] / L[2], d[:, 1] / L[2]
    return x0, y0, ex, ey, L


def limb_chain(post_w: np.ndarray, shape_w: BodyShape, direction: int, limb: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """Proximal points (N, S, 2) and axis vectors (N, S, 2) of one limb's cones, float32
    (:func:`_chain_axes` as points and vectors)."""
    x0, y0, ex, ey, L = _chain_axes(post_w, shape_w, direction, limb)
    return np.stack([x0, y0], -1), np.stack([ex * L, ey * L], -1)


@dataclass(frozen=True)
class _Coeffs:
    """Where a template's points sit on cones of given radii, in each cone's frame.

    A point is ``p0 + (U L + A) e + B e_perp`` with ``e`` the unit axis and ``e_perp``
    it turned by +90 degrees: interior points first (``A = 0``, ``B = v r(u)``), then
    contour points (sides ``B = +-r(u)``; distal cap ``U = 1``, ``(A, B) = r1 (cos,
    sin)``).  ``k_cos``, ``k_sin``: cos and sin of twice the angle between a contour
    point's outward normal and the axis, times ``orient / 2`` (oriented chamfer).
    """

    U: np.ndarray       # (S, K)
    A: np.ndarray       # (S, K)
    B: np.ndarray       # (S, K)
    ki: int             # interior points per cone
    k_cos: np.ndarray   # (S, Kc)
    k_sin: np.ndarray   # (S, Kc)


_COEFFS: dict = {}


def _coefficients(t: Template, radii: np.ndarray, orient: float) -> _Coeffs:
    key = (id(t), radii.tobytes(), orient)
    hit = _COEFFS.get(key)
    if hit is None:
        if len(_COEFFS) > 256:
            _COEFFS.clear()
        hit = _COEFFS[key] = _make_coefficients(t, radii, orient)
    return hit


def _make_coefficients(t: Template, radii: np.ndarray, orient: float) -> _Coeffs:
    r0, r1 = radii[:, :1], radii[:, 1:]
    ri = r0 + t.iu[None] * (r1 - r0)
    Ui = np.broadcast_to(t.iu[None], ri.shape)
    Bi = t.iv[None] * ri
    rc = r0 + t.cu[None] * (r1 - r0)
    cap = np.isfinite(t.cap)
    Ac = np.where(cap[None], r1 * np.cos(np.nan_to_num(t.cap))[None], 0.0)
    Bc = np.where(cap[None], r1 * np.sin(np.nan_to_num(t.cap))[None], t.cv[None] * rc)
    Uc = np.broadcast_to(t.cu[None], rc.shape)
    delta = 2.0 * np.arctan2(Bc, Ac)
    f = np.float32
    cat = lambda a, b: np.ascontiguousarray(np.concatenate([a, b], 1), f)  # noqa: E731
    return _Coeffs(cat(Ui, Uc), cat(np.zeros_like(Bi), Ac), cat(Bi, Bc), len(t.iu),
                   (0.5 * orient * np.cos(delta)).astype(f),
                   (0.5 * orient * np.sin(delta)).astype(f))


_SCALED: dict = {}


def _scaled(shape: BodyShape, scale: float) -> BodyShape:
    """``shape.scaled(scale)``, cached (the PEF asks for it on every call)."""
    key = (id(shape), scale)
    hit = _SCALED.get(key)
    if hit is None or hit[0] is not shape:
        if len(_SCALED) > 64:
            _SCALED.clear()
        hit = (shape, shape.scaled(scale))
        _SCALED[key] = hit
    return hit[1]


def _seg_radii(t: Template, shape_w: BodyShape) -> np.ndarray:
    return np.array([shape_w.radii[SEGMENTS[i][3]] for i in t.seg])


def _points(x0, y0, ex, ey, L, c: _Coeffs) -> tuple[np.ndarray, np.ndarray]:
    """Sample points (N, S, K) of cones with proximal points (x0, y0), unit axes (ex, ey)
    (N, S) and lengths L ((S,) or (N, S))."""
    ex, ey = ex[..., None], ey[..., None]
    along = c.U * (L[..., None] if np.ndim(L) == 2 else L[:, None]) + c.A
    return (x0[..., None] + ex * along - ey * c.B, y0[..., None] + ey * along + ex * c.B)


def _unit_axes(p0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x0, y0, ex, ey, L), each (N, S), of cones with proximal points p0 and axis vectors
    d (N, S, 2): the form :func:`_points` takes."""
    L = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    return (p0[..., 0], p0[..., 1], d[..., 0] / np.maximum(L, 1e-6),
            d[..., 1] / np.maximum(L, 1e-6), L)


def _cones(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray, shape: BodyShape,
           direction: int) -> tuple:
    """What every evaluation of a context starts from: the working-scale body, the radii
    of the context's cones, their axes (x0, y0, ex, ey, L) for N postures in video
    pixels, and the keypoints (whole-body contexts only, else None)."""
    shape_w = _scaled(shape, feats.scale)
    post = to_working(np.atleast_2d(postures), feats)
    t = ctx.template
    kps = None
    if ctx.head:
        kps = forward_keypoints(post, shape_w, direction).astype(np.float32)
        p0, p1 = cone_ends(kps, shape_w, direction, t.seg)   # (N, S, 2)
        axes = _unit_axes(p0, p1 - p0)
    else:
        axes = _chain_axes(post, shape_w, direction, ctx.limb)
    return shape_w, _seg_radii(t, shape_w), axes, kps


def _contour_points(p0: np.ndarray, d: np.ndarray, t: Template, radii: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
    """Contour sample points (x, y) and their unit outward normals (nx, ny), (N, S, Kc),
    of a template's cones with proximal points p0 and axes d (N, S, 2)."""
    c = _coefficients(t, radii, 0.0)
    x0, y0, ex, ey, L = _unit_axes(p0, d)
    x, y = _points(x0, y0, ex, ey, L, c)
    A, B = c.A[:, c.ki:], c.B[:, c.ki:]
    rho = np.sqrt(A ** 2 + B ** 2) + 1e-9
    a, b = A / rho, B / rho
    exx, eyy = ex[..., None], ey[..., None]
    return x[..., c.ki:], y[..., c.ki:], exx * a - eyy * b, eyy * a + exx * b


def limb_errors(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray,
                shape: BodyShape, direction: int, p: PefParams = PefParams(),
                shifts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """E_b and E_r (each (N,), in [0, 1]) for N postures in video pixels.

    ``shifts`` (G, 2), video pixels: evaluate one posture moved by each shift instead
    (G results), as the global-position search does -- the sample points are placed once
    and translated, since a shift of (x, y) moves every point alike.

    The hot path of the tracker: every sample point of every particle is placed by one
    affine map per cone (:func:`_points`), looked up by two ``remap`` calls (interior:
    silhouette and residual; contour: edge distance and orientation), and reduced per
    particle.  The orientation agreement ``cos^2`` of eq. 8's oriented chamfer is formed
    from the cone's doubled axis angle and the point's fixed doubled normal offset, so no
    normals are computed.
    """
    shape_w, radii, (x0, y0, ex, ey, L), kps = _cones(feats, ctx, postures, shape, direction)
    c = _coefficients(ctx.template, radii, p.orient)
    x, y = _points(x0, y0, ex, ey, L, c)
    if shifts is not None:
        if len(x) != 1:
            raise ValueError("shifts need exactly one posture")
        sh = (np.asarray(shifts, np.float32) * np.float32(feats.scale))[:, :, None, None]
        x, y = x + sh[:, 0], y + sh[:, 1]
    ki = c.ki
    n = len(x)
    # interior samples -> silhouette and residual (region error)
    gi = _gather_xy(ctx.imaps, x[..., :ki], y[..., :ki])
    area = L * (radii[:, 0] + radii[:, 1])       # (S,) or (N, S)
    wgt = np.broadcast_to(area / ki, (n, len(radii)))
    outside = np.sum(wgt * (ki - gi[..., 0].sum(-1)), axis=1)
    covered = np.sum(wgt * gi[..., 1].sum(-1), axis=1)
    A = wgt.sum(axis=1) * ki
    # contour samples -> oriented truncated chamfer over the visible points (boundary error)
    xc, yc = x[..., ki:], y[..., ki:]
    gc = _gather_xy(ctx.cmaps, xc, yc)
    tau = p.tau_frac * shape_w.height
    near = 1.0 - np.minimum(gc[..., 0], tau) * (1.0 / tau)
    if p.orient > 0:
        cos2, sin2 = (ex * ex - ey * ey)[..., None], (2.0 * ex * ey)[..., None]
        c2, s2 = gc[..., 1], gc[..., 2]
        agree = c.k_cos * (c2 * cos2 + s2 * sin2) + c.k_sin * (s2 * cos2 - c2 * sin2)
        near = near * ((1.0 - 0.5 * p.orient) + agree)
    cost = 1.0 - near
    kc = cost.shape[1] * cost.shape[2]
    if ctx.omap is None:
        eb_num = cost.reshape(n, -1).sum(1)
        eb_den = np.full(n, float(kc))
    else:
        vis = 1.0 - _gather_xy(ctx.omap, xc, yc)[..., 0]
        eb_num = np.sum(vis * cost, axis=(1, 2))
        eb_den = vis.reshape(n, -1).sum(1)
    if ctx.head:
        hc = kps[:, KP["head"]]
        if shifts is not None:
            hc = hc + sh[:, :, 0, 0]
        hr = shape_w.head_radius
        ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        ring = np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32)
        offs = np.concatenate([[[0.0, 0.0]], 0.45 * hr * ring, 0.8 * hr * ring]).astype(np.float32)
        gh = _gather_xy(ctx.imaps, hc[:, None, 0] + offs[None, :, 0], hc[:, None, 1] + offs[None, :, 1])
        ha = np.pi * hr ** 2
        outside += ha * (1 - gh[..., 0]).mean(1)
        covered += ha * gh[..., 1].mean(1)
        A = A + ha
        go = _gather_xy(ctx.cmaps, hc[:, None, 0] + hr * ring[None, :, 0],
                        hc[:, None, 1] + hr * ring[None, :, 1])
        hd = _contour_cost(go, ring[None, :, 0], ring[None, :, 1], tau, p.orient)
        eb_num += hd.sum(1)
        eb_den += hd.shape[1]
    e_r = np.clip((outside + ctx.R - np.minimum(covered, ctx.R)) / (A + ctx.R), 0.0, 1.0)
    e_b = np.where(eb_den >= 3, eb_num / np.maximum(eb_den, 1e-9), 0.5)
    return e_b.astype(float), e_r.astype(float)


def edge_support(feats: FrameFeatures, ctx: LimbContext, posture: np.ndarray,
                 shape: BodyShape, direction: int, tol: float = 1.5) -> float:
    """How much of a limb's outline the image shows: the fraction of its contour points
    (at ``posture``) that are visible and within ``tol`` working pixels of an edge.

    A limb drawn over a part of the same colour (an arm in a skin-coloured shirt over
    the trunk) leaves no edge: its PEF is flat there and no estimate can peak at the
    truth.  This measures that evidence, for diagnostics and for the PEF tests.
    """
    _, radii, axes, _ = _cones(feats, ctx, np.atleast_2d(posture)[:1], shape, direction)
    c = _coefficients(ctx.template, radii, 0.0)
    x, y = _points(*axes, c)
    xc, yc = x[..., c.ki:], y[..., c.ki:]
    near = _gather_xy(ctx.cmaps, xc, yc)[..., 0] <= tol
    vis = np.ones(near.shape) if ctx.omap is None else 1.0 - _gather_xy(ctx.omap, xc, yc)[..., 0]
    return float((vis * near).sum() / near.size)


def log_pef(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray, shape: BodyShape,
            direction: int, p: PefParams = PefParams(), shifts: np.ndarray | None = None
            ) -> np.ndarray:
    """log PEF (eq. 8) of N postures: ``-(a E_b + (1 - a) E_r) / s^2``, shape (N,)
    (or (G,) for one posture at G ``shifts``, see :func:`limb_errors`)."""
    e_b, e_r = limb_errors(feats, ctx, postures, shape, direction, p, shifts)
    return -(ctx.a * e_b + (1.0 - ctx.a) * e_r) / p.s2


def occluding_contour_cost(feats: FrameFeatures, posture: np.ndarray, shape: BodyShape,
                           direction: int, p: PefParams = PefParams(), search: int = 2,
                           arm: bool = True) -> tuple[float, float]:
    """Evidence against a posture's depth order: (sum of costs, number of points).

    Where a near limb passes in front of a far part (the near leg over the far leg, the
    near arm over the trunk) the image has an edge along the near limb's outline, inside
    the silhouette, however faint.  The two half-cycle hypotheses of a side view (left
    leg forward or right leg forward) give the same silhouette and differ exactly there.
    The cost of a point is ``1 - min(4 |n . grad I|, 1)`` (grad I in units of 255 per
    pixel), ``|n . grad I|`` the largest within ``search`` working pixels along the
    normal: the image gradient across the hypothesized occluding outline, with no edge
    threshold so that weak internal edges still count, saturating at a step of about 64
    grey levels per pixel so that a few strong edges of clutter cannot outweigh them, and
    found even when the tracked limb sits a pixel or two off its edge.  ``arm=False``:
    the legs' crossing only.
    ``python scripts/lr_margin.py --seeds 207 ... 216`` (40 tuning walks): at the true
    pose the mirror costs at least 6 % more in every 25-frame window; at the tracked pose,
    over the first 30 tracked frames, the wrong order costs more in every walk (10th
    percentile of the ratio 1.12).  In development the earlier cost (the gradient at the
    outline only, unscaled) gave worst and 10th-percentile ratios of 0.96 and 1.06 on
    seeds 201-216.
    """
    shape_w = _scaled(shape, feats.scale)
    post = to_working(np.atleast_2d(posture), feats)
    kps = forward_keypoints(post, shape_w, direction)
    near = near_side(direction)
    far = "l" if near == "r" else "r"
    pairs = ((LIMB_SEGMENTS[f"{near}_leg"], LIMB_SEGMENTS[f"{far}_leg"]),
             (LIMB_SEGMENTS[f"{near}_arm"], ("trunk",)))[:2 if arm else 1]
    total, count = 0.0, 0.0
    h, w = feats.shape
    gpad = getattr(feats, "_grad_pad", None)
    if gpad is None:
        gpad = np.zeros((h + 2, w + 2, 2), np.float32)
        if feats.grad is not None:
            gpad[1:-1, 1:-1] = feats.grad
        feats._grad_pad = gpad
    for front, behind in pairs:
        mask = _raster(feats.shape, kps[0], shape_w, direction, list(behind)).astype(np.float32)
        if not mask.any():
            continue
        t = _template(front, p, dense=True)
        p0, p1 = cone_ends(kps.astype(np.float32), shape_w, direction, t.seg)
        d = p1 - p0
        x, y, nx, ny = _contour_points(p0, d, t, _seg_radii(t, shape_w))
        pad = np.zeros((h + 2, w + 2, 1), np.float32)
        pad[1:-1, 1:-1, 0] = mask * feats.sil
        inside = _gather_xy(pad, x, y)[..., 0] > 0.5
        if not inside.any():
            continue
        x, y, nx, ny = x[inside], y[inside], nx[inside], ny[inside]
        off = np.arange(-search, search + 1, dtype=np.float32)[:, None]
        g = _gather_xy(gpad, x + off * nx, y + off * ny)          # (offsets, points, 2)
        across = np.abs(g[..., 0] * nx + g[..., 1] * ny).max(axis=0)
        cost = 1.0 - np.minimum(4.0 * across, 1.0)
        total += float(cost.sum())
        count += float(cost.size)
    return total, count
