"""The model: energy terms and constraints on a state, with their variational derivatives.

A state is an array of shape ``(n_fields, *grid.shape)``; field 0 is phi (+1 inside the
vesicle, -1 outside). Gradients are taken in the cell-volume inner product
<a, b> = sum_i w_i a_i b_i, so that dF = <dF/dphi, dphi> holds for the discrete
functionals exactly and the flow phi_t = -dF/dphi is the discrete L2 gradient flow.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import sparse

from ..grids import GridBackend
from . import kernels


class Workspace:
    """Arrays derived from one state, computed once and shared by the terms."""

    def __init__(self, grid: GridBackend, state: np.ndarray):
        self.grid = grid
        self.state = state
        self.phi = state[0]
        self.w = grid.cell_volumes.ravel()
        self._lap_phi: np.ndarray | None = None
        self._psi_marginals: list[np.ndarray] | None = None

    @property
    def laplace_matrix(self) -> sparse.csr_matrix:
        return self.grid.laplace_matrix()

    @property
    def view3(self) -> tuple[int, int, int]:
        """The grid's shape as three axes (the axisymmetric (nr, nz) as (nr, nz, 1))."""
        return (*self.phi.shape, 1, 1)[:3]

    def psi_derivative(self, out: np.ndarray, axis: int | None = None,
                       coordinate: np.ndarray | None = None) -> None:
        """out = psi'(phi), or x_axis psi'(phi) with the cell centres ``coordinate``."""
        scales = [np.ones(n) for n in self.view3]
        if axis is not None:
            scales[axis] = coordinate
        kernels.psi_derivative(self.phi.reshape(self.view3), *scales, out.reshape(self.view3))

    @property
    def psi_marginals(self) -> list[np.ndarray]:
        """Per grid axis a, sum over the other axes of w psi(phi): the volume is the sum
        of any of them, the centre along a its first moment (one pass, no field written)."""
        if self._psi_marginals is None:
            view = self.view3
            m = [np.zeros(n) for n in view]
            kernels.psi_marginals(self.phi.reshape(view), *self.grid.volume_factors, *m)
            self._psi_marginals = m
        return self._psi_marginals

    @property
    def lap_phi(self) -> np.ndarray:
        if self._lap_phi is None:
            self._lap_phi = self.grid.laplace(self.phi)
        return self._lap_phi


class Term(Protocol):
    """An energy term: adds its variational derivative to ``grad`` and returns its energy."""

    name: str

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float: ...

    def hessian(self, ws: Workspace) -> dict: ...


class Constraint(Protocol):
    """A functional held fixed by a Lagrange multiplier; its gradient vanishes outside
    ``fields`` (value_gradient writes those fields in full and leaves the rest)."""

    name: str
    fields: tuple[int, ...]

    def value(self, ws: Workspace) -> float: ...

    def value_gradient(self, ws: Workspace, grad: np.ndarray) -> float: ...

    def hessian(self, ws: Workspace) -> dict: ...


@dataclass
class Evaluation:
    """Energy and derivatives of a state."""

    energy: float
    parts: dict[str, float]
    gradient: np.ndarray
    constraints: np.ndarray
    constraint_gradients: np.ndarray


@dataclass
class Stabilization:
    """Coefficients of the implicit operator a2 L^2 - a1 L + a0 of one field."""

    a2: float
    a1: float
    a0: float

    def apply(self, grid: GridBackend, x: np.ndarray) -> np.ndarray:
        lx = grid.laplace(x)
        return self.a2 * grid.laplace(lx) - self.a1 * lx + self.a0 * x


@dataclass
class Model:
    """Energy terms and constraints of a scene, on one grid."""

    grid: GridBackend
    fields: tuple[str, ...]
    terms: list[Term]
    constraints: list[Constraint]
    stabilization: list[Stabilization]
    targets: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def constraint_names(self) -> list[str]:
        """The constraints' names, in the order of every per-constraint array."""
        return [c.name for c in self.constraints]

    def by_constraint(self, values) -> dict[str, float]:
        """A per-constraint array (values, targets, multipliers) by constraint name."""
        return dict(zip(self.constraint_names, values, strict=True))

    def constraint_index(self, name: str) -> int:
        """Where the constraint ``name`` is in every per-constraint array."""
        return self.constraint_names.index(name)

    def term(self, name: str) -> Term:
        """The energy term ``name`` (KeyError without one)."""
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)

    @property
    def scales(self) -> np.ndarray:
        """What each constraint's error is measured against: its target, or its own scale."""
        return np.array([getattr(c, "scale", None) or abs(t)
                         for c, t in zip(self.constraints, self.targets, strict=True)])

    def onto_constraints(self, state: np.ndarray, tolerance: float = 1e-12,
                         iterations: int = 30) -> np.ndarray:
        """The state moved along the constraint gradients until every constraint holds
        its target: X + sum_c mu_c dC_c/dX with mu from Newton's method on C(X) =
        targets (the L2-nearest point of the constraint manifold to first order): a
        state carried to another width, or after the targets moved."""
        x = np.array(state, dtype=float)
        w = self.grid.cell_volumes.reshape(1, *self.grid.shape)
        for _ in range(iterations):
            values, grads = self.constraint_values_gradients(x)
            residual = values - self.targets
            if np.max(np.abs(residual) / self.scales) < tolerance:
                break
            flat = grads.reshape(len(grads), -1)
            jac = (flat * np.broadcast_to(w, grads.shape[1:]).reshape(1, -1)) @ flat.T
            mu = np.linalg.lstsq(jac, -residual, rcond=1e-12)[0]
            x += np.tensordot(mu, grads, axes=1)
        return x

    def constraint_values(self, state: np.ndarray) -> np.ndarray:
        """Values of the constraints (no gradients: the projection's inner iterations)."""
        ws = Workspace(self.grid, state)
        return np.array([c.value(ws) for c in self.constraints])

    def constraint_values_gradients(self, state: np.ndarray, out: np.ndarray | None = None
                                    ) -> tuple[np.ndarray, np.ndarray]:
        """Values and gradients (shape (n_constraints, *state.shape)) of the constraints;
        ``out``, if given, receives the gradients: a buffer whose blocks outside
        ``constraint_fields`` are zero (they are never written)."""
        ws = Workspace(self.grid, state)
        return self._constraints(ws, out)

    @property
    def constraint_fields(self) -> np.ndarray:
        """mask[c, f]: whether constraint c's gradient can be nonzero in field f."""
        mask = np.zeros((len(self.constraints), len(self.fields)), bool)
        for n, c in enumerate(self.constraints):
            mask[n, list(c.fields)] = True
        return mask

    def _constraints(self, ws: Workspace, grads: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        if grads is None:
            grads = np.empty((len(self.constraints), *ws.state.shape))
            grads[~self.constraint_fields] = 0.0
        values = np.array(
            [c.value_gradient(ws, grads[n]) for n, c in enumerate(self.constraints)]
        )
        return values, grads

    def evaluate(self, state: np.ndarray) -> Evaluation:
        """Energy, its parts, dE/dstate and the constraints of a state."""
        ws = Workspace(self.grid, state)
        grad = np.zeros_like(state)
        parts = {t.name: t.contribute(ws, grad) for t in self.terms}
        values, cgrads = self._constraints(ws)
        return Evaluation(sum(parts.values()), parts, grad, values, cgrads)

    def hessian(self, state: np.ndarray, multipliers: np.ndarray) -> sparse.csc_matrix:
        """d^2 (E + sum_c mu_c C_c) / dX^2 in the cell-volume inner product (sparse).

        Terms return blocks {(field_i, field_j): matrix}; missing blocks are zero.
        """
        ws = Workspace(self.grid, state)
        nf = len(self.fields)
        blocks = [[None] * nf for _ in range(nf)]
        parts = [(1.0, t.hessian(ws)) for t in self.terms]
        parts += [(mu, c.hessian(ws)) for mu, c in zip(multipliers, self.constraints, strict=True)]
        for scale, hess in parts:
            for (i, j), m in hess.items():
                blocks[i][j] = scale * m if blocks[i][j] is None else blocks[i][j] + scale * m
        n = ws.phi.size
        for i in range(nf):
            if blocks[i][i] is None:
                blocks[i][i] = sparse.csr_matrix((n, n))
        return sparse.csc_matrix(sparse.bmat(blocks))

    def apply_linear(self, x: np.ndarray) -> np.ndarray:
        """The stabilized implicit operator A applied field by field."""
        pairs = zip(self.stabilization, x, strict=True)
        return np.stack([s.apply(self.grid, xi) for s, xi in pairs])

    def make_solver(self):
        """solve(b, tau, out, fields) = (I + tau A)^-1 b, field by field; ``fields`` (a
        mask) names the fields where b may be nonzero: the solution is zero in the others,
        which are left as they are in ``out`` (a caller that reuses ``out`` zeroes them
        once; most constraint gradients act on phi alone)."""
        solvers = [self.grid.make_solver(s.a2, s.a1, s.a0) for s in self.stabilization]

        def solve(b: np.ndarray, tau: float, out: np.ndarray | None = None,
                  fields: np.ndarray | None = None) -> np.ndarray:
            if out is None:
                out = np.empty_like(b) if fields is None else np.zeros_like(b)
            for f, (sv, bi, oi) in enumerate(zip(solvers, b, out, strict=True)):
                if fields is None or fields[f]:
                    oi[...] = sv(bi, tau)
            return out

        return solve
