"""Ground-truth helpers for tests and benchmarks (never imported by the tracker)."""

from __future__ import annotations

import json
from pathlib import Path

from ..body import BodyShape


def true_shape(seq_dir: str | Path) -> BodyShape:
    """The synthetic walker's own skeleton (its randomized proportions), from meta.json."""
    meta = json.loads((Path(seq_dir) / "meta.json").read_text())
    return BodyShape.from_height(meta["nominal_height_px"], scales=meta["appearance"]["scales"])
