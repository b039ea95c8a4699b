"""The phase area at equilibrium: the share of phase A on the phi = 0 surface of a
relaxed two-phase vesicle is the scene's fraction to 1e-3, on a cap and on a bud.

The held share is that of the membrane measure rho_g (model/constraints.py); the
measured one is the area of u > 0 on phi = 0 from the exact u = 0 crossings
(analysis/phases.py), an independent surface measure. Before the share was held on
rho_g these were 0.3029 (the cap, eps = 0.06) and 0.0977 (the bud): the equilibrium
profile's width, which int delta~ measures at first order (docs/two-phase.md)."""

from __future__ import annotations

import pytest

from phasefield_vesicle.config import builtin_config, load_scene
from phasefield_vesicle.run import run


def _relaxed(overrides: list[str]) -> dict:
    return run(load_scene(builtin_config("budding"), overrides), progress=False)


def test_a_relaxed_cap_holds_its_fraction_on_the_sharp_surface():
    """A 30 % cap on a v = 0.9 prolate, sigma = 2, eps = 0.08 (S1 of the jump study)."""
    s = _relaxed(["phases.fraction=0.3", "phases.line_tension=2.0",
                  "grid.interface_width=0.08", "phases.interface_width=0.1"])
    assert s["converged"] and s["neck_radius"] is None
    assert s["fraction"] == pytest.approx(0.3, abs=1e-3)


def test_a_budded_domain_holds_its_fraction_on_the_sharp_surface():
    """configs/budding.toml at eps = 0.08, xi = 0.1, a coarser grid than shipped (the
    suite's time): a 10 % domain budded off behind a neck (sigma = 6, neck
    about 0.27)."""
    s = _relaxed(["grid.interface_width=0.08", "phases.interface_width=0.1"])
    assert s["converged"] and s["neck_radius"] is not None
    assert s["fraction"] == pytest.approx(0.1, abs=1e-3)
