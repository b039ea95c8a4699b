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

from ..grids.base import gradient_square_derivative, table_matrix, weighted_laplace_derivative
from ..units import AREA_CONSTANT, PHASE_DELTA_A, PHASE_DELTA_B, VOLUME_A, VOLUME_B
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
    r"""Phase A's share of the diffuse membrane,

    .. math::
        C_A = c_A \int \Big[\frac{\epsilon}{2}|\nabla\phi|^2
              + \frac{(\phi^2-1)^2}{4\epsilon}\Big]\,g(\phi)\,\big(\psi(u) - f\big)\,dx
            = A_A - f M = 0,\qquad g = a + b\phi^2,

    with A_A and M the membrane measure rho_g = c_A [eps/2 |grad phi|^2 + W/eps] g(phi)
    weighted by psi(u) and by 1.

    * The indicator is the volume's weight psi (units.py): psi'(+-1) = 0, so a shift of
      the bulk composition off +-1 (the multiplier tilts the double well by
      O(mu xi / sigma)) changes A_A only at second order, and the first moment of
      psi(tanh t) - Theta(t) vanishes, so the diffuse domain boundary adds O(xi^3)
      instead of O(xi^2) per unit length and curvature.
    * On the tanh profile eps/2 |phi'|^2 = W/eps, so rho_g is delta~ = delta_eps
      (a + b phi^2), of unit mass across the profile and without second moment
      (units.PHASE_DELTA_A, _B): the O(eps^2) int_A K dA of delta_eps, which changes as a
      domain buds, is gone.
    * Written as a Ginzburg-Landau density, rho_g is stationary at tanh under every
      change of the profile across the membrane (the g' terms of its Euler-Lagrange
      equation cancel by equipartition), as the diffuse area is; delta~ alone is not:
      it measures the profile's width at first order, and the equilibrium profile's
      width moves with the multipliers, the spontaneous curvature and the grid,
      differently in the two phases (docs/two-phase.md, "Phase area", item 4).
    * The share A_A - f M rather than A_A against a number, because what the
      discretization leaves (the discrete profile's equipartition holds to
      O((h / eps)^2)) is common to both phases and cancels.

    Holding it by a multiplier makes the composition flow Allen-Cahn with a global
    Lagrange multiplier (conserved), the choice allowed by issue 4. In the sharp limit
    F = E + lambda A + mu C_A = E + (lambda + (1 - f) mu) A_A + (lambda - f mu) A_B, so
    the phases' tensions are those of :func:`phase_tensions`.

    With G = c_A g(phi) (psi(u) - f), Q = |grad phi|^2 and S = eps/2 Q + W/eps, the
    discrete C_A = <G, S> (the weighted Dirichlet form, grids/base.py) has the gradients
    -eps L_G phi + eps/2 G_phi Q + (G W)_phi / eps and G_u S.
    """

    name = "phase_area"
    fields = (0, 1)

    def __init__(self, eps: float, fraction: float):
        self.eps, self.fraction = eps, fraction
        #: C_A is held at zero; its error is measured against phase A's area
        self.scale = 4.0 * np.pi * fraction
        self._big_g: np.ndarray | None = None  # G, reused by every gradient

    def _weight(self, ws: Workspace) -> dict:
        """G = c_A g(phi) (psi(u) - f) and its derivatives, flat."""
        phi, u = ws.phi.ravel(), ws.state[1].ravel()
        p, p1, p2 = volume_weight(u)
        g, g1 = PHASE_DELTA_A + PHASE_DELTA_B * phi**2, 2 * PHASE_DELTA_B * phi
        share = AREA_CONSTANT * (p - self.fraction)
        return {"G": share * g, "phi": share * g1, "phiphi": share * 2 * PHASE_DELTA_B,
                "u": AREA_CONSTANT * g * p1, "uu": AREA_CONSTANT * g * p2,
                "uphi": AREA_CONSTANT * g1 * p1}

    def _well(self, ws: Workspace):
        """Q = |grad phi|^2, S = eps/2 Q + W/eps and W, W', W'' (W = (phi^2 - 1)^2 / 4)."""
        phi = ws.phi.ravel()
        q2 = ws.grid.gradient_square(ws.phi).ravel()
        well = 0.25 * (phi**2 - 1) ** 2
        return q2, 0.5 * self.eps * q2 + well / self.eps, (well, phi**3 - phi, 3 * phi**2 - 1)

    def value(self, ws: Workspace) -> float:
        q2 = ws.grid.gradient_square(ws.phi).ravel()
        return kernels.phase_share_value(ws.phi.ravel(), ws.state[1].ravel(), q2, ws.w,
                                         self.eps, self.fraction)

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        phi, u = ws.phi.ravel(), ws.state[1].ravel()
        q2 = ws.grid.gradient_square(ws.phi).ravel()
        if self._big_g is None or self._big_g.size != phi.size:
            self._big_g = np.empty(phi.size)
        kernels.phase_share_weight(phi, u, self.fraction, self._big_g)
        lap = ws.grid.weighted_laplace(self._big_g, ws.phi).ravel()
        return kernels.phase_share_gradient(phi, u, q2, lap, ws.w, self.eps, self.fraction,
                                            grad[0].reshape(-1), grad[1].reshape(-1))

    def hessian(self, ws: Workspace) -> dict:
        grid, eps, big = ws.grid, self.eps, self._weight(ws)
        q2, s, (well, well1, well2) = self._well(ws)
        dq = gradient_square_derivative(grid, ws.phi)
        g_w2 = big["phiphi"] * well + 2 * big["phi"] * well1 + big["G"] * well2  # (G W)''
        phiphi = (-eps * (table_matrix(*grid.neighbors(), weight=big["G"])
                          + weighted_laplace_derivative(grid, ws.phi, big["phi"]))
                  + 0.5 * eps * sparse.diags(big["phi"]) @ dq
                  + sparse.diags(0.5 * eps * big["phiphi"] * q2 + g_w2 / eps))
        u_phi = (sparse.diags(big["uphi"] * s + big["u"] * well1 / eps)
                 + 0.5 * eps * sparse.diags(big["u"]) @ dq)
        phi_u = sparse.diags(1 / ws.w) @ u_phi.T @ sparse.diags(ws.w)  # adjoint in <., .>_w
        return {(0, 0): phiphi.tocsr(), (0, 1): phi_u.tocsr(), (1, 0): u_phi.tocsr(),
                (1, 1): sparse.diags(big["uu"] * s)}


def phase_tensions(area_multiplier: float, phase_area_multiplier: float,
                   fraction: float) -> tuple[float, float]:
    """(lambda_A, lambda_B), the sharp phases' tensions, from the multipliers lambda of
    the area and mu of :class:`PhaseAreaConstraint`: lambda + (1 - f) mu and
    lambda - f mu (the tension jump lambda_B - lambda_A = -mu)."""
    return (area_multiplier + (1.0 - fraction) * phase_area_multiplier,
            area_multiplier - fraction * phase_area_multiplier)


def volume_weight(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """psi(x), psi'(x), psi''(x) of units.py: psi = 1/2 + a (x - x^3/3) + b (x^3/3 - x^5/5)."""
    x2 = x * x
    psi = 0.5 + VOLUME_A * (x - x * x2 / 3) + VOLUME_B * (x * x2 / 3 - x * x2 * x2 / 5)
    return psi, (1 - x2) * (VOLUME_A + VOLUME_B * x2), (
        -2 * x * (VOLUME_A + VOLUME_B * x2) + 2 * VOLUME_B * x * (1 - x2))
