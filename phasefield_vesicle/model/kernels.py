"""Fused pointwise kernels of the diffuse functionals (grid-agnostic, on flat arrays).

Each kernel does one pass over memory and returns the integral it contributes, so a
model evaluation costs two Laplacians (of phi and of k g) plus these passes.
"""

from __future__ import annotations

import numba as nb

from ..units import AREA_CONSTANT, BENDING_CONSTANT, DELTA_CONSTANT, SQRT2, VOLUME_A, VOLUME_B


@nb.njit(cache=True)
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


@nb.njit(cache=True)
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


@nb.njit(cache=True)
def area_value(phi, lap, w, eps):
    """A_eps alone (area_value_gradient without the gradient pass)."""
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        q = p * p - 1.0
        total += w[i] * (-0.5 * eps * p * lap[i] + 0.25 * q * q / eps)
    return AREA_CONSTANT * total


@nb.njit(cache=True)
def phase_area_value(phi, u, w, eps):
    """A_A = sum w delta_eps(phi) (1 + u) / 2 alone (phase_area_value_gradient's value)."""
    c = 0.5 * DELTA_CONSTANT / eps
    total = 0.0
    for i in range(phi.size):
        q = 1.0 - phi[i] * phi[i]
        total += w[i] * c * q * q * (1.0 + u[i])
    return total


@nb.njit(cache=True)
def volume_weight(phi, psi, dpsi):
    """psi(phi) = 1/2 + a (phi - phi^3/3) + b (phi^3/3 - phi^5/5), dpsi = psi'(phi) =
    (1 - phi^2)(a + b phi^2): one pass, shared by the volume and the centre constraints."""
    for i in range(phi.size):
        p = phi[i]
        p2 = p * p
        p3 = p * p2
        psi[i] = 0.5 + VOLUME_A * (p - p3 / 3.0) + VOLUME_B * (p3 / 3.0 - p3 * p2 / 5.0)
        dpsi[i] = (1.0 - p2) * (VOLUME_A + VOLUME_B * p2)


@nb.njit(cache=True)
def accumulate(x, coefficients, arrays, mask):
    """x[f] += sum_c coefficients[c] arrays[c, f] over the blocks with mask[c, f]; x is
    (n_fields, n), arrays (n_c, n_fields, n): one pass per nonzero block, in place."""
    for c in range(coefficients.size):
        a = coefficients[c]
        if a == 0.0:
            continue
        for f in range(x.shape[0]):
            if mask[c, f]:
                for i in range(x.shape[1]):
                    x[f, i] += a * arrays[c, f, i]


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
def phase_area_value_gradient(phi, u, w, eps, g0, g1):
    """A_A = sum w delta_eps(phi) (1 + u)/2; g0 = delta' (1 + u)/2, g1 = delta / 2."""
    c = DELTA_CONSTANT / eps
    total = 0.0
    for i in range(phi.size):
        p = phi[i]
        q = 1.0 - p * p
        half = 0.5 * (1.0 + u[i])
        d = c * q * q
        g0[i] = -4.0 * c * p * q * half
        g1[i] = 0.5 * d
        total += w[i] * d * half
    return total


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


@nb.njit(cache=True)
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
