"""Diffuse functionals: exact discrete derivatives and their sharp-interface limits."""

import numpy as np
import pytest

from phasefield_vesicle.scene import build
from phasefield_vesicle.units import AREA_MOMENT

CASES = [("axisymmetric", (48, 128), None), ("3d", (36, 36, 50), [3.0, 3.0, 4.2])]
PHASES = {
    "one-phase": None,
    "two-phase": {"fraction": 0.3, "line_tension": 1.5, "bending_modulus": [2.0, 1.0],
                  "spontaneous_curvature": [0.7, -0.2], "interface_width": 0.2,
                  "initial": "random"},
}


@pytest.fixture(params=[(c, p) for c in CASES for p in PHASES],
                ids=[f"{c[0]}-{p}" for c in CASES for p in PHASES])
def setup(request, scene_factory):
    (geometry, cells, box), phases = request.param
    extra = {"phases": PHASES[phases]} if PHASES[phases] else {}
    scene = scene_factory(geometry, cells, eps=0.1 if geometry == "axisymmetric" else 0.18,
                          initial="prolate", v=0.9, grid={"box": box} if box else {},
                          membrane={"spontaneous_curvature": 0.4, "bending_modulus": 1.3},
                          **extra)
    return build(scene)


def _direction(setup):
    rng = np.random.default_rng(7)
    return rng.standard_normal(setup.state.shape) * (1 - setup.state[0] ** 2)


def test_gradients_are_exact_derivatives(setup):
    model, x = setup.model, setup.state
    ev = model.evaluate(x)
    d = _direction(setup)
    h = 1e-5
    ep, em = model.evaluate(x + h * d), model.evaluate(x - h * d)
    fd = (ep.energy - em.energy) / (2 * h)
    an = setup.grid.integrate((ev.gradient * d).sum(0))
    assert fd == pytest.approx(an, rel=1e-6)
    for c in range(len(model.constraints)):
        fd = (ep.constraints[c] - em.constraints[c]) / (2 * h)
        an = setup.grid.integrate((ev.constraint_gradients[c] * d).sum(0))
        assert fd == pytest.approx(an, rel=1e-6)


def test_hessian_is_the_derivative_of_the_gradient(setup):
    model, x = setup.model, setup.state
    mu = np.linspace(0.7, -1.9, len(model.constraints))
    d = _direction(setup)
    h = 1e-6

    def total_gradient(y):
        ev = model.evaluate(y)
        return ev.gradient + np.tensordot(mu, ev.constraint_gradients, axes=1)

    fd = (total_gradient(x + h * d) - total_gradient(x - h * d)) / (2 * h)
    an = (model.hessian(x, mu) @ d.ravel()).reshape(d.shape)
    assert np.abs(fd - an).max() < 1e-5 * np.abs(an).max()


@pytest.mark.parametrize("ratio", [4, 6])
def test_area_functional_limit(scene_factory, ratio):
    """A_eps of the tanh sphere = 4 pi (1 + AREA_MOMENT eps^2) up to O(h^2)."""
    eps = 0.12
    box = 1.0 + 0.3 + 8 * eps
    n = round(box / (eps / ratio))
    setup = build(scene_factory(cells=(n, 2 * n), eps=eps, grid={"box": [box, 2 * box]}))
    area = setup.model.targets[0] / (4 * np.pi)
    correction = AREA_MOMENT * eps**2
    assert abs(area - 1 - correction) < 0.1 * correction


def test_volume_weight_removes_the_curvature_term(scene_factory):
    """V_psi - V is far below the (pi^2/2) eps^2 V error of int (1 + phi)/2 (sphere)."""
    eps = 0.12
    setup = build(scene_factory(cells=(70, 140), eps=eps, grid={"box": [2.3, 4.6]}))
    exact = 4 * np.pi / 3
    naive = setup.grid.integrate((1 + setup.state[0]) / 2)
    assert (naive - exact) / exact == pytest.approx(np.pi**2 / 2 * eps**2, rel=0.05)
    assert abs(setup.model.targets[1] - exact) / exact < 0.05 * np.pi**2 / 2 * eps**2


def test_bending_energy_of_the_tanh_sphere_converges_to_4pi(scene_factory):
    """E_b of tanh(d / sqrt2 eps) is exactly 4 pi k in the continuum: second order in h."""
    eps, errors = 0.12, []
    for ratio in (4, 8):
        box = 1.0 + 0.3 + 8 * eps
        n = round(box / (eps / ratio))
        setup = build(scene_factory(cells=(n, 2 * n), eps=eps, grid={"box": [box, 2 * box]}))
        errors.append(abs(setup.model.evaluate(setup.state).energy / (4 * np.pi) - 1))
    order = np.log2(errors[0] / errors[1])
    assert 1.7 < order < 2.3


@pytest.mark.parametrize("geometry", ["axisymmetric", "3d"])
def test_volume_moments_and_gradients_match_direct_sums(geometry):
    """The one-pass psi marginals give V_psi and the first moments, and psi_derivative the
    gradients x_a psi'(phi), as plain numpy sums over the cells do."""
    from phasefield_vesicle.grids import CartesianBackend, CylindricalBackend
    from phasefield_vesicle.model.base import Workspace
    from phasefield_vesicle.units import VOLUME_A, VOLUME_B

    grid = (CylindricalBackend((12, 20), (1.5, 3.0)) if geometry == "axisymmetric"
            else CartesianBackend((8, 10, 12), (2.0, 2.5, 3.0)))
    phi = np.tanh(np.random.default_rng(3).standard_normal(grid.shape))
    ws = Workspace(grid, phi[None])
    p = phi
    psi = 0.5 + VOLUME_A * (p - p**3 / 3) + VOLUME_B * (p**3 / 3 - p**5 / 5)
    dpsi = (1 - p**2) * (VOLUME_A + VOLUME_B * p**2)
    w = grid.cell_volumes
    marginals = ws.psi_marginals
    for axis, coords in enumerate(grid.pde_grid.axes_coords):
        x = coords.reshape([-1 if d == axis else 1 for d in range(phi.ndim)])
        assert marginals[axis].sum() == pytest.approx((w * psi).sum(), rel=1e-13)
        assert coords @ marginals[axis] == pytest.approx((w * x * psi).sum(), rel=1e-12,
                                                         abs=1e-13)
        out = np.empty_like(phi)
        ws.psi_derivative(out, axis, coords)
        np.testing.assert_allclose(out, x * dpsi, rtol=1e-14, atol=1e-15)
    out = np.empty_like(phi)
    ws.psi_derivative(out)
    np.testing.assert_allclose(out, dpsi, rtol=1e-14, atol=1e-15)


def _phase_share(grid, state, eps):
    """A_A / M, the share of phase A that C_A = A_A - f M holds (C_A(0) = A_A,
    C_A(0) - C_A(1) = M)."""
    from phasefield_vesicle.model import Workspace
    from phasefield_vesicle.model.constraints import PhaseAreaConstraint

    ws = Workspace(grid, state)
    a_a = PhaseAreaConstraint(eps, 0.0).value(ws)
    return a_a / (a_a - PhaseAreaConstraint(eps, 1.0).value(ws))


def test_phase_weight_constants_have_unit_mass_and_no_second_moment():
    from phasefield_vesicle.units import PHASE_DELTA_A, PHASE_DELTA_B

    t = np.linspace(-30, 30, 600001)
    w = np.cosh(t) ** -4 * (PHASE_DELTA_A + PHASE_DELTA_B * np.tanh(t) ** 2)
    assert np.trapezoid(w, t) == pytest.approx(4 / 3, rel=1e-10)
    assert abs(np.trapezoid(t**2 * w, t)) < 1e-10


@pytest.mark.parametrize("fraction", [0.1, 0.3])
def test_phase_share_of_a_cap_is_the_sharp_cap_fraction(scene_factory, fraction):
    """The share A_A / M held by C_A on a tanh cap (xi along the sphere, eps across it)
    against the exact fraction f: the model error is O(eps^3, xi^3), the discrete
    gradient's (h / eps)^2 is what is left (1.6e-3 of a 30 % cap at eps / h = 3, 4e-4 at
    6); the plain int delta_eps (1 + u)/2 misses by the O(xi^2) boundary moment and the
    O(eps^2) int K (8 % of a 10 % cap at eps = 0.1)."""
    from phasefield_vesicle.model.composition import surface_delta

    eps = 0.05
    box = 1.0 + 0.3 + 8 * eps
    errors = []
    for per_h in (3, 6):
        n = round(box / (eps / per_h))
        setup = build(scene_factory(cells=(n, 2 * n), eps=eps, grid={"box": [box, 2 * box]},
                                    phases={"fraction": fraction, "interface_width": 1.5 * eps,
                                            "initial": "cap"}))
        errors.append(abs(_phase_share(setup.grid, setup.state, eps) - fraction))
    phi, u = setup.state
    plain = setup.grid.integrate(surface_delta(phi, eps)[0] * (1 + u) / 2) / (4 * np.pi)
    assert errors[0] < 1e-3
    assert errors[1] < 0.1 * abs(plain - fraction)
    assert np.log2(errors[0] / errors[1]) > 1.8


def test_phase_area_ignores_a_shift_of_the_bulk_composition(scene_factory):
    """A multiplier tilts the double well: u = +-1 + du in the bulk of the phases. A_A
    changes at second order in du (psi'(+-1) = 0), int delta (1 + u)/2 by du A / 2."""
    setup = build(scene_factory(cells=(60, 120), eps=0.08, grid={"box": [1.94, 3.88]},
                                phases={"fraction": 0.3, "interface_width": 0.12,
                                        "initial": "cap"}))
    i = [c.name for c in setup.model.constraints].index("phase_area")
    base = setup.model.constraint_values(setup.state)[i]
    bulk = np.abs(setup.state[1]) > 0.99
    change = {}
    for du in (0.01, 0.02):
        shifted = setup.state.copy()
        shifted[1] += du * bulk
        change[du] = abs(setup.model.constraint_values(shifted)[i] - base)
    assert change[0.02] / change[0.01] > 3.0  # 2 for a first-order change
    assert change[0.02] < 0.03 * (0.02 / 2 * 4 * np.pi)


def test_phase_share_of_a_budded_shape_is_the_sharp_domain_fraction():
    """A two-lobed (Cassini) vesicle with a neck of radius 0.45 whose upper lobe above
    z = 0.2 is phase A (44 % of the area, int_A K dA = 3.7 pi, not 4 pi f): the held share
    against the exact fraction on the sharp surface, 1.2e-4 (the plain int delta_eps
    (1 + u)/2 misses A_A by 4.5e-4 of the total area)."""
    import math

    from phasefield_vesicle.grids import CylindricalBackend
    from phasefield_vesicle.model.composition import surface_delta
    from phasefield_vesicle.shapes import MeridianDistance

    a, eps, xi, z0 = math.sqrt(1.2025), 0.05, 0.06, 0.2  # neck sqrt(a^2 - 1) = 0.45
    theta = np.linspace(0.0, np.pi, 4001)
    c2 = np.cos(2 * theta)
    rho = np.sqrt(c2 + np.sqrt(c2**2 + a**4 - 1))
    r, z = rho * np.sin(theta), rho * np.cos(theta)
    ds = np.hypot(np.diff(r), np.diff(z))
    band = 2 * np.pi * 0.5 * (r[1:] + r[:-1]) * ds
    exact, total = float(band[0.5 * (z[1:] + z[:-1]) > z0].sum()), float(band.sum())
    h = eps / 3
    grid = CylindricalBackend((round(1.9 / h), round(4.4 / h)), (1.9, 4.4))
    gr, gz = grid.meridian_coordinates()
    phi = np.tanh(MeridianDistance(np.stack([r, z], 1))(gr, gz) / (math.sqrt(2) * eps))
    u = np.tanh((gz - z0) / (math.sqrt(2) * xi))
    share = _phase_share(grid, np.stack([phi, u]), eps)
    plain = grid.integrate(surface_delta(phi, eps)[0] * (1 + u) / 2)
    assert abs(share - exact / total) < 2e-4
    assert abs(plain - exact) / total > 2 * abs(share - exact / total)
