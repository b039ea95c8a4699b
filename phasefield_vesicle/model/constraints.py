r"""Area and volume functionals, held by Lagrange multipliers (tension, pressure).

Diffuse area (its sharp limit is the area of phi = 0 plus AREA_MOMENT eps^2 int K dA):

.. math::
    A_\epsilon = c_A \int \Big[\frac{\epsilon}{2}|\nabla\phi|^2
        + \frac{(\phi^2-1)^2}{4\epsilon}\Big] dx,\quad c_A = \frac{3}{2\sqrt2},\qquad
    \frac{\delta A_\epsilon}{\delta\phi}
        = c_A\Big[-\epsilon\Delta\phi + \frac{\phi^3-\phi}{\epsilon}\Big]

with |grad phi|^2 summed by parts, -<phi, L phi>, so the gradient is exact discretely.

Volume with a first-moment-free weight psi (units.py), V_psi - V = O(eps^3):

.. math::
    V_\psi = \int \psi(\phi)\, dx, \qquad \frac{\delta V_\psi}{\delta\phi} = \psi'(\phi)

Hessians: c_A (-eps L + (3 phi^2 - 1)/eps) and psi''(phi).

The multipliers enter as F = E + lambda A - p V (eq. 9 with mu = -lambda).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from ..units import AREA_CONSTANT, DELTA_CONSTANT, PHASE_DELTA_A, PHASE_DELTA_B, VOLUME_A, VOLUME_B
from . import kernels
from .base import Workspace


class AreaConstraint:
    name = "area"
    fields = (0,)

    def __init__(self, eps: float):
        self.eps = eps

    def value(self, ws: Workspace) -> float:
        return kernels.area_value(ws.phi.ravel(), ws.lap_phi.ravel(), ws.w, self.eps)

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        return kernels.area_value_gradient(
            ws.phi.ravel(), ws.lap_phi.ravel(), ws.w, self.eps, grad[0].reshape(-1)
        )

    def hessian(self, ws: Workspace) -> dict:
        phi = ws.phi.ravel()
        return {(0, 0): AREA_CONSTANT * (
            -self.eps * ws.laplace_matrix + sparse.diags((3 * phi**2 - 1) / self.eps)
        )}


class VolumeConstraint:
    name = "volume"
    fields = (0,)

    def value(self, ws: Workspace) -> float:
        return float(ws.psi_marginals[0].sum())

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        ws.psi_derivative(grad[0])
        return self.value(ws)

    def hessian(self, ws: Workspace) -> dict:
        return {(0, 0): sparse.diags(volume_weight(ws.phi.ravel())[2])}


class CentreConstraint:
    """Centre of volume along grid axis ``axis``, X = int x psi(phi) dx, held fixed
    (``coordinate``: the cell centres along that axis).

    Translations cost no energy, so the flow has a zero mode that lets the vesicle drift
    into the walls and makes the linearized step singular; holding the centre removes it.
    At an equilibrium the multiplier (a uniform body force) vanishes: a check.
    """

    fields = (0,)
    #: errors are measured against the volume of the unit sphere (R0^4 units), not 0
    scale = 4.0 * np.pi / 3.0

    def __init__(self, coordinate: np.ndarray, axis: int, name: str):
        self.x = np.asarray(coordinate, dtype=float)
        self.axis = axis
        self.name = f"centre_{name}"

    def value(self, ws: Workspace) -> float:
        return float(self.x @ ws.psi_marginals[self.axis])

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        ws.psi_derivative(grad[0], self.axis, self.x)
        return self.value(ws)

    def hessian(self, ws: Workspace) -> dict:
        second = volume_weight(ws.phi)[2]
        x = self.x.reshape([-1 if d == self.axis else 1 for d in range(ws.phi.ndim)])
        return {(0, 0): sparse.diags((x * second).ravel())}


class PhaseAreaConstraint:
    r"""Area of phase A on the diffuse membrane,

    .. math::
        A_A = \int \tilde\delta_\epsilon(\phi)\,\psi(u)\,dx,\qquad
        \tilde\delta_\epsilon = \delta_\epsilon(\phi)(a + b\phi^2),

    with the volume's weight psi (units.py) as the indicator of phase A: psi'(+-1) = 0,
    so a shift of the bulk composition off +-1 (the multiplier tilts the double well by
    O(mu xi / sigma)) changes A_A only at second order, and the first moment of
    psi(tanh t) - Theta(t) vanishes, so the diffuse domain boundary adds O(xi^3) instead
    of O(xi^2) per unit length and curvature. The membrane weight delta~ has no second
    moment across the profile (units.PHASE_DELTA_A, _B), so the O(eps^2) int_A K dA of
    delta_eps, which changes as a domain buds, is gone too. A_A is then the area of
    u > 0 on phi = 0 to O(eps^3, xi^3) (docs/two-phase.md).

    Holding it by a multiplier makes the composition flow Allen-Cahn with a global
    Lagrange multiplier (conserved), the choice allowed by issue 4.
    """

    name = "phase_area"
    fields = (0, 1)

    def __init__(self, eps: float):
        self.eps = eps

    def value(self, ws: Workspace) -> float:
        return kernels.phase_area_value(ws.phi.ravel(), ws.state[1].ravel(), ws.w, self.eps)

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        return kernels.phase_area_value_gradient(
            ws.phi.ravel(), ws.state[1].ravel(), ws.w, self.eps,
            grad[0].reshape(-1), grad[1].reshape(-1),
        )

    def hessian(self, ws: Workspace) -> dict:
        d, d1, d2 = phase_delta(ws.phi.ravel(), self.eps)
        p, p1, p2 = volume_weight(ws.state[1].ravel())
        cross = sparse.diags(d1 * p1)
        return {(0, 0): sparse.diags(d2 * p), (0, 1): cross, (1, 0): cross,
                (1, 1): sparse.diags(d * p2)}


def volume_weight(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """psi(x), psi'(x), psi''(x) of units.py: psi = 1/2 + a (x - x^3/3) + b (x^3/3 - x^5/5)."""
    x2 = x * x
    psi = 0.5 + VOLUME_A * (x - x * x2 / 3) + VOLUME_B * (x * x2 / 3 - x * x2 * x2 / 5)
    return psi, (1 - x2) * (VOLUME_A + VOLUME_B * x2), (
        -2 * x * (VOLUME_A + VOLUME_B * x2) + 2 * VOLUME_B * x * (1 - x2))


def phase_delta(phi: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """delta~(phi) = (c / eps) q^2 g, q = 1 - phi^2, g = a + b phi^2, and its first two
    derivatives: (c / eps)(-4 phi q g + 2 b phi q^2) and
    (c / eps)(-4 q g + 8 phi^2 g - 16 b phi^2 q + 2 b q^2)."""
    c = DELTA_CONSTANT / eps
    p2 = phi * phi
    q = 1 - p2
    g = PHASE_DELTA_A + PHASE_DELTA_B * p2
    b = PHASE_DELTA_B
    return (c * q * q * g, c * (-4 * phi * q * g + 2 * b * phi * q * q),
            c * (-4 * q * g + 8 * p2 * g - 16 * b * p2 * q + 2 * b * q * q))
