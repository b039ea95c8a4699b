r"""Adhesion to a flat, impenetrable substrate (sec. 6), in any geometry.

The substrate is the plane x_a = z_s normal to grid axis ``axis`` (z on the
axisymmetric grid; x, y or z in the periodic box); zeta = x_a - z_s is the height above
it. The membrane's distance to the substrate is read off the phase field: on the
profile phi = tanh(d / (sqrt2 eps)) of a membrane whose interior lies above it, every
cell of the profile knows the height of the membrane's centre,

.. math::
    h(\phi, \zeta) = \zeta - \sqrt2\,\epsilon\,\operatorname{artanh}\phi ,

so a contact potential U(h) of any range ell acts on the centre, not on the diffuse
layer (docs/theory.md, eq. A1-A10). The energy (A2-A3)

.. math::
    E_\mathrm{adh} = \int \delta_\epsilon(\phi)\, U(h(\phi, \zeta))\, dx,\qquad
    U(h) = w\,g(h/\ell) + \beta\,R(h/\ell),\qquad g = -P + b^* B,

tends to int_Gamma U(z) dA as eps -> 0 (int delta_eps dn = 1 across the profile) and
to -w x (contact area) as ell -> 0: P = 1 for h <= 0, 0 for h >= ell (the
attraction), B a barrier on the same ramp whose height b* cancels the contact line's
O(ell^(1/2)) boundary-layer energy (A6-A8), R = 0 for h >= 0, 1 for h <= -ell (the
substrate's repulsion beta >> w, which keeps the membrane and so the vesicle's
interior above the plane); all are polynomial smoothsteps, so U is C^2. w may depend
on the composition, w(u) = w_B + (w_A - w_B) h(u) (composition.py), or be a field over
the cells (a pattern in the substrate's plane). With q = 1 - phi^2, delta_eps = c q^2
(c = DELTA_CONSTANT / eps), a = sqrt2 eps and dh/dphi = -a / q, the pointwise
derivatives are

.. math::
    f_\phi = c\,q\,[-4\phi\,U - a\,U'],\qquad
    f_{\phi\phi} = c\,[(12\phi^2 - 4)\,U + 6a\phi\,U' + a^2 U''],

    f_u = c\,q^2\,w'(u)\,g,\qquad f_{uu} = c\,q^2\,w''(u)\,g,\qquad
    f_{\phi u} = -c\,q\,w'(u)\,[4\phi g + a g'/\ell]

(U' = dU/dh); no factor 1/q is left, so the gradient is bounded on the whole grid.
Where |phi| >= 1 (round-off outside the profile) h is frozen at artanh(1 - 1e-15)
and the U' terms are dropped.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import sparse

from ..units import DELTA_CONSTANT, SQRT2
from .base import Stabilization, Workspace
from .composition import interpolate

#: largest |phi| at which the centre height is evaluated (artanh stays finite)
PHI_CLIP = 1.0 - 1e-15
#: height of the barrier on the attraction's ramp that cancels the O(ell^(1/2)) energy
#: of the contact line's boundary layer (docs/theory.md, eq. A8;
#: benchmarks/adhesion_inner.py computes it)
B_STAR = 2.4323
#: the contact line's inner solution at B_STAR and beta / w = 25 (benchmarks/adhesion_inner.py,
#: docs/theory.md A11): beyond the centre height ell it is the parabola
#: z / ell = (X - X_v)^2 / sqrt2 + OUTER_PLANE (X = x / a, A4), so the outer (sharp)
#: solution it matches rests on the plane OUTER_PLANE * ell below the attached membrane
OUTER_PLANE = -0.12928


def smoothstep5(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S(x) = 10 x^3 - 15 x^4 + 6 x^5 on [0, 1], 0 below, 1 above; S', S''."""
    t = np.clip(x, 0.0, 1.0)
    inside = (x > 0.0) & (x < 1.0)
    t2 = t * t
    s = t2 * t * (10.0 + t * (6.0 * t - 15.0))
    s1 = np.where(inside, 30.0 * t2 * (1.0 - t) ** 2, 0.0)
    s2 = np.where(inside, 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t), 0.0)
    return s, s1, s2


def attraction(t: np.ndarray):
    """P(t) = 1 - S(t) and its t-derivatives: 1 up to t = 0, 0 from t = 1."""
    s, s1, s2 = smoothstep5(t)
    return 1.0 - s, -s1, -s2


def barrier(t: np.ndarray):
    """B(t) = 64 t^3 (1 - t)^3 on the attraction's ramp 0 < t < 1 (peak 1) and t-derivatives."""
    s = np.clip(t, 0.0, 1.0)
    inside = (t > 0.0) & (t < 1.0)
    m = 1.0 - s
    b = 64.0 * (s * m) ** 3
    b1 = np.where(inside, 192.0 * (s * m) ** 2 * (1.0 - 2.0 * s), 0.0)
    b2 = np.where(inside, 384.0 * s * m * (1.0 - 5.0 * s * m), 0.0)
    return b, b1, b2


def contact_shape(t: np.ndarray):
    """u(t) = -P(t) + B_STAR B(t), the potential per w, and its t-derivatives."""
    p, b = attraction(t), barrier(t)
    return tuple(B_STAR * bi - pi for pi, bi in zip(p, b, strict=True))


def repulsion(t: np.ndarray):
    """R(t) = S(-t) and its t-derivatives: 0 from t = 0, 1 below t = -1."""
    s, s1, s2 = smoothstep5(-t)
    return s, -s1, s2


class SubstrateTerm:
    """E_adh of a substrate at height ``height`` normal to grid axis ``axis``.

    ``adhesion``: w, a number, a per-cell array (a pattern) or a pair (w_A, w_B) of a
    two-phase scene; ``contact_range`` ell and ``repulsion`` beta as in the module text.
    """

    name = "adhesion"

    def __init__(self, grid, eps: float, axis: int, height: float,
                 adhesion, contact_range: float, repulsion: float):
        self.eps, self.ell, self.beta = eps, contact_range, repulsion
        self.axis, self.height = axis, height
        coord = np.asarray(grid.pde_grid.axes_coords[axis], dtype=float)
        shape = [1] * len(grid.shape)
        shape[axis] = -1
        self.zeta = np.broadcast_to(coord.reshape(shape) - height, grid.shape).ravel()
        self.phases = isinstance(adhesion, tuple)
        self.w = adhesion if self.phases else np.broadcast_to(
            np.asarray(adhesion, dtype=float), grid.shape).ravel()
        self._cw = grid.cell_volumes.ravel()

    def _strength(self, state: np.ndarray):
        """w, dw/du, d2w/du2 on every cell."""
        if not self.phases:
            return self.w, 0.0, 0.0
        return interpolate(self.w, state[1].ravel())

    def _pointwise(self, state: np.ndarray):
        """Everything energy, gradient and Hessian need, cell by cell."""
        phi = state[0].ravel()
        a, ell = SQRT2 * self.eps, self.ell
        inside = np.abs(phi) < 1.0
        h = self.zeta - a * np.arctanh(np.clip(phi, -PHI_CLIP, PHI_CLIP))
        g, g1, g2 = contact_shape(h / ell)
        r, r1, r2 = repulsion(h / ell)
        w, w1, w2 = self._strength(state)
        u = w * g + self.beta * r
        u1 = np.where(inside, (w * g1 + self.beta * r1) / ell, 0.0)
        u2 = np.where(inside, (w * g2 + self.beta * r2) / ell**2, 0.0)
        return {"phi": phi, "q": 1.0 - phi * phi, "c": DELTA_CONSTANT / self.eps, "a": a,
                "U": (u, u1, u2), "g": (g, np.where(inside, g1 / ell, 0.0)),
                "P": attraction(h / ell)[0], "w": (w, w1, w2)}

    def contact_area(self, state: np.ndarray) -> float:
        """int delta_eps(phi) P(h / ell) dx: the membrane area within the attraction's
        range, the contact area plus the free membrane on the ramp (O(ell^(1/2)), A7)."""
        v = self._pointwise(state)
        return float(np.dot(self._cw, v["c"] * v["q"] ** 2 * v["P"]))

    def contribute(self, ws: Workspace, grad: np.ndarray) -> float:
        phi = ws.state[0].reshape(-1)
        if self.phases:
            u, pair = ws.state[1].reshape(-1), np.asarray(self.w, dtype=float)
            w, g1 = np.empty(0), grad[1].reshape(-1)
        else:
            u, pair, w, g1 = phi, np.zeros(2), np.ascontiguousarray(self.w), np.empty(0)
        return _energy_gradient(phi, u, self.zeta, w, pair, self._cw, self.eps, self.ell,
                                self.beta, grad[0].reshape(-1), g1)

    def hessian(self, ws: Workspace) -> dict:
        v = self._pointwise(ws.state)
        phi, q, c, a = v["phi"], v["q"], v["c"], v["a"]
        u, u1, u2 = v["U"]
        blocks = {(0, 0): sparse.diags(c * ((12 * phi**2 - 4) * u + 6 * a * phi * u1
                                            + a * a * u2))}
        if self.phases:
            (g, g1), (_, w1, w2) = v["g"], v["w"]
            cross = sparse.diags(-c * q * w1 * (4 * phi * g + a * g1))
            blocks[(0, 1)] = blocks[(1, 0)] = cross
            blocks[(1, 1)] = sparse.diags(c * q * q * w2 * g)
        return blocks

    def stiffness(self) -> float:
        """A bound of |f_phiphi| (the stabilized step adds it to a0 of phi)."""
        t = np.linspace(-1.5, 2.5, 4001)  # every point where U varies
        w = float(np.max(np.abs(self.w)))
        parts = [np.max(np.abs(w * g + self.beta * r))
                 for g, r in zip(contact_shape(t), repulsion(t), strict=True)]
        a = SQRT2 * self.eps
        return DELTA_CONSTANT / self.eps * (8 * parts[0] + 6 * a * parts[1] / self.ell
                                            + a * a * parts[2] / self.ell**2)

    def stabilize(self, stab: Stabilization) -> Stabilization:
        """phi's stabilization with this term's stiffness added to a0."""
        return Stabilization(stab.a2, stab.a1, stab.a0 + self.stiffness())


@nb.njit(cache=True, inline="always")
def _step(x: float) -> tuple[float, float]:
    """smoothstep5 and its derivative at one point."""
    if x <= 0.0:
        return 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0
    return x * x * x * (10.0 + x * (6.0 * x - 15.0)), 30.0 * x * x * (1.0 - x) ** 2


@nb.njit(cache=True, parallel=True)
def _energy_gradient(phi, u, zeta, w, pair, cw, eps, ell, beta, g0, g1):  # pragma: no cover
    """E_adh, and f_phi (f_u with a pair (w_A, w_B)) added to g0 (g1): the numpy
    expressions of _pointwise in one pass over the cells."""
    c = DELTA_CONSTANT / eps
    a = SQRT2 * eps
    phases = w.size == 0
    energy = 0.0
    for i in nb.prange(phi.size):
        p = phi[i]
        q = 1.0 - p * p
        if q == 0.0:
            continue
        h = zeta[i] - a * np.arctanh(min(max(p, -PHI_CLIP), PHI_CLIP))
        t = h / ell
        if t >= 1.0:
            continue
        s, s1 = _step(t)
        m = min(max(t, 0.0), 1.0)
        inside = 0.0 < t < 1.0
        bump = 64.0 * (m * (1.0 - m)) ** 3
        bump1 = 192.0 * (m * (1.0 - m)) ** 2 * (1.0 - 2.0 * m) if inside else 0.0
        shape = B_STAR * bump - (1.0 - s)
        shape1 = B_STAR * bump1 + s1
        r, r1 = _step(-t)
        r1 = -r1
        if phases:
            hu = u[i]
            hh = (2.0 + hu * (3.0 - hu * hu)) / 4.0
            wi = pair[1] + (pair[0] - pair[1]) * hh
            w1 = (pair[0] - pair[1]) * 0.75 * (1.0 - hu * hu)
        else:
            wi, w1 = w[i], 0.0
        pot = wi * shape + beta * r
        pot1 = (wi * shape1 + beta * r1) / ell if abs(p) < 1.0 else 0.0
        energy += cw[i] * c * q * q * pot
        g0[i] += c * q * (-4.0 * p * pot - a * pot1)
        if phases:
            g1[i] += c * q * q * w1 * shape
    return energy
