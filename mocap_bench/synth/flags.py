"""The rendering flags that ``mocap-bench synth`` and ``scripts/eval_heldout.py`` share.

Both draw walks with the same renderer; their flags (and help texts) are declared once
here so that a new way to draw her is offered by both at once.
"""

from __future__ import annotations

import argparse


def frame_size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H), an argparse ``type`` for a frame size (``synth --size``,
    ``eval_heldout.py --sizes``)."""
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WxH, e.g. 384x288, got '{text}'") from None


def add_render_flags(p: argparse.ArgumentParser) -> None:
    """The renderer's options beside a walk's seed, size and look: frame rate, far
    limbs' shade, build, a pole in her path, a pinhole camera, a leaning trunk."""
    p.add_argument("--fps", type=float, default=25.0)
    p.add_argument("--pole", action="store_true",
                   help="a pole or tree stands in front of her path (a static occluder)")
    p.add_argument("--far-shade", type=float, default=None,
                   help="brightness of the far arm and leg, 0.3 to 1 (1: not darkened; "
                        "default: the look's, 0.75 for colour, 0.6 to 1 for the others)")
    p.add_argument("--radius-scale", type=float, default=None,
                   help="how wide the walker is, 0.5 to 2 (default: random per seed, 0.85 "
                        "to 1.2)")
    p.add_argument("--perspective", action="store_true",
                   help="a pinhole camera (45-75 deg lens, 0.7-1.6 m high, per seed): her near "
                        "and far sides at their own depths (synth/perspective.py); default "
                        "orthographic")
    p.add_argument("--lean", action="store_true",
                   help="her trunk leans (-8 to +10 deg per seed, pitching with the step; "
                        "synth/lean.py); default upright")
    p.add_argument("--noise", type=float, default=None,
                   help="sensor noise in grey levels (sd per channel and frame, 0 to 40; "
                        "default: 2 to 5 per seed; a dark scene or a cheap sensor: 10-20)")


def render_settings(a: argparse.Namespace) -> dict:
    """The :class:`~mocap_bench.synth.sequence.SynthSettings` fields those flags set."""
    return dict(fps=a.fps, pole=a.pole, far_shade=a.far_shade, radius_scale=a.radius_scale,
                perspective=a.perspective, lean=a.lean, noise=a.noise)
