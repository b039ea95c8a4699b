"""Convergence on a physical scale (issue 17, item 5): the relative dissipation rate
||G_proj||^2 / (k_max max(|E|, 4 pi k_max)) is invariant under a change of the bending
modulus (E and G_proj scale with k, time with 1/k), so a tiny k is not "converged"."""

from __future__ import annotations

import math

import pytest

from phasefield_vesicle.config import scene_from_text
from phasefield_vesicle.run import relative_rate, run
from phasefield_vesicle.scene import build

SCENE = """\
[scene]
name = "scale"
[membrane]
initial = "prolate"
reduced_volume = 0.9
bending_modulus = {k}
spontaneous_curvature = {c}
[grid]
cells = [25, 64]
box = [1.5, 3.84]
interface_width = 0.12
[dynamics]
max_steps = {steps}
[output]
progress = false
"""


def _rate(k: float, c: float = 0.0) -> float:
    setup = build(scene_from_text(SCENE.format(k=k, c=c, steps=1), "<scale>"))
    return relative_rate(setup, setup.model.evaluate(setup.state))[1]


@pytest.mark.parametrize("c", [0.0, 1.0])  # c = 1: E below 4 pi k, the floor is used
def test_the_rate_does_not_depend_on_the_bending_modulus(c):
    reference = _rate(1.0, c)
    assert reference > 1e-3
    for k in (1e-300, 1e-3, 7.0, 1e6):
        assert _rate(k, c) == pytest.approx(reference, rel=1e-9), k


def test_the_floor_is_the_energy_of_a_sphere():
    setup = build(scene_from_text(SCENE.format(k=1.0, c=1.0, steps=1), "<scale>"))
    ev = setup.model.evaluate(setup.state)
    assert abs(ev.energy) < 4 * math.pi  # C = 1 nearly cancels H of the unit sphere
    from phasefield_vesicle.dynamics import equilibrium_multipliers

    dissipation = equilibrium_multipliers(setup.model, ev)[1]
    assert relative_rate(setup, ev)[1] == pytest.approx(dissipation / (4 * math.pi), rel=1e-12)


def test_a_tiny_bending_modulus_is_not_converged_at_once():
    summary = run(scene_from_text(SCENE.format(k=1e-300, c=0.0, steps=4), "<scale>"))
    assert summary["stop_reason"] == "max_steps" and not summary["converged"], summary
    assert summary["rate"] > 1e-3
