r"""Axisymmetric (r, z) grid: finite-volume Laplacian and a fast-diagonalization solve.

Cells are centred at r_i = (i + 1/2) dr, z_j = z_0 + (j + 1/2) dz (py-pde's
``CylindricalSymGrid``), volumes w_ij = 2 pi r_i dr dz. The Laplacian is the
finite-volume form with zero flux through the axis (r = 0, a regularity condition, not
a boundary) and through the outer walls (Neumann):

.. math::
    (L a)_{ij} = \frac{r_{i+1/2}(a_{i+1,j} - a_{ij}) - r_{i-1/2}(a_{ij} - a_{i-1,j})}
                      {r_i\,dr^2}
               + \frac{a_{i,j+1} - 2 a_{ij} + a_{i,j-1}}{dz^2}

which equals py-pde's ``laplace`` with Neumann conditions and is symmetric in the
w-weighted inner product. L = L_r (x) 1 + 1 (x) L_z separates: L_z is diagonalized by
the DCT-II, L_r (an n_r x n_r matrix, W-symmetric) by a dense eigendecomposition made
once. Solving (I + tau p(L)) x = b then costs two DCTs and two n_r x n_r matrix
products, for any tau, with no refactorization when dt adapts.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.fft
from pde import CylindricalSymGrid
from scipy import sparse

from .base import Solver, StencilGrid, symbol


@nb.njit(cache=True)
def _laplace_cyl(a, out, cm, cp, dr2, dz2):
    nr, nz = a.shape
    for i in range(nr):
        for j in range(nz):
            c = a[i, j]
            s = 0.0
            if i > 0:
                s += cm[i] * (a[i - 1, j] - c)
            if i < nr - 1:
                s += cp[i] * (a[i + 1, j] - c)
            t = 0.0
            if j > 0:
                t += a[i, j - 1] - c
            if j < nz - 1:
                t += a[i, j + 1] - c
            out[i, j] = s * dr2 + t * dz2


def _central(n: int, h: float) -> sparse.csr_matrix:
    """Fourth-order central difference (8 (a_{i+1} - a_{i-1}) - (a_{i+2} - a_{i-2})) / 12h
    on n cells, ghost cells mirroring the end cells (even extension: a_{-1-k} = a_k)."""
    rows, cols, vals = [], [], []
    i = np.arange(n)
    for offset, weight in ((-2, 1.0), (-1, -8.0), (1, 8.0), (2, -1.0)):
        j = i + offset
        j = np.where(j < 0, -j - 1, np.where(j >= n, 2 * n - 1 - j, j))
        rows.append(i)
        cols.append(j)
        vals.append(np.full(n, weight / (12.0 * h)))
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n, n))


class CylindricalBackend(StencilGrid):
    """Axisymmetric grid r in [0, r_max], z in [-z_length/2, z_length/2]."""

    geometry = "axisymmetric"
    periodic = False

    def __init__(self, cells: tuple[int, int], box: tuple[float, float]):
        nr, nz = cells
        r_max, z_length = box
        self.pde_grid = CylindricalSymGrid(r_max, (-z_length / 2, z_length / 2), (nr, nz))
        self.shape = (nr, nz)
        self.spacing = np.asarray(self.pde_grid.discretization, dtype=float)
        self.r, self.z = (np.asarray(c, dtype=float) for c in self.pde_grid.axes_coords)
        dr, dz = self.spacing
        self.volume_factors = (2 * np.pi * dr * dz * self.r, np.ones(nz), np.ones(1))
        self.cell_volumes = np.ascontiguousarray(
            np.broadcast_to(self.volume_factors[0][:, None], self.shape)
        )
        faces = np.arange(nr + 1) * dr  # r_{i-1/2}, i = 0..nr
        self._cm = faces[:-1] / self.r  # r_{i-1/2} / r_i
        self._cp = faces[1:] / self.r  # r_{i+1/2} / r_i
        self._cp[-1] = 0.0  # no flux through r_max
        self._dr2, self._dz2 = 1.0 / dr**2, 1.0 / dz**2
        self._eig: np.ndarray | None = None

    # ------------------------------------------------------------------ operators
    def laplace(self, a: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty_like(a)
        _laplace_cyl(a, out, self._cm, self._cp, self._dr2, self._dz2)
        return out

    def wall_mask(self) -> np.ndarray:
        """Cells on the outer radius and the two z ends (the axis is no wall)."""
        mask = np.zeros(self.shape, bool)
        mask[-1, :] = mask[:, 0] = mask[:, -1] = True
        return mask

    def meridian_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        return np.meshgrid(self.r, self.z, indexing="ij")

    def gradient_matrices(self) -> tuple[sparse.csr_matrix, sparse.csr_matrix]:
        """Fourth-order central differences d/dr, d/dz in the meridian plane as sparse
        matrices (built once); mirror ghost cells at the axis (a is even in r) and at the
        walls (Neumann). Second order erred by 3 % in the Gaussian energy of a sphere at
        eps / h = 2.4, fourth order by 0.4 %."""
        if getattr(self, "_grad", None) is None:
            (nr, nz), (dr, dz) = self.shape, self.spacing
            self._grad = (sparse.kron(_central(nr, dr), sparse.identity(nz)).tocsr(),
                          sparse.kron(sparse.identity(nr), _central(nz, dz)).tocsr())
        return self._grad

    def _offsets(self):
        cm = self._cm[:, None] * self._dr2
        cp = self._cp[:, None] * self._dr2
        dz2 = np.full((1, self.shape[1]), self._dz2)
        return [((-1, 0), cm), ((1, 0), cp), ((0, -1), dz2), ((0, 1), dz2)]

    # ------------------------------------------------------------------ spectral part
    def _radial_eigensystem(self):
        """B = W^1/2 L_r W^-1/2 = Q diag(lam) Q^T, W = diag(r)."""
        nr = self.shape[0]
        lr = np.zeros((nr, nr))
        i = np.arange(nr)
        lr[i, i] = -(self._cm + self._cp) * self._dr2
        lr[i[1:], i[:-1]] = self._cm[1:] * self._dr2
        lr[i[:-1], i[1:]] = self._cp[:-1] * self._dr2
        sq = np.sqrt(self.r)
        b = sq[:, None] * lr / sq[None, :]
        lam, q = np.linalg.eigh(0.5 * (b + b.T))
        return lam, q, sq

    def laplace_eigenvalues(self) -> np.ndarray:
        """Eigenvalues Lambda_{m,k} = lam_r[m] + lam_z[k] of L (all <= 0)."""
        if self._eig is None:
            lam_r, self._q, self._sq = self._radial_eigensystem()
            nz = self.shape[1]
            lam_z = -4.0 * self._dz2 * np.sin(np.pi * np.arange(nz) / (2 * nz)) ** 2
            self._eig = lam_r[:, None] + lam_z[None, :]
        return self._eig

    def make_solver(self, a2: float, a1: float, a0: float) -> Solver:
        """x = (I + tau (a2 L^2 - a1 L + a0))^-1 b, by DCT in z and eigenvectors in r."""
        p = symbol(self.laplace_eigenvalues(), a2, a1, a0)
        q, sq = self._q, self._sq
        qt = np.ascontiguousarray(q.T)

        def solve(b: np.ndarray, tau: float) -> np.ndarray:
            bh = scipy.fft.dct(b * sq[:, None], type=2, axis=1, norm="ortho")
            xh = (qt @ bh) / (1.0 + tau * p)
            return scipy.fft.idct(q @ xh, type=2, axis=1, norm="ortho") / sq[:, None]

        return solve
