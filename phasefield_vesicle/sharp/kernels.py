r"""Compiled right-hand side of the shape equations on a chain of segments, and its
derivatives.

The state and equations are those of :func:`.equations.rhs` ((eq. 16)-(21) with the
pressure of (eq. 14)); a segment's material is packed as ``[k, c0, beta, alpha, s0]``
with the spontaneous curvature C(s) = c0 + beta/2 {1 - tanh[alpha (s - s0)]} (a constant
C has beta = 0; the coat of (eq. 27) has c0 = 0). Segment j of the chain maps t in
[0, 1] to s = start_j + ell_j t, so its block of d y / d t is ell_j times d y / d s.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .equations import NV

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, inline="always")
def _curvature(s, mat):
    th = math.tanh(mat[3] * (s - mat[4]))
    c = mat[1] + 0.5 * mat[2] * (1.0 - th)
    dc = -0.5 * mat[2] * mat[3] * (1.0 - th * th)
    return c, dc


@nb.njit(cache=True)
def _rhs_point(s, y, mat, p, out):
    """d y / d s at one point (equations.rhs for one column)."""
    k = mat[0]
    c, dc = _curvature(s, mat)
    r, psi, h, ell, lam = y[0], y[2], y[3], y[4], y[5]
    sp, cp = math.sin(psi), math.cos(psi)
    kp = sp / r
    u = h - c
    out[0] = cp
    out[1] = sp
    out[2] = -2.0 * h - kp
    out[3] = dc + ell / (k * r)
    out[4] = 2.0 * r * (h * (k * u * u + lam) - k * u * (h * h + (h + kp) ** 2)) - p * r
    out[5] = 2.0 * k * u * dc
    out[6] = TWO_PI * r
    out[7] = -math.pi * r * r * sp
    out[8] = TWO_PI * k * u * u * r


@nb.njit(cache=True)
def chain_rhs(t, Y, ells, starts, mats, p):
    """d Y / d t of the stacked chain: Y has shape (9 nseg, m)."""
    nseg, m = len(ells), len(t)
    out = np.empty_like(Y)
    f = np.empty(NV)
    y = np.empty(NV)
    for j in range(nseg):
        for i in range(m):
            for a in range(NV):
                y[a] = Y[NV * j + a, i]
            _rhs_point(starts[j] + ells[j] * t[i], y, mats[j], p, f)
            for a in range(NV):
                out[NV * j + a, i] = ells[j] * f[a]
    return out


@nb.njit(cache=True)
def chain_jac(t, Y, ells, starts, mats, p):
    """Derivatives of :func:`chain_rhs` at every node, by forward differences of the
    compiled right-hand side (steps sqrt(eps) (1 + |y|), as scipy's solve_bvp takes).

    Returns ``dfdy`` (m, 9 nseg, 9 nseg), block diagonal, and ``dfdq`` (m, 9 nseg,
    2 nseg + 1): the derivatives with respect to (ell_0.., start_0.., p).
    """
    nseg, m = len(ells), len(t)
    n = NV * nseg
    dfdy = np.zeros((m, n, n))
    dfdq = np.zeros((m, n, 2 * nseg + 1))
    f0 = np.empty(NV)
    f1 = np.empty(NV)
    y = np.empty(NV)
    eps = math.sqrt(np.finfo(np.float64).eps)
    for j in range(nseg):
        ell = ells[j]
        for i in range(m):
            for a in range(NV):
                y[a] = Y[NV * j + a, i]
            s = starts[j] + ell * t[i]
            _rhs_point(s, y, mats[j], p, f0)
            for b in range(NV):
                step = eps * (1.0 + abs(y[b]))
                keep = y[b]
                y[b] = keep + step
                _rhs_point(s, y, mats[j], p, f1)
                y[b] = keep
                for a in range(NV):
                    dfdy[i, NV * j + a, NV * j + b] = ell * (f1[a] - f0[a]) / step
            ds = eps * (1.0 + abs(s))
            _rhs_point(s + ds, y, mats[j], p, f1)
            for a in range(NV):
                dfds = (f1[a] - f0[a]) / ds
                dfdq[i, NV * j + a, j] = f0[a] + ell * t[i] * dfds
                dfdq[i, NV * j + a, nseg + j] = ell * dfds
            dfdq[i, NV * j + 4, 2 * nseg] = -ell * y[0]
    return dfdy, dfdq


# ----------------------------------------------------------------------- pole series


@nb.njit(cache=True)
def _mul(a, b, n):
    out = np.zeros(n + 1)
    for i in range(min(len(a), n + 1)):
        for j in range(min(len(b), n + 1 - i)):
            out[i + j] += a[i] * b[j]
    return out


@nb.njit(cache=True)
def _deriv(a):
    """Coefficients of the derivative, padded with a zero to the same length."""
    out = np.zeros(len(a))
    for i in range(1, len(a)):
        out[i - 1] = i * a[i]
    return out


@nb.njit(cache=True)
def _integ(a, n):
    out = np.zeros(n + 1)
    for i in range(min(len(a), n)):
        out[i + 1] = a[i] / (i + 1)
    return out


@nb.njit(cache=True)
def _sin_cos(psi, n):
    """Series of sin(psi(s)) and cos(psi(s)) for psi(0) = 0 (S' = C psi', C' = -S psi')."""
    sn = np.zeros(n + 1)
    cs = np.zeros(n + 1)
    cs[0] = 1.0
    for j in range(1, n + 1):
        a = 0.0
        b = 0.0
        for i in range(j):
            dpsi = (i + 1) * psi[i + 1]
            a += dpsi * cs[j - 1 - i]
            b += dpsi * sn[j - 1 - i]
        sn[j] = a / j
        cs[j] = -b / j
    return sn, cs


@nb.njit(cache=True)
def pole_coefficients(h0, lam0, p, k, c_taylor, order):
    """Taylor coefficients (9, order + 1) of the regular pole solution; the recursion
    of :func:`.equations.pole_series`, which documents it. ``c_taylor`` holds the
    coefficients c_0..c_{order+2} of C(u)."""
    n = order + 1
    cd = _deriv(c_taylor)[: n + 1]
    c = c_taylor[: n + 1]
    r = np.zeros(n + 1)
    psi = np.zeros(n + 1)
    h = np.zeros(n + 1)
    ell = np.zeros(n + 1)
    lam = np.zeros(n + 1)
    h[0] = h0
    lam[0] = lam0
    for m in range(1, order + 1):
        sn, cs = _sin_cos(psi, n)
        r[m] = cs[m - 1] / m
        u = h - c
        r2 = _mul(r, r, n)
        r3 = _mul(r2, r, n)
        hr = _mul(h, r, n) + sn
        rhs_l = (
            2.0 * _mul(r3, _mul(h, k * _mul(u, u, n) + lam, n), n)
            - 2.0 * k * _mul(_mul(r, u, n), _mul(_mul(h, h, n), r2, n) + _mul(hr, hr, n), n)
            - p * r3
        )
        ell[m] = (rhs_l[m + 1] - _mul(r2, _deriv(ell), n)[m + 1]) / m
        h[m] = -(k * _mul(r, _deriv(h) - cd, n) - ell)[m] / (k * m)
        psi[m] = -(_mul(r, _deriv(psi), n) + 2.0 * _mul(r, h, n) + sn)[m] / (m + 1)
        lam[m] = 2.0 * k * _mul(h - c, cd, n)[m - 1] / m
    sn, cs = _sin_cos(psi, n)
    u = h - c
    out = np.empty((NV, order + 1))
    out[0] = r[: order + 1]
    out[1] = _integ(sn, n)[: order + 1]
    out[2] = psi[: order + 1]
    out[3] = h[: order + 1]
    out[4] = ell[: order + 1]
    out[5] = lam[: order + 1]
    out[6] = TWO_PI * _integ(r, n)[: order + 1]
    out[7] = -math.pi * _integ(_mul(_mul(r, r, n), sn, n), n)[: order + 1]
    out[8] = TWO_PI * k * _integ(_mul(_mul(u, u, n), r, n), n)[: order + 1]
    return out
