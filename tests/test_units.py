"""The energy convention: W = k (H - C)^2 against Helfrich's kappa/2 (2H - c0)^2."""

import math

import numpy as np
import pytest

from phasefield_vesicle.analysis.surface import measure_axisymmetric
from phasefield_vesicle.grids import make_grid
from phasefield_vesicle.scene import phase_field
from phasefield_vesicle.units import from_helfrich, to_helfrich


def helfrich_sphere(kappa: float, c0: float, radius: float) -> float:
    """kappa/2 (2H - c0)^2 integrated over a sphere (H = 1 / R)."""
    return 0.5 * kappa * (2.0 / radius - c0) ** 2 * 4.0 * math.pi * radius**2


@pytest.mark.parametrize(("k", "c", "radius"), [(1.0, 0.0, 1.0), (2.5, 0.7, 0.8)])
def test_sphere_energy_converts_both_ways(k, c, radius):
    source = k * (1.0 / radius - c) ** 2 * 4.0 * math.pi * radius**2
    kappa, c0 = to_helfrich(k, c)
    assert kappa == pytest.approx(k / 2) and c0 == pytest.approx(2 * c)
    assert helfrich_sphere(kappa, c0, radius) == pytest.approx(source, rel=1e-14)
    assert from_helfrich(kappa, c0) == pytest.approx((k, c))
    if c == 0.0:  # the textbook values: 4 pi k = 8 pi kappa
        assert source == pytest.approx(4 * math.pi * k)
        assert helfrich_sphere(kappa, c0, radius) == pytest.approx(8 * math.pi * kappa)


def test_measured_sphere_energy_is_8_pi_kappa():
    """The code's own sharp-surface energy of a phase-field sphere, k = 3, in kappa units."""
    grid = make_grid("axisymmetric", (48, 96), (1.5, 3.0))
    rho, z = grid.meridian_coordinates()
    phi = phase_field(1.0 - np.hypot(rho, z), 0.06)
    k = 3.0
    energy = measure_axisymmetric(grid, phi, bending_modulus=k).bending_energy
    kappa, _ = to_helfrich(k)
    assert energy == pytest.approx(8 * math.pi * kappa, rel=2e-3)
