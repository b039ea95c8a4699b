"""Closed one-phase vesicles: exact spheres, the virial identity, dE/dV = p."""

import math
import warnings

import numpy as np
import pytest

from phasefield_vesicle.errors import RunFailed
from phasefield_vesicle.sharp import solve_closed

FOUR_PI = 4 * math.pi


def test_sphere_energy_is_4pi():
    sol = solve_closed(pressure=1.0)
    assert abs(sol.energy - FOUR_PI) < 1e-8
    assert sol.reduced_volume == pytest.approx(1.0, abs=1e-8)
    assert sol.tension == pytest.approx(0.5, abs=1e-8)  # p = 2 lambda / R
    assert np.allclose(sol.H, 1.0, atol=1e-8)


def test_sphere_with_spontaneous_curvature_and_gaussian():
    sol = solve_closed(pressure=-3.0, spontaneous_curvature=0.3, gaussian_modulus=0.25)
    assert abs(sol.energy - FOUR_PI * ((1 - 0.3) ** 2 + 0.25)) < 1e-8
    # shape equation of a sphere: 2 k C (1 - C) = 2 lambda - p
    assert 2 * 0.3 * 0.7 == pytest.approx(2 * sol.tension - sol.pressure, abs=1e-8)


@pytest.mark.parametrize("v,branch", [(0.9, "prolate"), (0.8, "prolate"), (0.8, "oblate")])
def test_constraints_and_virial(v, branch):
    sol = solve_closed(v, branch)
    assert sol.area == pytest.approx(FOUR_PI, abs=1e-9)
    assert sol.reduced_volume == pytest.approx(v, abs=1e-9)
    # scale invariance of the C = 0 bending energy: 2 lambda A = 3 p V
    assert abs(2 * sol.tension * sol.area - 3 * sol.pressure * sol.volume) < 1e-6
    height, width = np.ptp(sol.z), 2 * sol.r.max()
    assert (height > width) == (branch == "prolate")
    assert sol.residual < 1e-6


def test_pressure_is_dE_dV():
    """Envelope theorem: dE/dV at fixed area equals p (F = E + lambda A - p V)."""
    v, h = 0.85, 1e-3
    e = [solve_closed(x).energy for x in (v - h, v + h)]
    sol = solve_closed(v)
    dEdV = (e[1] - e[0]) / (2 * h) / (FOUR_PI / 3)
    assert dEdV == pytest.approx(sol.pressure, rel=1e-5)


def test_nonzero_spontaneous_curvature():
    sol = solve_closed(0.9, "prolate", spontaneous_curvature=0.5)
    assert sol.reduced_volume == pytest.approx(0.9, abs=1e-9)
    v, h = 0.9, 1e-3
    e = [solve_closed(x, spontaneous_curvature=0.5).energy for x in (v - h, v + h)]
    assert (e[1] - e[0]) / (2 * h) / (FOUR_PI / 3) == pytest.approx(sol.pressure, rel=1e-5)


def test_prolate_is_up_down_symmetric():
    sol = solve_closed(0.8)
    S = sol.s[-1]
    mirrored = np.interp(S - sol.s, sol.s, sol.H)
    assert np.max(np.abs(mirrored - sol.H)[5:-5]) < 1e-5
    assert sol.neck_radius is not None  # a dumbbell waist at v = 0.8


def test_prolate_oblate_crossing_near_seifert():
    """Seifert, Berndl & Lipowsky 1991: prolate and oblate energies cross at v ~ 0.652."""
    d = {
        v: solve_closed(v, "prolate").energy - solve_closed(v, "oblate").energy
        for v in (0.64, 0.66)
    }
    assert d[0.64] > 0 > d[0.66]


def test_unknown_branch():
    with pytest.raises(ValueError):
        solve_closed(0.9, "torus")


def test_failure_is_reported():
    """No closed shape has v > 1: the continuation stops with a one-line RunFailed that
    names the residual and the last parameter reached, and the overflow of its diverging
    Newton iterates does not leak out as a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RunFailed, match=r"residual .* last converged v"):
            solve_closed(1.05)
