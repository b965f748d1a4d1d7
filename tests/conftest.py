from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ASSETS = ROOT / "assets"


@pytest.fixture(scope="session")
def assets() -> Path:
    return ASSETS


@pytest.fixture(scope="session")
def synth_right(tmp_path_factory) -> Path:
    """A small synthetic sequence (C3D legs + synthesized arms), walking right."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    out = tmp_path_factory.mktemp("synth") / "right"
    synthesize(ASSETS / "treadmill_events.c3d", out, SynthSettings(seed=3, direction="right"))
    return out


@pytest.fixture(scope="session")
def synth_left(tmp_path_factory) -> Path:
    """A DeepMimic clip looped with variation, walking left, with an occluder."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize

    out = tmp_path_factory.mktemp("synth") / "left"
    synthesize(ASSETS / "deepmimic/humanoid3d_walk.txt", out,
               SynthSettings(seed=4, direction="left", occluder=True))
    return out


@pytest.fixture(autouse=True)
def _fresh_caches():
    """Each test computes the PEF's sample templates, coefficients and scaled bodies and
    the silhouette's structuring elements itself: a cache filled by an earlier test (or,
    under mutmut, by the process each mutant's run is forked from) would hide what the
    code computes now."""
    from mocap_bench.vision import pef, silhouette

    for cache in (pef._TEMPLATES, pef._COEFFS, pef._SCALED, pef._DRAW_TABLES, silhouette._DISCS):
        cache.clear()
    yield


def load_script(name: str):
    """``scripts/NAME.py`` imported as a module (the scripts are not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def tracked_walk(d: Path, seed: int, frames: int, **synth) -> Path:
    """A short DeepMimic walk rendered into ``d/seq`` and tracked into ``d/track``
    (``synth``: more :class:`SynthSettings` fields)."""
    from mocap_bench.synth.sequence import SynthSettings, synthesize
    from mocap_bench.tracking.run import track_video

    synthesize(ASSETS / "deepmimic/0walk_forward.txt", d / "seq",
               SynthSettings(seed=seed, max_frames=frames, **synth))
    track_video(d / "seq" / "video.mp4", d / "track", progress=False)
    return d


def serve_and_wait(args: list[str], prefix: str, seconds: float = 60.0):
    """Start ``mocap-bench ARGS`` and read its stdout until it prints ``PREFIX: URL`` on
    127.0.0.1: (process, url or None)."""
    import re
    import subprocess
    import sys
    import time

    p = subprocess.Popen([sys.executable, "-m", "mocap_bench.cli", *map(str, args)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url, t0 = None, time.time()
    while url is None and time.time() - t0 < seconds:
        m = re.search(rf"{prefix}: (http://127\.0\.0\.1:\d+/)", p.stdout.readline())
        url = m.group(1) if m else None
    return p, url


def chromium(pw, executable: str):
    """Headless Chromium with software WebGL (the viewer's and the labeller's tests)."""
    return pw.chromium.launch(executable_path=executable, args=[
        "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--disable-background-networking"])


def until(pg, pred, seconds: float) -> bool:
    """Poll ``pred`` (software WebGL under load is slow: no fixed waits)."""
    import time

    t = time.time()
    while time.time() - t < seconds:
        if pred():
            return True
        pg.wait_for_timeout(200)
    return pred()


def rrd_rows(path, timeline: str = "frame"):
    """entity path -> list of (``timeline``'s value or None, {column: value}) rows of an
    .rrd file (``timeline`` "time": the video time, a timedelta)."""
    from rerun.chunk import RrdReader

    out = {}
    for c in RrdReader(path).stream():
        rb = c.to_record_batch()
        names = rb.schema.names
        cols = {n: rb.column(n).to_pylist() for n in names if ":" in n}
        frames = rb.column(timeline).to_pylist() if timeline in names else [None] * rb.num_rows
        for k, f in enumerate(frames):
            out.setdefault(c.entity_path, []).append((f, {n: v[k] for n, v in cols.items()}))
    return out
