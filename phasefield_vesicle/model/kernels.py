"""Fused pointwise kernels of the diffuse functionals (grid-agnostic: on flat arrays, or
on the grid seen as three axes).

Each kernel does one pass over memory and returns the integral it contributes, so a
model evaluation costs two Laplacians (of phi and of k g) plus these passes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..units import (
    AREA_CONSTANT,
    BENDING_CONSTANT,
    DELTA_CONSTANT,
    PHASE_DELTA_A,
    PHASE_DELTA_B,
    SQRT2,
    VOLUME_A,
    VOLUME_B,
)

#: the integrals may be summed in any order (so that they vectorize: 6x faster at 64^3,
#: differences at round-off); NaN and inf keep their meaning (no 'fast' flags beyond these)
REDUCE = {"reassoc", "contract"}


@nb.njit(cache=True, fastmath=REDUCE)
def bending_density(phi, lap, k, c, w, eps, g, kg):
    """g = eps L phi - (phi^2 - 1)(phi + sqrt2 eps C) / eps, kg = k g; returns E_b."""
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        gi = eps * lap[i] - (p * p - 1.0) * (p + SQRT2 * eps * c[i]) / eps
        g[i] = gi
        kg[i] = k[i] * gi
        total += w[i] * kg[i] * gi
    return BENDING_CONSTANT / eps * total


@nb.njit(cache=True)
def bending_gradient(phi, lap_kg, kg, c, eps, out):
    """out += (2 c_b / eps) [eps L(k g) - f_C'(phi) k g / eps].

    f_C' = 3 phi^2 - 1 + 2 sqrt2 eps C phi.
    """
    s = 2.0 * BENDING_CONSTANT / eps
    for i in range(phi.size):
        p = phi[i]
        fp = 3.0 * p * p - 1.0 + 2.0 * SQRT2 * eps * c[i] * p
        out[i] += s * (eps * lap_kg[i] - fp * kg[i] / eps)


@nb.njit(cache=True, fastmath=REDUCE)
def area_value_gradient(phi, lap, w, eps, grad):
    """A_eps = c_A sum w [-(eps/2) phi L phi + (phi^2 - 1)^2 / (4 eps)].

    grad = c_A [-eps L phi + (phi^3 - phi) / eps].
    """
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        q = p * p - 1.0
        total += w[i] * (-0.5 * eps * p * lap[i] + 0.25 * q * q / eps)
        grad[i] = AREA_CONSTANT * (-eps * lap[i] + p * q / eps)
    return AREA_CONSTANT * total


@nb.njit(cache=True, fastmath=REDUCE)
def area_value(phi, lap, w, eps):
    """A_eps alone (area_value_gradient without the gradient pass)."""
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        q = p * p - 1.0
        total += w[i] * (-0.5 * eps * p * lap[i] + 0.25 * q * q / eps)
    return AREA_CONSTANT * total


@nb.njit(cache=True, inline="always")
def volume_weight(x):
    """psi(x) = 1/2 + a (x - x^3/3) + b (x^3/3 - x^5/5) (units.py): the volume's weight
    of phi and the phase-area indicator of u."""
    x2 = x * x
    return 0.5 + VOLUME_A * x * (1.0 - x2 / 3.0) + VOLUME_B * x * x2 * (1.0 / 3.0 - x2 / 5.0)


@nb.njit(cache=True, fastmath=REDUCE)
def phase_share_value(phi, u, q2, w, eps, fraction):
    """C_A = sum w G S, G = c_A (psi(u) - f)(a + b phi^2), S = eps/2 |grad phi|^2 + W/eps
    (``q2`` = |grad phi|^2; model/constraints.py, PhaseAreaConstraint)."""
    total = 0.0
    for i in range(phi.size):
        p2 = phi[i] * phi[i]
        big_g = (AREA_CONSTANT * (volume_weight(u[i]) - fraction)
                 * (PHASE_DELTA_A + PHASE_DELTA_B * p2))
        total += w[i] * big_g * (0.5 * eps * q2[i] + 0.25 * (p2 - 1.0) ** 2 / eps)
    return total


@nb.njit(cache=True)
def phase_share_weight(phi, u, fraction, out):
    """out = G = c_A (psi(u) - f)(a + b phi^2), the weight of the Dirichlet part."""
    for i in range(phi.size):
        out[i] = (AREA_CONSTANT * (volume_weight(u[i]) - fraction)
                  * (PHASE_DELTA_A + PHASE_DELTA_B * phi[i] * phi[i]))


@nb.njit(cache=True, fastmath=REDUCE)
def phase_share_gradient(phi, u, q2, lap, w, eps, fraction, g0, g1):
    """C_A and its gradients, given q2 = |grad phi|^2 and lap = L_G phi:
    g0 = -eps L_G phi + eps/2 G_phi q2 + (G_phi W + G W') / eps, g1 = G_u S."""
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        p2 = p * p
        x = u[i]
        x2 = x * x
        share = AREA_CONSTANT * (volume_weight(x) - fraction)
        g = PHASE_DELTA_A + PHASE_DELTA_B * p2
        big_g = share * g
        g_phi = share * 2.0 * PHASE_DELTA_B * p
        well = 0.25 * (p2 - 1.0) ** 2
        s = 0.5 * eps * q2[i] + well / eps
        g0[i] = (-eps * lap[i] + 0.5 * eps * g_phi * q2[i]
                 + (g_phi * well + big_g * (p2 - 1.0) * p) / eps)
        g1[i] = AREA_CONSTANT * g * (1.0 - x2) * (VOLUME_A + VOLUME_B * x2) * s
        total += w[i] * big_g * s
    return total


@nb.njit(cache=True)
def psi_derivative(phi, s0, s1, s2, out):
    """out = s0[i] s1[j] s2[k] psi'(phi), psi' = (1 - phi^2)(a + b phi^2), on a 3D view
    (n0, n1, n2): the gradient of the volume (all s ones) or of a first moment (the
    coordinate along its axis), in one pass."""
    n0, n1, n2 = phi.shape
    for i in range(n0):
        for j in range(n1):
            sij = s0[i] * s1[j]
            for k in range(n2):
                p2 = phi[i, j, k] ** 2
                out[i, j, k] = sij * s2[k] * (1.0 - p2) * (VOLUME_A + VOLUME_B * p2)


@nb.njit(cache=True, fastmath=REDUCE)
def psi_marginals(phi, w0, w1, w2, m0, m1, m2):
    """Marginals m_a[i_a] = sum over the other axes of w psi(phi) on a 3D view (n0, n1, n2)
    of the grid with cell volumes w = w0[i] w1[j] w2[k], in one pass that writes no
    field: sum(m0) is V_psi and x_a . m_a the first moment along axis a (the volume and
    centre constraints' values). psi = 1/2 + a (phi - phi^3/3) + b (phi^3/3 - phi^5/5)."""
    n0, n1, n2 = phi.shape
    along2 = np.zeros(n2)  # a local array: the compiler knows it aliases nothing
    for i in range(n0):
        for j in range(n1):
            wij = w0[i] * w1[j]
            pr = phi[i, j]
            row = 0.0
            for k in range(n2):
                p = pr[k]
                p2 = p * p
                p3 = p * p2
                v = w2[k] * (0.5 + VOLUME_A * (p - p3 / 3.0)
                             + VOLUME_B * (p3 / 3.0 - p3 * p2 / 5.0))
                along2[k] += wij * v
                row += v
            m1[j] += wij * row
            m0[i] += wij * row
    for k in range(n2):
        m2[k] += along2[k]


@nb.njit(cache=True)
def accumulate(x, coefficients, arrays, mask):
    """x[f] += sum_c coefficients[c] arrays[c, f] over the blocks with mask[c, f]; x is
    (n_fields, n), arrays (n_c, n_fields, n): in place, four blocks per pass over x (a
    short group repeats its last block with coefficient 0, read from cache): 1.3x faster
    than a pass per block; visiting the blocks in cache-sized chunks was 1.7x slower."""
    for f in range(x.shape[0]):
        rows = [c for c in range(coefficients.size) if mask[c, f] and coefficients[c] != 0.0]
        xf = x[f]
        for s in range(0, len(rows), 4):
            g = [rows[min(s + m, len(rows) - 1)] for m in range(4)]
            a = [coefficients[g[m]] if s + m < len(rows) else 0.0 for m in range(4)]
            b0, b1, b2, b3 = arrays[g[0], f], arrays[g[1], f], arrays[g[2], f], arrays[g[3], f]
            a0, a1, a2, a3 = a[0], a[1], a[2], a[3]
            for i in range(xf.size):
                xf[i] += a0 * b0[i] + a1 * b1[i] + a2 * b2[i] + a3 * b3[i]


@nb.njit(cache=True)
def max_abs(a):
    """max |a| over the flat array a, or inf if any entry is NaN or inf (one pass)."""
    m = 0.0
    for v in a:
        if not np.isfinite(v):
            return np.inf
        m = max(m, abs(v))
    return m


@nb.njit(cache=True, fastmath=REDUCE)
def gram(g, d, w, gmask, dmask, out):
    """out[c, e] = sum_f sum_i w_i g[c, f, i] d[e, f, i] over the blocks both masks allow
    (w of size 1: uniform cells), reading every block once: the constraint Jacobian
    <dC_c/dX, dirs_e>_w. Works in chunks that stay in the L1 cache, one dot per pair and
    chunk."""
    nc, ne, n = g.shape[0], d.shape[0], g.shape[2]
    chunk = 512
    uniform = w.size == 1
    out[:] = 0.0
    for f in range(g.shape[1]):
        for start in range(0, n, chunk):
            stop = min(start + chunk, n)
            for c in range(nc):
                if not gmask[c, f]:
                    continue
                gc = g[c, f, start:stop]
                for e in range(ne):
                    if not dmask[e, f]:
                        continue
                    de = d[e, f, start:stop]
                    s = 0.0
                    if uniform:
                        for i in range(stop - start):
                            s += gc[i] * de[i]
                        out[c, e] += w[0] * s
                    else:
                        wc = w[start:stop]
                        for i in range(stop - start):
                            s += wc[i] * gc[i] * de[i]
                        out[c, e] += s


@nb.njit(cache=True)
def combine(coefficients, arrays, out):
    """out = sum_c coefficients[c] arrays[c] (arrays flattened to (n_c, n)): one pass."""
    n = out.size
    for i in range(n):
        out[i] = 0.0
    for c in range(coefficients.size):
        a = coefficients[c]
        if a != 0.0:
            for i in range(n):
                out[i] += a * arrays[c, i]


@nb.njit(cache=True)
def two_phase_moduli(u, k_ab, c_ab, k, c, k1, c1):
    """k(u), C(u) and their u-derivatives by the smoothstep h(u) = (2 + 3u - u^3)/4."""
    for i in range(u.size):
        x = u[i]
        h = (2.0 + x * (3.0 - x * x)) / 4.0
        h1 = 0.75 * (1.0 - x * x)
        k[i] = k_ab[1] + (k_ab[0] - k_ab[1]) * h
        c[i] = c_ab[1] + (c_ab[0] - c_ab[1]) * h
        k1[i] = (k_ab[0] - k_ab[1]) * h1
        c1[i] = (c_ab[0] - c_ab[1]) * h1


@nb.njit(cache=True)
def bending_composition_gradient(phi, g, kg, k1, c1, eps, out):
    """out += (c_b / eps) [k'(u) g^2 + 2 k g gamma], gamma = sqrt2 (1 - phi^2) C'(u)."""
    s = BENDING_CONSTANT / eps
    for i in range(phi.size):
        gamma = SQRT2 * (1.0 - phi[i] * phi[i]) * c1[i]
        out[i] += s * (k1[i] * g[i] * g[i] + 2.0 * kg[i] * gamma)


@nb.njit(cache=True)
def line_weight(phi, eps, s_xi, eta, out):
    """c(phi) = s_xi delta_eps(phi) + eta (1 - (1 - phi^2)^2) of the line term."""
    cd = DELTA_CONSTANT / eps
    for i in range(phi.size):
        q = 1.0 - phi[i] * phi[i]
        out[i] = s_xi * cd * q * q + eta * (1.0 - q * q)


@nb.njit(cache=True, fastmath=REDUCE)
def line_gradient(phi, u, q2, lap_c_u, w, eps, s_xi, s_w, eta, g0, g1):
    """The line term's gradients and energy, given |grad u|^2 and L_c u:
    g0 += c'(phi) |grad u|^2 / 2 + s_w delta' W(u), g1 += -L_c u + s_w delta W'(u);
    returns sum w [c |grad u|^2 / 2 + s_w delta W(u)], W = (u^2 - 1)^2 / 4."""
    cd = DELTA_CONSTANT / eps
    total = 0.0
    for i in range(phi.size):
        p, x = phi[i], u[i]
        q = 1.0 - p * p
        d = cd * q * q
        d1 = -4.0 * cd * p * q
        c = s_xi * d + eta * (1.0 - q * q)
        c1 = s_xi * d1 + eta * 4.0 * p * q
        well = 0.25 * (x * x - 1.0) ** 2
        g0[i] += 0.5 * c1 * q2[i] + s_w * d1 * well
        g1[i] += -lap_c_u[i] + s_w * d * x * (x * x - 1.0)
        total += w[i] * (0.5 * c * q2[i] + s_w * d * well)
    return total
