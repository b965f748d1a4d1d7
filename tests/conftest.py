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

    for cache in (pef._TEMPLATES, pef._COEFFS, pef._SCALED, silhouette._DISCS):
        cache.clear()
    yield
