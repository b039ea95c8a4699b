r"""The axisymmetric shape equations, their pole expansions and the force resultants.

Conventions (docs/sharp.md, "Conventions"): arclength s runs from the top pole down;
r' = cos psi, z' = sin psi (eq. 16); the normal n = (-sin psi, cos psi) in the (r, z)
half plane is the outward one of a closed vesicle; H = (k1 + k2)/2 is positive for a
sphere with that normal, so, with the meridional and parallel curvatures
k_m = -psi', k_p = -sin(psi)/r,

    H = -(psi' + sin(psi)/r) / 2,         K = k_m k_p = psi' sin(psi) / r.

The source's H (eq. 17-19) has the opposite sign; with (H, C, L) -> -(H, C, L) its
equations become the ones below, and the pressure term of eq. 14 is restored:

* r' = cos psi, z' = sin psi                                        (eq. 16)
* psi' = -2 H - sin(psi)/r                                          (eq. 17)
* H' = C' + L / (k r)                                               (eq. 20)
* L' = 2 r {H [k (H - C)^2 + lambda] - k (H - C)[H^2 + (H + sin(psi)/r)^2]} - p r
                                                                    (eq. 19 with eq. 14)
* lambda' = 2 k (H - C) C'                                          (eq. 21)

plus three quadratures carried as states: the area a' = 2 pi r, the volume
V' = -pi r^2 sin psi and the bending energy e' = 2 pi k (H - C)^2 r.

The state vector of one segment is ``y = [r, z, psi, H, L, lam, a, V, e]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NV = 9
R, Z, PSI, H, L, LAM, A, V, E = range(NV)
STATE_NAMES = ("r", "z", "psi", "H", "L", "lam", "a", "V", "e")


# --------------------------------------------------------------------------- materials


class Profile:
    """A spontaneous curvature C(s): value, derivative and Taylor coefficients."""

    def value(self, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def slope(self, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def taylor(self, s0: float, n: int) -> np.ndarray:
        """Coefficients c_0..c_n of C(s0 + u) = sum c_j u^j."""
        raise NotImplementedError

    @property
    def constant(self) -> bool:
        return False

    def coefficients(self) -> tuple[float, float, float, float]:
        """(c0, beta, alpha, s0) of C(s) = c0 + beta/2 {1 - tanh[alpha (s - s0)]}, the
        form the compiled right-hand side (:mod:`.kernels`) evaluates."""
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantProfile(Profile):
    """C(s) = c."""

    c: float = 0.0

    def value(self, s):
        if np.ndim(s) == 0:
            return np.float64(self.c)
        return np.full_like(np.asarray(s, dtype=float), self.c)

    def slope(self, s):
        if np.ndim(s) == 0:
            return np.float64(0.0)
        return np.zeros_like(np.asarray(s, dtype=float))

    def taylor(self, s0, n):
        out = np.zeros(n + 1)
        out[0] = self.c
        return out

    def coefficients(self):
        return (self.c, 0.0, 0.0, 0.0)

    @property
    def constant(self) -> bool:
        return True


@dataclass(frozen=True)
class CoatProfile(Profile):
    """The protein coat of (eq. 27): C(s) = beta/2 {1 - tanh[alpha (s - s0)]}."""

    alpha: float
    beta: float
    s0: float

    def value(self, s):
        return 0.5 * self.beta * (1.0 - np.tanh(self.alpha * (np.asarray(s) - self.s0)))

    def slope(self, s):
        th = np.tanh(self.alpha * (np.asarray(s) - self.s0))
        return -0.5 * self.beta * self.alpha * (1.0 - th * th)

    def taylor(self, s0, n):
        # T = tanh(alpha (s - s0)) obeys T' = alpha (1 - T^2):
        # (j+1) T_{j+1} = alpha [j == 0] - alpha (T^2)_j
        t = np.zeros(n + 1)
        t[0] = math.tanh(self.alpha * (s0 - self.s0))
        for j in range(n):
            sq = float(np.dot(t[: j + 1], t[j::-1]))
            t[j + 1] = self.alpha * ((1.0 if j == 0 else 0.0) - sq) / (j + 1)
        c = -0.5 * self.beta * t
        c[0] += 0.5 * self.beta
        return c

    def coefficients(self):
        return (0.0, self.beta, self.alpha, self.s0)


@dataclass(frozen=True)
class Material:
    """Bending modulus k, spontaneous curvature C(s) and Gaussian modulus kG of a phase.

    W = k (H - C)^2 + kG K (eq. 12 with the Gaussian term kept).
    """

    k: float = 1.0
    C: Profile = ConstantProfile(0.0)
    kG: float = 0.0

    @staticmethod
    def of(k: float = 1.0, C: float | Profile = 0.0, kG: float = 0.0) -> Material:
        return Material(k, C if isinstance(C, Profile) else ConstantProfile(float(C)), kG)


# ---------------------------------------------------------------------- right-hand side


def rhs(s: np.ndarray, y: np.ndarray, mat: Material, p: float) -> np.ndarray:
    """d y / d s of (eq. 16), (17), (19) with the pressure of (eq. 14), (20), (21).

    ``y`` has shape (9, m); ``s`` shape (m,). Valid for r > 0 (the poles are handled by
    :func:`pole_series`).
    """
    r, psi, h, ell, lam = y[R], y[PSI], y[H], y[L], y[LAM]
    k = mat.k
    c = mat.C.value(s)
    dc = mat.C.slope(s)
    sp, cp = np.sin(psi), np.cos(psi)
    kp = sp / r  # = -k_p
    u = h - c
    out = np.empty_like(y)
    out[R] = cp
    out[Z] = sp
    out[PSI] = -2.0 * h - kp
    out[H] = dc + ell / (k * r)
    out[L] = 2.0 * r * (h * (k * u * u + lam) - k * u * (h * h + (h + kp) ** 2)) - p * r
    out[LAM] = 2.0 * k * u * dc
    out[A] = 2.0 * math.pi * r
    out[V] = -math.pi * r * r * sp
    out[E] = 2.0 * math.pi * k * u * u * r
    return out


# --------------------------------------------------------------------- force resultants


def meridional_force(y: np.ndarray, mat: Material, s: np.ndarray | float) -> np.ndarray:
    r"""Sigma = r F_nu = lambda r - k (H - C)[r (H + C) + sin psi].

    F_nu = W + lambda - kappa_nu M (eq. 32) with M = W_H/2 + kappa_tau W_K (eq. 31),
    evaluated on a parallel (nu the meridian tangent): the Gaussian modulus cancels.
    """
    c = mat.C.value(s)
    u = y[H] - c
    return y[LAM] * y[R] - mat.k * u * (y[R] * (y[H] + c) + np.sin(y[PSI]))


def radial_force(y: np.ndarray, mat: Material, s) -> np.ndarray:
    """gamma = Sigma cos psi - L sin psi: the radial force on a parallel, per 2 pi.

    It is the multiplier of r' = cos psi in the axisymmetric Lagrangian (docs/sharp.md).
    """
    return meridional_force(y, mat, s) * np.cos(y[PSI]) - y[L] * np.sin(y[PSI])


def axial_force(y: np.ndarray, mat: Material, s, p: float) -> np.ndarray:
    """eta = Sigma sin psi + L cos psi + p r^2 / 2: the axial force on a parallel, per 2 pi.

    A first integral of the shape equations for uniform C (docs/sharp.md); eta = 0 on a
    closed vesicle without point loads, eta = -F / (2 pi) under a pole force F (eq. 43).
    """
    return (
        meridional_force(y, mat, s) * np.sin(y[PSI])
        + y[L] * np.cos(y[PSI])
        + 0.5 * p * y[R] ** 2
    )


def bending_moment(y: np.ndarray, mat: Material, s) -> np.ndarray:
    """r M = k (H - C) r - kG sin psi, M = W_H/2 + kappa_tau W_K of (eq. 31) times r."""
    return mat.k * (y[H] - mat.C.value(s)) * y[R] - mat.kG * np.sin(y[PSI])


# --------------------------------------------------------------------------- pole series


@dataclass(frozen=True)
class PoleSeries:
    """Taylor coefficients (in the distance u from the pole) of a regular pole solution."""

    coef: np.ndarray  # (9, n+1)

    def __call__(self, u: float) -> np.ndarray:
        return self.coef @ (float(u) ** np.arange(self.coef.shape[1]))


def pole_series(
    h0: float,
    lam0: float,
    p: float,
    mat: Material,
    s_pole: float = 0.0,
    order: int = 8,
    direction: int = 1,
) -> PoleSeries:
    r"""Regular pole solution without point load: a power series in u = |s - s_pole|.

    r(0) = 0, psi(0) = 0, L(0) = 0 (eq. 23), H(0) = h0, lambda(0) = lam0, z(0) = 0. The
    coefficients follow level by level from the shape equations: at level m, r_m from
    r' = cos psi (eq. 16), L_m from r^2 L' = r^2 x (eq. 19) at u^(m+1), H_m from
    k r (H' - C') = L (eq. 20), psi_m from r psi' + 2 r H + sin psi = 0 (eq. 17) and
    lambda_m from (eq. 21). The series is exact through u^order.

    ``direction = -1`` gives the bottom pole seen from its own side: the coefficients
    refer to the mirrored meridian (u = s_pole - s, psi -> -pi - psi, L -> -L, z -> -z),
    for which C(u) = C(s_pole - u); :func:`pole_state` maps them back.
    """
    from .kernels import pole_coefficients

    c = mat.C.taylor(s_pole, order + 3)
    if direction < 0:
        c = c * (-1.0) ** np.arange(order + 4)
    coef = pole_coefficients(float(h0), float(lam0), float(p), float(mat.k), c, order)
    return PoleSeries(coef)


def pole_state(series: PoleSeries, u: float, direction: int = 1) -> np.ndarray:
    """The state at distance u from a pole, in the global orientation.

    For the bottom pole (``direction = -1``) the mirrored series maps back as
    psi -> -pi - psi, L -> -L, z -> -z; the quadratures a, V, e are the cap's own
    (positive) contributions.
    """
    y = series(u)
    if direction < 0:
        y = y.copy()
        y[PSI] = -math.pi - y[PSI]
        y[L] = -y[L]
        y[Z] = -y[Z]
    return y


_POLE_STATES: dict[tuple, np.ndarray] = {}


def regular_pole(
    h0: float,
    lam_at_u: float,
    p: float,
    mat: Material,
    u: float,
    s_pole: float = 0.0,
    direction: int = 1,
    order: int = 6,
) -> np.ndarray:
    """The pole state at distance u, with lambda(0) chosen so that lambda(u) = lam_at_u.

    For uniform C, lambda is constant and lambda(0) = lam_at_u; otherwise lambda(0) is
    found by fixed-point iteration (lambda depends on lambda(0) only from u^3 on).
    States are cached by their arguments (boundary residuals and their difference
    quotients ask for the same ones repeatedly) and returned read-only.
    """
    h0, lam_at_u, p, s_pole, u = float(h0), float(lam_at_u), float(p), float(s_pole), float(u)
    if mat.C.constant:
        s_pole = 0.0  # the series does not depend on where the pole is
    key = (h0, lam_at_u, p, mat.k, mat.C.coefficients(), s_pole, direction, order, u)
    y = _POLE_STATES.get(key)
    if y is not None:
        return y
    lam0 = lam_at_u
    ser = pole_series(h0, lam0, p, mat, s_pole, order, direction)
    if not mat.C.constant:
        for _ in range(3):
            lam0 += lam_at_u - ser(u)[LAM]
            ser = pole_series(h0, lam0, p, mat, s_pole, order, direction)
    y = pole_state(ser, u, direction)
    y.flags.writeable = False
    if len(_POLE_STATES) > 8192:
        _POLE_STATES.clear()
    _POLE_STATES[key] = y
    return y


# --------------------------------------------------------------------------- loaded pole


def loaded_pole(
    h0: float, l0: float, lam: float, p: float, k: float, u: float
) -> np.ndarray:
    r"""Pole state at distance u under a point force, for C = 0 (eq. 43)-(44).

    L(0) = l0 != 0 makes H logarithmic. With t = log u and ell = l0 / k (derived by
    matching powers u^i t^j of the shape equations; docs/sharp.md):

        H   = ell t + h0 + u^2 G(t),        L = l0 + u^2 M(t),
        psi = u (ell/2 - h0 - ell t) + u^3 B3(t),   r = u + u^3 A(t),

    exact to O(u^4 log^4 u) in H and L. The quadratures keep their leading terms.
    """
    t = math.log(u)
    el = l0 / k
    A_ = (
        -el * el * t * t / 6
        - 29 * el * el / 216
        + 5 * el * h0 / 18
        - h0 * h0 / 6
        + t * (60 * el * el - 72 * el * h0) / 216
    )
    B3 = (
        -30 * el**3 * t * t
        - 97 * el**3
        + 106 * el * el * h0
        - 30 * el * h0 * h0
        + 135 * el * lam / k
        - 108 * h0 * lam / k
        + 54 * p / k
        + t * (106 * el**3 - 60 * el * el * h0 - 108 * el * lam / k)
    ) / 432
    G = (
        36 * el**3 * t * t
        + 131 * el**3
        - 150 * el * el * h0
        + 36 * el * h0 * h0
        - 216 * el * lam / k
        + 216 * h0 * lam / k
        - 108 * p / k
        + t * (-150 * el**3 + 72 * el * el * h0 + 216 * el * lam / k)
    ) / 432
    M = (
        el**3 / 8
        - el * el * h0 / 4
        - el * lam / 2
        + h0 * lam / k
        - p / (2 * k)
        + t * (-(el**3) / 4 + el * lam)
    ) * k
    y = np.zeros(NV)
    y[R] = u + u**3 * A_
    y[PSI] = u * (0.5 * el - h0 - el * t) + u**3 * B3
    y[H] = el * t + h0 + u * u * G
    y[L] = l0 + u * u * M
    y[LAM] = lam
    # leading terms of the quadratures: int_0^u s log^j s ds
    i0 = u * u / 2
    i1 = u * u * t / 2 - u * u / 4
    i2 = u * u * t * t / 2 - i1
    y[Z] = -(u * u * (0.5 * el - h0) / 2 - el * i1)
    y[A] = math.pi * u * u
    y[V] = 0.0
    y[E] = 2.0 * math.pi * k * (el * el * i2 + 2 * el * h0 * i1 + h0 * h0 * i0)
    return y
