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

from ..body import _MIX, _OFF  # the joint -> segment angle map (body.segment_angles)
from ..body import (FOOT_TILT_DEG, SEGMENTS, SEGMENT_NAMES, BodyShape, cone_ends, depth_order,
                    foot_cone, forward_keypoints, near_side, segment_angles, sole_length,
                    trunk_axis)
from ..pinhole import Lens, scale_points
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


def _stack(feats: FrameFeatures, residual: np.ndarray | None, occlusion: np.ndarray | None,
           keep: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Padded (sil, residual) of a context, and its padded occlusion (None if empty).

    ``keep`` (bool, the crop's size) instead of ``residual``: the residual is the
    silhouette where ``keep``, multiplied straight into its place (no array between)."""
    h, w = feats.shape
    sp = getattr(feats, "_sil_pad", None)
    if sp is None:   # the padded silhouette, once per frame; each context copies it
        sp = np.zeros((h + 2, w + 2, 2), np.float32)
        sp[1:-1, 1:-1, 0] = feats.sil
        feats._sil_pad = sp
    im = sp.copy()
    if keep is not None:
        np.multiply(feats.sil, keep, out=im[1:-1, 1:-1, 1])
    else:
        im[1:-1, 1:-1, 1] = residual
    om = None
    if occlusion is not None and occlusion.any():
        om = np.zeros((h + 2, w + 2, 1), np.float32)
        om[1:-1, 1:-1, 0] = occlusion
    return im, om


def _draws(kps: np.ndarray, shape_w: BodyShape, direction: int, names: list[str]) -> list:
    """How to fill each named segment (1/16-pixel fixed point, as OpenCV's ``shift=4``):
    ``("disc", (cx, cy), r)`` for the head, ``("cone", quad, (cx, cy), r)`` for a cone
    with its distal joint disc, None for a degenerate cone.  The geometry of all cones
    is computed at once."""
    idx, r = _draw_table(tuple(names), shape_w)
    if len(idx):
        p0, p1 = cone_ends(kps, shape_w, direction, idx)
        d = p1 - p0
        L = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-6)[:, None]
        nrm = d[:, ::-1] * _TURN / L     # (-dy, dx): d turned by +90 degrees
        quads = np.round(np.stack([p0 + nrm * r[:, :1], p1 + nrm * r[:, 1:], p1 - nrm * r[:, 1:],
                                   p0 - nrm * r[:, :1]], 1) * 16).astype(np.int32)
        discs = np.round(np.concatenate([p1, r[:, 1:]], 1) * 16).astype(int).tolist()
        ok = (L[:, 0] > 1e-5).tolist()
    out, j = [], 0
    for name in names:
        if name == "head":
            c = kps[KP["head"]]
            out.append(("disc", (int(round(c[0] * 16)), int(round(c[1] * 16))),
                        int(round(shape_w.head_radius * 16))))
            continue
        cx, cy, rr = discs[j]
        out.append(("cone", quads[j], (cx, cy), rr) if ok[j] else None)
        j += 1
    return out


_TURN = np.array([-1.0, 1.0])
_DRAW_TABLES: dict = {}


def _draw_table(names: tuple[str, ...], shape_w: BodyShape) -> tuple[np.ndarray, np.ndarray]:
    """The cones' segment indexes and radii (S, 2) of :func:`_draws`' names (the head
    left out), kept per (names, body): asked for every raster of every frame."""
    key = (names, id(shape_w))
    hit = _DRAW_TABLES.get(key)
    if hit is None or hit[0] is not shape_w:
        if len(_DRAW_TABLES) > 256:
            _DRAW_TABLES.clear()
        idx = np.array([SEGMENT_NAMES.index(n) for n in names if n != "head"], int)
        r = np.array([shape_w.radii[SEGMENTS[i][3]] for i in idx]).reshape(len(idx), 2)
        hit = _DRAW_TABLES[key] = (shape_w, idx, r)
    return hit[1], hit[2]


def _fill(img: np.ndarray, draw, colour: int) -> None:
    """Fill one of :func:`_draws`' shapes with ``colour``."""
    if draw is None:
        return
    if draw[0] == "disc":
        cv2.circle(img, draw[1], draw[2], colour, -1, cv2.LINE_8, 4)
    else:
        cv2.fillConvexPoly(img, draw[1], colour, cv2.LINE_8, 4)
        cv2.circle(img, draw[2], draw[3], colour, -1, cv2.LINE_8, 4)


def _raster(shape_hw: tuple[int, int], kps: np.ndarray, shape_w: BodyShape, direction: int,
            segments: list[str] | tuple[str, ...], bits: bool = False) -> np.ndarray:
    """Fill the model's cones (with their distal joint discs) and the head of the named
    segments.

    ``bits=False``: their union, uint8 0/1.  ``bits=True``: a uint16 label image whose
    bit ``i`` is set where segment ``i`` covers, so that any union of them is one
    bitwise AND away.  OpenCV fills each (1/16-pixel precision).
    """
    draws = _draws(kps, shape_w, direction, list(segments))
    out = np.zeros(shape_hw, np.uint16 if bits else np.uint8)
    tmp = np.zeros(shape_hw, np.uint16) if bits else out
    for i, d in enumerate(draws):
        if bits:
            tmp.fill(0)
        _fill(tmp, d, (1 << i) if bits else 1)
        if bits:
            np.bitwise_or(out, tmp, out=out)
    return out


def _depth_paint(shape_hw: tuple[int, int], kps: np.ndarray, shape_w: BodyShape,
                 direction: int, order: tuple[str, ...], firsts: tuple[int, ...] = ()
                 ) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """The frontmost segment over each pixel, uint8 (``1 + `` its index in ``order``,
    0 where none covers: the painter's algorithm), and for each index ``i`` of
    ``firsts`` (indices into ``order``) the union of the segments before it (bool; all
    False for 0).

    Every union :func:`frame_contexts` needs is a comparison away, because each limb's
    segments are consecutive in the depth order: the pixels a part in front of the limb
    covers are those whose frontmost index is past the limb's, and the pixels any other
    part covers are those and the union of the parts behind it -- the painting as it
    stood before the limb's first segment.  One pass of fills, a copy per limb.
    """
    draws = _draws(kps, shape_w, direction, list(order))
    front = np.zeros(shape_hw, np.uint8)
    before = {}
    for i, d in enumerate(draws):
        if i in firsts:
            before[i] = front > 0
        _fill(front, d, i + 1)
    return front, before


def to_working(postures: np.ndarray, feats: FrameFeatures) -> np.ndarray:
    """Postures in video pixels -> postures whose (x, y) are crop pixels."""
    p = np.array(postures, dtype=float, copy=True)
    p[..., :2] = feats.to_crop(p[..., :2])
    return p


def _lens_centre(lens: Lens, feats: FrameFeatures, padded: bool = False) -> np.ndarray:
    """The lens's principal point in the crop's working pixels (``padded``: in the
    padded maps' pixels the fast paths place their points in, float32)."""
    c = feats.to_crop(np.asarray(lens.centre, float))
    return (c + 1.0).astype(np.float32) if padded else c


def _through_lens(pts: np.ndarray, seg, K: int, lens: Lens | None, feats: FrameFeatures,
                  direction: int) -> np.ndarray:
    """Sample points (N, M, 2) in the padded maps' pixels (:func:`_padded`, the fast
    paths') whose first ``S K`` are ``K`` per segment of ``seg`` (S segment indices, in
    order; any after them -- the head's -- stay), each segment's
    scaled about the principal point by its side's ``k`` (``c + k (p - c)``,
    :mod:`~mocap_bench.pinhole`; a ``delta`` per posture: each posture's points at
    its own).  None or ``delta == 0``: the points themselves."""
    if lens is None or lens.is_flat():
        return pts
    S = len(seg)
    k = _lens_scales(lens, tuple(int(i) for i in seg), K, direction)
    if k is None:   # only parts on her mid-plane (or an arm share of 0)
        return pts
    c = _lens_centre(lens, feats, padded=True)
    out = np.array(pts, dtype=np.float32, copy=True)
    out[:, :S * K] = c + k * (out[:, :S * K] - c)
    return out


def _lens_frames(x0: np.ndarray, y0: np.ndarray, ex: np.ndarray, ey: np.ndarray, seg,
                 lens: Lens | None, feats: FrameFeatures, direction: int) -> np.ndarray:
    """The cone frames (N, S, 4) ``(x0, y0, ex, ey)`` a point matrix (:func:`_point_matrix`)
    turns into sample points, through the lens: a point ``p0 + a e + b e_perp`` scaled
    about ``c`` by ``k`` is ``(c + k (p0 - c)) + a (k e) + b (k e)_perp``, so scaling
    each cone's origin about the principal point and its axis by ``k`` scales all its
    points (:func:`_through_lens`, four numbers per cone instead of every point).  The
    unit axes the orientation term reads stay the caller's."""
    k = None
    if lens is not None and not lens.is_flat():
        k = _lens_scales(lens, tuple(int(i) for i in seg), 1, direction)
    if k is None:
        return np.stack([x0, y0, ex, ey], -1)
    k = k[..., 0]                                   # (1, S) or (N, S)
    c = _lens_centre(lens, feats, padded=True)
    out = np.empty(x0.shape + (4,), np.result_type(x0, y0, ex, ey))
    out[..., 0] = c[0] + k * (x0 - c[0])
    out[..., 1] = c[1] + k * (y0 - c[1])
    out[..., 2] = k * ex
    out[..., 3] = k * ey
    return out


_LENS_K: dict = {}


def _lens_scales(lens: Lens, seg: tuple, K: int, direction: int) -> np.ndarray | None:
    """Each sample point's ``k`` for :func:`_through_lens`, (1, S K, 1) float32 (or (N,
    S K, 1) for a ``delta`` per posture); None when every ``k`` is 1.  Kept per lens and
    template for a float ``delta`` (the tracker asks for the same few every frame)."""
    key = None
    if isinstance(lens.delta, float):
        key = (lens.delta, lens.arm_share, direction, seg, K)
        if key in _LENS_K:
            return _LENS_K[key]
    ks = lens.segment_scales(direction)[..., list(seg)]
    k = None
    if not np.all(ks == 1.0):
        k = np.repeat(np.atleast_2d(ks), K, axis=-1).astype(np.float32)[..., None]
    if key is not None:
        if len(_LENS_K) > 512:
            _LENS_K.clear()
        _LENS_K[key] = k
    return k


def limb_context(feats: FrameFeatures, base: np.ndarray, shape: BodyShape, direction: int,
                 limb: str, p: PefParams = PefParams()) -> LimbContext:
    """Context of ``limb`` with the rest of the body at posture ``base`` (video pixels)."""
    return frame_contexts(feats, base, shape, direction, (limb,), p)[limb]


def frame_contexts(feats: FrameFeatures, base: np.ndarray, shape: BodyShape, direction: int,
                   limbs: tuple[str, ...] = tuple(LIMB_SEGMENTS), p: PefParams = PefParams(),
                   lens: Lens | None = None) -> dict[str, LimbContext]:
    """Contexts of several limbs for one frame, sharing the kinematics and the rasters.

    For each limb: the residual silhouette (silhouette minus the model of every other
    part), the occlusion mask (the parts drawn in front of it, ``body.depth_order``), and
    the residual area within its reach.  ``lens``: the parts drawn with her sides at
    their depths (:class:`~mocap_bench.pinhole.Lens`); None: in one plane.
    """
    shape_w = _scaled(shape, feats.scale)
    kps = forward_keypoints(to_working(base[None], feats), shape_w, direction)[0]
    if lens is not None and not lens.is_flat():
        kps = lens.keypoints(kps, direction, _lens_centre(lens, feats))
    order = depth_order(direction)
    # the painter's algorithm once, with each limb's union of the parts behind it kept on
    # the way: every union below is a comparison away (one limb too: its two unions were
    # two rasters, whose geometry cost more than the fills)
    spans = {}
    for limb in limbs:
        pos = [order.index(s) for s in LIMB_SEGMENTS[limb]]
        first, last = min(pos), max(pos)
        if last - first + 1 != len(pos):
            raise ValueError(f"{limb}: its segments are not consecutive in the depth order")
        spans[limb] = first, last
    front_i, before = _depth_paint(feats.shape, kps, shape_w, direction, order,
                                   tuple(sorted({f for f, _ in spans.values()})))
    h, w = feats.shape
    out = {}
    for limb in limbs:
        own = LIMB_SEGMENTS[limb]
        first, last = spans[limb]
        occl = front_i > last + 1                    # a part drawn in front of it
        im, om = _stack(feats, None, occl, keep=~(occl | before[first]))
        residual = im[1:-1, 1:-1, 1]                 # the silhouette less the other parts
        root = kps[KP[LIMBS[limb][0]]]
        reach = 1.1 * {"arm": shape_w.upper_arm + shape_w.forearm,
                       "leg": shape_w.thigh + shape_w.shank + shape_w.foot}[limb[2:]]
        x0, x1 = int(max(0, root[0] - reach)), int(min(w, root[0] + reach + 1))
        y0, y1 = int(max(0, root[1] - reach)), int(min(h, root[1] + reach + 1))
        R = float(residual[y0:y1, x0:x1].sum()) if x1 > x0 and y1 > y0 else 0.0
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


def torso_template(p: PefParams = PefParams()) -> Template:
    """The trunk's cone alone (with the head, in a context whose ``head`` is set): what
    the tracker scores its estimate of her lean on (:meth:`Tracker._update_lean`)."""
    return _template(("trunk",), p)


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


_RING = np.stack([np.cos(np.linspace(0, 2 * np.pi, 12, endpoint=False)),
                  np.sin(np.linspace(0, 2 * np.pi, 12, endpoint=False))], -1).astype(np.float32)
"""Unit directions of the head disc's 12 outline points (and its interior rings)."""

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
        dx, dy = _shoulder_offset(shape_w)
        rx, ry = rx + direction * dx, ry + dy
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


@dataclass(frozen=True)
class _ChainPlan:
    """Everything of one limb's PEF that does not change from particle to particle: the
    joint-to-segment angle mix, the cone lengths, each template point's place along and
    across its cone, the region weights and the orientation coefficients.

    Built once per (body, limb, template) and reused by every evaluation of the frame
    and of the following frames, so that :func:`_chain_errors` does only the per-particle
    arithmetic (the tracker evaluates ~14 particle sets a frame; their set-up cost was
    half of the PEF's time).
    """

    shape_w: BodyShape
    mix: np.ndarray          # (10, S) joint angles (deg) -> segment angles (rad)
    off: np.ndarray          # (S,)
    lengths: np.ndarray      # (S,) float32 kinematic lengths (thigh, shank, foot / arm)
    root_dy: float           # the chain's root below the pelvis (arms: the shoulder)
    root_dx: float           # ... and ahead of it in the walking direction (a leaning trunk)
    leg: bool
    sole: float              # heel -> toe along the sole (legs)
    foot_r: tuple[float, float]
    foot_e: tuple[float, float]   # the foot cone's axis in the sole's (u, up) frame
    wmat: np.ndarray         # (S * Ki * 2, 2) float32: region weights -> (silhouette, residual)
    area: float              # the limb's model area (working px^2)
    m_i: np.ndarray          # (4 S, 2 S Ki): cone frames -> interior points (x, y interleaved)
    m_c: np.ndarray          # (4 S, 2 S Kc): cone frames -> contour points
    m_o: np.ndarray          # (2 S, 2 S Kc): doubled axis angles -> orientation terms


_PLANS: dict = {}


_WHOLE: dict = {}


def _is_body(t: Template) -> bool:
    """Whether a head context's cones are whole limbs and the trunk (as
    :func:`body_context` makes them), which :func:`_body_errors` evaluates."""
    hit = _WHOLE.get(id(t))
    if hit is None or hit[0] is not t:
        seg = set(int(i) for i in t.seg)
        whole = all(set(SEGMENT_NAMES.index(n) for n in segs) <= seg
                    or not set(SEGMENT_NAMES.index(n) for n in segs) & seg
                    for segs in LIMB_SEGMENTS.values())
        hit = _WHOLE[id(t)] = (t, whole and len(seg) == len(t.seg))
    return hit[1]


def _chain_plan(shape_w: BodyShape, limb: str, t: Template, orient: float) -> _ChainPlan:
    """The cached :class:`_ChainPlan` of a limb on a working-scale body."""
    key = (id(shape_w), limb, id(t), orient)
    hit = _PLANS.get(key)
    if hit is not None and hit.shape_w is shape_w:
        return hit
    if len(_PLANS) > 256:
        _PLANS.clear()
    kind = limb[2:]
    idx = [ANGLE_IDX[n] for n in LIMBS[limb]]
    radii = _seg_radii(t, shape_w)
    c = _coefficients(t, radii, orient)
    f32 = np.float32
    lengths = np.array([getattr(shape_w, n) for n in _LENGTHS[kind]], f32)
    L = lengths.copy()
    sole, fr, fe = 0.0, (0.0, 0.0), (1.0, 0.0)
    if kind == "leg":
        sole = sole_length(shape_w)
        r0, r1 = shape_w.radii["foot"]
        L[2] = _foot_cone_length(shape_w)
        fr, fe = (float(r0), float(r1)), (float(sole / L[2]), float((r1 - r0) / L[2]))
    along = c.U * L[:, None] + c.A
    ki = c.ki
    area = L * (radii[:, 0] + radii[:, 1])
    w = np.repeat((area / ki).astype(f32), ki)
    wmat = np.zeros((2 * len(w), 2), f32)
    wmat[0::2, 0] = w
    wmat[1::2, 1] = w
    plan = _ChainPlan(
        shape_w, _MIX[:, idx].copy(), _OFF[idx].copy(), lengths,
        *(_shoulder_offset(shape_w)[::-1] if kind == "arm" else (0.0, 0.0)), kind == "leg",
        float(sole), fr, fe, wmat, float(area.sum()),
        _point_matrix(along[:, :ki], c.B[:, :ki]), _point_matrix(along[:, ki:], c.B[:, ki:]),
        _orient_matrix(c.k_cos, c.k_sin))
    _PLANS[key] = plan
    return plan


def _foot_cone_length(shape_w: BodyShape) -> float:
    """The foot cone's length, centre to centre (body.foot_cone: heel to toe along the
    sole, its ends raised by the two radii)."""
    r0, r1 = shape_w.radii["foot"]
    return float(np.hypot(sole_length(shape_w), r1 - r0))


def _point_matrix(along: np.ndarray, across: np.ndarray) -> np.ndarray:
    """(4 S, 2 S K) float32: a row of cone frames ``(x0, y0, ex, ey)`` per cone times this
    is every sample point ``p0 + along e + across e_perp`` as (x, y) pairs -- the points
    of all particles as one matrix product instead of eight array operations."""
    S, K = along.shape
    m = np.zeros((S, 4, S, K, 2))
    for j in range(S):
        m[j, 0, j, :, 0] = 1.0
        m[j, 1, j, :, 1] = 1.0
        m[j, 2, j, :, 0] = along[j]
        m[j, 2, j, :, 1] = across[j]
        m[j, 3, j, :, 0] = -across[j]
        m[j, 3, j, :, 1] = along[j]
    return m.reshape(4 * S, 2 * S * K).astype(np.float32)


def _orient_matrix(k_cos: np.ndarray, k_sin: np.ndarray) -> np.ndarray:
    """(2 S, 2 S Kc) float32: ``(cos 2a, sin 2a)`` of each cone's axis times this is each
    contour point's orientation weights on the edge map's (cos, sin) of the doubled
    gradient angle: first all ``k_cos cos2 - k_sin sin2``, then all ``k_cos sin2 +
    k_sin cos2`` (eq. 8's oriented chamfer, see :class:`_Coeffs`)."""
    S, K = k_cos.shape
    m = np.zeros((2, S, 2, S, K))
    for j in range(S):
        m[0, j, 0, j] = k_cos[j]
        m[1, j, 0, j] = -k_sin[j]
        m[0, j, 1, j] = k_sin[j]
        m[1, j, 1, j] = k_cos[j]
    return m.reshape(2 * S, 2 * S * K).astype(np.float32)


def _chain_frames(post_w: np.ndarray, pl: _ChainPlan, direction: int
                  ) -> tuple[np.ndarray, ...]:
    """Cone origins (x0, y0) and unit axes (ex, ey), (N, S) float32, of one limb at N
    working-scale postures: :func:`_chain_axes` with the foot's cone in closed form (the
    sole turned :data:`body.FOOT_TILT_DEG` from the ankle -> toe line, the cone's axis a
    fixed turn from the sole)."""
    r = (post_w[:, 2:] @ pl.mix + pl.off).astype(np.float32)
    ex = np.sin(r)
    if direction < 0:
        ex = -ex
    ey = np.cos(r)
    L = pl.lengths
    x0 = np.empty_like(ex)
    y0 = np.empty_like(ey)
    x0[:, 0] = post_w[:, 0] + direction * pl.root_dx if pl.root_dx else post_w[:, 0]
    y0[:, 0] = post_w[:, 1] + pl.root_dy
    x0[:, 1] = x0[:, 0] + L[0] * ex[:, 0]
    y0[:, 1] = y0[:, 0] + L[0] * ey[:, 0]
    if pl.leg:
        ax, ay = x0[:, 1] + L[1] * ex[:, 1], y0[:, 1] + L[1] * ey[:, 1]   # the ankle
        tx, ty = ax + L[2] * ex[:, 2], ay + L[2] * ey[:, 2]               # the toe tip
        th = r[:, 2] + np.float32(np.radians(FOOT_TILT_DEG))
        st, ct = np.sin(th), np.cos(th)
        ux, uy = (st if direction > 0 else -st), ct                       # heel -> toe
        upx, upy = (ct if direction > 0 else -ct), -st                    # toward the ankle
        (r0, _), (ca, cb) = pl.foot_r, pl.foot_e
        x0[:, 2] = tx - pl.sole * ux + r0 * upx
        y0[:, 2] = ty - pl.sole * uy + r0 * upy
        ex[:, 2] = ca * ux + cb * upx
        ey[:, 2] = ca * uy + cb * upy
    return x0, y0, ex, ey


def _shoulder_offset(shape_w: BodyShape) -> tuple[float, float]:
    """The shoulder joint from the pelvis, (ahead in the walking direction, down) in
    pixels: ``trunk - shoulder_drop`` along the leaning trunk's axis
    (:func:`body.trunk_axis`)."""
    dx, dy = (shape_w.trunk - shape_w.shoulder_drop) * trunk_axis(shape_w.lean, 1)
    return float(dx), float(dy)


def _chain_errors(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray,
                  shape: BodyShape, direction: int, p: PefParams, lens: Lens | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`limb_errors` of a limb's context (no head, no shifts) from its plan: the
    same sample points, lookups and sums, with the constant parts precomputed and the
    region sums as one matrix product."""
    shape_w = _scaled(shape, feats.scale)
    pl = _chain_plan(shape_w, ctx.limb, ctx.template, p.orient)
    pw = _padded(postures, feats)
    n = len(pw)
    x0, y0, ex, ey = _chain_frames(pw, pl, direction)
    frames = _lens_frames(x0, y0, ex, ey, ctx.template.seg, lens, feats, direction)
    frames = frames.reshape(n, -1)                              # (N, 4 S)
    pts_i = (frames @ pl.m_i).reshape(n, -1, 2)                 # (N, S Ki, (x, y))
    gi = cv2.remap(ctx.imaps, pts_i, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    sums = gi.reshape(n, -1) @ pl.wmat                  # (N, 2): silhouette, residual
    outside = pl.area - sums[:, 0]
    covered = sums[:, 1]
    pts_c = (frames @ pl.m_c).reshape(n, -1, 2)
    gc = cv2.remap(ctx.cmaps, pts_c, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    o = np.concatenate([ex * ex - ey * ey, 2.0 * ex * ey], 1) @ pl.m_o if p.orient > 0 else None
    kc = pl.m_c.shape[1] // 2
    near = _nearness(gc, None if o is None else (o[:, :kc], o[:, kc:]), p, shape_w.height)
    vis = None
    if ctx.omap is not None:
        vis = 1.0 - cv2.remap(ctx.omap, pts_c, None, cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE).reshape(n, -1)
    return _errors(1.0 - near, vis, outside, covered, pl.area, ctx.R)


def _padded(postures: np.ndarray, feats: FrameFeatures) -> np.ndarray:
    """(N, 12) postures with (x, y) in the padded maps' pixels: :func:`to_working` plus
    the maps' one pixel of padding, as remap reads them."""
    pw = to_working(np.atleast_2d(postures), feats)
    pw[:, :2] += 1.0
    return pw


def _nearness(gc: np.ndarray, orient_w: tuple[np.ndarray, np.ndarray] | None, p: PefParams,
              height: float) -> np.ndarray:
    """1 - each contour point's oriented truncated chamfer cost (eq. 8), from its edge
    lookups ``gc`` (N, K, 3: distance, cos and sin of the doubled gradient angle) and its
    orientation weights on those (N, K) each, None without the orientation term."""
    tau = np.float32(p.tau_frac * height)
    near = 1.0 - np.minimum(gc[..., 0], tau) * (1.0 / tau)
    if orient_w is not None:
        near = near * ((1.0 - 0.5 * p.orient) + gc[..., 1] * orient_w[0]
                       + gc[..., 2] * orient_w[1])
    return near


def _errors(cost: np.ndarray, vis: np.ndarray | None, outside: np.ndarray,
            covered: np.ndarray, area: float, R: float) -> tuple[np.ndarray, np.ndarray]:
    """E_b and E_r from the contour points' costs (N, K) and visibility (None: all
    visible), and the region's model area off the silhouette and residual area
    explained, both (N,)."""
    if vis is None:
        eb_num = cost.sum(1)
        eb_den = np.full(len(cost), float(cost.shape[1]))
    else:
        eb_num = np.einsum("ij,ij->i", vis, cost)
        eb_den = vis.sum(1)
    # np.clip's values by a minimum and a maximum (its dispatch costs more than both)
    e_r = np.minimum(np.maximum((outside + R - np.minimum(covered, R)) / (area + R), 0.0), 1.0)
    e_b = np.where(eb_den >= 3, eb_num / np.maximum(eb_den, 1e-9), 0.5)
    return e_b.astype(float), e_r.astype(float)


@dataclass(frozen=True)
class _BodyPlan:
    """The whole-body context's constants (trunk, near arm, both legs and the head):
    where each cone's sample points sit on it, the region weights of every interior
    point (the head's 25 included), and the head's fixed outline normals."""

    shape_w: BodyShape
    seg: tuple            # the template's segment indices (SEGMENTS order)
    chains: tuple         # (limb, _ChainPlan, [positions of its cones in seg])
    trunk_pos: int | None
    trunk_e: tuple        # the trunk cone's unit axis (pelvis -> neck), image pixels
    head_i: np.ndarray    # (25, 2) head interior offsets from the pelvis
    head_c: np.ndarray    # (12, 2) head outline offsets from the pelvis
    head_pc: np.ndarray   # (12,) orientation coefficients of the head outline
    head_ps: np.ndarray
    w: np.ndarray         # (S * Ki + 25,) region weight of every interior point
    area: float           # the model's area (cones and head disc)
    m_i: np.ndarray       # as _ChainPlan's
    m_c: np.ndarray
    m_o: np.ndarray


def _body_plan(shape_w: BodyShape, t: Template, orient: float, direction: int) -> _BodyPlan:
    """The cached :class:`_BodyPlan` of the whole-body context (:func:`body_context`)."""
    key = ("body", id(shape_w), id(t), orient, direction)
    hit = _PLANS.get(key)
    if hit is not None and hit.shape_w is shape_w:
        return hit
    if len(_PLANS) > 256:
        _PLANS.clear()
    seg = tuple(int(i) for i in t.seg)
    radii = _seg_radii(t, shape_w)
    c = _coefficients(t, radii, orient)
    f32 = np.float32
    L = np.empty(len(seg), f32)
    chains = []
    for limb, segs in LIMB_SEGMENTS.items():
        pos = [seg.index(SEGMENT_NAMES.index(n)) for n in segs if SEGMENT_NAMES.index(n) in seg]
        if not pos:
            continue
        if len(pos) != len(segs):
            raise ValueError(f"the body context holds part of {limb} only")
        pl = _chain_plan(shape_w, limb, _template(segs, PefParams(), dense=True), orient)
        lens = pl.lengths.copy()
        if pl.leg:
            lens[2] = _foot_cone_length(shape_w)
        L[pos] = lens
        chains.append((limb, pl, pos))
    trunk = SEGMENT_NAMES.index("trunk")
    trunk_pos = seg.index(trunk) if trunk in seg else None
    if trunk_pos is not None:
        L[trunk_pos] = shape_w.trunk
    along = c.U * L[:, None] + c.A
    ki = c.ki
    area = L * (radii[:, 0] + radii[:, 1])
    hr = shape_w.head_radius
    up = trunk_axis(shape_w.lean, direction)
    hc = (shape_w.trunk + shape_w.neck + hr) * up
    ring = _RING.astype(float)
    offs = np.concatenate([[[0.0, 0.0]], 0.45 * hr * ring, 0.8 * hr * ring])
    ha = np.pi * hr ** 2
    w = np.concatenate([np.repeat(area / ki, ki), np.full(len(offs), ha / len(offs))])
    phi2 = 2.0 * np.arctan2(ring[:, 1], ring[:, 0])
    plan = _BodyPlan(
        shape_w, seg, tuple(chains), trunk_pos, tuple(float(v) for v in up),
        (offs + hc).astype(f32), (hr * ring + hc).astype(f32),
        (0.5 * orient * np.cos(phi2)).astype(f32), (0.5 * orient * np.sin(phi2)).astype(f32),
        w.astype(f32), float(area.sum() + ha),
        _point_matrix(along[:, :ki], c.B[:, :ki]), _point_matrix(along[:, ki:], c.B[:, ki:]),
        _orient_matrix(c.k_cos, c.k_sin))
    _PLANS[key] = plan
    return plan


def _body_errors(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray,
                 shape: BodyShape, direction: int, p: PefParams,
                 shifts: np.ndarray | None, lens: Lens | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`limb_errors` of the whole-body context from its plan: the cones' frames
    from the limbs' chains (the trunk upright above the pelvis, the head above it), the
    head's points among the cones', two lookups in all."""
    shape_w = _scaled(shape, feats.scale)
    bp = _body_plan(shape_w, ctx.template, p.orient, direction)
    pw = _padded(postures, feats)
    if shifts is not None and len(pw) != 1:
        raise ValueError("shifts need exactly one posture")
    n = len(pw)
    kc = bp.m_c.shape[1] // 2
    # the search's fine grid asks the coarse grid's posture again: its points are kept
    # on the context with the plan (which holds the body and the orientation weight)
    # and the posture they belong to
    key = pw.tobytes() if shifts is not None else None
    hit = getattr(ctx, "_points", None)
    if key is not None and hit is not None and hit[0] is bp and hit[1] == key:
        pts_i, pts_c, pc, ps = hit[2]
    else:
        pts_i, pts_c, pc, ps = _body_points(bp, pw, direction, p.orient > 0)
        if key is not None:
            ctx._points = (bp, key, (pts_i, pts_c, pc, ps))
    if lens is not None and not lens.is_flat():   # each side's limbs through the lens
        S = len(bp.seg)
        pts_i = _through_lens(pts_i, bp.seg, bp.m_i.shape[1] // (2 * S), lens, feats, direction)
        pts_c = _through_lens(pts_c, bp.seg, bp.m_c.shape[1] // (2 * S), lens, feats, direction)
    if shifts is not None:   # one posture at G positions: its points moved alike
        sh = (np.asarray(shifts, np.float32) * np.float32(feats.scale))[:, None, :]
        pts_i, pts_c = pts_i + sh, pts_c + sh
        n = len(sh)
    gi = cv2.remap(ctx.imaps, pts_i, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    outside = bp.area - gi[..., 0] @ bp.w
    covered = gi[..., 1] @ bp.w
    gc = cv2.remap(ctx.cmaps, pts_c, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    near = _nearness(gc, (pc, ps) if p.orient > 0 else None, p, shape_w.height)
    vis = None
    if ctx.omap is not None:   # the head's outline counts whole, as in _generic_errors
        vis = np.ones(near.shape, np.float32)
        vis[:, :kc] = 1.0 - cv2.remap(ctx.omap, np.ascontiguousarray(pts_c[:, :kc]), None,
                                      cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_REPLICATE).reshape(n, -1)
    return _errors(1.0 - near, vis, outside, covered, bp.area, ctx.R)


def lean_errors(feats: FrameFeatures, ctx: LimbContext, posture: np.ndarray,
                shape: BodyShape, direction: int, leans: np.ndarray,
                p: PefParams = PefParams()) -> tuple[np.ndarray, np.ndarray]:
    """E_b and E_r (each (L,)) of one posture with the trunk at each of L leans (deg),
    for a whole-body context without arms, in one pass.

    :func:`limb_errors` with ``shape.leaning(lean)`` for each lean -- but a lean moves
    only the trunk's cone, which turns rigidly about the pelvis by ``dir * lean`` (its
    points' edge orientations by twice that, in the doubled angle), and the head disc,
    which moves with the trunk's top without turning.  So the upright points are placed
    once, moved L ways, and looked up by two ``remap`` calls (the tracker scores five
    leans every other frame, :meth:`Tracker._update_lean`).  Arms would move with the
    shoulders, which this does not do: a context with an arm is refused.
    """
    upright = shape if shape.lean == 0.0 else shape.leaning(0.0)
    shape_w = _scaled(upright, feats.scale)
    bp = _body_plan(shape_w, ctx.template, p.orient, direction)
    if any(limb.endswith("arm") for limb, _, _ in bp.chains):
        raise ValueError("lean_errors: the context holds an arm, whose shoulder leans too")
    pw = _padded(np.atleast_2d(posture)[:1], feats)
    pts_i, pts_c, pc, ps = _body_points(bp, pw, direction, p.orient > 0)
    phi = np.radians(np.asarray(leans, dtype=np.float64)) * direction
    n = len(phi)
    c, s_ = np.cos(phi).astype(np.float32)[:, None], np.sin(phi).astype(np.float32)[:, None]
    pel = pw[0, :2].astype(np.float32)
    S = len(bp.seg)
    ki, kc = bp.m_i.shape[1] // (2 * S), bp.m_c.shape[1] // (2 * S)
    hc = bp.head_c.mean(0)   # the head's centre from the pelvis (its outline is a ring)
    head_d = np.stack([c[:, 0] * hc[0] - s_[:, 0] * hc[1],
                       s_[:, 0] * hc[0] + c[:, 0] * hc[1]], -1) - hc   # (L, 2)

    def moved(pts: np.ndarray, k: int) -> np.ndarray:
        out = np.repeat(pts, n, axis=0)
        if bp.trunk_pos is not None:   # the trunk's cone turns about the pelvis
            sl = slice(bp.trunk_pos * k, (bp.trunk_pos + 1) * k)
            d = pts[0, sl] - pel
            out[:, sl, 0] = pel[0] + c * d[:, 0] - s_ * d[:, 1]
            out[:, sl, 1] = pel[1] + s_ * d[:, 0] + c * d[:, 1]
        out[:, S * k:] += head_d[:, None, :]   # the head moves with it
        return out

    pi, pcn = moved(pts_i, ki), moved(pts_c, kc)
    gi = cv2.remap(ctx.imaps, pi, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    outside = bp.area - gi[..., 0] @ bp.w
    covered = gi[..., 1] @ bp.w
    gc = cv2.remap(ctx.cmaps, pcn, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    ow = None
    if pc is not None:   # the trunk's doubled orientation angle turns by twice the lean
        pcs, pss = np.repeat(pc, n, 0), np.repeat(ps, n, 0)
        if bp.trunk_pos is not None:
            sl = slice(bp.trunk_pos * kc, (bp.trunk_pos + 1) * kc)
            c2, s2 = c * c - s_ * s_, 2.0 * s_ * c
            pcs[:, sl] = c2 * pc[0, sl] - s2 * ps[0, sl]
            pss[:, sl] = s2 * pc[0, sl] + c2 * ps[0, sl]
        ow = (pcs, pss)
    near = _nearness(gc, ow, p, shape_w.height)
    vis = None
    if ctx.omap is not None:   # the head's outline counts whole, as in _body_errors
        vis = np.ones(near.shape, np.float32)
        vis[:, :S * kc] = 1.0 - cv2.remap(ctx.omap, np.ascontiguousarray(pcn[:, :S * kc]), None,
                                          cv2.INTER_LINEAR,
                                          borderMode=cv2.BORDER_REPLICATE).reshape(n, -1)
    return _errors(1.0 - near, vis, outside, covered, bp.area, ctx.R)


def _body_points(bp: "_BodyPlan", pw: np.ndarray, direction: int, orient: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The whole body's interior and contour sample points (N, K, 2) of N padded
    postures, and the contour points' orientation weights (N, Kc) each (None without
    the orientation term)."""
    n = len(pw)
    S = len(bp.seg)
    x0 = np.empty((n, S), np.float32)
    y0 = np.empty_like(x0)
    ex = np.empty_like(x0)
    ey = np.empty_like(x0)
    for _, pl, pos in bp.chains:
        x0[:, pos], y0[:, pos], ex[:, pos], ey[:, pos] = _chain_frames(pw, pl, direction)
    if bp.trunk_pos is not None:
        j = bp.trunk_pos
        x0[:, j], y0[:, j], ex[:, j], ey[:, j] = pw[:, 0], pw[:, 1], *bp.trunk_e
    frames = np.stack([x0, y0, ex, ey], -1).reshape(n, -1)
    pel = pw[:, None, :2].astype(np.float32)
    pts_i = np.concatenate([(frames @ bp.m_i).reshape(n, -1, 2), pel + bp.head_i], 1)
    pts_c = np.concatenate([(frames @ bp.m_c).reshape(n, -1, 2), pel + bp.head_c], 1)
    pc = ps = None
    if orient:
        kc = bp.m_c.shape[1] // 2
        o = np.concatenate([ex * ex - ey * ey, 2.0 * ex * ey], 1) @ bp.m_o
        pc = np.concatenate([o[:, :kc], np.broadcast_to(bp.head_pc, (n, len(bp.head_pc)))], 1)
        ps = np.concatenate([o[:, kc:], np.broadcast_to(bp.head_ps, (n, len(bp.head_ps)))], 1)
    return pts_i, pts_c, pc, ps


def limb_errors(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray,
                shape: BodyShape, direction: int, p: PefParams = PefParams(),
                shifts: np.ndarray | None = None,
                lens: Lens | None = None) -> tuple[np.ndarray, np.ndarray]:
    """E_b and E_r (each (N,), in [0, 1]) for N postures in video pixels.

    ``lens``: her sides at their depths (:class:`~mocap_bench.pinhole.Lens`), each side's
    limbs scaled about the principal point; None: the one-plane body.

    ``shifts`` (G, 2), video pixels: evaluate one posture moved by each shift instead
    (G results), as the global-position search does -- the sample points are placed once
    and translated, since a shift of (x, y) moves every point alike.

    The hot path of the tracker: every sample point of every particle is placed by one
    affine map per cone (:func:`_points`), looked up by two ``remap`` calls (interior:
    silhouette and residual; contour: edge distance and orientation), and reduced per
    particle.  The orientation agreement ``cos^2`` of eq. 8's oriented chamfer is formed
    from the cone's doubled axis angle and the point's fixed doubled normal offset, so no
    normals are computed.

    A limb's context and the whole-body context take their fast paths
    (:func:`_chain_errors`, :func:`_body_errors`: the same points and sums, their
    constants kept from call to call); :func:`_generic_errors` is the reference they are
    tested against, and serves any other context.
    """
    if not ctx.head and shifts is None:
        return _chain_errors(feats, ctx, postures, shape, direction, p, lens)
    if ctx.head and _is_body(ctx.template):
        return _body_errors(feats, ctx, postures, shape, direction, p, shifts, lens)
    return _generic_errors(feats, ctx, postures, shape, direction, p, shifts, lens)


def _generic_errors(feats: FrameFeatures, ctx: LimbContext, postures: np.ndarray,
                    shape: BodyShape, direction: int, p: PefParams = PefParams(),
                    shifts: np.ndarray | None = None, lens: Lens | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`limb_errors` of any context, from the keypoints (or the limb's chain)."""
    shape_w, radii, (x0, y0, ex, ey, L), kps = _cones(feats, ctx, postures, shape, direction)
    c = _coefficients(ctx.template, radii, p.orient)
    x, y = _points(x0, y0, ex, ey, L, c)
    if lens is not None and not lens.is_flat():   # each side's limbs through the lens
        k = lens.segment_scales(direction)[..., np.asarray(ctx.template.seg, int)]
        x, y = scale_points(x, y, k, _lens_centre(lens, feats))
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
        ring = _RING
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
            direction: int, p: PefParams = PefParams(), shifts: np.ndarray | None = None,
            lens: Lens | None = None) -> np.ndarray:
    """log PEF (eq. 8) of N postures: ``-(a E_b + (1 - a) E_r) / s^2``, shape (N,)
    (or (G,) for one posture at G ``shifts``, see :func:`limb_errors`; ``lens``: her
    sides at their depths, :class:`~mocap_bench.pinhole.Lens`)."""
    e_b, e_r = limb_errors(feats, ctx, postures, shape, direction, p, shifts, lens)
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
