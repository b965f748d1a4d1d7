"""Load any supported motion file into a MotionSequence, choosing the reader by content."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MocapError
from .sequence import MotionSequence

FORMATS = ("C3D (.c3d), DeepMimic JSON (.txt/.json), BVH (.bvh), posture.csv (.csv), "
           "Schwartz 2008 normative curves (.json)")


def read_posture_motion(path: str | Path) -> MotionSequence:
    """A posture.csv as a MotionSequence (root = pelvis pixels, y up, no z)."""
    from ..io.tables import read_posture_csv

    t = read_posture_csv(path)
    fps = t.fps
    if not np.isfinite(fps):
        raise MocapError(f"{path}: time_s does not give a frame rate")
    root = np.c_[t.xy[:, 0], -t.xy[:, 1], np.zeros(len(t.xy))]
    return MotionSequence(t.angles, fps, f"{Path(path).name} (posture.csv)", root=root)


def load_motion(path: str | Path) -> MotionSequence:
    """Read a walk from C3D, DeepMimic, BVH, posture.csv or the normative curves.

    ``PATH@START:END`` (seconds, either may be empty) keeps only that time slice, e.g.
    ``treadmill_events.c3d@0:8`` -- how the default model holds part of a recording out.
    """
    spec = str(path)
    if "@" in spec and not Path(spec).exists():
        base, _, rng = spec.rpartition("@")
        try:
            a, b = (float(v) if v.strip() else None for v in rng.split(":"))
        except ValueError:
            raise MocapError(f"{spec}: a time slice is written PATH@START:END in seconds") from None
        return load_motion(base).sliced(a, b)
    p = Path(path)
    if not p.exists():
        raise MocapError(f"{p}: no such file")
    if p.is_dir():
        from ..labels import is_labelling

        if is_labelling(p):   # a labelling folder: every frame, filled between the labels
            return read_posture_motion(p / "filled_posture.csv")
        cand = [p / "gt_posture.csv", p / "posture.csv"]
        for c in cand:
            if c.is_file():
                return read_posture_motion(c)
        raise MocapError(f"{p}: a folder without posture.csv or gt_posture.csv")
    with open(p, "rb") as fh:
        head = fh.read(200)
    suffix = p.suffix.lower()
    if suffix == ".c3d":
        from .c3d import read_c3d
        return read_c3d(p)
    if suffix == ".bvh" or head.lstrip().upper().startswith(b"HIERARCHY"):
        from .bvh import read_bvh
        return read_bvh(p)
    if suffix == ".csv":
        return read_posture_motion(p)
    if suffix == ".json":
        from .normative import is_normative, read_normative
        if is_normative(head):
            return read_normative(p)
    if suffix in (".txt", ".json") or head.lstrip().startswith(b"{"):
        from .deepmimic import read_deepmimic
        return read_deepmimic(p)
    raise MocapError(f"{p}: unsupported motion format (expected {FORMATS})")
