"""How she holds her near arm (tracking/armstyle.py): the fits on known PEF grids."""

import numpy as np

from mocap_bench.tracking.armstyle import SwingFit, grid_lookup, held_choice, held_elbow, swing_fit

SH = np.arange(-60.0, 71.0, 10.0)
EL = np.arange(0.0, 131.0, 10.0)


def _grid(poses: np.ndarray) -> np.ndarray:
    """(F, S, E) log-PEF peaked (a quadratic bowl) at each frame's (shoulder, elbow)."""
    s, e = np.meshgrid(SH, EL, indexing="ij")
    return -((s[None] - poses[:, 0, None, None]) ** 2
             + (e[None] - poses[:, 1, None, None]) ** 2) / 200.0


def test_grid_lookup_is_bilinear():
    lp = np.random.default_rng(0).normal(size=(3, len(SH), len(EL)))
    f = np.arange(3)[:, None]
    # on grid points the grid's own values; halfway between two, their mean; clamped
    assert np.allclose(grid_lookup(lp, SH, EL, np.full((3, 1), 10.0), np.full((3, 1), 40.0)),
                       lp[f, 7, 4])
    mid = grid_lookup(lp, SH, EL, np.full((3, 1), 15.0), np.full((3, 1), 40.0))
    assert np.allclose(mid, 0.5 * (lp[f, 7, 4] + lp[f, 8, 4]))
    assert np.allclose(grid_lookup(lp, SH, EL, np.full((3, 1), 99.0), np.full((3, 1), 140.0)),
                       lp[f, -1, -1])


def test_a_held_arm_and_a_swinging_one():
    F = 8
    phase = np.linspace(0, 2 * np.pi, F, endpoint=False)
    model = np.stack([5.0 + 20.0 * np.sin(phase), 20.0 + 8.0 * np.sin(phase)], 1)
    centre = np.array([5.0, 20.0])
    # held bent at 70 deg, the shoulder still at 0: the best single elbow, gain 0
    held = _grid(np.tile([0.0, 70.0], (F, 1)))
    assert abs(held_elbow(held, EL) - 70.0) < 1.0
    # between grid values, by the parabola through the best three
    assert abs(held_elbow(_grid(np.tile([0.0, 65.0], (F, 1))), EL) - 65.0) < 1.0
    fit = swing_fit(held, SH, EL, model, centre)
    assert fit.gain == 0.0 and fit.offset == (-5.0, 50.0) and fit.over_model > 5.0
    # the model's own swing: gain 1, no offset, nothing gained over the model
    own = _grid(model)
    fit = swing_fit(own, SH, EL, model, centre)
    assert fit.gain == 1.0 and fit.offset == (0.0, 0.0) and fit.over_model == 0.0
    # half the model's swing, elbow 10 deg more: found as such
    half = _grid(centre + 0.5 * (model - centre) + [0.0, 10.0])
    fit = swing_fit(half, SH, EL, model, centre)
    assert fit.gain == 0.5 and fit.offset == (0.0, 10.0) and fit.over_model > 0


def test_the_held_prior_chosen():
    """Tracker._measure_held's choice at the settings' thresholds (40, 45)."""
    th = (40.0, 45.0)
    pockets = SwingFit(0.0, (-5.0, 25.0), 50.0)
    # beyond any walking arm's bend: the elbow alone, whatever the fit says
    assert held_choice(45.0, pockets, *th) == "elbow"
    # a swing far better than the model's (in the pockets, a still arm): the fit
    assert held_choice(28.0, pockets, *th) == "swing"
    assert held_choice(-8.0, SwingFit(0.0, (5.0, -10.0), 46.0), *th) == "swing"
    # neither far enough: the model's arm
    assert held_choice(38.0, SwingFit(0.25, (-10.0, 30.0), 44.0), *th) is None
    # a threshold of 0 turns its branch off
    assert held_choice(45.0, pockets, 0.0, 45.0) == "swing"
    assert held_choice(45.0, pockets, 0.0, 0.0) is None
    assert held_choice(28.0, pockets, 40.0, 0.0) is None
