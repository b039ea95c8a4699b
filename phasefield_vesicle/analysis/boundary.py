r"""Phase boundaries on the sharp membrane and the one-sided limits of its geometry there.

A two-phase equilibrium is checked against the sharp-interface jump conditions
(docs/theory.md, "Jump conditions at a phase boundary"), which need the geometry of the
membrane on either side of a boundary *in the limit* of the boundary. On a phase-field
state the boundary is a diffuse layer of width ~ xi along the surface (and eps across
it), in which H and its derivative change fast; the sharp limit of each side is the
extrapolation to the boundary of the smooth *outer* profile. This module

* builds the meridian of the phi = 0 surface with the fields the conditions need,
  in the sharp solver's orientation (:class:`MeridianData`): arclength s from the top
  pole, tangent angle psi with r' = cos psi, z' = sin psi (docs/sharp.md; the
  ``analysis/surface.py`` angle is psi + pi), H, the normal curvatures
  kappa_nu (along the meridian) and kappa_tau (along the parallel, = -sin(psi)/r), K and
  the composition u;
* locates the phase boundaries, u = 0 on the surface (:func:`locate_boundaries`);
* fits each quantity on each side by a least-squares polynomial in the distance x
  from the boundary, using only points outside a band |x| > ``band`` (a few interface
  widths), and extrapolates value and slope to x = 0 (:func:`fit_one_sided`), with an
  error estimate from the fit itself; the meridian is continued through its poles by its
  mirror image, and each side ends a band before the next boundary;
* does the same in 3D along the normal sections of the surface through stations of the
  boundary curve (:func:`boundary_points_3d`, :func:`normal_sections`,
  :func:`section_limits`), and measures the curve's geodesic curvature from the fields
  (:func:`geodesic_curvature`); :func:`revolve` makes 3D fields of cylindrical ones.

Orientation: x and the conormal nu point from phase A (u > 0) into phase B; every
one-sided slope is d/dx = d/dnu. kappa_nu, kappa_tau, H, K do not depend on it.

Fit error. For every window (SPANS) and degree (DEGREES) with enough points, the
extrapolated value p(0) is compared with (i) the degree d + 1 fit on the same window,
(ii) the degree-d fit on a window shortened by a third and (iii) the same extrapolation
repeated from a window one band further out and checked against the data at x = band
(the backtest); the largest difference plus the statistical standard error of p(0) is the
candidate's error. Of the CONSENSUS best candidates the one nearest their median is kept,
its error raised to SPREAD_FACTOR times their robust spread. On the sharp solver's
meridians the estimate bounds the true extrapolation error in 92 % of the cases and to
within a factor 2.8 in all (``tests/analysis/test_jumps.py``, docs/theory.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the measured quantities fitted on each side (kappa_nu = 2H - kappa_tau and
#: K = kappa_nu kappa_tau - twist^2 follow pointwise and are derived from the fits)
QUANTITIES = ("r", "z", "psi", "H", "kappa_tau")


# =============================================================================== fits
@dataclass(frozen=True)
class OneSidedFit:
    """Value and slope d/dx at x = 0 of a one-sided fit, with their error estimates."""

    value: float
    slope: float
    error: float
    slope_error: float
    points: int
    window: tuple[float, float]  # |x| range used
    backtested: bool = False  # the error includes the backtest of the extrapolation
    degree: int = 0


def _chebyshev(t: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """T_j(t) and T_j'(t), j = 0..degree (columns), by the three-term recurrences."""
    t = np.asarray(t, float)
    v = np.empty((t.size, degree + 1))
    dv = np.empty_like(v)
    v[:, 0], dv[:, 0] = 1.0, 0.0
    if degree:
        v[:, 1], dv[:, 1] = t, 1.0
    for j in range(2, degree + 1):
        v[:, j] = 2 * t * v[:, j - 1] - v[:, j - 2]
        dv[:, j] = 2 * v[:, j - 1] + 2 * t * dv[:, j - 1] - dv[:, j - 2]
    return v, dv


def _polyfit(t: np.ndarray, y: np.ndarray, degree: int):
    """Least squares in the Chebyshev basis of t in [-1, 1] (by QR); coefficients and
    their covariance (from the residual variance)."""
    v, _ = _chebyshev(t, degree)
    q, r = np.linalg.qr(v)
    coef = np.linalg.solve(r, q.T @ y)
    dof = len(t) - degree - 1
    ssr = float(np.sum((v @ coef - y) ** 2))
    s2 = ssr / dof if dof > 0 else 0.0
    rinv = np.linalg.inv(r)
    return coef, s2 * (rinv @ rinv.T)


#: window lengths (R0) and polynomial degrees tried by the one-sided fits
SPANS = (0.15, 0.25, 0.4, 0.6, 0.9, 1.3, 2.0)
DEGREES = (2, 3, 4, 5, 6, 7, 8, 10)
#: the chosen fit's error is at least its distance to the next SPREAD - 1 candidates
SPREAD = 3
#: the value is that of the candidate nearest the median of the best CONSENSUS
#: candidates, its error at least SPREAD_FACTOR times their (robust) spread
CONSENSUS = 5
SPREAD_FACTOR = 2.0
#: estimate the extrapolation error by repeating it from a window one band further out
BACKTEST = True


def _window(d: np.ndarray, y: np.ndarray, lo: float, span: float, degree: int):
    """Least-squares polynomial of y on lo <= d <= lo + span (Chebyshev, the window
    mapped to [-1, 1]): (coefficients, covariance, lo, span), or None if the window
    holds fewer than 3 (degree + 1) points or the data end before it does."""
    sel = (d >= lo) & (d <= lo + span) & np.isfinite(y)
    if sel.sum() < 3 * (degree + 1) or d[sel].max() < lo + 0.9 * span:
        return None
    coef, cov = _polyfit(2.0 * (d[sel] - lo) / span - 1.0, y[sel], degree)
    return coef, cov, lo, span


def _at(fit, d: float) -> tuple[float, float, float, float]:
    """Value and d/dd of a window fit at d, with their statistical standard errors."""
    coef, cov, lo, span = fit
    basis, dbasis = _chebyshev(np.array([2.0 * (d - lo) / span - 1.0]), len(coef) - 1)
    basis, dbasis = basis[0], dbasis[0] * (2.0 / span)
    v, sl = float(basis @ coef), float(dbasis @ coef)
    ev = math.sqrt(max(float(basis @ cov @ basis), 0.0))
    es = math.sqrt(max(float(dbasis @ cov @ dbasis), 0.0))
    return v, sl, ev, es


def _single_fit(d: np.ndarray, y: np.ndarray, side: int, band: float, span: float,
                degree: int, backtest: bool = True) -> OneSidedFit | None:  # fmt: skip
    """One window and degree (module docstring); None if the window is not usable."""
    main = _window(d, y, band, span, degree)
    if main is None:
        return None
    v0, s0, ev, es = _at(main, 0.0)
    dv = ds = 0.0
    for other in (_window(d, y, band, span, degree + 1),
                  _window(d, y, band, 2.0 * span / 3.0, degree)):  # fmt: skip
        if other is None:  # no comparison, no error estimate: not a candidate
            return None
        v1, s1, _, _ = _at(other, 0.0)
        dv, ds = max(dv, abs(v1 - v0)), max(ds, abs(s1 - s0))
    if band > 0 and BACKTEST and backtest:
        # the same extrapolation (distance band, same span and degree) from a window
        # one band further out, checked against the data at d = band
        far = _window(d, y, 2.0 * band, span, degree)
        near = _window(d, y, band, max(0.5 * band, 0.1), min(degree, 4))
        if far is None or near is None:
            return None
        pv, ps, _, _ = _at(far, band)
        rv, rs, _, _ = _at(near, band)
        dv, ds = max(dv, abs(pv - rv)), max(ds, abs(ps - rs))
    n = int(np.sum((d >= band) & (d <= band + span)))
    return OneSidedFit(v0, side * s0, dv + ev, ds + es, n, (band, band + span),
                       bool(band > 0 and BACKTEST and backtest), degree)  # fmt: skip




def fit_one_sided(
    x: np.ndarray,
    y: np.ndarray,
    side: int,
    band: float,
    span: float | tuple[float, ...] = SPANS,
    degree: int | tuple[int, ...] = DEGREES,
    target: str = "value",
) -> OneSidedFit:
    """Fit y(x) on one side of x = 0 and extrapolate value and slope dy/dx to x = 0.

    ``side`` -1 uses the points with -band - span <= x <= -band (phase A), +1 those with
    band <= x <= band + span (phase B). With several spans or degrees every combination
    is fitted and scored by its estimated error of the ``target`` ("value" or "slope");
    of the CONSENSUS best, the one nearest their median is kept, its error at least
    SPREAD_FACTOR times their robust spread, so that neither one lucky candidate nor the
    choice itself is trusted more than the data allow (module docstring). A side too
    short for the backtest window is fitted without it. Raises ValueError if no window
    holds enough points.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    d = side * x
    spans = (span,) if np.ndim(span) == 0 else tuple(span)
    degrees = (degree,) if np.ndim(degree) == 0 else tuple(degree)
    fits = [f for sp in spans for dg in degrees
            if (f := _single_fit(d, y, side, band, float(sp), int(dg))) is not None]  # fmt: skip
    if not fits and band > 0:  # a side too short for the backtest window: go without it
        fits = [f for sp in spans for dg in degrees
                if (f := _single_fit(d, y, side, band, float(sp), int(dg), False))
                is not None]  # fmt: skip
    if not fits:
        raise ValueError(
            f"one-sided fit: too few points beyond the band {band:.3g} on side {side:+d} "
            f"(windows {spans})"
        )
    score = [f.slope_error if target == "slope" else f.error for f in fits]
    order = np.argsort(score)
    if CONSENSUS > 1 and len(fits) >= 3:
        # the candidate nearest the median of the best CONSENSUS: one lucky outlier among
        # the best-scored fits neither sets the value nor hides its spread
        top = [fits[i] for i in order[:CONSENSUS]]
        key = (lambda f: f.slope) if target == "slope" else (lambda f: f.value)
        med = float(np.median([key(f) for f in top]))
        best = min(top, key=lambda f: abs(key(f) - med))
        mad_v = 1.4826 * float(np.median([abs(f.value - np.median([g.value for g in top]))
                                          for f in top]))  # fmt: skip
        mad_s = 1.4826 * float(np.median([abs(f.slope - np.median([g.slope for g in top]))
                                          for f in top]))  # fmt: skip
        return OneSidedFit(
            best.value, best.slope, max(best.error, SPREAD_FACTOR * mad_v),
            max(best.slope_error, SPREAD_FACTOR * mad_s),
            best.points, best.window, best.backtested, best.degree,
        )  # fmt: skip
    best = fits[order[0]]
    rivals = [fits[i] for i in order[1:SPREAD]]
    if rivals:
        best = OneSidedFit(
            best.value, best.slope,
            max(best.error, *(abs(best.value - f.value) for f in rivals)),
            max(best.slope_error, *(abs(best.slope - f.slope) for f in rivals)),
            best.points, best.window, best.backtested, best.degree,
        )  # fmt: skip
    return best


# ====================================================================== one-sided data
@dataclass
class Side:
    """One-sided limits at a boundary point: ``values[q]`` and ``errors[q]`` for q in
    r z psi H kappa_nu kappa_tau twist K, and ``dH`` = dH/dnu (nu from A to B)."""

    values: dict[str, float]
    errors: dict[str, float] = field(default_factory=dict)
    fits: dict[str, OneSidedFit] = field(default_factory=dict)

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    def error(self, key: str) -> float:
        return self.errors.get(key, 0.0)


@dataclass
class MeridianData:
    """The fields along a meridian, in the sharp solver's orientation (module docstring).

    ``phase`` (0 = A, 1 = B) is set for sharp meridians, whose boundary point is stored
    twice; ``u`` for phase-field meridians.
    """

    s: np.ndarray
    r: np.ndarray
    z: np.ndarray
    psi: np.ndarray
    H: np.ndarray
    kappa_nu: np.ndarray
    kappa_tau: np.ndarray
    K: np.ndarray
    u: np.ndarray | None = None
    phase: np.ndarray | None = None
    L: np.ndarray | None = None
    lam: np.ndarray | None = None
    neck_radius: float | None = None  # the narrowest interior waist, if any

    def field(self, name: str) -> np.ndarray:
        return getattr(self, name)


def sharp_meridian(s, r, z, psi, H, L=None, lam=None, phase=None) -> MeridianData:
    """MeridianData of a sharp-solver meridian (docs/sharp.md conventions):
    kappa_nu = -psi' = 2H + sin(psi)/r, kappa_tau = -sin(psi)/r, K = kappa_nu kappa_tau."""
    s, r, z, psi, H = (np.asarray(a, float) for a in (s, r, z, psi, H))
    with np.errstate(divide="ignore", invalid="ignore"):
        kt = -np.sin(psi) / r
    kn = 2.0 * H - kt
    return MeridianData(s, r, z, psi, H, kn, kt, kn * kt,
                        phase=None if phase is None else np.asarray(phase),
                        L=None if L is None else np.asarray(L, float),
                        lam=None if lam is None else np.asarray(lam, float))  # fmt: skip


def phase_field_meridian(grid, phi: np.ndarray, u: np.ndarray | None = None) -> MeridianData:
    """MeridianData of the phi = 0 surface on the cylindrical grid (main meridian of
    ``measure_axisymmetric``), with u sampled on it (cubic spline)."""
    from .interpolate import sample_on_surface
    from .surface import measure_axisymmetric

    m = measure_axisymmetric(grid, phi)
    us = None
    if u is not None:
        us = sample_on_surface(grid, u, np.stack([m.r, m.z], axis=1))
    # analysis/surface.py's angle is that of arclength from the bottom pole: psi + pi
    psi = np.asarray(m.psi) - np.pi
    return MeridianData(np.asarray(m.s), np.asarray(m.r), np.asarray(m.z), psi,
                        np.asarray(m.H), np.asarray(m.kappa_meridian),
                        np.asarray(m.kappa_parallel), np.asarray(m.K), u=us,
                        neck_radius=m.neck_radius)  # fmt: skip


@dataclass(frozen=True)
class BoundaryLocation:
    """A phase boundary on a meridian: arclength s_b and ``orientation`` +1 if phase A
    lies at s < s_b (x = orientation (s - s_b) then points from A into B)."""

    s: float
    orientation: int
    index: int  # last node before the boundary


def locate_boundaries(m: MeridianData) -> list[BoundaryLocation]:
    """Phase boundaries along a meridian: sign changes of u (linear interpolation between
    nodes; u is near its inflection there), or the duplicated node of a sharp meridian."""
    out = []
    if m.phase is not None:
        ph = np.asarray(m.phase)
        for i in np.nonzero(np.diff(ph) != 0)[0]:
            orient = 1 if ph[i] == 0 else -1
            out.append(BoundaryLocation(float(m.s[i]), orient, int(i)))
        return out
    if m.u is None:
        return out
    u = m.u
    for i in np.nonzero(np.sign(u[:-1]) * np.sign(u[1:]) < 0)[0]:
        w = u[i] / (u[i] - u[i + 1])
        sb = float(m.s[i] + w * (m.s[i + 1] - m.s[i]))
        out.append(BoundaryLocation(sb, 1 if u[i] > 0 else -1, int(i)))
    return out


def _oriented(name: str, values: np.ndarray, orientation: int) -> np.ndarray:
    """A meridian field seen with arclength from A to B: psi turns by pi when reversed."""
    if name == "psi" and orientation < 0:
        return values + np.pi
    return values


def _all_boundaries(m: MeridianData, loc: BoundaryLocation) -> list[float]:
    """Arclengths of every phase boundary of the meridian (a cut: only itself)."""
    found = [b.s for b in locate_boundaries(m)]
    return found if any(abs(b - loc.s) < 1e-9 for b in found) else [loc.s, *found]


#: parity of the meridian fields under the reflection through a pole (r -> -r)
_PARITY = {"r": -1.0, "z": 1.0, "H": 1.0, "kappa_nu": 1.0, "kappa_tau": 1.0, "K": 1.0,
           "L": 1.0, "lam": 1.0, "u": 1.0}  # fmt: skip


def _through_poles(m: MeridianData):
    """The meridian continued through its poles by its mirror image (r -> -r), on which
    every field is smooth (H, kappa_tau even; r, psi odd): one-sided windows may then
    reach across a pole. Returns the extended arclength and a field accessor."""
    s = np.asarray(m.s, float)
    r = np.asarray(m.r, float)
    tol = 1e-9 * max(float(np.max(np.abs(r))), 1.0)
    top, bottom = abs(r[0]) <= tol, abs(r[-1]) <= tol
    total = float(s[-1])

    def ext(name: str) -> np.ndarray:
        y = np.asarray(m.field(name), float)
        parts = []
        if top:  # s -> -s
            mirror = -y[:0:-1] if name == "psi" else _PARITY[name] * y[:0:-1]
            parts.append(mirror)
        parts.append(y)
        if bottom:  # s -> 2 S - s; the tangent angle psi -> -2 pi - psi
            mirror = (-2 * np.pi - y[-2::-1]) if name == "psi" else _PARITY[name] * y[-2::-1]
            parts.append(mirror)
        return np.concatenate(parts)

    sp = [-s[:0:-1]] if top else []
    sp.append(s)
    if bottom:
        sp.append(2 * total - s[-2::-1])

    def images(sb: float) -> list[float]:
        """A boundary at s_b and its mirror images on the extended meridian."""
        return [sb] + ([-sb] if top else []) + ([2 * total - sb] if bottom else [])

    return np.concatenate(sp), ext, images


def side_extents(m: MeridianData, loc: BoundaryLocation) -> tuple[float, float]:
    """Arclength from the boundary to the next boundary (or the mirror image of one
    through a pole) on side A and on side B: the room the one-sided fits have."""
    _, _, images = _through_poles(m)
    others = [loc.orientation * (b - loc.s) for sb in _all_boundaries(m, loc)
              for b in images(sb)]  # fmt: skip
    others = [o for o in others if abs(o) > 1e-12]
    return (-max([o for o in others if o < 0], default=-np.inf),
            min([o for o in others if o > 0], default=np.inf))


def one_sided_limits(
    m: MeridianData,
    loc: BoundaryLocation,
    band: float,
    spans=SPANS,
    degrees=DEGREES,
    k: tuple[float, float] | None = None,
    materials: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None,
) -> tuple[Side, Side]:
    """One-sided limits of r z psi H kappa_nu kappa_tau K and dH/dnu at a boundary, by
    fits outside |x| > band (phase-field meridians, or cuts of a sharp one), for sides
    A and B. dH/dnu is the slope of the H fit, or, where the meridian carries the shear
    resultant L (sharp solutions), L / (k r) from the fit of L (eq. 20; ``k`` per side).

    ``materials`` ((k, C, kG) of A, of B) with a phase-field meridian (``m.u`` set): H
    and dH/dnu of side n are fitted from the moment field with the diffuse interpolation
    of k, C, kG removed (:func:`moment_field`), which is smooth where H is not: the
    tail of C(u) beyond the band, ~ [C] (1 - h(u)), would otherwise enter the fits with
    a slope amplified by 2 sqrt2 / xi (docs/theory.md, "Certifying an equilibrium").
    """
    s_ext, raw_field, _ = _through_poles(m)
    x = loc.orientation * (s_ext - loc.s)
    # each side's data end a band before the next boundary (or mirror image of one)
    ext_a, ext_b = side_extents(m, loc)
    inside = (x > -ext_a + band) & (x < ext_b - band)

    def field(q):
        return np.where(inside, raw_field(q), np.nan)

    sides = []
    for n, side in enumerate((-1, 1)):
        vals, errs, fits = {}, {}, {}
        h_field = field("H")
        if materials is not None and m.u is not None:
            h_field = np.where(inside, moment_field(raw_field("H"), raw_field("kappa_tau"),
                                                    raw_field("u"), materials, n), np.nan)
        for q in QUANTITIES:
            y = h_field if q == "H" else _oriented(q, field(q), loc.orientation)
            f = fit_one_sided(x, y, side, band, spans, degrees)
            vals[q], errs[q], fits[q] = f.value, f.error, f
        vals["twist"], errs["twist"] = 0.0, 0.0
        if m.L is not None and k is not None:
            f = fit_one_sided(x, loc.orientation * field("L"), side, band, spans, degrees)
            fits["L"] = f
            vals["dH"] = f.value / (k[n] * vals["r"])
            errs["dH"] = abs(vals["dH"]) * (f.error / max(abs(f.value), 1e-300)
                                             + errs["r"] / vals["r"])  # fmt: skip
        else:
            f = fit_one_sided(x, h_field, side, band, spans, degrees, target="slope")
            fits["dH"] = f
            vals["dH"], errs["dH"] = f.slope, f.slope_error
        sides.append(Side(vals, errs, fits))
    return sides[0], sides[1]


#: starts of the continuation, in bands from the boundary; the local fits there span
#: +- LOCAL_WINDOW bands, or LOCAL_NODES meridian nodes where that is wider, at these
#: degrees, and stay 0.9 band from the boundary; fewer than MIN_STARTS usable starts
#: on a side: the polynomial fits (:func:`one_sided_limits`) instead
CONTINUATION_STARTS = (1.25, 1.5, 2.0, 2.5, 3.0)
LOCAL_WINDOW = 1.0 / 3.0
LOCAL_NODES = 20
LOCAL_DEGREES = (4, 5)
MIN_STARTS = 3


def continued_limits(
    m: MeridianData,
    loc: BoundaryLocation,
    band: float,
    materials: tuple[tuple[float, float, float], tuple[float, float, float]],
    tensions: tuple[float, float],
    pressure: float,
    starts: tuple[float, ...] = CONTINUATION_STARTS,
) -> tuple[Side, Side]:
    r"""One-sided limits at a boundary of a phase-field meridian by continuing each
    side's outer solution to the boundary with the sharp shape equations.

    Outside the layer the phase-field equilibrium is, to O(eps), a solution of the
    sharp equations of its side, r' = cos psi, z' = sin psi (eq. 16),
    psi' = -2H - sin(psi)/r (eq. 17), H' = L / (k r) (eq. 20) and L' of (eq. 19) with
    the pressure (eq. 14), with that phase's k, C (uniform: lambda' = 0, eq. 21) and
    tension lambda_n, and the pressure p of the state. From a start s_1 at
    ``starts`` x ``band`` from the boundary, r, z, psi, H (the moment field of side n,
    :func:`moment_field`) and L = k r dH/ds are read by a local least-squares
    polynomial (an interpolation, within the data) and the equations are integrated
    to the boundary. Extrapolating dH/dnu by a polynomial across the band is
    ill-conditioned where H bends within a few bands (a bud's neck); the equations
    carry every derivative through it instead.

    Value: the median over starts and LOCAL_DEGREES; error: the largest distance of a
    candidate from it. The spread measures what the continuation rests on: the
    inner layer's tail at the nearest start, and how far the outer solution departs
    from the sharp equations with the state's multipliers. Raises ValueError if a side
    has fewer than MIN_STARTS usable starts: the local window 0.9 band from the
    boundary and a band before the next one (or its mirror image through a pole),
    within the meridian, holding 3 (degree + 1) points, and no pole between start and
    boundary.
    """
    s = np.asarray(m.s, float)
    extents = side_extents(m, loc)
    half = max(LOCAL_WINDOW * band, 0.5 * LOCAL_NODES * float(np.median(np.diff(s))))
    sides = []
    for n, side in enumerate((-1, 1)):
        fields = (m.r, m.z, m.psi, moment_field(m.H, m.kappa_tau, m.u, materials, n))
        candidates, used = [], set()
        for mult in starts:
            s1 = loc.s + loc.orientation * side * mult * band
            room = mult * band - half >= 0.9 * band and mult * band + half <= extents[n] - band
            if not room or not s[0] <= s1 - half < s1 + half <= s[-1]:
                continue
            for degree in LOCAL_DEGREES:
                start = _start_state(s, fields, s1, half, degree)
                end = None if start is None else _continue_to(start, s1, loc, materials[n],
                                                              tensions[n], pressure)  # fmt: skip
                if end is not None:
                    candidates.append(end)
                    used.add(mult)
        if len(used) < MIN_STARTS:
            raise ValueError(f"continuation: {len(used)} usable starts on side {'AB'[n]} "
                             f"(at least {MIN_STARTS}: room, and {3 * (LOCAL_DEGREES[0] + 1)} "
                             "points in the local window)")  # fmt: skip
        vals, errs = {"twist": 0.0}, {"twist": 0.0}
        for q in candidates[0]:
            v = np.array([cand[q] for cand in candidates])
            vals[q] = float(np.median(v))
            errs[q] = float(np.max(np.abs(v - vals[q])))
        sides.append(Side(vals, errs))
    return sides[0], sides[1]


def _start_state(s: np.ndarray, fields, s1: float, half: float, degree: int):
    """(r, z, psi, H, dH/ds) at s1 from local least-squares polynomials of r, z, psi and
    the moment field over s1 +- half; None if a window holds too few points."""
    local = [_window(s - s1 + half, np.asarray(y, float), 0.0, 2 * half, degree)
             for y in fields]  # fmt: skip
    if any(f is None for f in local):
        return None
    (r, _, _, _), (z, _, _, _), (psi, _, _, _), (h, dh, _, _) = (_at(f, half) for f in local)
    return r, z, psi, h, dh


def _continue_to(start, s1: float, loc: BoundaryLocation, material, tension: float,
                 pressure: float) -> dict[str, float] | None:  # fmt: skip
    """The sharp equations of one phase integrated from s1 to the boundary: r z psi H
    kappa_tau and dH/dnu there (psi and dH/dnu seen from A to B), or None if the
    integration fails or crosses the axis."""
    from scipy.integrate import solve_ivp

    from ..sharp import equations as eq

    k, c, kg = material
    mat = eq.Material.of(k, c, kg)
    r, z, psi, h, dh = start
    y0 = np.zeros(eq.NV)
    y0[[eq.R, eq.Z, eq.PSI, eq.H, eq.L, eq.LAM]] = r, z, psi, h, k * r * dh, tension

    def rhs(t, y):
        return eq.rhs(np.array([t]), y[:, None], mat, pressure)[:, 0]

    sol = solve_ivp(rhs, (s1, loc.s), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    if not sol.success or np.any(sol.y[eq.R] <= 0):
        return None
    yb = sol.y[:, -1]
    return {"r": float(yb[eq.R]), "z": float(yb[eq.Z]),
            "psi": float(_oriented("psi", np.array(yb[eq.PSI]), loc.orientation)),
            "H": float(yb[eq.H]), "kappa_tau": -math.sin(yb[eq.PSI]) / yb[eq.R],
            "dH": loc.orientation * float(yb[eq.L]) / (k * yb[eq.R])}  # fmt: skip


def moment_field(H, kappa_tau, u, materials, side: int) -> np.ndarray:
    """H seen by side ``side`` (0 = A, 1 = B) with the diffuse interpolation removed:

    H_n(x) = C_n + [k(u) (H - C(u)) + (kG(u) - kG_n) kappa_tau] / k_n,

    k(u), C(u), kG(u) the phase field's interpolation (model/composition.py). It is
    (M(x) - kG_n kappa_tau) / k_n + C_n with M = k(u) (H - C(u)) + kG(u) kappa_tau the
    moment of eq. 53, continuous across a sharp boundary and smooth across a diffuse
    one; where u = +-1 (pure phase n) it is H itself, so a sharp meridian and the far
    field are unchanged, and its slope is the normal force F_n / k_n of eq. 53."""
    from ..model.composition import interpolate

    (ka, ca, ga), (kb, cb, gb) = materials
    k = interpolate((ka, kb), u)[0]
    c = interpolate((ca, cb), u)[0]
    g = interpolate((ga, gb), u)[0]
    kn, cn, gn = materials[side]
    return cn + (k * (H - c) + (g - gn) * kappa_tau) / kn


def sharp_limits(
    m: MeridianData, loc: BoundaryLocation, k: tuple[float, float]
) -> tuple[Side, Side]:
    """Exact one-sided values of a sharp meridian at its duplicated boundary node, with
    dH/dnu = L / (k r) (eq. 20, constant C per phase)."""
    i = loc.index
    idx = (i, i + 1) if loc.orientation > 0 else (i + 1, i)
    sides = []
    for j, kk in zip(idx, k, strict=True):
        vals = {q: float(_oriented(q, m.field(q)[j : j + 1], loc.orientation)[0])
                for q in QUANTITIES}  # fmt: skip
        vals["twist"] = 0.0
        vals["dH"] = loc.orientation * float(m.L[j]) / (kk * float(m.r[j]))
        sides.append(Side(vals))
    return sides[0], sides[1]


# ================================================================================= 3D
def shape_operator(interp, pts: np.ndarray):
    """Unit normal n = -grad phi/|grad phi| (outward) and the curvature tensor
    b = -P Hess(phi) P / |grad phi| (H = tr(b)/2 > 0 on a sphere) at points."""
    gx, gy, gz, hxx, hyy, hzz, hxy, hxz, hyz = interp._eval(pts, 1, 10)
    g = np.stack([gx, gy, gz], axis=1)
    gn = np.linalg.norm(g, axis=1)
    n = -g / gn[:, None]
    hs = np.stack([np.stack([hxx, hxy, hxz], 1), np.stack([hxy, hyy, hyz], 1),
                   np.stack([hxz, hyz, hzz], 1)], axis=1)  # fmt: skip
    p = np.eye(3)[None] - n[:, :, None] * n[:, None, :]
    b = -np.einsum("pij,pjk,pkl->pil", p, hs, p) / gn[:, None, None]
    return n, b


def _project_in_plane(interp, pts: np.ndarray, plane_normal: np.ndarray, iters: int = 20):
    """Move points onto phi = 0 by Newton steps along grad phi projected on the plane
    normal to ``plane_normal`` (one normal per point), staying in that plane."""
    p = pts.copy()
    tol = 1e-13 * interp.h
    for _ in range(iters):
        fg = interp._eval(p, 0, 4)
        f, g = fg[0], fg[1:].T
        g = g - np.einsum("ij,ij->i", g, plane_normal)[:, None] * plane_normal
        g2 = np.maximum(np.einsum("ij,ij->i", g, g), 1e-300)
        p -= (f / g2)[:, None] * g
        if np.max(np.abs(f) / np.sqrt(g2)) < tol:
            break
    return p


def boundary_points_3d(grid, phi: np.ndarray, u: np.ndarray, count: int = 24):
    """Points on the boundary curve (phi = 0 and u = 0) of a 3D state.

    The u = 0 line of the phi = 0 mesh is chained into closed polylines; the longest is
    resampled at ``count`` equal arclength stations, each moved onto phi = u = 0 by
    minimum-norm Newton steps; a periodic spline through them gives the unit tangent
    and the curve's curvature vector. Returns (points, tangents, curvature vectors,
    interpolants of phi and u, boundary length).
    """
    from scipy.interpolate import CubicSpline

    from .interpolate import PeriodicInterpolant, sample_on_surface
    from .surface import _mesh

    phi = np.asarray(phi, float)
    ip = PeriodicInterpolant(grid, phi)
    iu = PeriodicInterpolant(grid, np.asarray(u, float))
    verts, faces, _, _ = _mesh(grid, phi, ip)
    uv = sample_on_surface(grid, u, verts)
    loops = _zero_line_loops(verts, faces, uv)
    if not loops:
        raise ValueError("no phase boundary (u = 0) on the phi = 0 surface")
    loop = max(loops, key=lambda q: np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1)))
    seg = np.linalg.norm(np.diff(loop, axis=0), axis=1)
    sl = np.r_[0.0, np.cumsum(seg)]
    # a dense set of curve points (spacing ~ h / 2) for the spline, the stations among them
    dense = max(count * math.ceil(sl[-1] / (0.5 * ip.h) / count), 8 * count)
    tt = np.linspace(0.0, sl[-1], dense + 1)[:-1]
    pts = np.stack([np.interp(tt, sl, loop[:, d]) for d in range(3)], axis=1)
    pts = _project_two(ip, iu, pts)
    ext = np.vstack([pts, pts[:1]])
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ext, axis=0), axis=1))]
    spl = CubicSpline(t, ext, bc_type="periodic")
    every = dense // count
    ts = t[:-1][::every][:count]
    d1, d2 = spl(ts, 1), spl(ts, 2)
    speed = np.linalg.norm(d1, axis=1)
    tang = d1 / speed[:, None]
    # curvature vector d(tau)/dl = (d2 - (d2.tau) tau) / speed^2
    curv = (d2 - np.einsum("ij,ij->i", d2, tang)[:, None] * tang) / speed[:, None] ** 2
    return pts[::every][:count], tang, curv, ip, iu, float(t[-1])


def _project_two(ip, iu, pts: np.ndarray, iters: int = 25) -> np.ndarray:
    """Minimum-norm Newton steps onto phi = 0 and u = 0 together."""
    p = pts.copy()
    for _ in range(iters):
        fp = ip._eval(p, 0, 4)
        fu = iu._eval(p, 0, 4)
        f = np.stack([fp[0], fu[0]], axis=1)  # (n, 2)
        j = np.stack([fp[1:].T, fu[1:].T], axis=1)  # (n, 2, 3)
        jj = np.einsum("nij,nkj->nik", j, j)
        step = np.einsum("nji,nj->ni", j, np.linalg.solve(jj, f[..., None])[..., 0])
        p -= step
        if np.max(np.linalg.norm(step, axis=1)) < 1e-12 * ip.h:
            break
    return p


def _zero_line_loops(verts, faces, values) -> list[np.ndarray]:
    """Closed polylines of the zero line of vertex values on a triangle mesh."""
    tri_val = values[faces]
    edges_of = {}
    segs = []
    for f, (a, b, c) in enumerate(faces):
        va = tri_val[f]
        ends = []
        for i, j in ((a, b), (b, c), (c, a)):
            vi, vj = values[i], values[j]
            if (vi > 0) != (vj > 0):
                ends.append((min(i, j), max(i, j)))
        if len(ends) == 2:
            segs.append(ends)
            for e in ends:
                edges_of.setdefault(e, []).append(len(segs) - 1)
        del va
    point = {}
    for e in edges_of:
        i, j = e
        w = values[i] / (values[i] - values[j])
        point[e] = verts[i] + w * (verts[j] - verts[i])
    used = np.zeros(len(segs), bool)
    loops = []
    for start in range(len(segs)):
        if used[start]:
            continue
        used[start] = True
        first, cur = segs[start]
        chain = [first, cur]
        while True:
            nxt = [k for k in edges_of[cur] if not used[k]]
            if not nxt:
                break
            k = nxt[0]
            used[k] = True
            e0, e1 = segs[k]
            cur = e1 if e0 == cur else e0
            chain.append(cur)
            if cur == first:
                break
        if len(chain) > 3:
            loops.append(np.array([point[e] for e in chain]))
    return loops


def geodesic_curvature(ip, iu, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geodesic curvature of the level curve u = 0 on the surface phi = 0 at points of it,
    from the fields' second derivatives (no fit of the curve):

        kappa_g = div_s nu = -(tau.Hess(u).tau - (n.grad u) kappa_tau) / |P grad u|,

    nu = -P grad u / |P grad u| (from A, u > 0, into B), tau = n x nu, P = 1 - n n; a disc
    of A of radius R in a plane has kappa_g = 1/R. Returns (kappa_g, tau)."""
    n, b = shape_operator(ip, pts)
    vu = iu._eval(pts, 1, 10)
    gu = vu[:3].T
    hxx, hyy, hzz, hxy, hxz, hyz = vu[3:]
    hu = np.stack([np.stack([hxx, hxy, hxz], 1), np.stack([hxy, hyy, hyz], 1),
                   np.stack([hxz, hyz, hzz], 1)], axis=1)  # fmt: skip
    nu_dot = np.einsum("ij,ij->i", gu, n)
    g = gu - nu_dot[:, None] * n
    gn = np.linalg.norm(g, axis=1)
    nu = -g / gn[:, None]
    tau = np.cross(n, nu)
    tut = np.einsum("pi,pij,pj->p", tau, hu, tau)
    kt = np.einsum("pi,pij,pj->p", tau, b, tau)
    return -(tut - nu_dot * kt) / gn, tau


def normal_sections(ip, iu, x0: np.ndarray, tangents: np.ndarray, reach: float,
                    step: float) -> list[dict[str, np.ndarray]]:  # fmt: skip
    """Sample the phi = 0 surface along its sections by the planes through the boundary
    points ``x0`` (m, 3) normal to the boundary tangents (spanned by the conormal and
    the normal there); all sections are marched together.

    Each marches in both directions to arclength ``reach`` (steps ``step``, every point
    moved back onto phi = 0 within its plane); x is the signed arclength, positive
    towards phase B (decreasing u). Returns per section: x, points, H, K, kappa_nu
    (normal curvature along the section), kappa_tau (along the in-surface direction
    normal to it), twist, u, and the conormal nu and normal n at x0.
    """
    tau = tangents / np.linalg.norm(tangents, axis=1, keepdims=True)
    n0, _ = shape_operator(ip, x0)
    gu = iu.gradient(x0)
    nu = -(gu - np.einsum("ij,ij->i", gu, n0)[:, None] * n0
           - np.einsum("ij,ij->i", gu, tau)[:, None] * tau)  # fmt: skip
    nu /= np.linalg.norm(nu, axis=1, keepdims=True)
    # march with coarse steps (3 step, two Newton corrections: the tangent predictor is
    # good to O(kappa step^2)), then resample at ``step`` and project once more
    coarse = 3.0 * step
    nsteps = math.ceil(reach / coarse)
    branches = []
    for direction in (1.0, -1.0):
        p, d = x0.copy(), direction * nu
        pts = [x0]
        for _ in range(nsteps):
            q = _project_in_plane(ip, p + coarse * d, tau, iters=2)
            d = (q - p) / np.linalg.norm(q - p, axis=1, keepdims=True)
            p = q
            pts.append(p)
        poly = np.array(pts)  # (nsteps + 1, m, 3)
        seg = np.linalg.norm(np.diff(poly, axis=0), axis=2)
        arc = np.vstack([np.zeros((1, len(x0))), np.cumsum(seg, axis=0)])
        fine_s = np.arange(1, math.floor(reach / step) + 1) * step
        fine = np.stack([np.stack([np.interp(fine_s, arc[:, j], poly[:, j, c])
                                   for c in range(3)], axis=1)
                         for j in range(len(x0))], axis=1)  # fmt: skip
        k = len(fine_s)
        flat = _project_in_plane(ip, fine.reshape(-1, 3), np.repeat(tau[None], k, 0)
                                 .reshape(-1, 3), iters=3).reshape(k, len(x0), 3)  # fmt: skip
        full = np.concatenate([x0[None], flat])
        dist = np.cumsum(np.linalg.norm(np.diff(full, axis=0), axis=2), axis=0)
        branches.append((direction * dist, flat))
    xs = np.concatenate([branches[1][0][::-1], np.zeros((1, len(x0))), branches[0][0]])
    pts = np.concatenate([branches[1][1][::-1], x0[None], branches[0][1]])
    k, m = xs.shape
    flat = pts.reshape(-1, 3)
    n, b = shape_operator(ip, flat)
    hh, kk = ip.curvatures(flat)
    t_plane = np.repeat(tau[None], k, axis=0).reshape(-1, 3)
    nu_rep = np.repeat(nu[None], k, axis=0).reshape(-1, 3)
    t_sec = np.cross(t_plane, n)  # in-surface direction of the section
    t_sec /= np.linalg.norm(t_sec, axis=1, keepdims=True)
    t_sec *= np.sign(np.einsum("ij,ij->i", t_sec, nu_rep))[:, None]
    t_par = np.cross(n, t_sec)
    kn = np.einsum("pi,pij,pj->p", t_sec, b, t_sec)
    kt = np.einsum("pi,pij,pj->p", t_par, b, t_par)
    tw = np.einsum("pi,pij,pj->p", t_sec, b, t_par)
    uu = iu.value(flat)
    out = []
    for j in range(m):
        sl = np.s_[j::m]
        out.append({"x": xs[:, j], "points": pts[:, j], "H": hh[sl], "K": kk[sl],
                    "kappa_nu": kn[sl], "kappa_tau": kt[sl], "twist": tw[sl],
                    "u": uu[sl], "nu": nu[j], "normal": n0[j]})  # fmt: skip
    return out


#: 3D sections: fewer candidate fits (the surface is resampled at every station)
SPANS_3D = SPANS
DEGREES_3D = DEGREES


def section_limits(sec: dict, band: float, spans=SPANS_3D, degrees=DEGREES_3D,
                   materials=None) -> tuple[Side, Side]:
    """One-sided limits of H K kappa_nu kappa_tau twist and dH/dnu along a normal
    section (3D); positions are not fitted (the section passes through the boundary).
    With ``materials`` ((k, C, kG) of A, of B) H and dH/dnu of side n come from the
    moment field (:func:`moment_field`), as on the meridian (:func:`one_sided_limits`)."""
    sides = []
    for n, side in enumerate((-1, 1)):
        vals, errs, fits = {}, {}, {}
        h_field = sec["H"]
        if materials is not None:
            h_field = moment_field(sec["H"], sec["kappa_tau"], sec["u"], materials, n)
        for q in ("H", "kappa_tau", "twist"):
            y = h_field if q == "H" else sec[q]
            f = fit_one_sided(sec["x"], y, side, band, spans, degrees)
            vals[q], errs[q], fits[q] = f.value, f.error, f
        f = fit_one_sided(sec["x"], h_field, side, band, spans, degrees, target="slope")
        fits["dH"] = f
        vals["dH"], errs["dH"] = f.slope, f.slope_error
        sides.append(Side(vals, errs, fits))
    return sides[0], sides[1]


def revolve(grid2d, fields: np.ndarray, grid3d, outside=(-1.0, None)) -> np.ndarray:
    """Fields of the cylindrical grid revolved about the z axis onto a 3D box grid:
    f3(x, y, z) = f(sqrt(x^2 + y^2), z), by the spectral quintic interpolant of each
    field. Points outside the cylindrical box get ``outside[i]`` (None: the nearest
    boundary value). Used to cross-check the 3D analysis against the cylindrical one."""
    from .interpolate import AxisymmetricInterpolant

    x = grid3d.pde_grid.cell_coords
    rho = np.hypot(x[..., 0], x[..., 1])
    z = x[..., 2]
    rmax = float(grid2d.r[-1])
    z0, z1 = float(grid2d.z[0]), float(grid2d.z[-1])
    out = []
    for i, f in enumerate(np.asarray(fields, float)):
        ip = AxisymmetricInterpolant(grid2d, f)
        rr, zz = np.clip(rho, 0.0, rmax), np.clip(z, z0, z1)
        v = ip.value(rr.ravel(), zz.ravel()).reshape(rho.shape)
        fill = outside[i] if i < len(outside) else None
        if fill is not None:
            v = np.where((rho > rmax) | (z < z0) | (z > z1), fill, v)
        out.append(v)
    return np.stack(out)
