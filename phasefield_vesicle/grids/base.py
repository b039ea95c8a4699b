"""The interface every grid backend provides to the model and the stepper.

A backend wraps a py-pde grid and supplies exactly what differs between geometries:

* ``laplace(a, out)``, the discrete Laplacian L, symmetric with respect to the
  cell-volume inner product <a, b> = sum_i w_i a_i b_i (so that summation by parts
  holds exactly: <a, L b> = <L a, b>, and -<a, L a> / 2 is the discrete Dirichlet
  energy of a);
* ``integrate(a)`` = <a, 1>;
* ``make_solver(a2, a1, a0)``: the solve of (I + tau (a2 L^2 - a1 L + a0)) x = b for
  any tau, by a transform that diagonalizes L (so dt can change at no cost);
* ``laplace_matrix()``: L as a sparse matrix, for the frozen-Jacobian linear part;
* ``neighbors()``: the stencil as a table (neighbour index, coefficient), from which the
  weighted operators ``weighted_laplace(c, a)`` = div(c grad a) and
  ``gradient_square(a)`` = |grad a|^2 are built once for both geometries (the periodic
  box overrides them with direct stencil loops, 2-3x faster than the table);
* ``wall_mask()``: the outermost layer of cells, where the membrane must never be;
* ``meridian_coordinates()``: (rho, z) of every cell, rho the distance from the z axis,
  for seeding axisymmetric shapes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numba as nb
import numpy as np
from scipy import sparse

Solver = Callable[[np.ndarray, float], np.ndarray]


class GridBackend(Protocol):
    """What the model, the stepper and the analysis need from a grid."""

    geometry: str
    pde_grid: object  # the py-pde grid (CylindricalSymGrid or CartesianGrid)
    shape: tuple[int, ...]
    spacing: np.ndarray
    cell_volumes: np.ndarray
    #: (w0, w1, w2) with cell_volumes = w0[i] w1[j] w2[k] on the grid seen as three axes
    #: (the axisymmetric (nr, nz) as (nr, nz, 1)): integrals without reading a weight field
    volume_factors: tuple[np.ndarray, np.ndarray, np.ndarray]

    def laplace(self, a: np.ndarray, out: np.ndarray | None = None) -> np.ndarray: ...

    def integrate(self, a: np.ndarray) -> float: ...

    def laplace_eigenvalues(self) -> np.ndarray: ...

    def laplace_matrix(self) -> sparse.csr_matrix: ...

    def neighbors(self) -> tuple[np.ndarray, np.ndarray]: ...

    def weighted_laplace(self, c: np.ndarray, a: np.ndarray) -> np.ndarray: ...

    def gradient_square(self, a: np.ndarray) -> np.ndarray: ...

    def wall_mask(self) -> np.ndarray: ...

    def make_solver(self, a2: float, a1: float, a0: float) -> Solver: ...

    def meridian_coordinates(self) -> tuple[np.ndarray, np.ndarray]: ...


class StencilGrid:
    """The parts both backends share once they name their stencil (``_offsets``) and
    whether it wraps (``periodic``): the neighbour table, the sparse L, integration."""

    periodic: bool
    shape: tuple[int, ...]
    cell_volumes: np.ndarray

    def _offsets(self) -> list:
        raise NotImplementedError

    def neighbors(self) -> tuple[np.ndarray, np.ndarray]:
        """Stencil table (neighbour index, coefficient), built once."""
        if getattr(self, "_table", None) is None:
            self._table = neighbor_table(self.shape, self._offsets(), self.periodic)
        return self._table

    def laplace_matrix(self) -> sparse.csr_matrix:
        """L as a sparse CSR matrix (built once)."""
        if getattr(self, "_lmat", None) is None:
            self._lmat = table_matrix(*self.neighbors())
        return self._lmat

    def integrate(self, a: np.ndarray) -> float:
        return float(np.vdot(self.cell_volumes, a))

    def weighted_laplace(self, c: np.ndarray, a: np.ndarray) -> np.ndarray:
        """div(c grad a) with face values (c_i + c_j)/2; symmetric in the cell-volume product.

        The discrete weighted Dirichlet energy D_c(a) = -<a, L_c a> has the W-gradient
        -2 L_c a in a and c'(phi) |grad a|^2 (``gradient_square``) in phi when c = c(phi).
        """
        index, coef = self.neighbors()
        out = np.empty(a.size)
        _weighted_laplace(index, coef, c.ravel(), a.ravel(), out)
        return out.reshape(a.shape)

    def gradient_square(self, a: np.ndarray) -> np.ndarray:
        """|grad a|^2_i = (1/2) sum_j c_ij (a_j - a_i)^2, so that -<a, L a> = <|grad a|^2, 1>."""
        index, coef = self.neighbors()
        out = np.empty(a.size)
        _gradient_square(index, coef, a.ravel(), out)
        return out.reshape(a.shape)


def symbol(eig: np.ndarray, a2: float, a1: float, a0: float) -> np.ndarray:
    """p(Lambda) = a2 Lambda^2 - a1 Lambda + a0 of the stabilized operator at eigenvalues."""
    return (a2 * eig - a1) * eig + a0


def neighbor_table(shape: tuple[int, ...], offsets: list, periodic: bool):
    """(index, coef) arrays of shape (n_offsets, n_cells): the flat index of each cell's
    neighbour at every offset and the stencil coefficient c_ij (0 where there is none).

    With these, (L a)_i = sum_k coef[k, i] (a[index[k, i]] - a[i]) for either geometry.
    """
    n = int(np.prod(shape))
    index = np.arange(n).reshape(shape)
    nbs, coefs = [], []
    for offset, coef in offsets:
        coef = np.array(np.broadcast_to(coef, shape), dtype=float)
        if periodic:
            nb = np.roll(index, [-o for o in offset], axis=tuple(range(len(shape))))
        else:
            moved = [g + o for g, o in zip(np.indices(shape), offset, strict=True)]
            ok = np.all([(m >= 0) & (m < s) for m, s in zip(moved, shape, strict=True)], axis=0)
            nb = index.copy()
            nb[ok] = index[tuple(m[ok] for m in moved)]
            coef[~ok] = 0.0
        nbs.append(nb.ravel())
        coefs.append(coef.ravel())
    return np.array(nbs, dtype=np.int64), np.array(coefs)


def table_matrix(index: np.ndarray, coef: np.ndarray, weight: np.ndarray | None = None):
    """Sparse matrix of a -> sum_k coef_k w_ik (a[nb] - a[i]), w_ik = (c_i + c_nb) / 2."""
    k, n = coef.shape
    rows = np.tile(np.arange(n), k)
    c = coef if weight is None else coef * 0.5 * (weight[None, :] + weight[index])
    c = c.ravel()
    off = sparse.csr_matrix((c, (rows, index.ravel())), shape=(n, n))
    diag = np.asarray(off.sum(axis=1)).ravel()
    return (off - sparse.diags(diag)).tocsr()


@nb.njit(cache=True)
def _weighted_laplace(index, coef, c, a, out):
    k, n = coef.shape
    for i in range(n):
        s = 0.0
        for j in range(k):
            m = index[j, i]
            s += coef[j, i] * 0.5 * (c[i] + c[m]) * (a[m] - a[i])
        out[i] = s


@nb.njit(cache=True)
def _gradient_square(index, coef, a, out):
    k, n = coef.shape
    for i in range(n):
        s = 0.0
        for j in range(k):
            d = a[index[j, i]] - a[i]
            s += coef[j, i] * d * d
        out[i] = 0.5 * s


def gradient_square_derivative(grid: GridBackend, a: np.ndarray):
    """Sparse d|grad a|^2/da of ``gradient_square``: c_ij (a_j - a_i) off the diagonal,
    -sum_j c_ij (a_j - a_i) on it."""
    index, coef = grid.neighbors()
    av = a.ravel()
    k, n = coef.shape
    flux = coef * (av[index] - av[None, :])
    off = sparse.csr_matrix((flux.ravel(), (np.tile(np.arange(n), k), index.ravel())),
                            shape=(n, n))
    return (off - sparse.diags(flux.sum(axis=0))).tocsr()


def weighted_laplace_derivative(grid: GridBackend, a: np.ndarray, dc: np.ndarray):
    """Sparse d(L_c a)/dphi for c = c(phi), given dc = c'(phi) (Hessian cross terms)."""
    index, coef = grid.neighbors()
    av, dcv = a.ravel(), dc.ravel()
    k, n = coef.shape
    diff = av[index] - av[None, :]
    diag = 0.5 * dcv * (coef * diff).sum(axis=0)
    off = sparse.csr_matrix(((0.5 * coef * diff * dcv[index]).ravel(),
                             (np.tile(np.arange(n), k), index.ravel())), shape=(n, n))
    return (off + sparse.diags(diag)).tocsr()
