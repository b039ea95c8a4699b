r"""Line tension: a Ginzburg-Landau energy of the composition u on the diffuse membrane.

.. math::
    E_l = \sigma c_A \int \delta_\epsilon(\phi)\Big[\frac{\xi}{2}|\nabla u|^2
          + \frac{(u^2 - 1)^2}{4\xi}\Big] dx
        + \frac{\eta}{2}\int \big(1 - (1-\phi^2)^2\big)|\nabla u|^2 dx,
    \qquad c_A = \frac{3}{2\sqrt2}.

Along the membrane the composition relaxes to u = tanh(s / (sqrt2 xi)) across a domain
boundary, whose 1D Ginzburg-Landau energy is int [xi/2 u'^2 + (u^2-1)^2/(4 xi)] ds =
2 sqrt2 / 3 = 1 / c_A; with int delta_eps dn = 1 across the membrane, E_l -> sigma x
(boundary length). Normal variations of u inside the layer cost |grad u|^2 too, so u
becomes constant across the membrane. The second term (eta small, default 1e-3 k)
extends u harmonically off the membrane, where delta_eps vanishes, so that u stays
smooth and bounded there and nothing evolves without cost.

Both gradient terms are one weighted Dirichlet energy (1/2) D_c(u) with
c(phi) = sigma c_A xi delta_eps(phi) + eta (1 - (1 - phi^2)^2), discretized with face
weights (grids/base.py: weighted_laplace, gradient_square), so that

.. math::
    \frac{\delta E_l}{\delta u} = -\nabla\cdot(c\nabla u)
        + \frac{\sigma c_A}{\xi}\delta_\epsilon W'(u),
    \qquad
    \frac{\delta E_l}{\delta \phi} = \frac{c'(\phi)}{2}|\nabla u|^2
        + \frac{\sigma c_A}{\xi}\delta_\epsilon'(\phi) W(u),\qquad W = \frac{(u^2-1)^2}{4}.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from ..grids.base import table_matrix, weighted_laplace_derivative
from ..units import AREA_CONSTANT, DELTA_CONSTANT
from . import kernels
from .base import Stabilization, Workspace
from .composition import surface_delta


class LineTerm:
    name = "line"

    def __init__(self, eps: float, line_tension: float, width: float, extension: float):
        self.eps, self.sigma, self.xi, self.eta = eps, line_tension, width, extension
        self._c: np.ndarray | None = None

    def _weight(self, phi: np.ndarray):
        """c(phi), c'(phi), c''(phi) of the Dirichlet term."""
        d, d1, d2 = surface_delta(phi, self.eps)
        s = self.sigma * AREA_CONSTANT * self.xi
        q = 1 - phi**2
        e0, e1, e2 = 1 - q * q, 4 * phi * q, 4 * (1 - 3 * phi**2)
        return s * d + self.eta * e0, s * d1 + self.eta * e1, s * d2 + self.eta * e2

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float:
        phi, u, grid = ws.phi.ravel(), ws.state[1], ws.grid
        if self._c is None:
            self._c = np.empty(phi.size)
        s_xi = self.sigma * AREA_CONSTANT * self.xi
        kernels.line_weight(phi, self.eps, s_xi, self.eta, self._c)
        q2 = grid.gradient_square(u).ravel()
        lap_c_u = grid.weighted_laplace(self._c, u).ravel()
        return kernels.line_gradient(
            phi, u.ravel(), q2, lap_c_u, ws.w, self.eps, s_xi,
            self.sigma * AREA_CONSTANT / self.xi, self.eta,
            grad[0].reshape(-1), grad[1].reshape(-1),
        )

    def hessian(self, ws: Workspace) -> dict:
        phi, u, grid = ws.phi.ravel(), ws.state[1].ravel(), ws.grid
        c, c1, c2 = self._weight(phi)
        d, d1, d2 = surface_delta(phi, self.eps)
        s = self.sigma * AREA_CONSTANT / self.xi
        lap_c = table_matrix(*grid.neighbors(), weight=c)
        q2 = grid.gradient_square(ws.state[1]).ravel()
        u_phi = -weighted_laplace_derivative(grid, u, c1) + sparse.diags(s * d1 * (u**3 - u))
        w = grid.cell_volumes.ravel()
        phi_u = sparse.diags(1 / w) @ u_phi.T @ sparse.diags(w)  # adjoint in <., .>_w
        return {
            (0, 0): sparse.diags(0.5 * c2 * q2 + s * d2 * 0.25 * (u**2 - 1) ** 2),
            (0, 1): phi_u,
            (1, 0): u_phi,
            (1, 1): -lap_c + sparse.diags(s * d * (3 * u**2 - 1)),
        }

    def stabilization(self) -> Stabilization:
        """Constant-coefficient bound of the u-block: a1 (-L) + a0."""
        d_max = DELTA_CONSTANT / self.eps
        s = self.sigma * AREA_CONSTANT
        return Stabilization(0.0, max(s * self.xi * d_max, self.eta), 2.0 * s * d_max / self.xi)
