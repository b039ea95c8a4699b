r"""The contact line's boundary layer of the adhesion potential (docs/theory.md, A6-A8).

In the limit ell -> 0 the membrane near the contact line solves, in the scaled
variables x = a X, z = ell Z (a = (kappa ell^2 / w)^(1/4), kappa = k / 2),

.. math::
    \min \int \Big[\frac{Z''^2}{2} + u(Z)\Big] dX - \sqrt2\, Z'(L),
    \qquad Z(0) = Z'(0) = 0,

u = U / w the potential's shape (model/substrate.py); the end moment sqrt2 is the far
field's curvature, the contact condition (A5). The attached part costs -1 per length
and the free parabola +1 - 2 = -1, so E_min + L = I[u] is the excess of the boundary
layer, the O(ell^(1/2)) term w a I of the energy per contact-line length. This script
finds the barrier height b that zeroes I, shows that the result does not depend on
the repulsion beta / w (the attached membrane's dip stays above the repulsion), and
measures the far field that the outer solution sees (A11): the plane offset Z_v
(model/substrate.py OUTER_PLANE) and where the profile crosses Z = 1/2 and Z = 1.

    PYTHONPATH=. python benchmarks/adhesion_inner.py
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import brentq
from scipy.sparse.linalg import spsolve

from phasefield_vesicle.model import substrate


def shape(z: np.ndarray, barrier: float, beta: float):
    """u, u', u'' of -P + barrier B + beta R."""
    p, b, r = substrate.attraction(z), substrate.barrier(z), substrate.repulsion(z)
    return tuple(-pi + barrier * bi + beta * ri for pi, bi, ri in zip(p, b, r, strict=True))


def excess(barrier: float, beta: float = 25.0, length: float = 16.0, n: int = 1600
           ) -> tuple[float, np.ndarray]:
    """(I, Z): the boundary layer's excess energy and its profile (damped Newton)."""
    h = length / n
    m = np.sqrt(2.0)
    x = np.arange(n + 1) * h
    d2 = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 1, n + 1)) / h**2
    free = slice(2, n + 1)
    z = np.where(x > length / 2, m / 2 * (x - length / 2) ** 2, 0.0)

    def energy(z):
        c = d2 @ z
        return 0.5 * h * c @ c + h * shape(z, barrier, beta)[0].sum() - m * (z[-1] - z[-2]) / h

    e = energy(z)
    for _ in range(200):
        _, u1, u2 = shape(z, barrier, beta)
        g = h * (d2.T @ (d2 @ z)) + h * u1
        g[-1] -= m / h
        g[-2] += m / h
        hess = (h * (d2.T @ d2) + sparse.diags(h * u2)).tocsr()[free][:, free]
        damping = 0.0
        while True:
            step = spsolve((hess + damping * sparse.identity(hess.shape[0])).tocsc(), -g[free])
            trial = z.copy()
            trial[free] += step
            e_new = energy(trial)
            if e_new <= e or damping > 1e6:
                break
            damping = max(10 * damping, 1e-6)
        z, drop, e = trial, e - e_new, e_new
        if drop < 1e-13:
            break
    return e + length, z


def main() -> None:
    print("barrier  I (beta/w = 25)")
    for b in (0.0, 1.0, 2.0):
        print(f"{b:7.3f}  {excess(b)[0]:+.5f}")
    b_star = brentq(lambda b: excess(b)[0], 2.0, 3.0, xtol=1e-7)
    print(f"I = 0 at barrier {b_star:.5f}")
    for beta in (10.0, 25.0, 100.0):
        i, z = excess(b_star, beta)
        print(f"beta/w = {beta:6.1f}: I = {i:+.2e}, lowest Z = {z.min():.4f}")
    for n in (800, 3200):
        print(f"n = {n}: I = {excess(b_star, n=n)[0]:+.2e}")
    # the far field beyond Z = 1: u = 0 there, so Z^(4) = 0 and Z'' -> sqrt2, exactly the
    # parabola Z = (X - X_v)^2 / sqrt2 + Z_v, the outer solution's contact line (A11)
    for n in (1600, 3200):
        x, z = np.linspace(0.0, 16.0, n + 1), excess(b_star, n=n)[1]
        c = np.polyfit(x[z > 1.2], z[z > 1.2], 2)
        xv = -c[1] / (2 * c[0])
        one = np.nonzero(z <= 1.0)[0][-1]
        half = np.nonzero(z <= 0.5)[0][-1]
        x1 = np.interp(1.0, z[one:one + 2], x[one:one + 2])
        xh = np.interp(0.5, z[half:half + 2], x[half:half + 2])
        print(f"n = {n}: far field Z'' = {2 * c[0]:.6f} (sqrt2 = {np.sqrt(2):.6f}), "
              f"Z_v = {np.polyval(c, xv):+.5f}, X(Z = 1/2) - X_v = {xh - xv:.5f}, "
              f"X(Z = 1) - X_v = {x1 - xv:.5f}, lowest Z = {z.min():+.5f}")


if __name__ == "__main__":
    main()
