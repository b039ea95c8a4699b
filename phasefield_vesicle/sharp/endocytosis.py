r"""Protein-coated endocytosis (sec. 4): a membrane patch with the coat profile of eq. 27.

Lengths are scaled by the curvature H0 (eq. 24)-(26): sbar = s H0 etc.; energies in k.
The patch runs from the pole, sbar = 0, to sbar = Sbar (fixed), with
C(sbar) = beta/2 {1 - tanh[alpha (sbar - sbar0)]} (eq. 27), no pressure, and

* at the pole: x = 0, psi = 0, y = 0, L = 0 (eq. 28), by the regular pole series;
* at the far end: psi(Sbar) = 0, lambda(Sbar) = 0 (eq. 29).

The tension varies along the coat edge by (eq. 21). With this code's sign of H (positive
for a sphere seen from outside, docs/sharp.md) a positive coat curvature bends the patch
away from its normal at the pole (+z): the bud rises above the far membrane, the pole at
y = 0 is its apex, and the shapes fall in the source's axes x in [-1.5, 1.5],
y in [-2, 0.5].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import RunFailed
from .bvp import Chain, ChainResult, Segment, solve_chain
from .closed import DELTA, TOL, TOP, _pole_point
from .continuation import follow
from .equations import LAM, NV, PSI, A, CoatProfile, E, Material, R, V, Z, regular_pole
from .solution import SharpSolution, cap, meridian_arrays, neck_radius, sample

ALPHA, BETA, S_TOTAL = 5.5, math.pi / 2, 3.0


def _material(alpha: float, beta: float, s0: float) -> Material:
    return Material(1.0, CoatProfile(alpha, beta, s0), 0.0)


def solve_chain_endo(
    s0: float, alpha: float, beta: float, S: float, t, Y, P, tol: float = TOL
) -> ChainResult:
    mat = _material(alpha, beta, s0)
    chain = Chain(
        [Segment(mat, 1)], ["h0"], s_begin=DELTA, pressure=0.0, fixed_lengths={0: S - DELTA}
    )

    def bc(ya, yb, P):
        top = regular_pole(P[0], ya[LAM], 0.0, mat, DELTA)
        return np.concatenate([ya[TOP] - top[TOP], [yb[PSI], yb[LAM]]])

    return solve_chain(chain, bc, t, Y, P, tol=tol)


def flat_guess(S: float, beta: float, m: int = 200):
    t = np.linspace(0.0, 1.0, m)
    s = DELTA + (S - DELTA) * t
    Y = np.zeros((NV, m))
    Y[R] = s
    Y[A] = math.pi * s * s
    return t, Y, np.array([0.0])


def endocytosis_solution(
    res: ChainResult, s0: float, alpha: float, beta: float, S: float
) -> SharpSolution:
    P = res.P
    mat = res.chain.segments[0].material
    y0, y1 = res.start(0), res.end(0)

    def top(u):
        return (
            regular_pole(P[0], y0[LAM], 0.0, mat, u) if u > 0 else _pole_point(P[0], y0, 1)
        )

    s_mid, y_mid = sample(res, 0, 400)
    arrays = meridian_arrays([(*cap(top, 0.0, DELTA, 1, y0[Z]), 1), (s_mid, y_mid, 1)])
    arrays["z"] -= arrays["z"][0]  # y = 0 at the pole (eq. 28), held to ~1e-22 by Newton
    coated = (arrays["s"] <= s0).astype(np.int8)
    arrays["phase"] = (1 - coated).astype(np.int8)  # 0 = coated (A), 1 = bare (B)
    bending = float(y1[E])
    return SharpSolution(
        **arrays,
        energy=bending,
        parts={"bending": bending, "gaussian": 0.0, "line": 0.0},
        tension=float(y0[LAM]),
        pressure=0.0,
        area=float(y1[A]),
        volume=float(y1[V]),
        reduced_volume=float("nan"),
        neck_radius=neck_radius(arrays["r"], arrays["psi"]),
        residual=res.residual,
        case="endocytosis",
        params={
            "sbar0": s0,
            "alpha": alpha,
            "beta": beta,
            "Sbar": S,
            "pole_curvature": float(P[0]),
            "pole_tension": float(y0[LAM]),
            "bud_height": float(-arrays["z"].min()),
            "units": "1/H0",
        },
        nodes=res.nodes,
        raw=res,
    )


def endocytosis_path(
    s0_values: Sequence[float],
    alpha: float = ALPHA,
    beta: float = BETA,
    S: float = S_TOTAL,
    tol: float = TOL,
    stop_neck: float | None = None,
) -> list[SharpSolution]:
    """Shapes along a continuation in sbar0 (eq. 27), from a flat patch at the first
    value. With ``stop_neck`` the path ends early (without error) once the neck radius
    falls below it: the closing neck."""
    s0_values = list(s0_values)
    t, Y, P = flat_guess(S, beta)
    first = s0_values[0]
    start = follow(
        lambda v, prev: solve_chain_endo(v, alpha, beta, S, *prev.guess(), tol),
        _Flat(t, Y, P),
        0.0,
        [first],
        "sbar0 (from a flat patch)",
    )[-1][1]
    out = [endocytosis_solution(start, first, alpha, beta, S)]
    prev, prev_v = start, first
    for v in s0_values[1:]:
        pts = follow(
            lambda val, pr: solve_chain_endo(val, alpha, beta, S, *pr.guess(), tol),
            prev,
            prev_v,
            [v],
            "sbar0",
        )
        prev, prev_v = pts[-1][1], v
        sol = endocytosis_solution(prev, v, alpha, beta, S)
        out.append(sol)
        if (
            stop_neck is not None
            and sol.neck_radius is not None
            and sol.neck_radius < stop_neck
        ):
            break
    return out


class _Flat:
    success = True

    def __init__(self, t, Y, P):
        self._g = (t, Y, P)

    def guess(self):
        return self._g


def solve_endocytosis(
    sbar0: float,
    alpha: float = ALPHA,
    beta: float = BETA,
    Sbar: float = S_TOTAL,
    tol: float = TOL,
) -> SharpSolution:
    """The coated patch at coat size sbar0, by continuation from a flat patch."""
    try:
        return endocytosis_path([sbar0], alpha, beta, Sbar, tol)[-1]
    except RunFailed:
        raise
