r"""Units, conventions and the constants of the diffuse functionals.

Units (dimensionless, used everywhere):

* length: R0 = sqrt(A / 4 pi), the radius of the sphere of the vesicle's area;
* energy: k0, the unit the scene's moduli are written in: the bending modulus k of
  W = k (H - C)^2 with the default ``bending_modulus = 1`` (k_B with phase B at 1);
  energies are absolute in k0, never divided by a scene's own modulus;
* time: tau = R0^3 / (M k) for the L2 gradient flow phi_t = -M dF/dphi (M = 1);
* tension lambda in k / R0^2, pressure p in k / R0^3, line tension sigma in k / R0.

Energy convention (the source's, eq. 12): W = k (H - C)^2 + kG K with H = (k1 + k2)/2,
positive for a sphere with outward normal; a sphere costs 4 pi k for any radius.

=====================  ===================  =========================
quantity               this code / source   Helfrich W = kappa/2 (2H - c0)^2 + kappa_G K
=====================  ===================  =========================
bending modulus        k                    kappa = k / 2
spontaneous curvature  C                    c0 = 2 C
Gaussian modulus       kG                   kappa_G = kG
sphere energy          4 pi k               8 pi kappa
=====================  ===================  =========================

Diffuse interface: phi = +1 inside, -1 outside, equilibrium profile
phi = tanh(d / (sqrt(2) eps)) with d the signed distance (positive inside). Its moments
fix the constants below (derivations in docs/theory.md).
"""

from __future__ import annotations

import math

SQRT2 = math.sqrt(2.0)


def to_helfrich(k: float, spontaneous_curvature: float = 0.0) -> tuple[float, float]:
    """(kappa, c0) of Helfrich's kappa/2 (2H - c0)^2 for the source's k (H - C)^2:
    kappa = k / 2, c0 = 2 C (both write the same energy density)."""
    return 0.5 * k, 2.0 * spontaneous_curvature


def from_helfrich(kappa: float, c0: float = 0.0) -> tuple[float, float]:
    """(k, C) of the source's k (H - C)^2 for Helfrich's kappa/2 (2H - c0)^2."""
    return 2.0 * kappa, 0.5 * c0

#: E_b = (k c_bend / eps) int g^2 dx  ->  int k (H - C)^2 dA,
#: because g -> -sqrt(2) (H - C) (1 - phi^2) and int (1 - q^2)^2 dd = (4 sqrt 2 / 3) eps.
BENDING_CONSTANT = 3.0 / (8.0 * SQRT2)

#: A_eps = c_area int [eps/2 |grad phi|^2 + (phi^2 - 1)^2 / (4 eps)] dx  ->  area,
#: because int eps q'^2 dd = 2 sqrt(2) / 3.
AREA_CONSTANT = 3.0 / (2.0 * SQRT2)

#: delta_eps(phi) = DELTA_CONSTANT / eps (1 - phi^2)^2 integrates to 1 across the profile,
#: because int (1 - q^2)^2 dd = (4 sqrt 2 / 3) eps.
DELTA_CONSTANT = 3.0 / (4.0 * SQRT2)

#: A_eps - A = AREA_MOMENT eps^2 int K dA + O(eps^4) for the tanh profile
#: (second moment 1.5 int t^2 sech^4 t dt = (pi^2 - 6) / 6); 4 pi AREA_MOMENT eps^2 for genus 0.
AREA_MOMENT = (math.pi**2 - 6.0) / 6.0

#: V_psi = int psi(phi) dx with psi(phi) = 1/2 + a (phi - phi^3/3) + b (phi^3/3 - phi^5/5):
#: psi(-1) = 0, psi(1) = 1, psi' = (1 - phi^2)(a + b phi^2) vanishes in the bulk, and the
#: first moment int t (psi(tanh t) - Theta(t)) dt is zero, so V_psi - V = O(eps^3)
#: instead of the (pi^2 / 12) eps^2 int 2H dA of int (1 + phi)/2.
#: (closed form: the first moment of (1 + tanh t)/2 - Theta(t) is -pi^2/24.)
VOLUME_A = math.pi**2 / 8.0
VOLUME_B = -5.0 * (math.pi**2 / 8.0 - 0.75)

#: The weight g = a + b phi^2 of the phase area's membrane measure (model/constraints.py,
#: PhaseAreaConstraint), which on the tanh profile is delta~ = delta_eps(phi) g:
#: int sech^4 t (a + b tanh^2 t) dt = 4/3 (unit
#: weight across the profile) and int t^2 sech^4 t (a + b tanh^2 t) dt = 0 (no second
#: moment), so int delta~ f dx - int_Gamma f dA = O(eps^4) instead of the
#: 0.645 eps^2 int f K dA of delta_eps, which is not a topological constant on a domain.
#: The first condition gives b = 5 (1 - a) (int sech^4 tanh^2 = 4/15), the second
#: a = pi^2 / 6.
PHASE_DELTA_A = math.pi**2 / 6.0
PHASE_DELTA_B = 5.0 * (1.0 - math.pi**2 / 6.0)
