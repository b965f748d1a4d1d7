"""Locate the shipped data in the repository's ``assets/`` folder.

The project runs from its own checkout (``pip install -e .``); ``MOCAP_BENCH_ASSETS``
overrides the location for other layouts.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import MocapError


def assets_dir() -> Path:
    env = os.environ.get("MOCAP_BENCH_ASSETS")
    p = Path(env) if env else Path(__file__).resolve().parents[1] / "assets"
    if not p.is_dir():
        raise MocapError(f"assets folder not found at {p} (set MOCAP_BENCH_ASSETS)")
    return p


def asset(name: str) -> Path:
    p = assets_dir() / name
    if not p.exists():
        raise MocapError(f"shipped asset missing: {p}")
    return p


C3D_WALK = "treadmill_events.c3d"
DEEPMIMIC_WALKS = ("deepmimic/humanoid3d_walk.txt", "deepmimic/0walk_forward.txt")
