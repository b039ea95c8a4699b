"""A chain of meridian segments solved together by a collocation Newton.

Every segment (a phase, or the whole meridian) is mapped onto t in [0, 1]; the states
of all segments are stacked, so interface conditions become boundary conditions that
couple the end of one segment with the start of the next. Segment lengths are unknown
parameters (the "rescale s by the total arclength" device), as are the pressure and the
pole curvatures where a case needs them. Each case module (closed, two-phase,
endocytosis, adhesion, edge) supplies the boundary residuals; the right-hand side is
the one of :mod:`.equations`, compiled in :mod:`.kernels`; the solver,
:func:`.collocation.solve`, is scipy's solve_bvp algorithm with a compiled Jacobian and
a structured linear solve.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from . import collocation
from .equations import NV, Material
from .kernels import chain_jac, chain_rhs


@dataclass(frozen=True)
class Segment:
    """One stretch of meridian with uniform properties (a phase)."""

    material: Material
    phase: int = 1


@dataclass
class Chain:
    """Segments, the names of the unknown parameters and where arclength starts.

    ``params`` must contain ``len0 .. len{n-1}`` (segment lengths); ``p`` when the
    pressure is unknown (otherwise ``pressure`` is fixed). ``s_begin`` is the arclength
    of t = 0 of the first segment (the pole offset delta when the meridian starts with a
    pole expansion).
    """

    segments: Sequence[Segment]
    params: Sequence[str]
    s_begin: float = 0.0
    pressure: float | None = None
    fixed_lengths: dict[int, float] = field(default_factory=dict)

    def __post_init__(self):
        self._index = {name: i for i, name in enumerate(self.params)}
        self._mats = np.array(
            [[seg.material.k, *seg.material.C.coefficients()] for seg in self.segments]
        )
        self._dq = self._q_jacobian()

    @property
    def n(self) -> int:
        return len(self.segments)

    def ix(self, name: str) -> int:
        return self._index[name]

    def has(self, name: str) -> bool:
        return name in self._index

    def length(self, i: int, P: np.ndarray) -> float:
        if i in self.fixed_lengths:
            return self.fixed_lengths[i]
        return P[self._index[f"len{i}"]]

    def lengths(self, P: np.ndarray) -> np.ndarray:
        return np.array([self.length(i, P) for i in range(self.n)], dtype=float)

    def starts(self, P: np.ndarray) -> list[float]:
        out, s = [], self.s_begin
        for i in range(self.n):
            out.append(s)
            s += self.length(i, P)
        return out

    def p(self, P: np.ndarray) -> float:
        return self.pressure if self.pressure is not None else P[self._index["p"]]

    def _q_jacobian(self) -> np.ndarray:
        """d (ell_0.., start_0.., p) / d P: the chain's parameters as the compiled
        right-hand side sees them."""
        n = self.n
        dq = np.zeros((2 * n + 1, len(self.params)))
        for i in range(n):
            if i not in self.fixed_lengths:
                dq[i, self._index[f"len{i}"]] = 1.0
            dq[n + i] = dq[n + i - 1] + dq[i - 1] if i > 0 else 0.0
        if self.pressure is None:
            dq[2 * n, self._index["p"]] = 1.0
        return dq

    def _args(self, P):
        return self.lengths(P), np.array(self.starts(P)), self._mats, float(self.p(P))

    def fun(self, t: np.ndarray, Y: np.ndarray, P: np.ndarray) -> np.ndarray:
        return chain_rhs(np.asarray(t, float), np.ascontiguousarray(Y), *self._args(P))

    def jac(self, t: np.ndarray, Y: np.ndarray, P: np.ndarray):
        """(d fun / d Y at every node (m, n, n), d fun / d P (m, n, k))."""
        dfdy, dfdq = chain_jac(
            np.asarray(t, float), np.ascontiguousarray(Y), *self._args(P)
        )
        return dfdy, dfdq @ self._dq


@dataclass
class ChainResult:
    """A converged (or not) chain solve."""

    chain: Chain
    t: np.ndarray
    Y: np.ndarray
    P: np.ndarray
    sol: Callable[[np.ndarray], np.ndarray]
    success: bool
    message: str
    residual: float
    nodes: int

    def param(self, name: str) -> float:
        return float(self.P[self.chain.ix(name)])

    def seg(self, i: int, t: np.ndarray | float) -> np.ndarray:
        return self.sol(np.atleast_1d(t))[NV * i : NV * (i + 1)]

    def end(self, i: int) -> np.ndarray:
        return self.Y[NV * i : NV * (i + 1), -1]

    def start(self, i: int) -> np.ndarray:
        return self.Y[NV * i : NV * (i + 1), 0]

    def guess(self, max_nodes: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, Y, P) to start a nearby solve from: the mesh thinned to at most
        ``max_nodes`` (the solver only ever adds nodes, so continuation would grow it)."""
        t = self.t
        if len(t) > max_nodes:
            step = int(np.ceil(len(t) / max_nodes))
            t = np.union1d(t[::step], [t[-1]])
        return t, self.sol(t), self.P.copy()


def solve_chain(
    chain: Chain,
    bc: Callable,
    t: np.ndarray,
    Y: np.ndarray,
    P: np.ndarray,
    tol: float = 1e-8,
    max_nodes: int = 20000,
) -> ChainResult:
    """Run the collocation Newton and wrap the result; the residual is the larger of the
    collocation residual (relative, as solve_bvp measures it) and the boundary
    residual."""
    problem = collocation.Problem(chain.fun, chain.jac, bc, NV)
    res = collocation.solve(problem, t, Y, P, tol=tol, max_nodes=max_nodes, bc_tol=tol)
    bres = float(np.max(np.abs(bc(res.y[:, 0], res.y[:, -1], res.p))))
    rms = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.inf
    ok = bool(res.success) and np.all(np.isfinite(res.y)) and bres < 1e3 * tol
    return ChainResult(
        chain, res.x, res.y, res.p, res.sol, ok, res.message, max(rms, bres), len(res.x)
    )


# --------------------------------------------------------------------------- guesses


@dataclass
class Meridian:
    """A sampled meridian from which a chain's initial guess is interpolated."""

    s: np.ndarray
    y: np.ndarray  # (NV, m): r z psi H L lam a V e along s

    @staticmethod
    def from_curve(
        s: np.ndarray,
        r: np.ndarray,
        z: np.ndarray,
        k: float = 1.0,
        C: float = 0.0,
        lam: float = 0.0,
    ) -> Meridian:
        """States of a smooth curve (r(s), z(s)) sampled finely, s its arclength."""
        s = np.asarray(s, float)
        cr, cz = CubicSpline(s, r), CubicSpline(s, z)
        dr, dz = cr(s, 1), cz(s, 1)
        psi = np.unwrap(np.arctan2(dz, dr))
        dpsi = CubicSpline(s, psi)(s, 1)
        rs = np.maximum(np.abs(r), 1e-9)
        kp = np.where(np.abs(r) > 1e-6, np.sin(psi) / rs, dpsi)
        h = -(dpsi + kp) / 2
        ell = k * rs * CubicSpline(s, h)(s, 1)
        y = np.zeros((NV, len(s)))
        y[0], y[1], y[2], y[3], y[4], y[5] = r, z, psi, h, ell, lam
        return Meridian(s, y).with_quadratures(k, C)

    def with_quadratures(self, k: float = 1.0, C: float = 0.0) -> Meridian:
        from scipy.integrate import cumulative_trapezoid

        y = self.y.copy()
        r, psi, h = y[0], y[2], y[3]
        y[6] = cumulative_trapezoid(2 * np.pi * r, self.s, initial=0)
        y[7] = cumulative_trapezoid(-np.pi * r * r * np.sin(psi), self.s, initial=0)
        y[8] = cumulative_trapezoid(2 * np.pi * k * (h - C) ** 2 * r, self.s, initial=0)
        return Meridian(self.s, y)

    def at(self, s: np.ndarray) -> np.ndarray:
        return np.array([np.interp(s, self.s, row) for row in self.y])


def chain_guess(
    merid: Meridian, bounds: Sequence[float], m: int = 200
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh t and stacked states for segments [bounds[i], bounds[i+1]] of ``merid``."""
    t = np.linspace(0.0, 1.0, m)
    Y = np.concatenate(
        [merid.at(a + (b - a) * t) for a, b in itertools.pairwise(bounds)]
    )
    return t, Y
