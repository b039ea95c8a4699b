r"""External loads: a fixed osmotic pressure, and a point force at the top pole.

Pressure instead of volume: the term -p V_psi (constraints.py's volume functional)
replaces the volume constraint, so F = E + lambda A - p V (eq. 9) with p given and V
free; p = 0 is the sharp adhesion model's condition (eq. 48).

Point load (eq. 43-44): the diffuse model holds the pole height fixed, and the force is
its multiplier. On the cells next to the axis (r = dr / 2), above a cut z_c below the
pole,

.. math::
    Z = z_c + \int_{z_c}^{\infty} \frac{1 + \phi(r_0, z)}{2}\, dz ,

which is the height of the top pole for a vesicle that is interior from z_c up to the
pole (the profile's odd part integrates to zero). It is linear in phi, so its Hessian
vanishes. At an equilibrium of E + mu Z, dE = -mu dZ: the vesicle is held by the force
F = -mu along +z (F > 0 pulls the pole away from the substrate), the load whose energy
is -F Z; in the sharp solver's units Fbar = F / (2 pi) (eq. 51). With a substrate the
target counts from the outer solution's plane, OUTER_PLANE ell below the attached
membrane (scene.py; docs/theory.md A11-A12): the force is then read at the sharp
shape's height, not 0.129 ell above it (dFbar/dZ ~ 1.4 made that an O(ell) error).
"""

from __future__ import annotations

import numpy as np

from .base import Workspace
from .constraints import VolumeConstraint


class PressureTerm:
    """-p V_psi: a fixed pressure difference p (k / R0^3) across the membrane."""

    name = "pressure"

    def __init__(self, pressure: float):
        self.p = pressure
        self._volume = VolumeConstraint()

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float:
        g = np.empty_like(grad[0])
        volume = self._volume.value_gradient(ws, g[None])
        grad[0] -= self.p * g
        return -self.p * volume

    def hessian(self, ws: Workspace) -> dict:
        return {(0, 0): -self.p * self._volume.hessian(ws)[(0, 0)]}


class PoleHeightConstraint:
    """Z, the height of the top pole on the axis (axisymmetric grid), held fixed."""

    name = "pole_height"
    fields = (0,)

    def __init__(self, grid, cut: float):
        z = np.asarray(grid.pde_grid.axes_coords[1], dtype=float)
        dz = float(grid.spacing[1])
        above = z > cut
        self.cut = float(z[above][0]) - 0.5 * dz  # the cell face just above ``cut``
        weight = np.zeros(grid.shape)
        weight[0] = np.where(above, 0.5 * dz, 0.0)
        self._weight = weight
        self._grad = np.divide(weight, grid.cell_volumes)
        self._offset = self.cut + float(weight[0].sum())  # the 1/2 of (1 + phi)/2

    def value(self, ws: Workspace) -> float:
        return self._offset + float(np.sum(self._weight[0] * ws.phi[0]))

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float:
        grad[0] = self._grad
        return self.value(ws)

    def hessian(self, ws: Workspace) -> dict:
        return {}
