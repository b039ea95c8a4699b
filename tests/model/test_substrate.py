"""Adhesion to a substrate: exact derivatives, the sharp limit of the functional, w = 0."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from phasefield_vesicle.grids import CylindricalBackend
from phasefield_vesicle.model.base import Workspace
from phasefield_vesicle.model.substrate import SubstrateTerm, contact_shape
from phasefield_vesicle.scene import build, phase_field
from phasefield_vesicle.shapes import MeridianDistance

TWO_PHASE = {"fraction": 0.3, "line_tension": 1.0, "interface_width": 0.2,
             "initial": "random"}
CASES = {
    "axisymmetric": ("axisymmetric", (48, 128), None, {"adhesion": 3.0}, {}),
    "axisymmetric-phases-load": ("axisymmetric", (48, 128), None,
                                 {"adhesion_phases": [5.0, 1.0]},
                                 {"phases": TWO_PHASE, "load": {"pressure": 0.3,
                                                                "pole_height": 3.0}}),
    "3d-pattern": ("3d", (36, 36, 56), [3.0, 3.0, 4.7],
                   {"adhesion_profile": "2 * (1 + tanh(5 * sin(3 * x))) / 2"}, {}),
    "3d-normal-x": ("3d", (40, 36, 48), [3.4, 3.0, 4.2],
                    {"adhesion": 2.0, "normal": "x"}, {}),
}


@pytest.fixture(params=list(CASES), ids=list(CASES))
def setup(request, scene_factory):
    geometry, cells, box, substrate, extra = CASES[request.param]
    eps = 0.1 if geometry == "axisymmetric" else 0.18
    # the substrate touches the lowest point (the default height)
    scene = scene_factory(geometry, cells, eps=eps, initial="prolate", v=0.9,
                          grid={"box": box} if box else {},
                          substrate={**substrate, "range": 0.5 * eps},
                          **extra)
    return build(scene)


def _direction(setup):
    rng = np.random.default_rng(3)
    return rng.standard_normal(setup.state.shape) * (1 - setup.state[0] ** 2)


def _adhesion(setup):
    return next(t for t in setup.model.terms if t.name == "adhesion")


def test_the_initial_shape_feels_the_substrate(setup):
    """The touching shape lies in the potential's range (on the barrier, eq. A8)."""
    energy = setup.model.evaluate(setup.state).parts["adhesion"]
    assert abs(energy) > 0.01


def test_gradient_is_the_exact_derivative(setup):
    term, x, grid = _adhesion(setup), setup.state, setup.grid
    d = _direction(setup)
    h = 1e-5

    def energy(y):
        return term.contribute(Workspace(grid, y), np.zeros_like(y))

    grad = np.zeros_like(x)
    term.contribute(Workspace(grid, x), grad)
    fd = (energy(x + h * d) - energy(x - h * d)) / (2 * h)
    assert fd == pytest.approx(grid.integrate((grad * d).sum(0)), rel=1e-7)


def test_hessian_is_the_derivative_of_the_gradient(setup):
    model, x = setup.model, setup.state
    d = _direction(setup)
    mu = np.linspace(0.7, -1.9, len(model.constraints))
    h = 1e-6

    def total_gradient(y):
        ev = model.evaluate(y)
        return ev.gradient + np.tensordot(mu, ev.constraint_gradients, axes=1)

    fd = (total_gradient(x + h * d) - total_gradient(x - h * d)) / (2 * h)
    an = (model.hessian(x, mu) @ d.ravel()).reshape(d.shape)
    assert np.abs(fd - an).max() < 1e-5 * np.abs(an).max()


def test_no_adhesion_leaves_the_free_vesicle(scene_factory):
    """w = 0, the substrate below the shape's reach: the energy and its gradient are those
    of the scene without the section (the repulsion only acts below the plane)."""
    free = build(scene_factory(cells=(48, 128), initial="prolate", v=0.9))
    held = build(scene_factory(cells=(48, 128), initial="prolate", v=0.9,
                               substrate={"height": -1.8, "adhesion": 0.0}))
    a, b = free.model.evaluate(free.state), held.model.evaluate(held.state)
    assert abs(b.parts["adhesion"]) < 1e-14
    assert b.energy == pytest.approx(a.energy, rel=1e-14)
    assert np.abs(b.gradient - a.gradient).max() < 1e-12 * np.abs(a.gradient).max()


def sharp_adhered_shape(alpha_c: float = 0.3375):
    """The sharp sigmabar = 4 equilibrium nearest zero load (contact plane z = 0)."""
    from phasefield_vesicle.sharp.adhesion import adhesion_path

    sol = adhesion_path([alpha_c], 4.0)[-1]
    return np.column_stack([sol.r, sol.z]), sol.params["contact_radius"]


@pytest.fixture(scope="module")
def adhered():
    return sharp_adhered_shape()


def _functional(meridian, eps, ell, h):
    top = float(meridian[:, 1].max())
    grid = CylindricalBackend((round(1.6 / h), round((top + 0.4) / h)), (1.6, top + 0.4))
    shift = float(grid.pde_grid.axes_bounds[1][0]) + 0.2  # the plane 0.2 above the bottom
    rho, z = grid.meridian_coordinates()
    phi = phase_field(MeridianDistance(meridian)(rho, z - shift), eps)
    term = SubstrateTerm(grid, eps, 1, shift, 4.0, ell, 100.0)
    return term.contribute(Workspace(grid, phi[None]), np.zeros((1, *grid.shape)))


def _surface_integral(meridian, ell):
    """int_Gamma U(z) dA on the sharp surface (w = 4): the eps -> 0 limit at fixed ell."""
    from phasefield_vesicle.shapes import MeridianDistance

    spline = MeridianDistance(meridian)._spline
    chord = np.linspace(0.0, spline.x[-1], 400001)
    (r, z), (dr, dz) = spline(chord).T, spline(chord, 1).T
    u = 4.0 * contact_shape(z / ell)[0]
    f = u * 2 * np.pi * np.abs(r) * np.hypot(dr, dz)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(chord)))


def test_functional_tends_to_the_surface_integral_of_the_potential(adhered):
    """At fixed range ell, E_adh -> int_Gamma U(z) dA as eps -> 0 (eq. A2), measured on
    the sharp sigmabar = 4 shape: on the tanh profile the centre height is exact wherever
    the membrane is parallel to the plane, and the errors (2e-2, 4e-5, 7e-8) fall faster
    than any power of eps in this range."""
    meridian, _ = adhered
    ell = 0.04
    exact = _surface_integral(meridian, ell)
    eps = np.array([0.08, 0.04, 0.02])
    errors = np.array([_functional(meridian, e, ell, e / 2.5) - exact for e in eps])
    assert np.all(np.abs(errors[1:]) < np.abs(errors[:-1]) / 100)
    assert abs(errors[-1]) < 1e-7 * abs(exact)


def test_functional_tends_to_the_contact_area(adhered):
    """On the sharp equilibrium (tangential contact, meridional curvature c1 = 2 sqrt(w)
    at the contact line), E_adh -> -w pi x_p^2 as eps -> 0 with ell = eps / 4. The free
    membrane within ell of the plane adds the leading error of eq. A7,
    w 2 pi x_p (2 ell / c1)^(1/2) int_0^1 u(t^2) dt: the error tends to that term
    (ratio 1.41, 1.24, 1.18 at eps = 0.08, 0.04, 0.02; the rest is O(ell))."""
    meridian, xp = adhered
    exact = -4.0 * math.pi * xp**2
    tail = quad(lambda t: contact_shape(np.array(t * t))[0], 0.0, 1.0)[0]
    eps = np.array([0.08, 0.04, 0.02])
    errors = np.array([_functional(meridian, e, e / 4, e / 2.5) - exact for e in eps])
    leading = 4.0 * 2 * math.pi * xp * np.sqrt(2 * (eps / 4) / 4.0) * tail
    ratio = errors / leading
    assert np.all(np.diff(ratio) < 0) and np.all(ratio > 1) and ratio[-1] < 1.2
