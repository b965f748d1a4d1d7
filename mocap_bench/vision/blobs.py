"""Choosing and following the walker's blob among everything that moves.

Fragments of one person (a head split from the body by a dark collar, a hand) are
grouped by labelling a vertically dilated copy of the mask.  During start-up every blob
is followed as a candidate; the walker is the candidate that, over ``confirm`` frames,
is person-shaped (taller than wide, a head narrower than what is below it), fully
inside the frame and moving steadily
sideways -- a person jumping on the spot or a tree swaying is not.  Once chosen, the
walker is followed by a constant-velocity prediction with a size gate, so that another
person passing by (the real video's second man at frame ~190) does not hijack it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np


@dataclass
class Blob:
    """One connected foreground group (pixel coordinates of the mask it came from)."""

    x0: int
    y0: int
    x1: int       # exclusive
    y1: int
    area: int
    cx: float
    cy: float
    label: int | tuple[int, ...]
    head_frac: float = float("nan")  # see :func:`head_fraction`
    legs_gap: bool = False  # parts joined across a leg-length gap (:func:`join_stacked`)

    @property
    def w(self) -> int:
        return self.x1 - self.x0

    @property
    def h(self) -> int:
        return self.y1 - self.y0


def find_blobs(mask: np.ndarray, min_area: int, join_px: int = 4,
               offset: tuple[int, int] = (0, 0), stacked: bool = True,
               person_h: float | None = None) -> tuple[list[Blob], "BlobLabels"]:
    """Foreground groups of a 0/1 mask with at least ``min_area`` pixels, and their labels.

    Grouping runs at half resolution (a 2x2 max-pool of the mask, dilated vertically by
    ``join_px`` so that a head or hand split from the body joins it); each group's
    area and centroid count the original pixels of the pooled mask.  ``offset`` (x, y)
    is where ``mask`` sits in the frame: blob coordinates are frame coordinates.
    ``stacked``: groups one above the other are then joined (:func:`join_stacked`;
    ``person_h``, the walker's expected height in these pixels, lets parts whose union
    is person-sized join across a wider gap).
    """
    ox, oy = offset
    H, W = mask.shape
    small = cv2.resize(mask, ((W + 1) // 2, (H + 1) // 2), interpolation=cv2.INTER_AREA) > 0
    small = small.astype(np.uint8)
    kx, ky = max(1, join_px // 4), max(1, join_px)
    k = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * kx + 1, 2 * ky + 1))
    joined = cv2.dilate(small, k)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(joined, connectivity=8)
    labels = BlobLabels(lab, small, offset)
    blobs: list[Blob] = []
    if n <= 1:
        return blobs, labels
    ys, xs = np.nonzero(small)
    lv = lab[ys, xs]
    area = np.bincount(lv, minlength=n) * 4
    sx = np.bincount(lv, weights=xs, minlength=n)
    sy = np.bincount(lv, weights=ys, minlength=n)
    h2, w2 = small.shape
    for L in np.flatnonzero(area >= min_area):
        if L == 0:
            continue
        x, y, w, h, _ = stats[L]
        if x > 0 and y > 0 and x + w < w2 and y + h < h2:
            # the dilation grew the group's box by the kernel's half sizes
            x0, y0, x1, y1 = x + kx, y + ky, x + w - kx, y + h - ky
        else:
            # ... less where a border clipped it: the group's own pixels' box (a walker
            # whose feet were within the kernel of the frame's bottom was given the
            # bottom row as her soles: 6 % too tall on a tuning walk)
            inl = lv == L
            gy, gx = ys[inl], xs[inl]
            x0, y0, x1, y1 = int(gx.min()), int(gy.min()), int(gx.max()) + 1, int(gy.max()) + 1
        c = area[L] / 4
        hf = _group_head_fraction(lab, small, (int(L),), (x0, y0, x1, y1))
        blobs.append(Blob(int(2 * x0) + ox, int(2 * y0) + oy, int(min(W, 2 * max(x1, x0 + 1))) + ox,
                          int(min(H, 2 * max(y1, y0 + 1))) + oy, int(area[L]),
                          float(2 * sx[L] / c + 0.5) + ox, float(2 * sy[L] / c + 0.5) + oy, int(L),
                          hf))
    if stacked and len(blobs) > 1:
        blobs = join_stacked(blobs, person_h=person_h)
        for k, b in enumerate(blobs):
            if isinstance(b.label, tuple):   # its shape, as for one group
                box = ((b.x0 - ox) // 2, (b.y0 - oy) // 2, (b.x1 - ox + 1) // 2,
                       (b.y1 - oy + 1) // 2)
                blobs[k] = replace(b, head_frac=_group_head_fraction(lab, small, b.label, box))
    return blobs, labels


def _group_head_fraction(lab: np.ndarray, small: np.ndarray, labels: tuple[int, ...],
                         box: tuple[int, int, int, int]) -> float:
    """:func:`head_fraction` of the groups ``labels`` inside ``box`` (half-resolution
    x0, y0, x1, y1): one group's, or stacked parts joined into one."""
    x0, y0, x1, y1 = box
    return head_fraction(_in_labels(lab[y0:y1, x0:x1], labels) & (small[y0:y1, x0:x1] > 0))


def _in_labels(lab: np.ndarray, labels: tuple[int, ...]) -> np.ndarray:
    """``np.isin(lab, labels)``; one label (the usual blob) by one comparison, which
    costs a small part of ``isin``'s general path."""
    return lab == labels[0] if len(labels) == 1 else np.isin(lab, labels)


def _her_shape(b: Blob, wide: float) -> bool:
    """A blob shaped like the walker alone: narrower than a merge (``wide``) and, when it
    is one group, a head narrower than what is below it (:func:`head_fraction` under
    0.6, as a walker's own blob in :meth:`BlobFollower._follow`).  Not her height: a
    silhouette that loses her legs in low contrast is still her."""
    return b.w < wide and not (np.isfinite(b.head_frac) and b.head_frac >= 0.6)


def join_stacked(blobs: list[Blob], max_gap: float = 0.35, min_overlap: float = 0.3,
                 person_h: float | None = None, person_gap: float = 0.5,
                 person_max: float = 1.2) -> list[Blob]:
    """Groups one above the other joined into one blob: a person whose trousers (or
    shorts, or shirt) match the background falls apart into a trunk and a pair of legs,
    with a gap of up to a third of either part's height between them, and the trunk
    alone is person-shaped -- it was chosen as the walker, 37 % too short (issue 12,
    the ``matched`` look).  Joined when they overlap along x by ``min_overlap`` of the
    narrower and the vertical gap is under ``max_gap`` times the taller part's height.
    Side by side (two people, a person and a pole) is never joined.

    ``person_h``: the walker's expected height (the set-up's estimate, or the followed
    walker's).  Trousers that match both the wall and the floor leave only a trunk and
    a pair of shoes, a leg's length apart (a quarter to half of her height: tuning walk
    226 low_contrast, where no blob was ever person-shaped and nobody was tracked); two
    such parts are joined too when the gap is under ``person_gap`` of that height and
    their union is no taller than ``person_max`` of it -- the union is then the size of
    the person being looked for, which a trunk over an unrelated blob seldom is.  Such a
    blob is marked ``legs_gap``: its silhouette does not show her legs.
    """
    out = sorted(blobs, key=lambda b: b.y0)
    merged = True
    while merged and len(out) > 1:
        merged = False
        for i in range(len(out)):
            for j in range(len(out)):
                a, b = out[i], out[j]
                if i == j or not (a.y0 <= b.y0 and a.cy < b.cy):
                    continue
                ox = min(a.x1, b.x1) - max(a.x0, b.x0)
                gap = b.y0 - a.y1
                close = gap <= max_gap * max(a.h, b.h)
                apart = (not close and person_h is not None and gap <= person_gap * person_h
                         and max(a.y1, b.y1) - min(a.y0, b.y0) <= person_max * person_h)
                if ox >= min_overlap * min(a.w, b.w) and (close or apart) and b.y1 > a.y1:
                    u = _union([a, b])
                    if apart or a.legs_gap or b.legs_gap:
                        u = replace(u, legs_gap=True)
                    out = [x for k, x in enumerate(out) if k not in (i, j)] + [u]
                    merged = True
                    break
            if merged:
                break
    return sorted(out, key=lambda b: b.y0)


def _grows_steadily(h: np.ndarray, rate: float = 0.005, r2: float = 0.8) -> bool:
    """Whether blob heights ``h`` (one per frame, at least 10) grow or shrink by more
    than ``rate`` per frame along a straight line of log height that explains ``r2``
    of their variance: someone walking toward or away from the camera.  A side-view
    walker's height swings by ~2 % over a step and jumps where parts join the blob, so
    it neither trends nor fits a line."""
    if len(h) < 10 or np.any(h <= 0):
        return False
    y = np.log(h)
    t = np.arange(len(y)) - (len(y) - 1) / 2.0
    slope = float(t @ (y - y.mean()) / (t @ t))
    ss = float(np.sum((y - y.mean()) ** 2))
    fit = slope * slope * float(t @ t)
    return abs(slope) > rate and ss > 0 and fit / ss >= r2


def head_fraction(m: np.ndarray, top: float = 0.1) -> float:
    """The widest extent of a blob's top ``top`` of rows over its widest extent overall.

    A person's top is her head, 0.13 of her height across in side view, under the
    torso and arms (0.2-0.3) and the legs in stride (up to 0.45): below 0.8, and well
    below within a step.  A panel, a door or a pole carried past is as wide at the top
    as anywhere: about 1.  ``m``: the blob's boolean mask in its box.
    """
    rows = np.flatnonzero(m.any(axis=1))
    if rows.size < 5:
        return float("nan")
    m = m[rows[0]:rows[-1] + 1]
    any_ = m.any(axis=1)
    first = np.argmax(m, axis=1)
    last = m.shape[1] - 1 - np.argmax(m[:, ::-1], axis=1)
    ext = np.where(any_, last - first + 1, 0)
    k = max(1, int(round(top * len(ext))))
    return float(ext[:k].max() / max(ext.max(), 1))


@dataclass
class BlobLabels:
    """Half-resolution group labels; :meth:`mask_of` gives one group's full-resolution mask."""

    lab: np.ndarray
    small: np.ndarray
    offset: tuple[int, int] = (0, 0)

    def mask_of(self, blob: Blob, full: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
        """0/1 mask of ``blob``'s pixels of the full-resolution mask ``full`` inside ``box``.

        ``full`` and the labels cover the same region (at ``offset``); ``box`` is in frame
        coordinates and is clipped to that region (outside: no pixels).
        """
        ox, oy = self.offset
        bx0, by0, bx1, by1 = box
        H, W = full.shape
        x0, y0 = max(0, bx0 - ox), max(0, by0 - oy)
        x1, y1 = min(W, bx1 - ox), min(H, by1 - oy)
        out = np.zeros((by1 - by0, bx1 - bx0), np.uint8)
        if x1 <= x0 or y1 <= y0:
            return out
        labels = blob.label if isinstance(blob.label, tuple) else (blob.label,)
        sub = _in_labels(self.lab[y0 // 2:(y1 + 1) // 2 + 1, x0 // 2:(x1 + 1) // 2 + 1], labels)
        up = np.repeat(np.repeat(sub, 2, axis=0), 2, axis=1)
        sy_, sx_ = y0 - 2 * (y0 // 2), x0 - 2 * (x0 // 2)
        up = up[sy_:sy_ + (y1 - y0), sx_:sx_ + (x1 - x0)]
        out[y0 + oy - by0:y1 + oy - by0, x0 + ox - bx0:x1 + ox - bx0] = full[y0:y1, x0:x1] & up
        return out


def person_fill(b: Blob) -> bool:
    """A person fills well under her box (limbs apart, head narrower than shoulders); a
    panel, a door or a box fills it almost completely."""
    return b.area < 0.8 * b.w * b.h


def _union(parts: list[Blob]) -> Blob:
    """One blob made of several groups (area-weighted centroid, joint box, all labels)."""
    if len(parts) == 1:
        return parts[0]
    area = sum(b.area for b in parts)
    labels: tuple[int, ...] = ()
    for b in parts:
        labels += b.label if isinstance(b.label, tuple) else (b.label,)
    return Blob(min(b.x0 for b in parts), min(b.y0 for b in parts), max(b.x1 for b in parts),
                max(b.y1 for b in parts), area, sum(b.cx * b.area for b in parts) / area,
                sum(b.cy * b.area for b in parts) / area, labels)


@dataclass
class _Track:
    blobs: list = field(default_factory=list)
    frames: list = field(default_factory=list)
    misses: int = 0


class BlobFollower:
    """Pick the walker's blob at start-up and follow it frame to frame.

    Parameters
    ----------
    frame_size : (width, height) of the masks.
    confirm : frames a candidate needs before it can be chosen.
    max_misses : frames the walker may vanish (occlusion) before it is declared lost.
    expected_height : the walker's height estimated at set-up; smaller candidates (people
        farther away) are not chosen.
    fps : the video's frame rate (the walking tests are per 1/25 s).
    max_head_frac : a candidate whose top is this wide (relative to its widest row, see
        :func:`head_fraction`) in most of its last ``5 confirm`` frames is not a person
        (nor is a walker who has been that shape for ``2 confirm`` frames).
    rigid : a candidate whose width changed by less than this factor over its last
        ``2 confirm`` frames (at 25 fps) is rigid (a panel carried past beside her): it
        is not chosen while another person-shaped candidate is in view.
    memory_frames : for this many frames after losing the walker, only a candidate with
        her direction, pace and size can replace her (an occluder moving the other way
        cannot); after that, whoever walks is the walker -- but once she has walked out
        of the frame, only someone who walks in from a side (a bystander already in the
        frame who starts moving is not the next walker).
    """

    def __init__(self, frame_size: tuple[int, int], confirm: int = 6, max_misses: int = 8,
                 min_height_frac: float = 0.12, expected_height: float | None = None,
                 memory_frames: int = 25, max_head_frac: float = 0.8, fps: float = 25.0,
                 person: int = 1, min_wide: float = 0.6, narrow: float = 0.3,
                 min_part: float = 0.6, rigid: float = 1.1):
        self.W, self.H = frame_size
        # her pieces side by side, up to ``min_wide`` of her height across, are not
        # "something merged with her" when her clean blobs' median width was under
        # ``narrow`` of it (part of her hidden when they were measured; see _follow)
        self.min_wide = min_wide
        self.narrow = narrow
        # a blob of under ``min_part`` of her clean blobs' upper-quartile area (over the
        # last two seconds) is a part of her: she is going behind something
        self.min_part = min_part
        self.area_frames = max(1, int(round(2.0 * fps)))
        # the walking tests below are per 25-fps step: at 60 or 120 fps a walker moves a
        # fraction of a pixel per frame and the centroid's jitter swamps it, so a
        # candidate is judged on every ``step``-th frame (1/25 s apart)
        self.step = max(1, int(round(fps / 25.0)))
        self.max_head_frac = max_head_frac
        self.rigid = rigid
        self.panel = 0  # consecutive followed frames shaped like a panel
        self.confirm = confirm
        self.max_misses = max_misses
        self.min_h = min_height_frac * self.H
        if expected_height and person <= 1:
            # the set-up's estimate of the (tallest) walker's height, in the same pixels;
            # another walker (``person`` > 1) may be smaller
            self.min_h = max(self.min_h, 0.6 * expected_height)
        self.tracks: list[_Track] = []
        self.walker: _Track | None = None
        self.vx = 0.0
        self.vy = 0.0
        self.height = 0.0
        self.frame = -1
        self.memory: tuple[float, float] | None = None  # (vx, height) of a lost walker
        self.pace_known = True  # her pace in memory was measured on clean frames
        self.merged_run = 0     # consecutive followed frames with something merged with her
        self.memory_frames = memory_frames
        self.clean_widths: list[int] = []
        self.clean_areas: list[int] = []
        self.lost_frame = -1
        self.occluded = False
        self.last_seen: tuple[float, int] | None = None  # (cx, frame) of her last blob
        self.exited = False  # the walker left through a side of the frame
        # frames in which a person-shaped candidate grew or shrank steadily on the spot:
        # someone walking toward or away from the camera (not a side view)
        self.frontal = 0
        # which walker to follow when several walk at once: 1 = the tallest, 2 = the next
        self.person = max(1, int(person))
        self.most_walkers = 0  # the most walkers seen eligible at once (for the error)
        self.backward = 0      # consecutive frames her own blob moved the other way
        self.lost_cx: float | None = None  # where a lost walker was last seen alone
        # frames in which a tall candidate walked steadily sideways with its top on the
        # frame's top edge (her head cut off: not eligible, and said when nobody is
        # tracked); and of the frames she was followed, those her blob touched the top
        # or the bottom edge (summary.json ``cut_by_frame``)
        self.cut_top = 0
        self.followed = 0
        self.edge_frames = {"top": 0, "bottom": 0}

    # -- helpers --------------------------------------------------------------------------
    def _person_like(self, b: Blob) -> bool:
        return b.h >= self.min_h and b.h >= 0.9 * b.w and person_fill(b)

    def _inside(self, b: Blob) -> bool:
        m = 2
        return b.x0 > m and b.x1 < self.W - m and b.y0 > m

    def _at_border(self, b: Blob) -> bool:
        return b.x0 <= 2 or b.x1 >= self.W - 3

    def _score(self, t: _Track) -> float:
        """Steady sideways motion of a confirmed person-like candidate (0 = not eligible)."""
        n = (self.confirm - 1) * self.step + 1
        bs = t.blobs[-n:][::self.step]
        if len(t.blobs) < n or t.misses:
            return 0.0
        if all(b.y0 <= 2 and b.h >= self.min_h and b.x0 > 2 and b.x1 < self.W - 3 for b in bs):
            dx = np.diff([b.cx for b in bs])
            if np.all(np.sign(dx) == np.sign(dx.sum())) and abs(dx.mean()) >= 0.012 * bs[-1].h:
                self.cut_top += 1   # walking across with the top of her cut off
            return 0.0
        if not all(self._person_like(b) and self._inside(b) for b in bs):
            return 0.0
        hf = np.array([b.head_frac for b in t.blobs[-5 * self.confirm * self.step:]])
        if np.isfinite(hf).any() and np.nanmedian(hf) >= self.max_head_frac:
            return 0.0  # as wide at the top as below most of the time: a panel, not a person
        dx = np.diff([b.cx for b in bs])
        hs = np.array([b.h for b in bs])
        if np.any(np.sign(dx) != np.sign(dx.sum())) or abs(dx.mean()) < 0.012 * hs.mean():
            # a walker covers > 1 % of her height per frame, always the same way; one who
            # grows (or shrinks) steadily instead walks toward (away from) the camera
            # (one reversal allowed: a part joining or leaving the blob for a frame)
            if (abs(dx.mean()) < 0.012 * hs.mean()
                    and np.mean(np.diff(hs) * (hs[-1] - hs[0]) >= 0) >= 0.75
                    and abs(hs[-1] / hs[0] - 1.0) > 0.01 * (len(hs) - 1)):
                self.frontal += 1
            return 0.0
        if dx.std() > 0.6 * abs(dx.mean()):
            return 0.0  # ... at a steady pace (arms waved on the spot are not)
        if abs(bs[-1].cy - bs[0].cy) > 0.06 * hs.mean():
            return 0.0  # ... and at a steady height (jumping or crouching is not walking)
        if _grows_steadily(np.array([b.h for b in t.blobs[-3 * n:]], float)):
            # ... and the same size: one who grows by ~1 % a frame, steadily, walks toward
            # the camera, whatever her centroid does (parts of her joining and leaving
            # the blob move it sideways)
            self.frontal += 1
            return 0.0
        if self.memory is not None and self.frame - self.lost_frame > self.memory_frames:
            self.memory = None  # long gone: whoever walks next is the walker
        if self.memory is not None:  # re-finding a lost walker: same way, similar pace ...
            vx, h = self.memory
            # ... or the other way from where she was lost (she stood and turned round)
            turned = self.lost_cx is not None and abs(t.blobs[0].cx - self.lost_cx) < 0.5 * h
            ratio = dx.mean() / vx if vx else 0.0
            if not self.pace_known:   # her way, at any walking pace
                if abs(vx) > 0.003 * h and ratio <= 0 and not turned:
                    return 0.0
            elif not (0.5 < ratio < 2.0 or (turned and -2.0 < ratio < -0.5)):
                return 0.0
            if not (0.7 < hs.mean() / h < 1.4):
                return 0.0
        if hs.std() > 0.15 * hs.mean():
            return 0.0
        if self.exited and not self._at_border(t.blobs[0]):
            return 0.0  # she walked out of the frame: the next walker walks in
        return abs(dx.mean()) * hs.mean()

    def _rigid(self, t: _Track) -> bool:
        """As wide in every frame (within ``rigid``) over up to ``2 confirm`` frames (at
        25 fps): a rigid thing carried past, a panel or a board -- or a strip of her that
        a wide pole leaves.  A whole walker's stride widens and narrows her, over 0.48 s
        by 27-57 % on the real clip and five synthetic walks."""
        n = (2 * self.confirm - 1) * self.step + 1
        ws = np.array([b.w for b in t.blobs[-n:][::self.step]], float)
        return bool(ws.max() < self.rigid * ws.min())

    def predicted(self) -> tuple[float, float]:
        """Constant-velocity prediction from the last blob that was the walker alone.

        Sideways at her pace; up or down for one frame (1/25 s) at most: a side-view
        walker barely moves up or down, and her centroid's vertical pace is its jitter
        with her stride, or her top going behind something (4 px a frame on a tuning
        walk, which carried on through the merge after it until her box was off her).
        """
        b, k = self.anchor, self.frame + 1 - self.anchor_frame
        return b.cx + self.vx * k, b.cy + self.vy * min(k, self.step)

    # -- main -----------------------------------------------------------------------------
    def update(self, blobs: list[Blob]) -> Blob | None:
        """Feed one frame's blobs; return the walker's blob (None while choosing or lost)."""
        self.frame += 1
        if self.walker is not None:
            b = self._follow(blobs)
            if b is not None:
                self.followed += 1
                self.edge_frames["top"] += int(b.y0 <= 1)
                self.edge_frames["bottom"] += int(b.y1 >= self.H - 2)
            return b
        self.occluded = False
        self._associate(blobs)
        best = self._choose()
        if best is not None:
            self.walker = best
            bs = best.blobs[-self.confirm:]
            self.vx = float(np.mean(np.diff([b.cx for b in bs])))
            self.vy = 0.0
            self.height = float(np.median([b.h for b in bs]))
            self.tracks = []
            self.anchor, self.anchor_frame = best.blobs[-1], self.frame
            self.last_seen = (best.blobs[-1].cx, self.frame)
            self.exited = False
            self.panel = 0
            self.merged_run = 0
            self.clean_widths = [b.w for b in bs]
            self.clean_areas = [b.area for b in bs]
            return best.blobs[-1]
        return None

    def _choose(self) -> _Track | None:
        """The candidate to follow: of those walking steadily sideways (``_score`` > 0),
        the ``person``-th tallest (their median height over the confirmation frames).
        With ``person`` > 1 nobody is chosen until that many walk at once -- and then
        only while the first pass has not begun (a lost walker is re-found by her pace
        and size, not by rank)."""
        scores = {id(t): self._score(t) for t in self.tracks}   # once each (_score counts)
        ok = [t for t in self.tracks if scores[id(t)] > 0]
        self.most_walkers = max(self.most_walkers, len(ok))
        # a rigid one waits while someone else person-shaped is in view: a panel of her
        # height whose top matched the wall read as shaped like a person and was chosen
        # over her -- as tall (dark_on_light seed 284 at 854x480), or while her
        # centroid's swing kept her from being chosen (grey, the same seed).  A rigid one
        # alone is still chosen: the strip of her beside a wide pole is as steady
        n = (self.confirm - 1) * self.step + 1
        others = [t for t in self.tracks if len(t.blobs) >= n and not t.misses
                  and self._person_like(t.blobs[-1]) and self._inside(t.blobs[-1])]
        ok = [t for t in ok if not (self._rigid(t) and any(o is not t for o in others))]
        if self.memory is not None:
            return max(ok, key=lambda t: scores[id(t)], default=None)
        ok.sort(key=lambda t: -float(np.median([b.h for b in t.blobs[-self.confirm:]])))
        return ok[self.person - 1] if len(ok) >= self.person else None

    def _associate(self, blobs: list[Blob]) -> None:
        used = set()
        for t in self.tracks:
            last = t.blobs[-1]
            cand = [(np.hypot(b.cx - last.cx, b.cy - last.cy) / max(last.h, 1), i)
                    for i, b in enumerate(blobs) if i not in used]
            cand = [c for c in cand if c[0] < 0.5]
            if cand:
                _, i = min(cand)
                used.add(i)
                t.blobs.append(blobs[i])
                t.frames.append(self.frame)
                t.misses = 0
            else:
                t.misses += 1
        self.tracks = [t for t in self.tracks if t.misses <= 2]
        for i, b in enumerate(blobs):
            if i not in used:
                self.tracks.append(_Track([b], [self.frame]))

    def _follow(self, blobs: list[Blob]) -> Blob | None:
        """The walker = the union of the groups that overlap her predicted box.

        A person often falls apart into several groups where her clothes match the
        background; merging what lies inside the predicted box keeps her whole.  The
        union must sit near the prediction and be at least half her height.
        """
        px, py = self.predicted()
        if self.backward > 0 and self.last_seen is not None:
            # her own blob has walked the other way (a turn begins): look where it goes,
            # not where her old pace from the anchor would have taken her (the box drifts
            # off her at twice her pace per frame, and a turn was missed by a hair)
            px = self.last_seen[0] - self.vx * (self.frame - self.last_seen[1])
        h = self.height
        last = self.anchor
        hw = 0.5 * max(last.w, 0.3 * h) + 0.15 * h
        bx0, bx1 = px - hw, px + hw
        by0, by1 = py - 0.65 * h, py + 0.65 * h
        parts = []
        for b in blobs:
            ix = max(0.0, min(b.x1, bx1) - max(b.x0, bx0))
            iy = max(0.0, min(b.y1, by1) - max(b.y0, by0))
            if ix * iy >= 0.5 * b.w * b.h:
                parts.append(b)
        best = _union(parts) if parts else None
        ok = best is not None and best.h >= 0.5 * h and \
            np.hypot(best.cx - px, best.cy - py) < 0.6 * h
        if not ok:
            self.walker.misses += 1
            if self.walker.misses > self.max_misses:
                self.lose()
            return None
        if np.isfinite(best.head_frac):  # a lone group: is it still shaped like a person?
            self.panel = self.panel + 1 if best.head_frac >= self.max_head_frac else 0
            if self.panel >= 2 * self.confirm * self.step:
                # as wide at the top as below for this long: the walker was confused with
                # a panel carried past (or merged with it when chosen); forget both
                self.lose()
                self.memory, self.exited = None, False
                return None
        widths = self.clean_widths[-10:] or [best.w]
        # something merged with the walker (a passer-by, an occluder): keep her pace and
        # predict from the last blob that was hers alone
        k = self.frame - self.anchor_frame
        implied = (best.cx - self.anchor.cx) / k
        # a walker's pace changes slowly: a jump of the centroid means a merge, and a
        # frame-to-frame stall or step backwards means the blob is something else (an
        # occluder moving the other way that hides her completely); a jump forward is
        # only part of her disappearing behind something
        prev_cx, prev_frame = self.last_seen if self.last_seen else (self.anchor.cx, self.anchor_frame)
        along = np.sign(self.vx) * (best.cx - prev_cx) / max(self.frame - prev_frame, 1)
        self.last_seen = (best.cx, self.frame)
        # she turned back: her own blob (her height and width, where she was, and shaped
        # like a person: a head narrower than her trunk) moving the other way, frame after
        # frame -- not an occluder that replaced her or merged with her (another size, a
        # jump, or a pole beside her making her top as wide as her: head fraction 0.6-0.9
        # behind a pole on a tuning walk, 0.3-0.5 in a turn)
        clean_w = float(np.median(widths))
        wide = 1.6 * clean_w   # wider than this: something merged with her
        # ... unless it is groups side by side no wider than a walker of her height in
        # stride, and her clean widths were too narrow for a whole walker (their median
        # is 0.35-0.44 of her height over a walk): they were measured while a pole hid
        # part of her (found walking into it, tuning walk 224 grey with a pole: 32-38 px
        # for a 168-px walker), and her own halves either side of it were "a merge", her
        # pace the hidden part's (2.4 px a frame for her 3.9) for seven frames.  One
        # group that wide stays a merge (a panel carried past her joins her blob)
        if len(parts) > 1 and clean_w < self.narrow * h:
            wide = max(wide, self.min_wide * h)
        own = (_her_shape(best, wide) and 0.85 * h < best.h < 1.15 * h
               and np.isfinite(best.head_frac) and abs(best.cx - prev_cx) < 0.3 * h)
        back = along < -0.3 * abs(self.vx) and own
        self.backward = self.backward + 1 if back else 0
        # a part of her only: she is going behind something (a pole, a tree) and the
        # part that shows slows down -- her pace is not its pace (tuning walk 222 right
        # low_sun with a pole: 3.5 -> 1.35 px a frame while she went behind it, lost
        # where she came out).  Against her clean blobs' upper quartile over two
        # seconds, which a blob shrinking frame by frame does not drag down with it (a
        # whole walker's blob is 0.64-0.86 of it at its smallest: seven tuning walks)
        areas = self.clean_areas[-self.area_frames:] or [best.area]
        small = self.min_part * float(np.percentile(areas, 75))
        self.occluded = (best.w > wide or best.h > 1.3 * h or best.area < small
                         or abs(implied - self.vx) > 0.4 * abs(self.vx) + 0.015 * h
                         or along < 0.3 * abs(self.vx) - 0.003 * h)
        if self.merged_run and not self.occluded and not _her_shape(best, wide):
            # a merge ends only on a blob of her shape: a panel carried past
            # that hid her whole (its top as wide as its bottom), or she and it still
            # joined, passes the tests above for a frame now and then -- the anchor
            # then jumped onto it and its pace became hers (HD occluder walks, seeds
            # 283-284 at 854x480 and 1280x720: the skeleton on the panel for 60 frames)
            self.occluded = True
        self.merged_run = self.merged_run + 1 if self.occluded else 0
        cleared = False
        if self.occluded and self.merged_run >= self.confirm * self.step:
            # merged for a while, yet her own blob has walked steadily her way at a
            # walking pace over the last confirmation span: she is clear of what merged
            # with her, and the pace to keep is hers now (a pace dragged down while a
            # panel and a pole cut her kept the box, and the skeleton, on the pole for
            # 25 frames while she walked on: tuning walk 222_384_left_occ_arms_pole)
            n = (self.confirm - 1) * self.step + 1
            rb = (self.walker.blobs + [best])[-n:]
            dx = np.diff([b.cx for b in rb[::self.step]])
            if (len(rb) == n and own and self.vx != 0
                    and all(0.85 * h < b.h < 1.15 * h and b.w < wide and b.area >= small
                            for b in rb)
                    and np.all(np.sign(dx) == np.sign(self.vx))
                    and abs(dx.mean()) >= 0.012 * h):
                self.occluded = False
                self.merged_run = 0
                self.vx = float(dx.mean()) / self.step
                self.vy = 0.0
                self.anchor, self.anchor_frame = best, self.frame
                cleared = True
        if not self.occluded:
            self.clean_widths.append(best.w)
            self.clean_areas.append(best.area)
        if not self.occluded and not cleared:
            self.vx = 0.7 * self.vx + 0.3 * (best.cx - self.anchor.cx) / k
            self.vy = 0.7 * self.vy + 0.3 * (best.cy - self.anchor.cy) / k
            self.anchor, self.anchor_frame = best, self.frame
        if best.h > 0.7 * h and self._inside(best):  # partial views do not shrink the walker
            self.height = 0.9 * h + 0.1 * best.h
        self.walker.blobs.append(best)
        self.walker.misses = 0
        return best

    def lose(self) -> None:
        """Forget the followed walker but remember her pace and size for re-finding her."""
        if self.walker is not None:
            self.memory = (self.vx, self.height)
            # her pace is known only once she has been followed clean for a while, and
            # only if it is a walking pace (the walker test's 1.2 % of her height a
            # step): found half behind a pole, or dragged while she passed behind one,
            # the pace is that of the part of her that showed -- she is then re-found
            # at any pace her way
            self.pace_known = (len(self.clean_widths) >= 3 * self.confirm
                               and abs(self.vx) * self.step >= 0.012 * self.height)
            self.lost_frame = self.frame
            self.exited = self.out_of_frame
            self.lost_cx = self.anchor.cx if self.anchor is not None else None
        self.walker = None
        self.tracks = []
        self.last_seen = None
        self.backward = 0

    @property
    def turned(self) -> bool:
        """She has walked the other way for 0.2 s (5 frames at 25 fps)."""
        return self.walker is not None and self.backward >= 5 * self.step

    def turn(self) -> None:
        """End the pass of a walker who turned back: forget her, and her direction, so
        that she is found again at once walking the other way (a new pass)."""
        self.lose()
        self.memory, self.exited, self.backward = None, False, 0

    @property
    def out_of_frame(self) -> bool:
        """The followed walker's predicted centre is beyond a side of the frame."""
        if self.walker is None:
            return False
        px, _ = self.predicted()
        return not (0.0 < px < self.W)

    @property
    def direction(self) -> int:
        """+1 when the walker moves toward +x."""
        return 1 if self.vx >= 0 else -1

    @property
    def lost(self) -> bool:
        return self.walker is None
