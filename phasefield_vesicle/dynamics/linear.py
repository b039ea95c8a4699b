r"""The implicit linear part A of the IMEX step: two strategies behind one interface.

``stabilized``
    A constant-coefficient operator per field (for phi: 2 k c_b (eps L^2 - (4/eps) L
    + 4/eps^3), the exact linearization about phi = +-1). Its solve is a transform
    (DCT / eigenvectors on the cylindrical grid, FFT on the periodic box), free to redo
    for any dt. Energy-stable at any dt, but it penalizes the translation mode of the
    interface (whose true stiffness is ~0) with ~6 k c_b / eps^3: interface motion per
    step is capped near eps^3 / (13 k c_b), so shape relaxation takes ~10^4 steps.

``jacobian``
    The exact Hessian of E + sum_c mu_c C_c frozen at the start of the step
    (linearly implicit / Rosenbrock-Euler), factorized by sparse LU once per step. It
    leaves the translation mode free; as dt grows the step becomes a Newton step of the
    constrained equilibrium, which converges quadratically in a few tens of steps.

The LU of ``jacobian`` is SciPy's SuperLU (``dynamics.factorization = "superlu"``, the
default: serial and bit-reproducible) or Intel MKL's PARDISO through pypardiso
(``"pardiso"``, the optional extra ``phasefield-vesicle[pardiso]``: a nested-dissection,
multithreaded LU, several times faster on the fine grids of ``check --refine``;
docs/numerics.md).

J is the L2 Hessian W^-1 S of the discrete energy, W the cell volumes and S = d^2 L / dX^2
symmetric. PARDISO therefore factorizes the symmetric form of the step,

.. math::
    (I + \tau J)\, x = b \iff (W + \tau S)\, x = W b,

by a symmetric indefinite LDL^T (Bunch-Kaufman pivoting: the Hessian of the Lagrangian
has a few negative directions off the constraints' tangent space), which stores half the
factor of the LU. The symmetry of W J is tested once per run; a model whose Hessian is
not symmetric to SYMMETRY keeps the LU.
"""

from __future__ import annotations

import weakref

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

from ..model import Model

FACTORIZATIONS = ("superlu", "pardiso")
#: largest relative asymmetry max|S - S^T| / max|S| factorized as symmetric (the exact
#: Hessians are symmetric to 3e-16; the Gaussian term's dropped entries below 1e-9 of
#: its largest leave 5e-11)
SYMMETRY = 1e-9


class SuperLUFactor:
    """SciPy's SuperLU of a sparse matrix (column ordering ``ordering``)."""

    def __init__(self, matrix: sparse.spmatrix, ordering: str):
        self._lu = spla.splu(matrix.tocsc(), permc_spec=ordering)

    @property
    def nnz(self) -> int:
        return int(self._lu.L.nnz + self._lu.U.nnz)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b)


class PardisoFactor:
    """MKL PARDISO's LU of a sparse matrix (pypardiso; real unsymmetric, mtype 11), or
    with ``symmetric`` the LDL^T (real symmetric indefinite, mtype -2) of the symmetric
    matrix whose upper triangle ``matrix`` is (PARDISO reads only that). The
    factorization lives in MKL's memory and is released with this object."""

    def __init__(self, matrix: sparse.spmatrix, symmetric: bool = False):
        from pypardiso import PyPardisoSolver

        self._matrix = matrix.tocsr()
        self._matrix.sort_indices()
        self._solver = PyPardisoSolver(mtype=-2 if symmetric else 11)
        weakref.finalize(self, self._solver.free_memory, True)
        self._solver.factorize(self._matrix)

    @property
    def nnz(self) -> int:
        return int(self._solver.get_iparm(18))  # nonzeros in the factors

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._solver.solve(self._matrix, b)


def pardiso_available() -> bool:
    """Whether pypardiso and MKL's runtime can be loaded."""
    try:
        from pypardiso import PyPardisoSolver

        PyPardisoSolver()
    except (ImportError, OSError):
        return False
    return True


def unknown_weights(model: Model) -> np.ndarray:
    """The cell volume W of every unknown (the fields' cells in the state's order)."""
    return np.tile(model.grid.cell_volumes.ravel(), len(model.fields))


def asymmetry(jac: sparse.spmatrix, w: np.ndarray) -> float:
    """max |S - S^T| / max |S| of S = W J: whether J is the L2 Hessian of an energy."""
    s = sparse.diags(w) @ jac
    return float(abs(s - s.T).max() / abs(s).max())


def upper_triangle(jac: sparse.spmatrix, w: np.ndarray, tau: float) -> sparse.csr_matrix:
    """The upper triangle of W + tau W J, the symmetric form of I + tau J."""
    return sparse.diags(w, format="csr") + tau * sparse.triu(sparse.diags(w) @ jac,
                                                             format="csr")


def factorize(matrix: sparse.spmatrix, factorization: str, ordering: str = "COLAMD",
              symmetric: bool = False):
    """The LU of ``matrix`` by ``factorization`` (FACTORIZATIONS); with ``symmetric``
    PARDISO's LDL^T, ``matrix`` then the upper triangle (:func:`upper_triangle`);
    RuntimeError if it is singular."""
    if factorization not in FACTORIZATIONS:
        raise ValueError(f"factorization {factorization!r}; allowed: {FACTORIZATIONS}")
    if factorization == "pardiso":
        from pypardiso.pardiso_wrapper import PyPardisoError

        try:
            return PardisoFactor(matrix, symmetric)
        except PyPardisoError as err:
            raise RuntimeError(str(err)) from err
    return SuperLUFactor(matrix, ordering)


class StabilizedLinear:
    name = "stabilized"
    field_diagonal = True  # a field with zero right-hand side has a zero solution

    def __init__(self, model: Model, factorization: str = "superlu"):
        """``factorization`` is unused: the solve is a transform."""
        self.model = model
        self._solve = model.make_solver()

    def prepare(self, state: np.ndarray, multipliers: np.ndarray) -> None:
        pass

    def solver(self, tau: float):
        return lambda b, out=None, fields=None: self._solve(b, tau, out, fields)

    def apply(self, x: np.ndarray) -> np.ndarray:
        return self.model.apply_linear(x)


class JacobianLinear:
    name = "jacobian"
    field_diagonal = False

    def __init__(self, model: Model, factorization: str = "superlu"):
        self.model = model
        self.factorization = factorization
        self._jac: sparse.csc_matrix | None = None
        self._lu: dict[float, SuperLUFactor | PardisoFactor] = {}
        # measured at 64 x 176 (one field) and 72 x 220 (two fields): minimum degree on
        # A + A^T factors one field fastest (0.3 s vs 0.7 s COLAMD) but is 4-14x slower
        # than COLAMD on the coupled (phi, u) system
        self.ordering = "MMD_AT_PLUS_A" if len(model.fields) == 1 else "COLAMD"
        #: the cell volumes W of every unknown, and whether W J is factorized as the
        #: symmetric S (PARDISO only; decided at the first prepare)
        self._w = unknown_weights(model)
        self.symmetric: bool | None = None if factorization == "pardiso" else False

    def prepare(self, state: np.ndarray, multipliers: np.ndarray) -> None:
        self._jac = self.model.hessian(state, multipliers)
        self._lu = {}
        if self.symmetric is None:
            self.symmetric = asymmetry(self._jac, self._w) <= SYMMETRY

    def solver(self, tau: float):
        if tau not in self._lu:
            try:
                if self.symmetric:
                    self._lu[tau] = factorize(upper_triangle(self._jac, self._w, tau),
                                              self.factorization, symmetric=True)
                else:
                    matrix = sparse.identity(self._jac.shape[0], format="csc") + tau * self._jac
                    self._lu[tau] = factorize(matrix, self.factorization, self.ordering)
            except RuntimeError:  # exactly singular: the caller rejects and shrinks dt
                return lambda b, out=None, fields=None: _into(out, np.full_like(b, np.nan))
        lu, w = self._lu[tau], self._w if self.symmetric else None
        return lambda b, out=None, fields=None: _into(
            out, lu.solve(b.reshape(-1) if w is None else w * b.reshape(-1)).reshape(b.shape))

    def apply(self, x: np.ndarray) -> np.ndarray:
        return (self._jac @ x.reshape(-1)).reshape(x.shape)


def _into(out: np.ndarray | None, x: np.ndarray) -> np.ndarray:
    if out is None:
        return x
    out[...] = x
    return out


LINEAR_PARTS = {"stabilized": StabilizedLinear, "jacobian": JacobianLinear}
