r"""Gaussian bending with a phase-dependent modulus, on the axisymmetric grid.

The sharp energy is int kG(u) K dA with kG(u) = kG_B + (kG_A - kG_B) h(u) (h the
smoothstep of composition.py). By Gauss-Bonnet only the domain boundaries matter at
fixed topology. Along the meridian from the top pole (s = 0) to the bottom one (s = L),
with outward normal n = (sin theta, cos theta) and tangent t = (n_z, -n_r) in (r, z),
K dA = 2 pi sin(theta) theta' ds, and integration by parts gives

.. math::
    \int_\Gamma h K\, dA = 2\pi\,[h(0) + h(L)] + 2\pi \int_0^L n_z\, \partial_s h\, ds .

A cap of phase A at a pole, boundary at theta_b, gives 2 pi (1 - cos theta_b); with the
constant 4 pi kG_B this is the sharp solver's 2 pi kG_A (1 - cos theta_b) + 2 pi kG_B
(1 + cos theta_b) (sharp/twophase.py), and 4 pi (kG_B + (kG_A - kG_B) f) for a cap of
area fraction f on a sphere. The diffuse form averages this over the level sets
phi = c with the coarea weight (3/4)(1 - phi^2)|grad phi|, which integrates to exactly 1
across any monotone profile (int (3/4)(1 - c^2) dc over [-1, 1]) and equals
delta_eps(phi) on the tanh one; with n = -grad phi / |grad phi|:

.. math::
    E_G = 4\pi k_{G,\mathrm{ref}} + \Delta k_G \Big\{
          2\pi \int_\mathrm{axis} \tfrac34 (1 - \phi^2)\,|\partial_z\phi|\, h\, dz
        + 2\pi \iint \tfrac34 (1 - \phi^2)\,
          \frac{\phi_z\,(\phi_z\,\partial_r h - \phi_r\,\partial_z h)}{|\nabla\phi|}
          \,dr\,dz\Big\}.

The axis integral (over the cells next to the axis) is the pole term h(0) + h(L) of
every level set, so it sees which phase sits at each pole. Parallel curves of the
meridian share its normals and ds_d d/ds_d = ds d/ds, so for u constant along the
normals every level set gives the same value: the form is exact for any profile of phi,
not only in the limit, and bounded by the variation of h along the level sets. The
reference is the phase with the larger kG (Delta kG = kG_other - kG_ref <= 0, h the
other phase's indicator, h(-u) = 1 - h(u)), and h is taken at u clipped to [-1, 1]
(C^1, h'(+-1) = 0: the cubic h is unbounded outside). Simpler variants ran away in
budding runs; they and the bound on |Delta kG| the config enforces are in
docs/two-phase.md.

Energy and gradients use fourth-order central differences D_r, D_z
(grids/cylindrical.py). With (a, b) = (D_r phi, D_z phi), (p, q) = (D_r h, D_z h),
F = b^2 p - a b q, s = (a^2 + b^2 + r^2)^(1/2) (r = 1e-3 / eps, against
|grad phi| ~ 1 / (sqrt2 eps) on the membrane), G = (3/4)(1 - phi^2), the pole value
P h = (7/6 h_0 - 1/6 h_1) / dr on the cells next to the axis (h_1 the next cell out) and
0 elsewhere, and c = Delta kG 2 pi dr dz, the energy is c sum G Phi,
Phi = F / s + s P h. P is minus the axis end of sum_i (D_r h)_i dr for the mirrored
fourth-order D_r, so the pole term and the boundary term telescope for any h on the
grid (:func:`_pole_operator`), and

.. math::
    \partial_\phi E = c\,[G' \Phi + D_r^T(G\,\Phi_a) + D_z^T(G\,\Phi_b)],\qquad
    \partial_u E = c\, h'(u)\,[D_r^T(G\,\Phi_p) + D_z^T(G\,\Phi_q) + P^T(G s)],

with the slot derivatives Phi_a = -b q / s - F a / s^3 + (P h) a / s, Phi_b =
(2 b p - a q) / s - F b / s^3 + (P h) b / s, Phi_p = b^2 / s, Phi_q = -a b / s;
divided by the cell volumes for the W-gradient. The Hessian is exact too.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse

from .base import Workspace
from .composition import smoothstep


class GaussianTerm:
    """E_G of a two-phase axisymmetric scene with moduli (kG_A, kG_B)."""

    name = "gaussian"

    def __init__(self, grid, eps: float, moduli: tuple[float, float]):
        self.eps = eps
        # the phase with the larger kG is the reference (kG_ref K integrates to the
        # constant 4 pi kG_ref); the other one enters through h(+-u) = its indicator
        self._sign = 1.0 if moduli[0] <= moduli[1] else -1.0
        reference, other = (moduli[1], moduli[0]) if self._sign > 0 else moduli
        self.delta_kg = other - reference
        self.constant = 4 * math.pi * reference
        self._d = grid.gradient_matrices()
        self._dt = tuple(m.T.tocsr() for m in self._d)
        self._c = self.delta_kg * 2 * math.pi * float(np.prod(grid.spacing))
        self._w = grid.cell_volumes.ravel()
        self._reg = (1e-3 / eps) ** 2
        self._axis = _pole_operator(grid.shape, grid.spacing[0])

    def _parts(self, state: np.ndarray):
        """Everything the energy and its derivatives need, cell by cell: G(phi) and its
        derivatives, h(u) and its, the slots x = (a, b), y = (p, q), s, Phi and the slot
        derivatives Phi_x, Phi_y, Phi_h (h pointwise, the pole term)."""
        phi, u = state[0].ravel(), self._sign * state[1].ravel()
        dr, dz = self._d
        h, h1, h2 = smoothstep(np.clip(u, -1.0, 1.0))
        h1, h2 = self._sign * h1, np.where(np.abs(u) < 1.0, h2, 0.0)
        a, b, p, q = dr @ phi, dz @ phi, dr @ h, dz @ h
        s, ah = np.sqrt(a * a + b * b + self._reg), self._axis @ h
        f = b * (b * p - a * q)
        fx = (-b * q, 2 * b * p - a * q)  # dF/da, dF/db
        return {
            "G": (0.75 * (1 - phi * phi), -1.5 * phi, -1.5), "h": (h, h1, h2),
            "x": (a, b), "y": (p, q), "s": s, "f": f, "fx": fx, "ah": ah,
            "Phi": f / s + s * ah,
            "Phi_x": tuple(fx[i] / s - f * x / s**3 + ah * x / s
                           for i, x in enumerate((a, b))),
            "Phi_y": (b * b / s, -a * b / s),
        }

    def _energy_partials(self, state: np.ndarray):
        """(energy, dE/dphi, dE/du): the diffuse integral and its plain partials."""
        v = self._parts(state)
        (g, g1, _), (_, h1, _), c = v["G"], v["h"], self._c
        dt = self._dt
        e_phi = c * (g1 * v["Phi"] + dt[0] @ (g * v["Phi_x"][0]) + dt[1] @ (g * v["Phi_x"][1]))
        return c * float(np.dot(g, v["Phi"])), e_phi, h1 * self._d_energy_dh(v)

    def _d_energy_dh(self, v: dict) -> np.ndarray:
        """dE/dh at fixed phi (h taken as a free field)."""
        g, dt = v["G"][0], self._dt
        return self._c * (dt[0] @ (g * v["Phi_y"][0]) + dt[1] @ (g * v["Phi_y"][1])
                          + self._axis.T @ (g * v["s"]))

    def gradient(self, state: np.ndarray) -> np.ndarray:
        """The W-gradient (dE/dphi, dE/du) / w, shaped like the state."""
        _, e_phi, e_u = self._energy_partials(state)
        return (np.stack([e_phi, e_u]) / self._w).reshape(state.shape)

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float:
        energy, e_phi, e_u = self._energy_partials(ws.state)
        grad[0] += (e_phi / self._w).reshape(grad[0].shape)
        grad[1] += (e_u / self._w).reshape(grad[1].shape)
        return self.constant + energy

    def hessian(self, ws: Workspace) -> dict:
        r"""W-Hessian blocks of E = c sum G(phi) Phi(x, y, h): with D_x = (D_r, D_z) on
        phi and D_y = (D_r, D_z) on h(u),

        .. math::
            H_{\phi\phi} = c\,\big[G''\Phi + \textstyle\sum_i (D_{x_i}^T G'\Phi_{x_i}
                + G'\Phi_{x_i} D_{x_i}) + \sum_{ij} D_{x_i}^T G \Phi_{x_i x_j} D_{x_j}\big],

            H_{\phi h} = c\,\big[\textstyle\sum_k G'\Phi_{y_k} D_{y_k} + G'\Phi_h
                + \sum_{ik} D_{x_i}^T G\Phi_{x_i y_k} D_{y_k}
                + \sum_i D_{x_i}^T G \Phi_{x_i h}\big]

        (Phi is linear in y and h, so H_hh = 0), H_phiu = H_phih h'(u), H_uphi its
        adjoint, H_uu = h''(u) dE/dh, all divided by w. Entries below 1e-9 of the
        largest are dropped: the tanh tails of phi and u fill the whole box with them,
        and they tripled the LU's fill (10x its time) for no change of the Newton step.
        They are judged in the symmetric scaling W^-1/2 S W^-1/2 (S = w H), so that w H
        stays symmetric (the symmetric factorization of dynamics/linear.py).
        """
        v = self._parts(ws.state)
        (g, g1, g2), (_, h1, h2), c = v["G"], v["h"], self._c
        (a, b), (p, q), s, f, fx, ah = v["x"], v["y"], v["s"], v["f"], v["fx"], v["ah"]
        x, s3, s5 = (a, b), s**3, s**5
        fxy = {(0, 0): 0.0, (0, 1): -b, (1, 0): 2 * b, (1, 1): -a}  # d^2 F / dx_i dy_k
        fy = (b * b, -a * b)
        fxx = {(0, 0): 0.0, (0, 1): -q, (1, 0): -q, (1, 1): 2 * p}
        phi_xx = {(i, j): fxx[i, j] / s - (fx[i] * x[j] + fx[j] * x[i]) / s3
                  - f * (i == j) / s3 + 3 * f * x[i] * x[j] / s5
                  + ah * ((i == j) / s - x[i] * x[j] / s3)
                  for i in (0, 1) for j in (0, 1)}
        phi_xy = {(i, k): fxy[i, k] / s - fy[k] * x[i] / s3 for i in (0, 1) for k in (0, 1)}
        d, dt, diag = self._d, self._dt, sparse.diags
        phi_phi = c * (diag(g2 * v["Phi"])
                       + sum(dt[i] @ diag(g1 * v["Phi_x"][i]) + diag(g1 * v["Phi_x"][i]) @ d[i]
                             for i in (0, 1))
                       + sum(dt[i] @ diag(g * w) @ d[j] for (i, j), w in phi_xx.items()))
        phi_h = c * (sum(diag(g1 * v["Phi_y"][k]) @ d[k] for k in (0, 1))
                     + diag(g1 * s) @ self._axis
                     + sum(dt[i] @ diag(g * w) @ d[k] for (i, k), w in phi_xy.items())
                     + sum(dt[i] @ diag(g * x[i] / s) for i in (0, 1)) @ self._axis)
        e_h = self._d_energy_dh(v)
        cross = sparse.csr_matrix(phi_h @ diag(h1))
        blocks = {(0, 0): sparse.csr_matrix(phi_phi), (0, 1): cross,
                  (1, 0): cross.T.tocsr(), (1, 1): sparse.csr_matrix(diag(h2 * e_h))}
        scaled = {key: np.abs(_symmetrically_scaled(mat, self._w)) for key, mat in blocks.items()}
        floor = 1e-9 * max(a.max(initial=0.0) for a in scaled.values())
        inv_w = diag(1.0 / self._w)
        for key, mat in blocks.items():
            mat.data[scaled[key] < floor] = 0.0
            mat.eliminate_zeros()
            blocks[key] = sparse.csr_matrix(inv_w @ mat)
        return blocks


def _symmetrically_scaled(mat: sparse.csr_matrix, w: np.ndarray) -> np.ndarray:
    """The entries of W^-1/2 S W^-1/2 in the order of ``mat.data`` (S = ``mat``)."""
    rows = np.repeat(np.arange(mat.shape[0]), np.diff(mat.indptr))
    return mat.data / np.sqrt(w[rows] * w[mat.indices])


def _pole_operator(shape: tuple[int, int], dr: float) -> sparse.csr_matrix:
    """The pole term's h on the cells next to the axis, (7/6 h_0 - 1/6 h_1) / dr per row
    z (h_1 the next cell out), 0 elsewhere: minus the axis end of sum_i (D_r h)_i dr
    for the fourth-order D_r with mirror ghosts (h_-1 = h_0, h_-2 = h_1), so that the
    pole term and the boundary term telescope for any h on the grid, as
    2 pi h(0) + 2 pi int n_z h' ds do in the continuum. With h_0 alone (the earlier
    form) a patch of the other phase one cell wide at the axis gained a spurious
    (1/6) 2 pi |Delta kG| (docs/theory.md, "Certifying an equilibrium")."""
    nr, nz = shape
    j = np.arange(nz)
    rows = np.concatenate([j, j])
    cols = np.concatenate([j, nz + j])  # cell (0, j) and (1, j) of the (nr, nz) raveling
    vals = np.concatenate([np.full(nz, 7.0 / 6.0), np.full(nz, -1.0 / 6.0)]) / dr
    return sparse.csr_matrix((vals, (rows, cols)), shape=(nr * nz, nr * nz))
