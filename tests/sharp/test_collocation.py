"""The compiled collocation Newton against independent references: the numpy right-hand
side, a dense solve of the assembled Newton matrix, and scipy's solve_bvp itself."""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from phasefield_vesicle.sharp import closed as cl
from phasefield_vesicle.sharp.bvp import Chain, Segment
from phasefield_vesicle.sharp.collocation import _blocks, factorize
from phasefield_vesicle.sharp.equations import NV, CoatProfile, Material, rhs

COAT = Material(1.5, CoatProfile(5.5, 1.2, 0.8), 0.0)
PLAIN = Material.of(0.7, 0.3, 0.1)


def _chain_and_state(m=7, seed=0):
    rng = np.random.default_rng(seed)
    chain = Chain(
        [Segment(COAT, 0), Segment(PLAIN, 1)], ["len0", "len1", "p", "h0"], s_begin=0.01
    )
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, m - 2)]))
    Y = rng.uniform(0.2, 1.0, (2 * NV, m))
    P = np.array([1.3, 0.9, 0.4, 0.2])
    return chain, t, Y, P


def test_compiled_rhs_is_the_numpy_one():
    chain, t, Y, P = _chain_and_state()
    f = chain.fun(t, Y, P)
    for i, (seg, s0) in enumerate(zip(chain.segments, chain.starts(P), strict=True)):
        ell = chain.length(i, P)
        want = ell * rhs(s0 + ell * t, Y[NV * i : NV * (i + 1)], seg.material, P[2])
        np.testing.assert_allclose(f[NV * i : NV * (i + 1)], want, rtol=1e-13, atol=1e-14)


def test_compiled_jacobian_matches_central_differences():
    chain, t, Y, P = _chain_and_state()
    dfdy, dfdp = chain.jac(t, Y, P)
    h = 1e-6
    for j in range(2 * NV):
        e = np.zeros_like(Y)
        e[j] = h
        cd = (chain.fun(t, Y + e, P) - chain.fun(t, Y - e, P)) / (2 * h)
        np.testing.assert_allclose(dfdy[:, :, j], cd.T, rtol=1e-5, atol=1e-6)
    for j in range(len(P)):
        e = np.zeros_like(P)
        e[j] = h
        cd = (chain.fun(t, Y, P + e) - chain.fun(t, Y, P - e)) / (2 * h)
        np.testing.assert_allclose(dfdp[:, :, j], cd.T, rtol=1e-5, atol=1e-6)


def test_structured_solve_equals_dense_solve():
    """Random collocation blocks of two segments with three parameters: the interval
    elimination and the dense LU of the ends give the dense matrix's solution."""
    rng = np.random.default_rng(3)
    ns, nseg, m, k = 4, 2, 9, 3
    n = ns * nseg
    h = rng.uniform(0.05, 0.2, m - 1)
    mask = np.kron(np.eye(nseg), np.ones((ns, ns)))  # segments are independent
    J, Jm = (rng.normal(size=(q, n, n)) * mask for q in (m, m - 1))
    Jp, Jpm = rng.normal(size=(m, n, k)), rng.normal(size=(m - 1, n, k))
    dya, dyb, dp = rng.normal(size=(n + k, n)), rng.normal(size=(n + k, n)), rng.normal(
        size=(n + k, k)
    )
    A = np.zeros((n * m + k, n * m + k))
    for j in range(nseg):
        D0, D1, Pc = _blocks(h, J, Jm, Jp, Jpm, ns * j, ns * (j + 1))
        for i in range(m - 1):
            rows = slice(n * i + ns * j, n * i + ns * (j + 1))
            A[rows, n * i + ns * j : n * i + ns * (j + 1)] = D0[i]
            A[rows, n * (i + 1) + ns * j : n * (i + 1) + ns * (j + 1)] = D1[i]
            A[rows, n * m :] = Pc[i]
    A[n * (m - 1) :, :n] = dya
    A[n * (m - 1) :, n * (m - 1) : n * m] = dyb
    A[n * (m - 1) :, n * m :] = dp
    col, bc = rng.normal(size=(n, m - 1)), rng.normal(size=n + k)
    want = np.linalg.solve(A, np.concatenate([col.ravel(order="F"), bc]))
    y, p = factorize(h, J, Jm, Jp, Jpm, dya, dyb, dp, ns).solve(col, bc)
    np.testing.assert_allclose(y.ravel(order="F"), want[: n * m], rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(p, want[n * m :], rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("v", [0.9, 0.75])
def test_same_solution_as_scipy_solve_bvp(v):
    """The closed BVP solved by scipy's solve_bvp from the same guess: the same mesh
    and the same states to far below the tolerance."""
    mat = Material.of()
    merid = cl.spheroid_guess(v, "prolate")
    t, Y, P = cl.initial_closed(merid, mat, None)
    ours = cl.solve_chain_closed(mat, v, None, t, Y, P, cl.TOL)
    chain = ours.chain
    vt = 4 * np.pi / 3 * v

    def bc(ya, yb, P):
        rt, rb, bot = cl.pole_residuals(chain, 0, 0, ya, yb, P, P[1], P[2])
        return np.concatenate([rt, rb, [yb[6] + bot[6] - 4 * np.pi, yb[7] + bot[7] - vt]])

    ref = solve_bvp(chain.fun, bc, t, Y, p=P, tol=cl.TOL, max_nodes=20000, bc_tol=cl.TOL)
    assert ours.success and ref.success
    assert len(ours.t) == len(ref.x)
    np.testing.assert_allclose(ours.P, ref.p, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(ours.Y, ref.y, atol=1e-9)
