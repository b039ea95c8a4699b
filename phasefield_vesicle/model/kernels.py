"""Fused pointwise kernels of the diffuse functionals (grid-agnostic, on flat arrays).

Each kernel does one pass over memory and returns the integral it contributes, so a
model evaluation costs two Laplacians (of phi and of k g) plus these passes.
"""

from __future__ import annotations

import numba as nb

from ..units import AREA_CONSTANT, BENDING_CONSTANT, SQRT2, VOLUME_A, VOLUME_B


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
