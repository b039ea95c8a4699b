r"""Periodic 3D box: 7-point Laplacian and an FFT solve.

Cells of size h_x h_y h_z on py-pde's periodic ``CartesianGrid``, centred on the
origin. The Laplacian is the second-order 7-point stencil; its Fourier symbol
Lambda(k) = -sum_d (4 / h_d^2) sin^2(k_d h_d / 2) is used in the solve, so the implicit
operator and the explicit remainder are discretized alike and the split is exact.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.fft
from pde import CartesianGrid

from .base import Solver, StencilGrid, symbol

# The kernels walk rows along z and pick the x and y neighbours' rows once per row, not
# per cell (3x faster than wrapping every index); the Laplacian, called most, also treats
# the two wrapped ends of each row apart.


@nb.njit(inline="always")
def _neighbour_rows(a, i, j):
    """Row (i, j, :) of a and the rows of its four x and y neighbours (periodic)."""
    nx, ny = a.shape[0], a.shape[1]
    return a[i, j], a[(i - 1) % nx, j], a[(i + 1) % nx, j], a[i, (j - 1) % ny], a[i, (j + 1) % ny]


@nb.njit(cache=True)
def _laplace_periodic(a, out, cx, cy, cz):
    nx, ny, nz = a.shape
    for i in range(nx):
        for j in range(ny):
            row, xm, xp, ym, yp = _neighbour_rows(a, i, j)
            o = out[i, j]
            for k in range(nz):
                c = row[k]
                o[k] = cx * (xm[k] + xp[k] - 2 * c) + cy * (ym[k] + yp[k] - 2 * c)
            for k in range(1, nz - 1):
                o[k] += cz * (row[k - 1] + row[k + 1] - 2 * row[k])
            o[0] += cz * (row[nz - 1] + row[1] - 2 * row[0])
            o[nz - 1] += cz * (row[nz - 2] + row[0] - 2 * row[nz - 1])


@nb.njit(cache=True)
def _weighted_laplace_periodic(c, a, out, cx, cy, cz):
    nx, ny, nz = a.shape
    for i in range(nx):
        for j in range(ny):
            ar, axm, axp, aym, ayp = _neighbour_rows(a, i, j)
            cr, cxm, cxp, cym, cyp = _neighbour_rows(c, i, j)
            o = out[i, j]
            for k in range(nz):
                ci, ai = cr[k], ar[k]
                o[k] = 0.5 * (
                    cx * ((cxm[k] + ci) * (axm[k] - ai) + (cxp[k] + ci) * (axp[k] - ai))
                    + cy * ((cym[k] + ci) * (aym[k] - ai) + (cyp[k] + ci) * (ayp[k] - ai))
                )
            for k in range(nz):  # the faces (k, k + 1), each added to both its cells
                kp = k + 1 if k < nz - 1 else 0
                flux = 0.5 * cz * (cr[kp] + cr[k]) * (ar[kp] - ar[k])
                o[k] += flux
                o[kp] -= flux


@nb.njit(cache=True)
def _gradient_square_periodic(a, out, cx, cy, cz):
    nx, ny, nz = a.shape
    for i in range(nx):
        for j in range(ny):
            row, xm, xp, ym, yp = _neighbour_rows(a, i, j)
            o = out[i, j]
            for k in range(nz):
                ai = row[k]
                o[k] = 0.5 * (cx * ((xm[k] - ai) ** 2 + (xp[k] - ai) ** 2)
                              + cy * ((ym[k] - ai) ** 2 + (yp[k] - ai) ** 2))
            for k in range(nz):  # the faces (k, k + 1), half to each of their cells
                kp = k + 1 if k < nz - 1 else 0
                half = 0.5 * cz * (row[kp] - row[k]) ** 2
                o[k] += half
                o[kp] += half


@nb.njit(cache=True)
def _scale_spectrum(bh, factor):
    """bh *= factor in place, complex by real (numpy casts factor to complex: 2x slower)."""
    for i in range(bh.size):
        bh[i] = bh[i] * factor[i]


class CartesianBackend(StencilGrid):
    """Periodic box [-L_x/2, L_x/2] x [-L_y/2, L_y/2] x [-L_z/2, L_z/2]."""

    geometry = "3d"
    periodic = True

    def __init__(self, cells: tuple[int, int, int], box: tuple[float, float, float]):
        bounds = [(-length / 2, length / 2) for length in box]
        self.pde_grid = CartesianGrid(bounds, list(cells), periodic=True)
        self.shape = tuple(int(n) for n in cells)
        self.spacing = np.asarray(self.pde_grid.discretization, dtype=float)
        self.cell_volume = float(np.prod(self.spacing))
        self.cell_volumes = np.full(self.shape, self.cell_volume)
        nx, ny, nz = self.shape
        self.volume_factors = (np.full(nx, self.cell_volume), np.ones(ny), np.ones(nz))
        self._c = tuple(float(c) for c in 1.0 / self.spacing**2)
        self._eig: np.ndarray | None = None

    def laplace(self, a: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty_like(a)
        _laplace_periodic(a, out, *self._c)
        return out

    def integrate(self, a: np.ndarray) -> float:
        return float(a.sum()) * self.cell_volume

    def weighted_laplace(self, c: np.ndarray, a: np.ndarray) -> np.ndarray:
        out = np.empty(self.shape)
        _weighted_laplace_periodic(c.reshape(self.shape), a.reshape(self.shape), out, *self._c)
        return out.reshape(a.shape)

    def gradient_square(self, a: np.ndarray) -> np.ndarray:
        out = np.empty(self.shape)
        _gradient_square_periodic(a.reshape(self.shape), out, *self._c)
        return out.reshape(a.shape)

    def wall_mask(self) -> np.ndarray:
        """The six faces of the box (a vesicle must not wrap around the periodic box)."""
        mask = np.zeros(self.shape, bool)
        for d in range(3):
            idx = [slice(None)] * 3
            for end in (0, -1):
                idx[d] = end
                mask[tuple(idx)] = True
        return mask

    def meridian_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = self.pde_grid.cell_coords.transpose(3, 0, 1, 2)
        return np.hypot(x, y), z

    def _offsets(self):
        offsets = []
        for d, c in enumerate(self._c):
            for sign in (-1, 1):
                off = [0, 0, 0]
                off[d] = sign
                offsets.append((tuple(off), np.asarray(c)))
        return offsets

    def laplace_eigenvalues(self) -> np.ndarray:
        """Symbol of the 7-point Laplacian on the rfftn frequency grid."""
        if self._eig is None:
            eig = 0.0
            for d, (n, h) in enumerate(zip(self.shape, self.spacing, strict=True)):
                m = np.arange(n // 2 + 1) if d == 2 else np.arange(n)
                lam = -4.0 / h**2 * np.sin(np.pi * m / n) ** 2
                shape = [1, 1, 1]
                shape[d] = len(m)
                eig = eig + lam.reshape(shape)
            self._eig = np.asarray(eig)
        return self._eig

    def make_solver(self, a2: float, a1: float, a0: float) -> Solver:
        """x = (I + tau (a2 L^2 - a1 L + a0))^-1 b by a real FFT."""
        p = symbol(self.laplace_eigenvalues(), a2, a1, a0)
        shape = self.shape
        cache: dict[float, np.ndarray] = {}  # 1 / (1 + tau p) of the last tau

        def solve(b: np.ndarray, tau: float) -> np.ndarray:
            if tau not in cache:
                cache.clear()
                cache[tau] = 1.0 / (1.0 + tau * p)
            bh = scipy.fft.rfftn(b)
            _scale_spectrum(bh.reshape(-1), cache[tau].reshape(-1))
            return scipy.fft.irfftn(bh, s=shape, overwrite_x=True)

        return solve
