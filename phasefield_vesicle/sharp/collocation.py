r"""A collocation Newton for chains of segments: scipy's solve_bvp algorithm with a
compiled Jacobian and a linear solver that uses the structure of the system.

The discretization, the damped Newton iteration and the mesh refinement are those of
:func:`scipy.integrate.solve_bvp` (Kierzenka & Shampine, ACM TOMS 27, 299 (2001)):
a cubic C1 spline collocated at the interval midpoints (Lobatto IIIA, fourth order),
Newton with an affine-invariant backtracking line search, rms residuals by 5-point
Lobatto quadrature, and nodes inserted where those exceed the tolerance. What differs:

* the right-hand side and its derivatives come compiled (:mod:`.kernels`), together
  with the collocation blocks of each interval;
* the Newton system (m - 1 interval blocks, each coupling y_i and y_{i+1} and the
  parameters, plus the boundary rows coupling y_0, y_{m-1} and the parameters) is
  solved by eliminating the interior nodes one interval after the other, with partial
  pivoting over the rows of two neighbouring blocks, segment by segment (the segments'
  ODEs are independent), and a dense LU of the remaining ends and parameters. That is
  O(m n^3) with small blocks instead of a general sparse LU.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.interpolate import PPoly
from scipy.linalg import LinAlgWarning, lu_factor, lu_solve

EPS = np.finfo(float).eps
MESSAGES = {
    0: "The algorithm converged to the desired accuracy.",
    1: "The maximum number of mesh nodes is exceeded.",
    2: "A singular Jacobian encountered when solving the collocation system.",
    3: "The solver was unable to satisfy boundary conditions tolerance on iteration 10.",
}


# ----------------------------------------------------------------- structured solve


@nb.njit(cache=True)
def _blocks(h, J, Jm, Jp, Jpm, lo, hi):
    """Collocation blocks of rows/columns [lo, hi) for every interval (scipy's
    construct_global_jac): D0 on y_i, D1 on y_{i+1}, Pc on the parameters."""
    m1, ns, k = len(h), hi - lo, Jp.shape[2]
    D0 = np.empty((m1, ns, ns))
    D1 = np.empty((m1, ns, ns))
    Pc = np.empty((m1, ns, k))
    for i in range(m1):
        w = h[i]
        for r in range(ns):
            for q in range(ns):
                ca = 0.0
                cb = 0.0
                for l in range(ns):
                    c = Jm[i, lo + r, lo + l]
                    ca += c * J[i, lo + l, lo + q]
                    cb += c * J[i + 1, lo + l, lo + q]
                eye = 1.0 if r == q else 0.0
                cm = 2.0 * Jm[i, lo + r, lo + q]
                D0[i, r, q] = -eye - w / 6 * (J[i, lo + r, lo + q] + cm) - w * w / 12 * ca
                D1[i, r, q] = eye - w / 6 * (J[i + 1, lo + r, lo + q] + cm) + w * w / 12 * cb
            for q in range(k):
                cd = 0.0
                for l in range(ns):
                    cd += Jm[i, lo + r, lo + l] * (Jp[i, lo + l, q] - Jp[i + 1, lo + l, q])
                mid = Jpm[i, lo + r, q] + 0.125 * w * cd
                Pc[i, r, q] = -w / 6 * (Jp[i, lo + r, q] + Jp[i + 1, lo + r, q] + 4 * mid)
    return D0, D1, Pc


@nb.njit(cache=True)
def _eliminate(D0, D1, Pc):
    """Eliminate y_1 .. y_{m-2} of one segment.

    Unknowns z = (y_0, p) are carried. Step i stacks the carried rows
    [C y_i + Z z] over interval i's rows [D0 y_i + D1 y_{i+1} + Pc p] and eliminates y_i
    by Gaussian elimination with partial pivoting over those 2 ns rows. Returns the
    eliminated blocks W (multipliers below, U | E | F on top), the pivots and the final
    carry (C on y_{m-1}, Z on z). ``ok`` is False at a zero pivot.
    """
    m1, ns, k = D0.shape[0], D0.shape[1], Pc.shape[2]
    nz = ns + k
    ncol = 2 * ns + nz
    W = np.zeros((max(m1 - 1, 0), 2 * ns, ncol))
    piv = np.zeros((max(m1 - 1, 0), ns), dtype=np.int64)
    carry = np.empty((ns, ns + nz))  # [C | Z], written as plain loops (compiles fast)
    for r in range(ns):
        for q in range(ns):
            carry[r, q] = D1[0, r, q]
            carry[r, ns + q] = D0[0, r, q]
        for q in range(k):
            carry[r, 2 * ns + q] = Pc[0, r, q]
    ok = True
    for i in range(1, m1):
        w = W[i - 1]
        for r in range(ns):
            for q in range(ns):
                w[r, q] = carry[r, q]
                w[ns + r, q] = D0[i, r, q]
                w[ns + r, ns + q] = D1[i, r, q]
            for q in range(nz):
                w[r, 2 * ns + q] = carry[r, ns + q]
            for q in range(k):
                w[ns + r, 3 * ns + q] = Pc[i, r, q]
        for c in range(ns):
            best, pr = abs(w[c, c]), c
            for r in range(c + 1, 2 * ns):
                if abs(w[r, c]) > best:
                    best, pr = abs(w[r, c]), r
            piv[i - 1, c] = pr
            if best == 0.0:
                ok = False
                continue
            if pr != c:
                for q in range(c, ncol):
                    w[c, q], w[pr, q] = w[pr, q], w[c, q]
            inv = 1.0 / w[c, c]
            for r in range(c + 1, 2 * ns):
                f = w[r, c] * inv
                w[r, c] = f
                if f != 0.0:
                    for q in range(c + 1, ncol):
                        w[r, q] -= f * w[c, q]
        for r in range(ns):
            for q in range(ns + nz):
                carry[r, q] = w[ns + r, ns + q]
    return W, piv, carry[:, :ns].copy(), carry[:, ns:].copy(), ok


@nb.njit(cache=True)
def _forward(W, piv, r):
    """Replay the elimination on the right-hand sides r (ns, m - 1) of one segment:
    g (the top rows of every step) and the final carried right-hand side."""
    ns = r.shape[0]
    steps = W.shape[0]
    g = np.empty((steps, ns))
    carry = r[:, 0].copy()
    b = np.empty(2 * ns)
    for i in range(steps):
        b[:ns] = carry
        b[ns:] = r[:, i + 1]
        w = W[i]
        for c in range(ns):
            pr = piv[i, c]
            if pr != c:
                b[c], b[pr] = b[pr], b[c]
            for q in range(c + 1, 2 * ns):
                b[q] -= w[q, c] * b[c]
        g[i] = b[:ns]
        carry = b[ns:].copy()
    return g, carry


@nb.njit(cache=True)
def _backward(W, g, y_last, z):
    """Nodes y_0 .. y_{m-1} of one segment from the top rows of each step."""
    steps, ns = g.shape
    nz = len(z)
    out = np.empty((ns, steps + 2))
    out[:, 0] = z[:ns]
    out[:, steps + 1] = y_last
    for i in range(steps - 1, -1, -1):
        w = W[i]
        for c in range(ns - 1, -1, -1):
            acc = g[i, c]
            for q in range(ns):
                acc -= w[c, ns + q] * out[q, i + 2]
            for q in range(nz):
                acc -= w[c, 2 * ns + q] * z[q]
            for q in range(c + 1, ns):
                acc -= w[c, q] * out[q, i + 1]
            out[c, i + 1] = acc / w[c, c]
    return out


@dataclass
class Factorization:
    """The eliminated collocation system of a chain; :meth:`solve` returns J^-1 res."""

    n_seg: int
    ns: int
    k: int
    W: list
    piv: list
    lu: tuple

    def solve(self, col_res: np.ndarray, bc_res: np.ndarray):
        ns, n, k = self.ns, self.ns * self.n_seg, self.k
        gs, rhs = [], np.empty(2 * n + k)
        for j in range(self.n_seg):
            g, carry = _forward(self.W[j], self.piv[j], col_res[ns * j : ns * (j + 1)])
            gs.append(g)
            rhs[ns * j : ns * (j + 1)] = carry
        rhs[n:] = bc_res
        u = lu_solve(self.lu, rhs, check_finite=False)
        ya, yb, p = u[:n], u[n : 2 * n], u[2 * n :]
        y = np.concatenate(
            [
                _backward(
                    self.W[j],
                    gs[j],
                    yb[ns * j : ns * (j + 1)],
                    np.concatenate([ya[ns * j : ns * (j + 1)], p]),
                )
                for j in range(self.n_seg)
            ]
        )
        return y, p


def factorize(h, J, Jm, Jp, Jpm, dbc_dya, dbc_dyb, dbc_dp, ns: int):
    """Factorization of the Newton matrix, or None where it is singular."""
    n, k = J.shape[1], Jp.shape[2]
    n_seg = n // ns
    if not (np.isfinite(J).all() and np.isfinite(Jm).all()):
        return None
    A = np.zeros((2 * n + k, 2 * n + k))
    Ws, pivs = [], []
    for j in range(n_seg):
        lo, hi = ns * j, ns * (j + 1)
        W, piv, C, Z, ok = _eliminate(*_blocks(h, J, Jm, Jp, Jpm, lo, hi))
        if not ok:
            return None
        Ws.append(W)
        pivs.append(piv)
        A[lo:hi, n + lo : n + hi] = C
        A[lo:hi, lo:hi] = Z[:, :ns]
        A[lo:hi, 2 * n :] = Z[:, ns:]
    A[n:, :n] = dbc_dya
    A[n:, n : 2 * n] = dbc_dyb
    A[n:, 2 * n :] = dbc_dp
    if not np.all(np.isfinite(A)):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinAlgWarning)  # a zero pivot is checked below
        lu = lu_factor(A, check_finite=False)
    if np.any(np.diag(lu[0]) == 0.0):
        return None
    return Factorization(n_seg, ns, k, Ws, pivs, lu)


# ----------------------------------------------------------------- Newton and mesh


@dataclass
class Problem:
    """fun(x, y, p) -> f (n, m); jac(x, y, p) -> (df/dy (m, n, n), df/dp (m, n, k));
    bc(ya, yb, p) -> (n + k,); ``ns`` states per segment (df/dy block diagonal)."""

    fun: Callable
    jac: Callable
    bc: Callable
    ns: int


@dataclass
class Result:
    x: np.ndarray
    y: np.ndarray
    p: np.ndarray
    sol: PPoly
    rms_residuals: np.ndarray
    status: int
    message: str
    success: bool
    niter: int


def _bc_jac(bc, ya, yb, p, bc0):
    """Forward differences of the boundary residuals (scipy's estimate_bc_jac)."""
    n = len(ya)
    z = np.concatenate([ya, yb, p])
    d = np.empty((len(bc0), len(z)))
    for i, step in enumerate(EPS**0.5 * (1 + np.abs(z))):
        w = z.copy()
        w[i] += step
        d[:, i] = (bc(w[:n], w[n : 2 * n], w[2 * n :]) - bc0) / step
    return d[:, :n], d[:, n : 2 * n], d[:, 2 * n :]


def _collocation(fun, y, p, x, h):
    f = fun(x, y, p)
    y_mid = 0.5 * (y[:, 1:] + y[:, :-1]) - 0.125 * h * (f[:, 1:] - f[:, :-1])
    f_mid = fun(x[:-1] + 0.5 * h, y_mid, p)
    res = y[:, 1:] - y[:, :-1] - h / 6 * (f[:, :-1] + f[:, 1:] + 4 * f_mid)
    return res, y_mid, f, f_mid


def _newton(prob: Problem, x, h, y, p, tol, bc_tol):
    """scipy's solve_newton with the structured factorization."""
    tol_r = 2 / 3 * h * 5e-2 * tol
    max_njev, max_iter, sigma, tau, n_trial = 4, 8, 0.2, 0.5, 4
    x_mid = x[:-1] + 0.5 * h
    col, y_mid, _, f_mid = _collocation(prob.fun, y, p, x, h)
    bc_res = prob.bc(y[:, 0], y[:, -1], p)
    njev, singular, recompute = 0, False, True
    for _ in range(max_iter):
        if recompute:
            J, Jp = prob.jac(x, y, p)
            Jm, Jpm = prob.jac(x_mid, y_mid, p)
            dya, dyb, dp = _bc_jac(prob.bc, y[:, 0], y[:, -1], p, bc_res)
            lu = factorize(h, J, Jm, Jp, Jpm, dya, dyb, dp, prob.ns)
            njev += 1
            if lu is None:
                singular = True
                break
            y_step, p_step = lu.solve(col, bc_res)
            cost = np.dot(y_step.ravel(), y_step.ravel()) + np.dot(p_step, p_step)
        alpha = 1.0
        for trial in range(n_trial + 1):
            y_new = y - alpha * y_step
            p_new = p - alpha * p_step
            col, y_mid, _, f_mid = _collocation(prob.fun, y_new, p_new, x, h)
            bc_res = prob.bc(y_new[:, 0], y_new[:, -1], p_new)
            ys_new, ps_new = lu.solve(col, bc_res)
            cost_new = np.dot(ys_new.ravel(), ys_new.ravel()) + np.dot(ps_new, ps_new)
            if cost_new < (1 - 2 * alpha * sigma) * cost:
                break
            if trial < n_trial:
                alpha *= tau
        y, p = y_new, p_new
        if njev == max_njev:
            break
        if np.all(np.abs(col) < tol_r * (1 + np.abs(f_mid))) and np.all(
            np.abs(bc_res) < bc_tol
        ):
            break
        if alpha == 1:
            y_step, p_step, cost = ys_new, ps_new, cost_new
            recompute = False
        else:
            recompute = True
    return y, p, singular


def _spline(y, yp, x, h) -> PPoly:
    n, m = y.shape
    c = np.empty((4, n, m - 1))
    slope = (y[:, 1:] - y[:, :-1]) / h
    t = (yp[:, :-1] + yp[:, 1:] - 2 * slope) / h
    c[0] = t / h
    c[1] = (slope - yp[:, :-1]) / h - t
    c[2] = yp[:, :-1]
    c[3] = y[:, :-1]
    return PPoly(np.moveaxis(c, 1, 0), x, extrapolate=True, axis=1)


def _rms(fun, sol, x, h, p, r_mid, f_mid):
    x_mid = x[:-1] + 0.5 * h
    s = 0.5 * h * (3 / 7) ** 0.5
    out = 32 / 45 * np.sum((r_mid / (1 + np.abs(f_mid))) ** 2, axis=0)
    for xq in (x_mid + s, x_mid - s):
        fq = fun(xq, sol(xq), p)
        out += 49 / 90 * np.sum(((sol(xq, 1) - fq) / (1 + np.abs(fq))) ** 2, axis=0)
    return (0.5 * out) ** 0.5


def solve(prob: Problem, x, y, p, tol: float, max_nodes: int, bc_tol: float) -> Result:
    """scipy.integrate.solve_bvp(fun, bc, x, y, p, tol=tol, max_nodes=max_nodes,
    bc_tol=bc_tol), with the compiled Jacobian and structured linear solve.

    Overflow in a diverging iterate is not warned about: it shows in the result (a
    residual that is not small, or ``success`` False)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _solve(prob, x, y, p, tol, max_nodes, bc_tol)


def _solve(prob: Problem, x, y, p, tol, max_nodes, bc_tol) -> Result:
    x = np.asarray(x, float)
    y = np.array(y, float)
    p = np.array(p, float)
    h = np.diff(x)
    status, iteration = 0, 0
    while True:
        m = len(x)
        y, p, singular = _newton(prob, x, h, y, p, tol, bc_tol)
        iteration += 1
        col, _, f, f_mid = _collocation(prob.fun, y, p, x, h)
        max_bc = np.max(np.abs(prob.bc(y[:, 0], y[:, -1], p)))
        sol = _spline(y, f, x, h)
        rms = _rms(prob.fun, sol, x, h, p, 1.5 * col / h, f_mid)
        if singular:
            status = 2
            break
        (ins1,) = np.nonzero((rms > tol) & (rms < 100 * tol))
        (ins2,) = np.nonzero(rms >= 100 * tol)
        added = len(ins1) + 2 * len(ins2)
        if m + added > max_nodes:
            status = 1
            break
        if added > 0:
            x = np.sort(
                np.concatenate(
                    [
                        x,
                        0.5 * (x[ins1] + x[ins1 + 1]),
                        (2 * x[ins2] + x[ins2 + 1]) / 3,
                        (x[ins2] + 2 * x[ins2 + 1]) / 3,
                    ]
                )
            )
            h = np.diff(x)
            y = sol(x)
        elif max_bc <= bc_tol:
            break
        elif iteration >= 10:
            status = 3
            break
    return Result(x, y, p, sol, rms, status, MESSAGES[status], status == 0, iteration)
