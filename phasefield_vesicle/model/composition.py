r"""The composition field u (+1 phase A, -1 phase B) on the diffuse membrane.

Interpolation of a per-phase property between B (u = -1) and A (u = +1):

.. math::
    p(u) = p_B + (p_A - p_B)\, h(u), \qquad h(u) = \frac{2 + 3u - u^3}{4},

with h(-1) = 0, h(1) = 1 and h'(+-1) = 0, so pure phases feel no force from the
interpolation. The diffuse surface delta of the membrane,

.. math::
    \delta_\epsilon(\phi) = \frac{3}{4\sqrt2\,\epsilon}(1 - \phi^2)^2,

integrates to 1 across the profile tanh(d / (sqrt2 eps)) (int (1 - q^2)^2 dd =
(4 sqrt2 / 3) eps), so int delta f dx -> int_Gamma f dA.
"""

from __future__ import annotations

import numpy as np

from ..units import DELTA_CONSTANT


def smoothstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h(u), h'(u), h''(u)."""
    u2 = u * u
    return (2.0 + u * (3.0 - u2)) / 4.0, 0.75 * (1.0 - u2), -1.5 * u


def interpolate(values: tuple[float, float], u: np.ndarray):
    """p(u), p'(u), p''(u) for per-phase values (p_A, p_B)."""
    h, h1, h2 = smoothstep(u)
    a, b = values
    return b + (a - b) * h, (a - b) * h1, (a - b) * h2


def surface_delta(phi: np.ndarray, eps: float):
    """delta_eps(phi) and its first two derivatives."""
    c = DELTA_CONSTANT / eps
    p2 = phi * phi
    q = 1.0 - p2
    return c * q * q, -4.0 * c * phi * q, -4.0 * c * (1.0 - 3.0 * p2)
