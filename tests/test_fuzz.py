"""Fuzzed inputs for every reader (issue 15): one clear line, a non-zero exit, no
traceback, and nothing left behind -- or, when the damage left a valid file, a complete
output.

Each case takes a valid file, damages it (truncation, flipped or inserted bytes, a line
dropped, duplicated or garbled, a value made NaN, an empty file), runs the command that
reads it in-process (``mocap_bench.cli.main``, so an uncaught exception *is* a failure
here) and checks the outcome.  Hypothesis draws the damage from a fixed seed
(``derandomize``): the same 8 x 30 = 240 inputs every run.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mocap_bench.cli import main
from mocap_bench.synth.sequence import SynthSettings, synthesize

EXAMPLES = 30


@pytest.fixture(scope="module")
def seeds(tmp_path_factory, assets):
    """One valid file per reader."""
    d = tmp_path_factory.mktemp("fuzz_seeds")
    synthesize(assets / "deepmimic/0walk_forward.txt", d / "seq",
               SynthSettings(seed=7, size=(160, 120), max_frames=14))
    # a BVH long enough to learn from (a few cycles), written by `export`
    synthesize(assets / "deepmimic/0walk_forward.txt", d / "long",
               SynthSettings(seed=8, size=(160, 120), max_frames=100))
    r = subprocess.run([sys.executable, "-m", "mocap_bench.cli", "export",
                        str(d / "long" / "gt_posture.csv"), "--bvh", str(d / "walk.bvh")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return {
        "video": d / "seq" / "video.mp4",
        "posture": d / "seq" / "gt_posture.csv",
        "joints": d / "seq" / "gt_joints2d.csv",
        "bvh": d / "walk.bvh",
        "deepmimic": assets / "deepmimic/humanoid3d_walk.txt",
        "model": assets / "model_default.npz",
        "c3d": assets / "treadmill_events.c3d",
        "normative": assets / "Schwartz2008.json",
    }


def damage(data: bytes, op: int, a: int, b: int, text: bool) -> bytes:
    """One kind of damage (``op``) at positions drawn from ``a`` and ``b``."""
    n = len(data)
    if op == 0:                                    # truncated
        return data[: a % max(n, 1)]
    if op == 1:                                    # a few bytes flipped
        x = bytearray(data)
        rng = np.random.default_rng(a)
        for i in rng.integers(0, n, 1 + b % 16):
            x[i] ^= 1 + int(rng.integers(0, 255))
        return bytes(x)
    if op == 2:                                    # garbage inserted
        i = a % max(n, 1)
        return data[:i] + np.random.default_rng(b).bytes(1 + b % 64) + data[i:]
    if op == 3:
        return b""                                 # empty
    if not text:                                   # binary files: one more flip kind
        return damage(data, 1, a + 1, b + 1, text)
    lines = data.split(b"\n")
    i = a % len(lines)
    if op == 4:                                    # a line dropped
        del lines[i]
    elif op == 5:                                  # a line duplicated
        lines.insert(i, lines[i])
    elif op == 6:                                  # a value made NaN / text
        cells = lines[i].split(b",")
        cells[b % len(cells)] = [b"nan", b"abc", b"", b"1e999", b"-"][b % 5]
        lines[i] = b",".join(cells)
    else:                                          # the header garbled
        lines[0] = lines[0][::-1]
    return b"\n".join(lines)


def run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)  # anything but MocapError escapes: the test fails (a traceback)
    return rc, err.getvalue()


def check(rc: int, err: str, outputs: list[Path]) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("\r")]
    if rc == 0:
        assert all(p.exists() for p in outputs)
    else:
        assert rc == 2, err
        assert "Traceback" not in err
        assert len([ln for ln in lines if ln.startswith("mocap-bench")]) == 1, err
        assert not any(p.exists() for p in outputs), err


COMMANDS = {
    # reader -> (suffix of the damaged file, text?, argv builder, outputs)
    "posture": (".csv", True, lambda f, o, s: ["export", str(f), "--bvh", str(o / "x.bvh")],
                ["x.bvh"]),
    "joints": (".csv", True, lambda f, o, s: ["eval", "--gt", str(s["posture"]), "--est",
                                              str(s["posture"]), "--gt-joints", str(f),
                                              "--est-joints", str(f)], []),
    "bvh": (".bvh", True, lambda f, o, s: ["learn", str(f), "--out", str(o / "m.npz")],
            ["m.npz"]),
    "deepmimic": (".txt", True, lambda f, o, s: ["learn", str(f), "--out", str(o / "m.npz")],
                  ["m.npz"]),
    "normative": (".json", True, lambda f, o, s: ["learn", str(s["deepmimic"]), str(f),
                                                  "--balance", "--out", str(o / "m.npz")],
                  ["m.npz"]),
    "model": (".npz", False, lambda f, o, s: ["track", str(s["video"]), "--out", str(o / "t"),
                                              "--model", str(f), "--threads", "1"],
              ["t/posture.csv"]),
    "video": (".mp4", False, lambda f, o, s: ["track", str(f), "--out", str(o / "t"),
                                              "--threads", "1"], ["t/posture.csv"]),
}


@pytest.mark.parametrize("kind", list(COMMANDS))
def test_fuzzed_inputs_fail_cleanly(kind, seeds, tmp_path_factory):
    suffix, text, argv, outs = COMMANDS[kind]
    data = Path(seeds[kind]).read_bytes()

    @settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(op=st.integers(0, 7), a=st.integers(0, 2**31), b=st.integers(0, 2**31))
    def one(op, a, b):
        d = tmp_path_factory.mktemp(f"fuzz_{kind}")
        f = d / f"input{suffix}"
        f.write_bytes(damage(data, op, a, b, text))
        rc, err = run(argv(f, d, seeds))
        check(rc, err, [d / o for o in outs])
        shutil.rmtree(d, ignore_errors=True)

    one()


def test_fuzzed_c3d_fail_cleanly(seeds, tmp_path):
    """C3D goes through ezc3d's C++ parser: in a child process, so that a crash in it
    would show here as a failure instead of taking pytest down."""
    data = Path(seeds["c3d"]).read_bytes()
    rng = np.random.default_rng(11)
    files = []
    for k in range(EXAMPLES):
        op = k % 4
        files.append(tmp_path / f"in{k}.c3d")
        files[-1].write_bytes(damage(data, op, int(rng.integers(0, len(data))),
                                     int(rng.integers(0, 2**31)), False))
    script = (
        "import sys, io, contextlib\n"
        "from pathlib import Path\n"
        "from mocap_bench.cli import main\n"
        "for f in sys.argv[1:]:\n"
        "    out = Path(f).with_suffix('.npz')\n"
        "    err = io.StringIO()\n"
        "    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):\n"
        "        rc = main(['learn', f, '--out', str(out)])\n"
        "    e = err.getvalue()\n"
        "    ok = (rc == 0 and out.exists()) or (rc == 2 and 'Traceback' not in e and "
        "not out.exists() and len([l for l in e.splitlines() if l.startswith('mocap-bench')]) == 1)\n"
        "    print(f, rc, 'OK' if ok else 'BAD: ' + e.strip())\n")
    r = subprocess.run([sys.executable, "-c", script, *map(str, files)], capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    assert len(lines) == EXAMPLES and all(ln.endswith("OK") for ln in lines), r.stdout


def test_damaged_models_are_a_clear_error(assets, tmp_path):
    """Damage inside the .npz's compressed members surfaced as zlib.error, and inside an
    array header as tokenize.TokenError: both escaped as tracebacks."""
    from mocap_bench.errors import MocapError
    from mocap_bench.motion.model import MotionModel

    data = (assets / "model_default.npz").read_bytes()
    rng = np.random.default_rng(0)
    failed = 0
    for k in range(40):
        raw = damage(data, [1, 4][k % 2], int(rng.integers(0, 2**31)),
                     int(rng.integers(0, 2**31)), text=bool(k % 2))
        f = tmp_path / f"model_{k}.npz"
        f.write_bytes(raw)
        try:
            MotionModel.load(f)
        except MocapError:
            failed += 1
        finally:
            f.unlink()
    assert failed >= 30  # nearly every damage is caught as MocapError (none escapes)
