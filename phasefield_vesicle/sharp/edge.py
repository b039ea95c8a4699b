r"""A membrane patch whose edge meets a flat wall (sec. 5): conical anchoring and wetting.

The patch (area 4 pi, lengths in R0) runs from its top pole to an edge circle on the
wall z = 0; the liquid between wall and membrane has the volume 4 pi v / 3 (pressure p
its multiplier) and wets the disk under the patch, with energy -sigma pi r_e^2
(eq. 36). Conical anchoring n . N = cos gamma (eq. 38) with N = e_z fixes the tangent
angle at the edge, psi_e = -gamma. The edge slides freely on the wall; its natural
condition is the generalized Young equation (eq. 39),

    F_nu cos gamma + F_n sin gamma = sigma,   F_tau = 0 (identically, no twist),

which in the variables of the shape equations reads gamma_r = Sigma cos psi - L sin psi
= sigma r at the edge (docs/sharp.md: F_nu = Sigma / r, F_n = L / r in the source's
orientation). A spherical cap is an exact solution for C = 0 with lambda cos gamma =
sigma (Young's law), for any bending modulus: the test of this module.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RunFailed
from .bvp import Chain, ChainResult, Meridian, Segment, chain_guess, solve_chain
from .closed import DELTA, FOUR_PI, TOL, _pole_point
from .continuation import follow
from .equations import LAM, PSI, A, E, H, Material, R, V, Z, radial_force, regular_pole
from .solution import (
    SharpSolution,
    cap,
    meridian_arrays,
    neck_radius,
    reduced_volume,
    sample,
)

TOP = [R, PSI, H, 4, A, V, E]  # r psi H L a V e; z is fixed at the edge instead


def cap_volume(gamma: float) -> float:
    """Reduced volume (V / (4 pi / 3)) of the spherical cap of area 4 pi and polar
    angle gamma (the cap that meets the wall at the anchoring angle)."""
    rad = math.sqrt(2.0 / (1.0 - math.cos(gamma)))  # 2 pi R^2 (1 - cos g) = 4 pi
    h = rad * (1 - math.cos(gamma))
    vol = math.pi * h * h * (3 * rad - h) / 3
    return vol / (FOUR_PI / 3)


def solve_chain_edge(
    v: float, gamma: float, sigma: float, mat: Material, t, Y, P, tol: float = TOL
) -> ChainResult:
    chain = Chain([Segment(mat, 1)], ["len0", "h0", "p"], s_begin=DELTA)
    vt = FOUR_PI / 3 * v

    def bc(ya, yb, P):
        top = regular_pole(P[1], ya[LAM], P[2], mat, DELTA)
        s_e = DELTA + P[0]
        young = radial_force(yb, mat, s_e) - sigma * yb[R]
        return np.concatenate(
            [
                ya[TOP] - top[TOP],
                [yb[Z], yb[PSI] + gamma, young, yb[A] - FOUR_PI, yb[V] - vt],
            ]
        )

    return solve_chain(chain, bc, t, Y, P, tol=tol)


def cap_guess(gamma: float, lam: float = 0.0):
    rad = math.sqrt(2.0 / (1.0 - math.cos(gamma)))
    th = np.linspace(0, gamma, 1000)
    r, z = rad * np.sin(th), rad * (np.cos(th) - math.cos(gamma))
    merid = Meridian.from_curve(rad * th, r, z, lam=lam)
    t, Y = chain_guess(merid, [DELTA, rad * gamma])
    return t, Y, np.array([rad * gamma - DELTA, 1 / rad, 2 * lam / rad])


def edge_solution(res: ChainResult, v: float, gamma: float, sigma: float) -> SharpSolution:
    P = res.P
    mat = res.chain.segments[0].material
    y0, y1 = res.start(0), res.end(0)

    def top(u):
        return (
            regular_pole(P[1], y0[LAM], P[2], mat, u) if u > 0 else _pole_point(P[1], y0, 1)
        )

    s_mid, y_mid = sample(res, 0)
    arrays = meridian_arrays([(*cap(top, 0.0, DELTA, 1, y0[Z]), 1), (s_mid, y_mid, 1)])
    bending = float(y1[E])
    gauss = 2 * math.pi * mat.kG * (1 - math.cos(gamma))
    re = float(y1[R])
    wet = -sigma * math.pi * re * re
    return SharpSolution(
        **arrays,
        energy=bending + gauss + wet,
        parts={"bending": bending, "gaussian": gauss, "line": 0.0, "wetting": wet},
        tension=float(y0[LAM]),
        pressure=float(P[2]),
        area=float(y1[A]),
        volume=float(y1[V]),
        reduced_volume=reduced_volume(float(y1[A]), float(y1[V])),
        boundary_radius=re,
        neck_radius=neck_radius(arrays["r"], arrays["psi"]),
        residual=res.residual,
        case="edge",
        params={
            "anchoring_angle": math.degrees(gamma),  # degrees, as the config key
            "wetting": sigma,
            "edge_radius": re,
            "young_tension": sigma / math.cos(gamma)
            if abs(math.cos(gamma)) > 1e-12
            else float("nan"),
            "height": float(y0[Z]),
        },
        nodes=res.nodes,
        raw=res,
    )


def solve_edge(
    reduced_volume: float | None,
    anchoring_angle: float,
    wetting: float,
    bending_modulus: float = 1.0,
    spontaneous_curvature: float = 0.0,
    gaussian_modulus: float = 0.0,
    tol: float = TOL,
    *,
    guess: SharpSolution | None = None,
) -> SharpSolution:
    """Patch on a wall with anchoring angle gamma (radians) and wetting sigma.

    ``reduced_volume=None`` takes the volume of the spherical cap of angle gamma (an
    exact solution for C = 0). Otherwise the volume is reached by continuation from
    that cap, or solved directly from ``guess`` (a nearby edge solution). The figures
    give ``anchoring_angle`` in degrees, the unit of the config key.
    """
    mat = Material.of(bending_modulus, spontaneous_curvature, gaussian_modulus)
    v_cap = cap_volume(anchoring_angle)
    v = v_cap if reduced_volume is None else reduced_volume
    if guess is not None and guess.raw is not None:
        res = solve_chain_edge(v, anchoring_angle, wetting, mat, *guess.raw.guess(), tol)
        if not res.success:
            raise _failed(res, f"v = {v:.6g}, wetting = {wetting:.6g}")
        return edge_solution(res, v, anchoring_angle, wetting)
    lam0 = (
        wetting / math.cos(anchoring_angle) if abs(math.cos(anchoring_angle)) > 1e-9 else 0
    )
    g = cap_guess(anchoring_angle, lam0)
    first = solve_chain_edge(v_cap, anchoring_angle, wetting, mat, *g, tol)
    if not first.success:
        raise _failed(first, f"v = {v_cap:.6g} (the cap)")
    if abs(v - v_cap) < 1e-14:
        return edge_solution(first, v_cap, anchoring_angle, wetting)

    def step(val, prev):
        return solve_chain_edge(val, anchoring_angle, wetting, mat, *prev.guess(), tol)

    n = max(2, math.ceil(abs(v - v_cap) / 0.05) + 1)
    path = follow(step, first, v_cap, list(np.linspace(v_cap, v, n)[1:]), "v")
    return edge_solution(path[-1][1], v, anchoring_angle, wetting)


def _failed(res: ChainResult, where: str) -> RunFailed:
    return RunFailed(
        f"sharp solver did not converge (edge): residual {res.residual:.2e} "
        f"at {where} ({res.message})"
    )
