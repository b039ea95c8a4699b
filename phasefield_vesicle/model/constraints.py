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

from ..units import AREA_CONSTANT, VOLUME_A, VOLUME_B
from . import kernels
from .base import Workspace
from .composition import surface_delta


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
        p = ws.phi.ravel()
        return {(0, 0): sparse.diags(
            -2 * p * (VOLUME_A + VOLUME_B * p**2) + 2 * VOLUME_B * p * (1 - p**2)
        )}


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
        p = ws.phi
        second = -2 * p * (VOLUME_A + VOLUME_B * p**2) + 2 * VOLUME_B * p * (1 - p**2)
        x = self.x.reshape([-1 if d == self.axis else 1 for d in range(p.ndim)])
        return {(0, 0): sparse.diags((x * second).ravel())}


class PhaseAreaConstraint:
    """Area of phase A on the diffuse membrane, A_A = int delta_eps(phi) (1 + u)/2 dx.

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
        _, d1, d2 = (x.ravel() for x in surface_delta(ws.phi, self.eps))
        half = 0.5 * (1 + ws.state[1].ravel())
        cross = sparse.diags(0.5 * d1)
        return {(0, 0): sparse.diags(d2 * half), (0, 1): cross, (1, 0): cross}
