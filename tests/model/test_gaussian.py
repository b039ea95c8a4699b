"""Gaussian bending with kG_A != kG_B: Gauss-Bonnet on a sphere, exact derivatives."""

import math

import numpy as np
import pytest

from phasefield_vesicle.config import ConfigError, scene_from_dict
from phasefield_vesicle.model.base import Workspace
from phasefield_vesicle.model.gaussian import GaussianTerm
from phasefield_vesicle.scene import build

MODULI = (-0.5, 0.4)  # kG_A, kG_B


def _sphere_with_cap(fraction: float, xi: float, cells: int = 120, geometry="axisymmetric",
                     moduli=MODULI):
    axisymmetric = geometry == "axisymmetric"
    box = [1.5, 3.0] if axisymmetric else [3.0] * 3
    n = [cells, 2 * cells] if axisymmetric else [cells] * 3
    data = {"scene": {"name": "gauss", "geometry": geometry},
            "membrane": {"initial": "sphere"},
            "phases": {"fraction": fraction, "line_tension": 1.0, "interface_width": xi,
                       "initial": "cap", "gaussian_modulus": list(moduli)},
            "grid": {"cells": n, "interface_width": 0.06, "box": box}}
    return build(scene_from_dict(data))


def _term(setup) -> GaussianTerm:
    return next(t for t in setup.model.terms if t.name == "gaussian")


@pytest.mark.parametrize("moduli", [MODULI, MODULI[::-1]])
@pytest.mark.parametrize("fraction", [0.1, 0.25, 0.5])
def test_cap_on_a_sphere_gives_gauss_bonnet(fraction, moduli):
    """A cap of area fraction f: int kG K dA = 4 pi (kG_B + (kG_A - kG_B) f) (sharp), to
    second order in the composition width xi (the diffuse profile averages n_z over the
    boundary), independently of eps (the form is exact across the membrane); either
    phase may have the larger kG (it is the reference)."""
    exact = 4 * math.pi * (moduli[1] + (moduli[0] - moduli[1]) * fraction)
    errors = []
    for xi in (0.075, 0.0375):
        setup = _sphere_with_cap(fraction, xi, moduli=moduli)
        energy = _term(setup).contribute(Workspace(setup.grid, setup.state),
                                         np.zeros_like(setup.state))
        cap = 4 * math.pi * (moduli[0] - moduli[1]) * fraction  # the cap's own part
        errors.append(abs((energy - exact) / cap))
    assert errors[0] < 0.01 and errors[1] < 0.0025
    if fraction != 0.5:  # at the equator n_z vanishes to first order: no xi error at all
        assert 1.8 < math.log2(errors[0] / errors[1]) < 2.2


@pytest.mark.parametrize("width", [1, 2])
def test_a_patch_of_the_other_phase_at_the_axis_gains_nothing(width):
    """u = -1 on the cells next to the axis at the top pole (a patch of phase B inside
    the cap, ``width`` cells wide): the sharp change is [kG] K pi r^2 (1e-3 here). The
    pole term telescopes with the boundary term's D_r h, so the diffuse energy moves by
    that much; with h_0 alone in the pole term the one-cell patch had gained 0.26 (the
    Gaussian scene nucleated such specks on fine grids)."""
    setup = _sphere_with_cap(0.25, 0.05)
    ws = Workspace(setup.grid, setup.state)
    base = _term(setup).contribute(ws, np.zeros_like(setup.state))
    r, z = setup.grid.meridian_coordinates()
    patch = setup.state.copy()
    patch[1][(r < width * setup.grid.spacing[0]) & (z > 0.7)] = -1.0
    changed = _term(setup).contribute(Workspace(setup.grid, patch), np.zeros_like(patch))
    sharp = abs(MODULI[0] - MODULI[1]) * np.pi * (width * setup.grid.spacing[0]) ** 2
    assert abs(changed - base) < 5 * sharp + 2e-3


def test_a_ring_domain_counts_its_own_pole_phases():
    """A ring of phase A between polar angles 0.6 and 1.4, phase B at both poles:
    int_A K dA = 2 pi (cos 0.6 - cos 1.4). The pole term is the coarea line integral of
    h along the axis, so it sees which phase sits at each pole."""
    setup = _sphere_with_cap(0.25, 0.05)
    r, z = setup.grid.meridian_coordinates()
    theta, xi = np.arctan2(r, z), 0.05
    x = setup.state.copy()
    x[1] = np.tanh(np.minimum(theta - 0.6, 1.4 - theta) / (np.sqrt(2) * xi))
    energy = _term(setup).contribute(Workspace(setup.grid, x), np.zeros_like(x))
    ring = 2 * math.pi * (math.cos(0.6) - math.cos(1.4))
    exact = 4 * math.pi * MODULI[1] + (MODULI[0] - MODULI[1]) * ring
    assert abs((energy - exact) / ((MODULI[0] - MODULI[1]) * ring)) < 0.003


def test_bending_stability_bounds_the_moduli_difference():
    with pytest.raises(ConfigError, match=r"phases\.gaussian_modulus.*bounded below"):
        _sphere_with_cap(0.25, 0.1, moduli=(-1.0, 0.0))


def _random_direction(setup, seed=0):
    rng = np.random.default_rng(seed)
    x = setup.state
    # on the membrane, and u kept inside [-1, 1] (h is taken at u clipped there)
    return rng.standard_normal(x.shape) * (1 - x[0] ** 2) * (1 - x[1] ** 2)


def test_gradient_is_the_derivative_of_the_energy():
    setup = _sphere_with_cap(0.25, 0.075, cells=60)
    term, x, w = _term(setup), setup.state, setup.grid.cell_volumes
    v = _random_direction(setup)
    energy = lambda y: term.contribute(Workspace(setup.grid, y), np.zeros_like(y))  # noqa: E731
    step = 1e-5
    numeric = (energy(x + step * v) - energy(x - step * v)) / (2 * step)
    exact = float(np.sum(w * term.gradient(x) * v))
    assert numeric == pytest.approx(exact, rel=1e-7)


def test_hessian_is_the_derivative_of_the_gradient():
    setup = _sphere_with_cap(0.25, 0.075, cells=60)
    term, x = _term(setup), setup.state
    v = _random_direction(setup, seed=1)
    blocks = term.hessian(Workspace(setup.grid, x))
    hv = np.stack([blocks[i, 0] @ v[0].ravel() + blocks[i, 1] @ v[1].ravel() for i in (0, 1)])
    step = 1e-5
    numeric = (term.gradient(x + step * v) - term.gradient(x - step * v)) / (2 * step)
    numeric = numeric.reshape(2, -1)
    assert np.abs(hv - numeric).max() < 1e-7 * np.abs(numeric).max()


def test_equal_moduli_build_no_gaussian_term():
    data = {"scene": {"name": "g"}, "membrane": {"initial": "sphere"},
            "phases": {"fraction": 0.2, "line_tension": 1.0, "interface_width": 0.08,
                       "gaussian_modulus": [0.7, 0.7]},
            "grid": {"cells": [60, 120], "interface_width": 0.06, "box": [1.5, 3.0]}}
    assert [t.name for t in build(scene_from_dict(data)).model.terms] == ["bending", "line"]


def test_3d_rejects_unequal_moduli_in_one_line():
    with pytest.raises(ConfigError, match=r"phases\.gaussian_modulus.*axisymmetric"):
        _sphere_with_cap(0.25, 0.1, cells=60, geometry="3d", moduli=(-0.5, 0.0))


def test_equilibrium_follows_the_sharp_solver_with_a_gaussian_modulus_difference():
    """v = 0.9, f = 0.3, sigma = 2 with kG_A - kG_B = -0.5 against kG_A = kG_B, at
    eps = 0.1 (xi = 0.125, h = 0.04): the modulus difference curves the domain (sharp:
    energy -2.95, boundary radius +0.0152, Gaussian energy -3.24); the phase field gives
    the same changes within its first-order resolution error (convergence in eps:
    benchmarks/two_phase_convergence.py, docs/two-phase.md)."""
    from phasefield_vesicle.run import run
    from phasefield_vesicle.sharp import solve_two_phase

    def phase_field(kg):
        eps = 0.1
        box = [1.3 + 8 * eps, 2 * (2.0 + 8 * eps)]
        return run(scene_from_dict({
            "scene": {"name": "gauss-eq"},
            "membrane": {"initial": "prolate", "reduced_volume": 0.9},
            "phases": {"fraction": 0.3, "line_tension": 2.0, "interface_width": 1.25 * eps,
                       "gaussian_modulus": [kg, 0.0]},
            "grid": {"cells": [round(box[0] / 0.04), round(box[1] / 0.04)],
                     "interface_width": eps, "box": box},
            "dynamics": {"tolerance": 1e-10, "max_steps": 200},
            "output": {"progress": False},
        }))

    pf = {kg: phase_field(kg) for kg in (0.0, -0.5)}
    sharp = {kg: solve_two_phase(0.9, 0.3, 2.0, gaussian_modulus=(kg, 0.0)) for kg in pf}
    assert all(s["converged"] for s in pf.values())
    d_energy = pf[-0.5]["energy"] - pf[0.0]["energy"]
    d_radius = pf[-0.5]["boundary_radius"] - pf[0.0]["boundary_radius"]
    ref_energy = sharp[-0.5].energy - sharp[0.0].energy
    ref_radius = sharp[-0.5].boundary_radius - sharp[0.0].boundary_radius
    assert d_energy == pytest.approx(ref_energy, rel=0.1)
    assert d_radius == pytest.approx(ref_radius, rel=0.15)
    gaussian = pf[-0.5]["energy_parts"]["gaussian"]
    assert gaussian == pytest.approx(sharp[-0.5].parts["gaussian"], rel=0.1)
    assert pf[-0.5]["energy_parts_diffuse"]["gaussian"] == pytest.approx(gaussian, rel=0.01)
