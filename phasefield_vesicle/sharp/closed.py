"""Closed one-phase vesicles of area 4 pi: prolate, oblate and stomatocyte branches.

Shape equations (eq. 16)-(21) with the pressure of (eq. 14); unknowns: the length S of
the meridian, the pressure p (or the volume, when p is given), the pole curvatures
H(0), H(S); lambda is a state with lambda' = 0. Boundary conditions: the regular pole
expansion (eq. 23) at both poles (:func:`.equations.regular_pole`), area 4 pi and
volume 4 pi v / 3. The axial-force first integral makes L = 0 at the second pole a
consequence of the others, so it is not imposed (docs/sharp.md).

Stomatocytes (docs/sharp.md, "Stomatocytes"): the meridian runs from the outer top pole
over the outer shell, through a neck (psi = -3 pi/2 at its waist) and up the inverted
inner bud to the bud's pole, where psi = -pi again and H < 0. They are started from a
smooth three-arc curve (:func:`stomatocyte_guess`), solved first with the neck pinned
as a segment boundary at a loose tolerance (:func:`solve_neck_pinned`), then as the
ordinary one-segment chain. :func:`energy_crossing` finds where two branches have equal
energy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid, trapezoid
from scipy.optimize import brentq, fsolve

from ..errors import RunFailed
from ..shapes import spheroid_aspect_ratio, spheroid_meridian
from .bvp import Chain, ChainResult, Meridian, Segment, chain_guess, solve_chain
from .continuation import follow, grid
from .equations import LAM, NV, PSI, A, E, H, L, Material, R, V, Z, regular_pole
from .solution import (
    SharpSolution,
    cap,
    meridian_arrays,
    neck_radius,
    reduced_volume,
    sample,
)

DELTA = 1e-3
TOL = 1e-7
FOUR_PI = 4.0 * math.pi
TOP = [R, Z, PSI, H, L, A, V, E]
BOTTOM = [R, PSI, H]


def _closed_chain(mat: Material, pressure: float | None) -> Chain:
    names = ["len0", "h0", "h1"] + ([] if pressure is not None else ["p"])
    return Chain([Segment(mat, 1)], names, s_begin=DELTA, pressure=pressure)


def pole_residuals(chain: Chain, seg_top: int, seg_bot: int, ya, yb, P, h0, h1):
    """Residuals at the top (8) and bottom (3) pole and the bottom cap's quadratures."""
    p = chain.p(P)
    m_top = chain.segments[seg_top].material
    m_bot = chain.segments[seg_bot].material
    top = regular_pole(h0, ya[LAM], p, m_top, DELTA)
    s_end = chain.starts(P)[seg_bot] + chain.length(seg_bot, P)
    bot = regular_pole(h1, yb[LAM], p, m_bot, DELTA, s_pole=s_end + DELTA, direction=-1)
    return ya[TOP] - top[TOP], yb[BOTTOM] - bot[BOTTOM], bot


def spheroid_guess(v: float, branch: str) -> Meridian:
    aspect = spheroid_aspect_ratio(v, branch) if v < 1 else 1.0
    m = spheroid_meridian(aspect, 2001)
    seg = np.hypot(*np.diff(m, axis=0).T)
    s = np.concatenate([[0], np.cumsum(seg)])
    return Meridian.from_curve(s, m[:, 0], m[:, 1] - m[0, 1], lam=0.0)


def _curvature_chain(ks, lengths, w, n):
    """psi, r, z on n points of a meridian whose curvature psi' steps smoothly (tanh of
    width w) through the values ks on consecutive stretches of the given lengths."""
    s = np.linspace(0.0, float(sum(lengths)), n)
    kap = np.full(n, ks[0])
    edge = 0.0
    for k_prev, k_next, ell in zip(ks[:-1], ks[1:], lengths[:-1], strict=True):
        edge += ell
        kap += (k_next - k_prev) * 0.5 * (1.0 + np.tanh((s - edge) / w))
    psi = cumulative_trapezoid(kap, s, initial=0.0)
    r = cumulative_trapezoid(np.cos(psi), s, initial=0.0)
    z = cumulative_trapezoid(np.sin(psi), s, initial=0.0)
    return s, kap, psi, r, z


def _three_arcs(r2: float, rim: float, neck: float, blend: float, n: int):
    """The stomatocyte curve for an outer radius 1: outer arc (psi' = -1), a rim of
    radius ``rim`` turning the meridian back up into the interior (psi' = -1/rim) and
    the inner bud (psi' > 0, radius ~r2) ending at its pole with psi = -pi.

    With exact circles the neck waist (psi = -3 pi/2) has radius
    sin(e1) - rim (1 + sin e1), e1 the polar angle of the mouth seen from the bottom;
    e1 is set from ``neck``. The curvature steps are then smoothed over ``blend`` and the
    bud's curvature and length adjusted so that it still closes (r = 0, psi = -pi).
    """
    e1 = math.asin((neck + rim) / (1.0 - rim))
    q = (1.0 - rim) * math.sin(e1) / (r2 + rim)
    if not 0.0 < q < 1.0:
        raise ValueError("no stomatocyte curve for these proportions")
    psi_a = -math.pi + e1  # end of the outer arc
    psi_p = -2.0 * math.pi + math.asin(q)  # end of the rim
    ells = [math.pi - e1, rim * (psi_a - psi_p), r2 * (-math.pi - psi_p)]

    def miss(x):
        _, _, psi, r, _ = _curvature_chain([-1.0, -1.0 / rim, x[0]], [*ells[:2], x[1]],
                                           blend, n // 2)
        return [psi[-1] + math.pi, r[-1]]

    x, _, ier, _ = fsolve(miss, [1.0 / r2, ells[2]], full_output=True)
    if ier != 1 or x[1] <= 0:
        raise ValueError("stomatocyte curve does not close")
    return _curvature_chain([-1.0, -1.0 / rim, x[0]], [*ells[:2], x[1]], blend, n)


def stomatocyte_guess(
    v: float, neck: float = 0.07, rim: float = 0.15, blend: float = 0.07, n: int = 3001
) -> Meridian:
    """A stomatocyte-like meridian of area 4 pi and reduced volume v.

    An outer sphere whose meridian, near the bottom, turns over a rim of radius ``rim``
    back up into the interior through a neck (radius ~``neck``) and ends on an inner,
    inverted bud at its pole (psi from 0 down past -3 pi/2 and back up to -pi). Lengths
    are in units of the outer radius before the curve is scaled to area 4 pi; the bud's
    radius is found so that the reduced volume is v. The curvature is smooth (steps of
    width ``blend``), so H is continuous and L = k r H' finite; it is not an
    equilibrium.
    """

    def curve(r2):
        s, kap, psi, r, z = _three_arcs(r2, rim, neck, blend, n)
        area = trapezoid(2.0 * math.pi * r, s)
        vol = trapezoid(-math.pi * r * r * np.sin(psi), s)
        return (s, kap, psi, r, z), area, vol

    def miss(r2):
        _, area, vol = curve(r2)
        return vol / (FOUR_PI / 3.0 * (area / FOUR_PI) ** 1.5) - v

    lo, hi = 0.25, 0.7  # bud radius / outer radius; above 0.7 the bud meets the shell
    try:
        r2 = brentq(miss, lo, hi, xtol=1e-5)
    except ValueError as exc:
        raise ValueError(f"no stomatocyte guess of reduced volume {v}") from exc
    (s, kap, psi, r, z), area, _ = curve(r2)
    c = math.sqrt(FOUR_PI / area)
    s, r, z, kap = s * c, r * c, z * c, kap / c
    pole = r < 1e-3 * r.max()
    kp = np.where(pole, kap, np.sin(psi) / np.where(pole, 1.0, r))
    y = np.zeros((NV, len(s)))
    y[R], y[Z], y[PSI] = r, z, psi
    y[H] = -0.5 * (kap + kp)
    y[L] = r * np.gradient(y[H], s)
    return Meridian(s, y).with_quadratures()


def solve_chain_closed(
    mat: Material,
    v: float | None,
    pressure: float | None,
    t: np.ndarray,
    Y: np.ndarray,
    P: np.ndarray,
    tol: float,
    max_nodes: int = 20000,
) -> ChainResult:
    chain = _closed_chain(mat, pressure)
    vt = None if v is None else FOUR_PI / 3.0 * v

    def bc(ya, yb, P):
        rt, rb, bot = pole_residuals(chain, 0, 0, ya, yb, P, P[1], P[2])
        extra = [yb[A] + bot[A] - FOUR_PI]
        if vt is not None:
            extra.append(yb[V] + bot[V] - vt)
        return np.concatenate([rt, rb, extra])

    return solve_chain(chain, bc, t, Y, P, tol=tol, max_nodes=max_nodes)


def initial_closed(merid: Meridian, mat: Material, pressure: float | None, lam=0.0, p=0.0):
    S = merid.s[-1]
    t, Y = chain_guess(merid, [DELTA, S - DELTA])
    Y[LAM] = lam
    P = [S - 2 * DELTA, merid.y[H, 0], merid.y[H, -1]] + (
        [] if pressure is not None else [p]
    )
    return t, Y, np.array(P)


def closed_solution(res: ChainResult, branch: str) -> SharpSolution:
    """Assemble the meridian (with the pole caps) and the figures of a closed solve."""
    chain, P = res.chain, res.P
    mat = chain.segments[0].material
    p = chain.p(P)
    y0, y1 = res.start(0), res.end(0)
    s_end = chain.starts(P)[0] + chain.length(0, P)
    S = s_end + DELTA

    def top(u):
        return regular_pole(P[1], y0[LAM], p, mat, u) if u > 0 else _pole_point(P[1], y0, 1)

    def bot(u):
        return (
            regular_pole(P[2], y1[LAM], p, mat, u, S, -1)
            if u > 0
            else _pole_point(P[2], y1, -1)
        )

    s_mid, y_mid = sample(res, 0)
    pieces = [
        (*cap(top, 0.0, DELTA, 1, y0[Z]), 1),
        (s_mid, y_mid, 1),
        (*cap(bot, S, DELTA, -1, y1[Z]), 1),
    ]
    arrays = meridian_arrays(pieces)
    bcap = regular_pole(P[2], y1[LAM], p, mat, DELTA, S, -1)
    area = float(y1[A] + bcap[A])
    vol = float(y1[V] + bcap[V])
    bending = float(y1[E] + bcap[E])
    gauss = FOUR_PI * mat.kG
    lam = float(np.mean(y_mid[LAM]))
    return SharpSolution(
        **arrays,
        energy=bending + gauss,
        parts={"bending": bending, "gaussian": gauss, "line": 0.0},
        tension=lam,
        pressure=float(p),
        area=area,
        volume=vol,
        reduced_volume=reduced_volume(area, vol),
        boundary_radius=None,
        neck_radius=neck_radius(arrays["r"], arrays["psi"]),
        residual=res.residual,
        case="closed",
        params={"branch": branch, "spontaneous_curvature": mat.C.value(0.0).item()},
        nodes=res.nodes,
        raw=res,
    )


# ------------------------------------------------------------------- stomatocytes

NECK_PSI = -1.5 * math.pi  # tangent angle at the waist of a stomatocyte's neck
STOMATOCYTE_GUESSES = ((0.07, 0.15, 0.07), (0.06, 0.13, 0.06), (0.07, 0.17, 0.08))
STOMATOCYTE_ANCHOR = 0.59
STOMATOCYTE_LOW = 0.40
LOOSE_TOL = 1e-3


def stomatocyte_max_nodes(tol: float) -> int:
    """Mesh cap of the stomatocyte solves: about 2.5 times what a converged one needs
    (1100-1700 nodes at tol 1e-7, growing like tol^(-1/3): ~3000 at 1e-8), so that a
    failing step (past the fold of the branch) gives up after ~1 s."""
    return int(3500 * max(1.0, (1e-7 / tol) ** (1.0 / 3.0)))


def _neck_chain(mat: Material) -> Chain:
    seg = Segment(mat, 1)
    return Chain([seg, seg], ["len0", "len1", "h0", "h1", "p"], s_begin=DELTA)


def solve_neck_pinned(
    mat: Material, v: float, t: np.ndarray, Y: np.ndarray, P: np.ndarray, tol: float,
    max_nodes: int = 1000,
) -> ChainResult:
    """The closed BVP on two segments, top pole -> neck waist -> inner pole.

    The segment boundary is pinned where psi = -3 pi/2 (the waist), all nine states are
    continuous there; the extra condition fixes the split, the extra length parameter
    balances it. The problem is the one of :func:`solve_chain_closed`; the pinned neck
    only keeps Newton's iterates from sliding the neck along the meridian, which is
    what makes the single-segment solve from a rough stomatocyte guess erratic.
    """
    chain = _neck_chain(mat)
    vt = FOUR_PI / 3.0 * v

    def bc(ya, yb, P):
        rt, rb, bot = pole_residuals(chain, 0, 1, ya[:NV], yb[NV:], P, P[2], P[3])
        extra = [ya[NV + PSI] - NECK_PSI, yb[NV + A] + bot[A] - FOUR_PI,
                 yb[NV + V] + bot[V] - vt]
        return np.concatenate([rt, rb, yb[:NV] - ya[NV:], extra])

    return solve_chain(chain, bc, t, Y, P, tol=tol, max_nodes=max_nodes)


def _neck_initial(merid: Meridian, m: int = 60):
    S = merid.s[-1]
    psi = merid.y[PSI]
    i = int(np.nonzero((psi[:-1] > NECK_PSI) & (psi[1:] <= NECK_PSI))[0][0])
    w = (psi[i] - NECK_PSI) / (psi[i] - psi[i + 1])
    s_neck = merid.s[i] + w * (merid.s[i + 1] - merid.s[i])
    t, Y = chain_guess(merid, [DELTA, s_neck, S - DELTA], m)
    P = np.array([s_neck - DELTA, S - DELTA - s_neck, merid.y[H, 0], merid.y[H, -1], 0.0])
    return t, Y, P


def _merge_neck(res: ChainResult):
    """(t, Y, P) of the one-segment closed chain from a neck-pinned solution."""
    l0, l1 = res.P[0], res.P[1]
    t = res.t
    ta, tb = t * l0 / (l0 + l1), (l0 + t * l1) / (l0 + l1)
    Y = np.concatenate([res.Y[:NV], res.Y[NV:, 1:]], axis=1)
    return np.concatenate([ta, tb[1:]]), Y, np.array([l0 + l1, *res.P[2:5]])


def stomatocyte_start(v: float, mat: Material, tol: float) -> ChainResult | None:
    """Stomatocyte at reduced volume v from the guesses of :func:`stomatocyte_guess`.

    Each guess is solved first neck-pinned at the loose tolerance 1e-3, then as the
    ordinary one-segment chain at ``tol``. Returns the first converged (and embedded)
    result, else the last failed one; None if no guess has this v (v < ~0.39).
    """
    res = None
    for neck, rim, blend in STOMATOCYTE_GUESSES:
        try:
            merid = stomatocyte_guess(v, neck, rim, blend)
        except ValueError:
            continue
        coarse = solve_neck_pinned(mat, v, *_neck_initial(merid), LOOSE_TOL)
        res = coarse
        if coarse.success:
            res = solve_chain_closed(
                mat, v, None, *_merge_neck(coarse), tol, stomatocyte_max_nodes(tol)
            )
            if res.success and _stomatocyte_ok(res):
                return res
    return res


def _stomatocyte_ok(res: ChainResult) -> bool:
    """Converged onto an embedded stomatocyte: the meridian turns up into the interior
    (psi below -3 pi/2), stays off the axis between the poles and does not cross
    itself."""
    _, y = sample(res, 0)
    if y[PSI].min() > NECK_PSI or y[R].min() <= 0.0:
        return False
    return not self_intersects(y[R], y[Z])


def self_intersects(r: np.ndarray, z: np.ndarray, n: int = 500) -> bool:
    """Whether the polyline (r, z), resampled to ~n vertices, crosses itself (pairs of
    non-adjacent segments with a proper crossing)."""
    step = max(1, len(r) // n)
    p = np.stack([np.append(r[::step], r[-1]), np.append(z[::step], z[-1])], axis=1)
    a, d = p[:-1], np.diff(p, axis=0)

    def cross(u, w):
        return u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]

    rel = a[None, :, :] - a[:, None, :]  # a_j - a_i
    den = cross(d[:, None, :], d[None, :, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        ti = cross(rel, d[None, :, :]) / den
        tj = cross(rel, d[:, None, :]) / den
    hit = (ti > 0) & (ti < 1) & (tj > 0) & (tj < 1)
    idx = np.arange(len(a))
    hit &= np.abs(idx[:, None] - idx[None, :]) > 1
    return bool(hit.any())


def stomatocyte_path(v, mat: Material, pressure, tol) -> ChainResult:
    """Reach the stomatocyte at reduced volume v (or pressure p).

    Directly from the stomatocyte guesses at v (with C = 0 first when C != 0 fails,
    then continuation in C); failing that (or for v < 0.4, where the guesses do not
    reach), from the guesses at v = 0.59 (0.4) and continuation in v. At given
    pressure: from v = 0.59, continuation in p (p falls monotonically along the branch
    and through its fold, so a p below the fold's, ~-1.4 at C = 0, lands on the upper,
    unstable part).
    """
    cap = stomatocyte_max_nodes(tol)

    def v_step(val, prev):
        return solve_chain_closed(mat, val, None, *prev.guess(), tol, cap)

    def start(v0):
        res = stomatocyte_start(v0, mat, tol)
        c_target = float(mat.C.value(0.0))
        if res is None or res.success or c_target == 0.0:
            return res
        mat0 = Material.of(mat.k, 0.0, mat.kG)
        res = stomatocyte_start(v0, mat0, tol)
        if res is None or not res.success:
            return res

        def c_step(val, prev):
            m = Material.of(mat.k, val, mat.kG)
            return solve_chain_closed(m, v0, None, *prev.guess(), tol, cap)

        res = follow(c_step, res, 0.0, [c_target], "C")[-1][1]
        if not _stomatocyte_ok(res):
            raise _not_embedded(f"v = {v0}, C = {c_target}")
        return res

    v_first = STOMATOCYTE_ANCHOR if v is None else v
    res = start(v_first)
    continued = False  # stomatocyte_start checked its result; continuations are checked here
    if (res is None or not res.success) and v is not None and v != STOMATOCYTE_ANCHOR:
        continued = True
        # below ~0.39 the guesses have no such v: start at the lowest v where they do
        anchor = STOMATOCYTE_LOW if v < STOMATOCYTE_LOW else STOMATOCYTE_ANCHOR
        res0 = start(anchor)
        if res0 is None or not res0.success:
            raise RunFailed(f"sharp solver did not converge (stomatocyte) at v = {anchor}")
        n = max(2, int(np.ceil(abs(v - anchor) / 0.02)) + 1)
        values = np.linspace(anchor, v, n)[1:]
        res = follow(v_step, res0, anchor, values, "v")[-1][1]
    if res is None:
        raise RunFailed(f"sharp solver: no stomatocyte start at v = {v_first}")
    if not res.success:
        raise _fail("stomatocyte", res, f"v = {v_first}")
    if pressure is not None:
        continued = True
        p0 = res.param("p")

        def p_step(val, prev):
            t, Y, P = prev.guess()
            if prev.chain.has("p"):
                P = P[:3]
            return solve_chain_closed(mat, None, val, t, Y, P, tol, cap)

        n = max(2, int(np.ceil(abs(pressure - p0) / 0.1)) + 1)
        values = np.linspace(p0, pressure, n)[1:]
        res = follow(p_step, res, p0, values, "p")[-1][1]
    if continued and not _stomatocyte_ok(res):
        raise _not_embedded(f"v = {v}" if pressure is None else f"p = {pressure}")
    return res


def _not_embedded(where: str) -> RunFailed:
    return RunFailed(
        f"sharp solver: the stomatocyte solve at {where} converged onto a shape that is "
        "not an embedded stomatocyte (self-intersecting, or without an inner bud)"
    )


def _pole_point(h0: float, y: np.ndarray, direction: int) -> np.ndarray:
    out = np.zeros(NV)
    out[H], out[LAM] = h0, y[LAM]
    out[PSI] = 0.0 if direction > 0 else -math.pi
    return out


def _fail(what: str, res: ChainResult, param: str) -> RunFailed:
    return RunFailed(
        f"sharp solver did not converge ({what}): residual {res.residual:.2e} at {param} "
        f"({res.message})"
    )


def solve_closed(
    reduced_volume: float | None = None,
    branch: str = "prolate",
    spontaneous_curvature: float = 0.0,
    *,
    bending_modulus: float = 1.0,
    gaussian_modulus: float = 0.0,
    pressure: float | None = None,
    guess: SharpSolution | None = None,
    tol: float = TOL,
) -> SharpSolution:
    """Closed vesicle of area 4 pi and reduced volume v (or at given pressure p).

    ``branch`` picks the initial guess: 'prolate' or 'oblate' spheroid, or
    'stomatocyte' (an outer sphere with an inverted inner bud). Without a ``guess``,
    prolate and oblate shapes are reached by continuation in v from a start where the
    spheroid guess converges; stomatocytes are solved directly at v (for v in ~[0.39,
    0.66] at C = 0, else by continuation from v = 0.4 or 0.59; at given pressure by
    continuation in p), see :func:`stomatocyte_path`. A stomatocyte must come out
    embedded (no self-crossing of the meridian) with its inner bud. Raises
    :class:`RunFailed` if the BVP does not converge.
    """
    if branch not in ("prolate", "oblate", "stomatocyte"):
        raise ValueError(f"unknown branch {branch!r}")
    if (reduced_volume is None) == (pressure is None):
        raise ValueError("give exactly one of reduced_volume and pressure")
    mat = Material.of(bending_modulus, spontaneous_curvature, gaussian_modulus)
    if guess is not None and guess.raw is not None:
        res = guess.raw
        t, Y, P = res.guess()
        if pressure is None and not res.chain.has("p"):
            P = np.append(P, guess.pressure)
        elif pressure is not None and res.chain.has("p"):
            P = P[:3]
        res = solve_chain_closed(mat, reduced_volume, pressure, t, Y, P, tol)
        if not res.success:
            raise _fail(branch, res, f"v = {reduced_volume}")
        if branch == "stomatocyte" and not _stomatocyte_ok(res):
            raise RunFailed(
                f"sharp solver: the stomatocyte at v = {reduced_volume} left the branch "
                "(self-intersecting, or without an inner bud)"
            )
        return closed_solution(res, branch)
    if branch == "stomatocyte":
        return closed_solution(stomatocyte_path(reduced_volume, mat, pressure, tol), branch)
    return closed_path(reduced_volume, branch, mat, pressure, tol)


DIRECT_LOW = 0.7  # C = 0: lowest v where the spheroid lands on the prolate/oblate branch


def closed_path(v, branch, mat, pressure, tol):
    """Reach a closed vesicle of reduced volume v (or pressure p) on ``branch``.

    prolate/oblate: the spheroid of the target v is tried first, for v in [0.7, 1] at
    C = 0 (there it converges onto the branch: energies equal those of the continuation
    from 0.95 to 1e-9, docs/sharp.md), within 0.1 of 0.95 otherwise; failing that, by
    continuation in v from the spheroid at 0.7 (C = 0, v below) or 0.95. Nonzero C is
    reached by continuation in C when the start fails. (The stomatocyte branch has its
    own start, :func:`stomatocyte_path`.)
    """

    def attempt(v_start, material):
        merid = spheroid_guess(v_start if v_start is not None else 1.0, branch)
        t, Y, P = initial_closed(merid, material, pressure, lam=0.5 * (pressure or 0.0))
        return solve_chain_closed(material, v_start, pressure, t, Y, P, tol)

    def v_step(val, prev):
        return solve_chain_closed(mat, val, pressure, *prev.guess(), tol)

    if pressure is not None:
        res = attempt(None, mat)
        if not res.success:
            raise _fail(branch, res, f"p = {pressure}")
        return closed_solution(res, branch)

    c_target = float(mat.C.value(0.0))
    low = DIRECT_LOW if c_target == 0.0 else 0.85
    if low <= v <= 1.0:
        res = attempt(v, mat)
        if res.success:
            return closed_solution(res, branch)
    v_start = low if v < low and c_target == 0.0 else 0.95
    res0 = attempt(v_start, mat)
    if not res0.success and c_target != 0.0:
        res0 = attempt(v_start, Material.of(mat.k, 0.0, mat.kG))

        def c_step(val, prev):
            m = Material.of(mat.k, val, mat.kG)
            return solve_chain_closed(m, v_start, None, *prev.guess(), tol)

        if res0.success:
            res0 = follow(c_step, res0, 0.0, [c_target], "C")[-1][1]
    if not res0.success:
        raise _fail(branch, res0, f"v = {v_start} (start)")
    n = max(2, int(np.ceil(abs(v - v_start) / 0.1)) + 1)
    path = follow(v_step, res0, v_start, grid(v_start, v, n)[1:], "v")
    return closed_solution(path[-1][1], branch)


# ------------------------------------------------------------------ branch crossings


@dataclass(frozen=True)
class Crossing:
    """Reduced volume where two branches have the same energy (E in units of 4 pi k)."""

    v: float
    energy: float
    branches: tuple[str, str]
    solves: int


def energy_crossing(
    branch_a: str,
    branch_b: str,
    bracket: tuple[float, float],
    *,
    xtol: float = 1e-6,
    tol: float = TOL,
    **kw,
) -> Crossing:
    """Root of E_a(v) - E_b(v) in ``bracket`` (brentq), each branch by :func:`solve_closed`.

    Every evaluation starts from the branch's solved point nearest in v (a solve from
    scratch only where that fails), so a root costs two starts and ~2 x 8 short solves.
    ``kw`` goes to :func:`solve_closed` (spontaneous_curvature, moduli).
    """
    solved: dict[str, list[SharpSolution]] = {branch_a: [], branch_b: []}
    count = [0]

    def energy(branch: str, v: float) -> float:
        count[0] += 1
        near = sorted(solved[branch], key=lambda s: abs(s.reduced_volume - v))
        sol = None
        if near:
            try:
                sol = solve_closed(v, branch, guess=near[0], tol=tol, **kw)
            except RunFailed:
                sol = None
        if sol is None:
            sol = solve_closed(v, branch, tol=tol, **kw)
        solved[branch].append(sol)
        return sol.energy

    def diff(v: float) -> float:
        return energy(branch_a, v) - energy(branch_b, v)

    v_c = brentq(diff, *bracket, xtol=xtol)
    e_c = energy(branch_a, v_c) / FOUR_PI
    return Crossing(float(v_c), float(e_c), (branch_a, branch_b), count[0])
