r"""Diffuse Helfrich energy (Du, Liu & Wang 2004) with spontaneous curvature.

.. math::
    E_b[\phi] = \frac{c_b}{\epsilon} \int k\, g^2 \,dx, \qquad
    g = \epsilon \Delta\phi - \frac{1}{\epsilon}(\phi^2 - 1)(\phi + \sqrt2\,\epsilon C),
    \qquad c_b = \frac{3}{8\sqrt2}

For phi = tanh(d / (sqrt2 eps)), g -> -sqrt2 (H - C)(1 - phi^2), and E_b tends to the
source's E = int k (H - C)^2 dA (eq. 12); a sphere gives 4 pi k. The variational
derivative is

.. math::
    \frac{\delta E_b}{\delta\phi} = \frac{2 c_b}{\epsilon}\Big[\epsilon\,\Delta(k g)
        - \frac{1}{\epsilon} f_C'(\phi)\, k g\Big],\qquad
    f_C'(\phi) = 3\phi^2 - 1 + 2\sqrt2\,\epsilon C\phi .
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from ..units import BENDING_CONSTANT, SQRT2
from . import kernels
from .base import Stabilization, Workspace
from .composition import interpolate


class BendingTerm:
    r"""E_b with modulus k and spontaneous curvature C.

    One phase: k and C are numbers. Two phases (``phases`` given): k(u) and C(u)
    interpolate (k_A, k_B) and (C_A, C_B) with the smoothstep of composition.py, and
    the term also acts on u:

    .. math::
        \frac{\delta E_b}{\delta u} = \frac{c_b}{\epsilon}\big[k'(u)\, g^2
            + 2 k\, g\, \gamma\big],\qquad \gamma = \partial g/\partial u
            = \sqrt2\,(1 - \phi^2)\, C'(u).
    """

    name = "bending"

    def __init__(self, eps: float, k: float, c: float | np.ndarray, size: int,
                 phases: tuple[tuple[float, float], tuple[float, float]] | None = None):
        self.eps = eps
        self.phases = phases
        self.k = np.full(size, float(k))
        self.c = np.array(np.broadcast_to(np.asarray(c, dtype=float), (size,)))
        self._g = np.empty(size)
        self._kg = np.empty(size)
        self._k1 = np.empty(size)
        self._c1 = np.empty(size)
        self._pairs = tuple(np.asarray(p, dtype=float) for p in phases) if phases else None

    def _moduli(self, ws: Workspace):
        """k, C and their u-derivatives (zeros for one phase)."""
        if self.phases is None:
            zero = np.zeros_like(self.k)
            return (zero,) * 4
        u = ws.state[1].ravel()
        self.k[:], k1, k2 = interpolate(self.phases[0], u)
        self.c[:], c1, c2 = interpolate(self.phases[1], u)
        return k1, k2, c1, c2

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float:
        if self.phases is not None:
            kernels.two_phase_moduli(ws.state[1].ravel(), *self._pairs,
                                     self.k, self.c, self._k1, self._c1)
        phi, lap = ws.phi.ravel(), ws.lap_phi.ravel()
        energy = kernels.bending_density(
            phi, lap, self.k, self.c, ws.w, self.eps, self._g, self._kg
        )
        lap_kg = ws.grid.laplace(self._kg.reshape(ws.phi.shape)).ravel()
        kernels.bending_gradient(phi, lap_kg, self._kg, self.c, self.eps, grad[0].reshape(-1))
        if self.phases is not None:
            kernels.bending_composition_gradient(
                phi, self._g, self._kg, self._k1, self._c1, self.eps, grad[1].reshape(-1)
            )
        return energy

    def hessian(self, ws: Workspace) -> dict:
        k1, k2, c1, c2 = self._moduli(ws)
        phi, eps, k, c = ws.phi.ravel(), self.eps, self.k, self.c
        g = eps * ws.lap_phi.ravel() - (phi**2 - 1) * (phi + SQRT2 * eps * c) / eps
        fp = 3 * phi**2 - 1 + 2 * SQRT2 * eps * c * phi
        fpp = 6 * phi + 2 * SQRT2 * eps * c
        b = eps * ws.laplace_matrix - sparse.diags(fp / eps)
        s = 2.0 * BENDING_CONSTANT / eps
        blocks = {(0, 0): s * (b @ sparse.diags(k) @ b - sparse.diags(k * g * fpp / eps))}
        if self.phases is not None:
            gamma = SQRT2 * (1 - phi**2) * c1
            cross = sparse.diags(2 * SQRT2 * c1 * phi * k * g)
            dkg = sparse.diags(k1 * g + k * gamma)
            blocks[0, 1] = s * (b @ dkg - cross)
            blocks[1, 0] = s * (dkg @ b - cross)
            blocks[1, 1] = sparse.diags(0.5 * s * (
                k2 * g**2 + 4 * k1 * g * gamma + 2 * k * gamma**2
                + 2 * k * g * SQRT2 * (1 - phi**2) * c2
            ))
        return blocks

    def stabilization(self, s1: float = 4.0, s2: float = 4.0) -> Stabilization:
        """2 k c_b (eps L^2 - (s1/eps) L + s2/eps^3): the exact bulk linearization for s = 4."""
        k_max = max(self.phases[0]) if self.phases else float(self.k.max())
        scale = 2.0 * k_max * BENDING_CONSTANT
        return Stabilization(scale * self.eps, scale * s1 / self.eps, scale * s2 / self.eps**3)
