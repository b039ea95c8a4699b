r"""Equilibria checked against the sharp-interface jump conditions at a phase boundary.

The conditions (docs/theory.md, "Jump conditions at a phase boundary"; eq. 52-54 of the
source, generalized for a line tension sigma and per-phase k, C, kG and tensions),
evaluated from the one-sided limits of ``analysis/boundary.py`` on sides A (u > 0) and
B, with [x] = x_B - x_A and the conormal nu pointing from A into B:

===========  ======  =============================================================
name         eq.     residual (before scaling)
===========  ======  =============================================================
position     (52)    |x_B - x_A| (continuous surface)
tangent      (52)    psi_B - psi_A (continuous tangent plane; theta in 3D)
kappa_tau    (52)    [kappa_tau]
twist        (52)    [t], t the twist (3D only; zero by symmetry on a meridian)
gauss        (52)    [K] - 2 kappa_tau [H]      ([H] = n.u/2, [K] = kappa_tau n.u)
moment       (53)    [M],  M = W_H/2 + kappa_tau W_K = k (H - C) + kG kappa_tau
conormal     (53)    [F_nu] - sigma kappa_g,  F_nu = W + lambda - kappa_nu M
normal       (53)    [F_n] - sigma kappa_tau, F_n = k d(H - C)/dnu
WE (A), (B)  (54)    [W + lambda] - W_H^(A|B) [H] - W_K^(A|B) [K] - sigma kappa_g
===========  ======  =============================================================

with W = k (H - C)^2 + kG K, W_H = 2 k (H - C), W_K = kG, kappa_g = -tau'.nu the
geodesic curvature of the boundary: on a meridian cos(psi)/r from the one-sided limits
(psi and r the means of the two sides' values, psi in the A -> B direction), like every
other input, not the meridian's own psi at s_b: inside a diffuse boundary kappa_nu turns
from kappa_nu^A to kappa_nu^B over ~ xi, so psi there is off the outer limits by O(xi
[kappa_nu]), and sigma cos(psi) / r by sigma xi [kappa_nu] / r, which was most of the
conormal and W-E residuals of the coat and Gaussian-modulus scenes (docs/theory.md,
"Certifying an equilibrium"). In 3D the level-set formula of
``boundary.geodesic_curvature`` at the boundary curve (still inside the layer). The
one-sided inputs are r, z, psi (3D: the section's in-plane position and angle), H,
dH/dnu, kappa_tau and t; kappa_nu = 2H - kappa_tau and K = kappa_nu kappa_tau - t^2 are
formed from them. Each residual is divided by a scale, the largest magnitude among the
terms it balances and 1 (units R0, k), so that it is dimensionless and relative.

Tolerance: ``floor + coefficient * w + fit_factor * error`` where ``error`` is the fit
error of the one-sided values propagated linearly (sum of |d residual| over every input
moved by its error) and w = max(eps, xi) the interface width (0 for the sharp solver,
whose tolerance is the floor 1e-6). Each condition ends in one of three statuses:
"pass" (|residual| <= tolerance), "FAIL" (|residual| > tolerance: beyond what the
resolution allows) or "unresolvable" (the stored state cannot decide it: its tolerance
exceeds MAX_TOLERANCE, or the boundary is not resolved, ``check.py``), the last always
with the reason in numbers and what would resolve it. The coefficients
are calibrated on the refinement study (``benchmarks/jumps_convergence.py``;
docs/theory.md).

Phase-field multipliers: F = E + lambda A - p V + mu_A A_A with one area and one
phase-area multiplier; with A = A_A + A_B this is sum_i lambda_i A_i - p V with
lambda_A = lambda + mu_A and lambda_B = lambda: the sharp model's per-phase tensions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .boundary import Side

CONDITIONS = {
    "position": ("(52)", "continuous surface |x_B - x_A|"),
    "tangent": ("(52)", "continuous tangent [psi] = 0"),
    "kappa_tau": ("(52)", "[kappa_tau] = 0"),
    "twist": ("(52)", "[twist] = 0"),
    "gauss": ("(52)", "[K] = kappa_tau n.u, n.u = 2[H]"),
    "moment": ("(53)", "[M] = 0"),
    "conormal": ("(53)", "[F_nu] = sigma kappa_g"),
    "normal": ("(53)", "[F_n] = sigma kappa_tau"),
    "we_A": ("(54)", "W-E [W+lam] = W_H^A[H] + W_K^A[K] + sigma kappa_g"),
    "we_B": ("(54)", "W-E [W+lam] = W_H^B[H] + W_K^B[K] + sigma kappa_g"),
}

#: quantities the conditions derive from the measured ones (H = (kappa_nu + kappa_tau)/2
#: and K = kappa_nu kappa_tau - twist^2 hold pointwise for the curvature tensor)
DERIVED = ("kappa_nu", "K")

#: tolerance coefficients c (residual allowance c * w * kappa, :class:`Tolerance`) per
#: condition for phase-field results, w = max(eps, xi): 1.5 times the largest
#: (|residual| - 3 error) / (w kappa) of the jump study's decided rows, rounded up to a
#: multiple of 0.25, at least 0.25 (benchmarks/jumps_recheck.py on the runs of
#: benchmarks/jumps_convergence.py: 4 scenes x 3 widths; docs/theory.md)
WIDTH_COEFFICIENTS = {
    "position": 0.25,
    "tangent": 0.5,
    "kappa_tau": 0.25,
    "twist": 0.25,
    "gauss": 0.25,
    "moment": 0.25,
    "conormal": 0.25,
    "normal": 0.5,
    "we_A": 0.5,
    "we_B": 0.25,
}


#: a condition whose tolerance exceeds this (relative) value cannot be decided by the
#: fits: it is reported "unresolved" and does not pass
MAX_TOLERANCE = 0.5


@dataclass(frozen=True)
class PhaseMaterial:
    """k, C, kG of one phase (W = k (H - C)^2 + kG K) and its tension lambda."""

    k: float
    C: float
    kG: float
    tension: float


@dataclass(frozen=True)
class Tolerance:
    """Allowed |residual|: floor + coefficient(condition) * width * curvature +
    fit_factor * error, with ``curvature`` = max(1, |kappa|) over the principal
    curvatures of both sides at the boundary: the width in units of the boundary's
    smallest curvature radius (and of R0 where the surface is flatter than the unit
    sphere), the length the diffuse profile must be small against."""

    floor: float = 1e-6
    width: float = 0.0
    spacing: float = 0.0
    fit_factor: float = 3.0
    coefficients: dict[str, float] = field(default_factory=dict)

    def __call__(self, name: str, error: float, curvature: float = 1.0) -> float:
        c = self.coefficients.get(name, 0.0)
        return self.floor + c * self.width * curvature + self.fit_factor * error

    def describe(self) -> dict[str, Any]:
        return {"rule": "floor + coefficient * width * curvature + fit_factor * error",
                "floor": self.floor, "width": self.width, "spacing": self.spacing,
                "fit_factor": self.fit_factor, "coefficients": dict(self.coefficients)}


def phase_materials(phases) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """((k, C, kG) of phase A, of phase B) from a scene's [phases] section."""
    return tuple((float(phases.bending_modulus[i]), float(phases.spontaneous_curvature[i]),
                  float(phases.gaussian_modulus[i])) for i in (0, 1))  # fmt: skip


def sharp_tolerance() -> Tolerance:
    return Tolerance(floor=1e-6)


def phase_field_tolerance(eps: float, xi: float, h: float) -> Tolerance:
    return Tolerance(floor=1e-6, width=max(eps, xi), spacing=h,
                     coefficients=dict(WIDTH_COEFFICIENTS))  # fmt: skip


@dataclass
class Condition:
    """One condition at one boundary (for 3D: statistics over the boundary points)."""

    name: str
    equation: str
    label: str
    side_a: float
    side_b: float
    residual: float  # dimensionless, signed (3D: the worst point's)
    error: float  # propagated fit error of the residual
    tolerance: float
    passed: bool
    inputs: dict[str, Any] = field(default_factory=dict)
    mean: float | None = None  # 3D: mean |residual| over the boundary points
    points: int = 1
    reason: str | None = None  # why the state cannot decide it (status "unresolvable")

    @property
    def status(self) -> str:
        """"unresolvable" if the boundary is not resolved (a reason is set), else "FAIL"
        if |residual| > tolerance (beyond even the fits' error), else "unresolvable" if
        the tolerance exceeds MAX_TOLERANCE (the one-sided limits cannot decide), else
        "pass"."""
        if self.reason is not None:
            return "unresolvable"
        if abs(self.residual) > self.tolerance:
            return "FAIL"
        return "unresolvable" if self.tolerance > MAX_TOLERANCE else "pass"

    def unresolvable_because(self) -> str | None:
        """The reason of an unresolvable condition (None otherwise)."""
        if self.reason is not None:
            return self.reason
        if self.status == "unresolvable":
            return (f"{self.name}: fit error {self.error:.2g} allows a tolerance "
                    f"{self.tolerance:.2g} > {MAX_TOLERANCE:g}, the one-sided limits cannot "
                    "decide it (check --refine decides it on finer grids)")
        return None

    def to_dict(self) -> dict[str, Any]:
        return {
            "condition": self.name, "equation": self.equation, "label": self.label,
            "side_A": self.side_a, "side_B": self.side_b, "residual": self.residual,
            "error": self.error, "tolerance": self.tolerance, "pass": self.status == "pass",
            "status": self.status, "reason": self.unresolvable_because(),
            "mean_abs_residual": self.mean, "points": self.points, "inputs": self.inputs,
        }  # fmt: skip


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _raw(a: dict, b: dict, ma: PhaseMaterial, mb: PhaseMaterial, sigma: float,
         extra: dict) -> dict[str, tuple[float, float, float, float]]:  # fmt: skip
    """name -> (residual, scale, side A value, side B value) from one-sided values."""
    out = {}
    three_d = "theta" in a
    if three_d:
        dx = math.hypot(b["xn"] - a["xn"], b["xc"] - a["xc"])
        out["position"] = (dx, 1.0, 0.0, dx)
        out["tangent"] = (_wrap(b["theta"] - a["theta"]), 1.0, a["theta"], b["theta"])
        kg = extra["kappa_g"]
    else:
        dx = math.hypot(b["r"] - a["r"], b["z"] - a["z"])
        out["position"] = (dx, 1.0, a["r"], b["r"])
        out["tangent"] = (_wrap(b["psi"] - a["psi"]), 1.0, a["psi"], b["psi"])
        if "kappa_g" in extra:  # measured on the boundary circle itself
            kg = extra["kappa_g"]
        else:
            psi = a["psi"] + 0.5 * _wrap(b["psi"] - a["psi"])
            kg = math.cos(psi) / (0.5 * (a["r"] + b["r"]))
    kta, ktb = a["kappa_tau"], b["kappa_tau"]
    kt = 0.5 * (kta + ktb)
    for v in (a, b):  # pointwise identities of the measured curvature tensor
        v["kappa_nu"] = 2.0 * v["H"] - v["kappa_tau"]
        v["K"] = v["kappa_nu"] * v["kappa_tau"] - v.get("twist", 0.0) ** 2
    out["kappa_tau"] = (ktb - kta, max(1.0, abs(kta), abs(ktb)), kta, ktb)
    if three_d:
        out["twist"] = (b["twist"] - a["twist"], max(1.0, abs(a["twist"]), abs(b["twist"])),
                        a["twist"], b["twist"])  # fmt: skip
    dH, dK = b["H"] - a["H"], b["K"] - a["K"]
    out["gauss"] = (dK - 2.0 * kt * dH, max(1.0, abs(a["K"]), abs(b["K"]), abs(2 * kt * dH)),
                    a["K"], b["K"])  # fmt: skip

    def parts(v, m):
        w = m.k * (v["H"] - m.C) ** 2 + m.kG * v["K"]
        mom = m.k * (v["H"] - m.C) + m.kG * v["kappa_tau"]
        return w, mom, 2.0 * m.k * (v["H"] - m.C), m.kG

    wa, Ma, wha, wka = parts(a, ma)
    wb, Mb, whb, wkb = parts(b, mb)
    out["moment"] = (Mb - Ma, max(1.0, abs(Ma), abs(Mb)), Ma, Mb)
    dlam = mb.tension - ma.tension
    fa = wa + ma.tension - a["kappa_nu"] * Ma
    fb = wb + mb.tension - b["kappa_nu"] * Mb
    out["conormal"] = (
        fb - fa - sigma * kg,
        max(1.0, abs(fa - ma.tension), abs(fb - mb.tension), abs(dlam), abs(sigma * kg)),
        fa, fb,
    )  # fmt: skip
    na, nb = ma.k * a["dH"], mb.k * b["dH"]
    out["normal"] = (nb - na - sigma * kt, max(1.0, abs(na), abs(nb), abs(sigma * kt)), na, nb)
    for tag, wh, wk in (("we_A", wha, wka), ("we_B", whb, wkb)):
        rhs_h, rhs_k = wh * dH, wk * dK
        res = (wb - wa) + dlam - rhs_h - rhs_k - sigma * kg
        scale = max(1.0, abs(wa), abs(wb), abs(dlam), abs(rhs_h), abs(rhs_k), abs(sigma * kg))
        out[tag] = (res, scale, wa + ma.tension, wb + mb.tension)
    return out


def boundary_curvature(a: dict, b: dict) -> float:
    """max(1, |kappa_nu|, |kappa_tau|) over both sides' one-sided values: the inverse of
    the smallest curvature radius at the boundary (in 1 / R0, at least 1)."""
    return max(1.0, *(abs(v[q]) for v in (a, b) for q in ("kappa_nu", "kappa_tau")))


def evaluate_conditions(
    side_a: Side,
    side_b: Side,
    mat_a: PhaseMaterial,
    mat_b: PhaseMaterial,
    sigma: float,
    tolerance: Tolerance,
    extra: dict | None = None,
) -> list[Condition]:
    """Every condition at one boundary point, with propagated fit errors."""
    extra = dict(extra or {})
    a, b = dict(side_a.values), dict(side_b.values)
    base = _raw(a, b, mat_a, mat_b, sigma, extra)  # also fills the derived kappa_nu, K
    curvature = boundary_curvature(a, b)
    err = {k: 0.0 for k in base}
    moves = [(w, q, sd.error(q)) for w, sd, v in (("a", side_a, a), ("b", side_b, b))
             for q in v if q not in DERIVED]  # fmt: skip
    moves += [("x", q, extra.get(f"{q}_error", 0.0)) for q in ("kappa_g",) if q in extra]
    for where, q, e in moves:
        if not e or not np.isfinite(e):
            continue
        aa, bb, xx = dict(a), dict(b), dict(extra)
        {"a": aa, "b": bb, "x": xx}[where][q] += e
        moved = _raw(aa, bb, mat_a, mat_b, sigma, xx)
        for k, (r, s, _, _) in moved.items():
            err[k] += abs(r / s - base[k][0] / base[k][1])
    inputs = {
        "A": {k: float(v) for k, v in a.items()},
        "B": {k: float(v) for k, v in b.items()},
        "A_error": {k: float(side_a.error(k)) for k in a},
        "B_error": {k: float(side_b.error(k)) for k in b},
        "materials": {"A": mat_a.__dict__, "B": mat_b.__dict__},
        "line_tension": sigma,
        "curvature": float(curvature),
        **{k: float(v) for k, v in extra.items()},
    }
    out = []
    for name, (r, s, va, vb) in base.items():
        res = r / s
        tol = tolerance(name, err[name], curvature)
        eq, label = CONDITIONS[name]
        out.append(Condition(name, eq, label, float(va), float(vb), float(res),
                             float(err[name]), float(tol),
                             bool(abs(res) <= tol and tol <= MAX_TOLERANCE),
                             {"scale": float(s)}))  # fmt: skip
    out[0].inputs.update(inputs)  # the shared one-sided values, once
    return out


def distance_bound(state: dict[str, Any], sharp: dict[str, Any]) -> dict[str, float]:
    r"""Per condition, a bound of a state's |residual| by its distance from the sharp
    solution of the same scene at the same boundary.

    ``state`` and ``sharp`` are boundary reports' ``inputs`` (one-sided values of sides
    A and B and the phases' tensions). With g = residual / scale a function of these
    inputs x, x* the sharp solution's and x^(q) the state's with its first q inputs
    moved to x*,

    .. math:: |g(x)| \le |g(x^*)| + \sum_q |g(x^{(q)}) - g(x^{(q-1)})|

    exactly (a telescoping sum and the triangle inequality). Inputs a condition does not
    depend on add nothing, so each row's bound falls as fast as the slowest of its own
    inputs approaches the sharp value. The sharp meridian is first translated along z
    to the state's boundary (every residual is invariant under it), and psi is moved by
    its wrapped difference.
    """
    sides = {t: {k: float(v) for k, v in state[t].items() if k not in DERIVED}
             for t in ("A", "B")}  # fmt: skip
    shift = 0.5 * (sides["A"]["z"] + sides["B"]["z"] - sharp["A"]["z"] - sharp["B"]["z"])
    target = {t: {k: float(sharp[t][k]) + (shift if k == "z" else 0.0)
                  for k in sides[t] if k in sharp[t]} for t in ("A", "B")}  # fmt: skip
    tensions = {t: float(state["materials"][t]["tension"]) for t in ("A", "B")}
    sigma = float(state["line_tension"])

    def g() -> dict[str, float]:
        ma, mb = (PhaseMaterial(**{**state["materials"][t], "tension": tensions[t]})
                  for t in ("A", "B"))  # fmt: skip
        raw = _raw(dict(sides["A"]), dict(sides["B"]), ma, mb, sigma, {})
        return {k: r / s for k, (r, s, _, _) in raw.items()}

    last = g()
    bound = {k: 0.0 for k in last}
    moves = [(t, q) for t in ("A", "B") for q in target[t]] + [("tension", "A"), ("tension", "B")]
    for where, q in moves:
        if where == "tension":
            tensions[q] = float(sharp["materials"][q]["tension"])
        elif q == "psi":
            sides[where][q] += _wrap(target[where][q] - sides[where][q])
        else:
            sides[where][q] = target[where][q]
        now = g()
        for k in bound:
            bound[k] += abs(now[k] - last[k])
        last = now
    return {k: bound[k] + abs(last[k]) for k in bound}


# =================================================================== reports
@dataclass
class BoundaryReport:
    """The conditions at one phase boundary (or one cut of a one-phase meridian)."""

    kind: str  # "boundary" or "cut"
    location: dict[str, Any]
    conditions: list[Condition]
    inputs: dict[str, Any] = field(default_factory=dict)
    #: why the state cannot decide this boundary at all (then every condition is
    #: unresolvable), with what would resolve it
    unresolvable: list[str] = field(default_factory=list)

    def mark_unresolvable(self, reason: str) -> None:
        self.unresolvable.append(reason)
        for c in self.conditions:
            c.reason = c.reason or reason
            c.passed = False

    @property
    def verdict(self) -> str:
        """"FAIL" if a condition fails, else "unresolvable" if one cannot be decided (or
        none could be evaluated), else "pass"."""
        statuses = {c.status for c in self.conditions}
        if "FAIL" in statuses:
            return "FAIL"
        if "unresolvable" in statuses or self.unresolvable or not self.conditions:
            return "unresolvable"
        return "pass"

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "location": self.location, "verdict": self.verdict,
                "pass": self.passed, "unresolvable": self.unresolvable, "inputs": self.inputs,
                "conditions": [c.to_dict() for c in self.conditions]}


@dataclass
class JumpReport:
    """The check of one stored state against the jump conditions."""

    source: str
    model: str
    geometry: str
    state: str
    boundaries: list[BoundaryReport]
    settings: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: why the state is not an equilibrium (then the verdict is FAIL whatever the rows)
    not_converged: str | None = None

    @property
    def verdict(self) -> str:
        """"pass" (exit 0), "FAIL" (exit 1: a residual beyond what the resolution allows,
        no boundary to check, or a state that is not converged) or "unresolvable" (exit 4:
        nothing fails, but the state cannot decide every condition)."""
        if self.not_converged is not None or not self.boundaries:
            return "FAIL"
        verdicts = {b.verdict for b in self.boundaries}
        if "FAIL" in verdicts:
            return "FAIL"
        return "unresolvable" if "unresolvable" in verdicts else "pass"

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.verdict]

    def mark_unresolvable(self, reason: str) -> None:
        """The whole state cannot decide the conditions (e.g. an unresolved neck)."""
        for b in self.boundaries:
            b.mark_unresolvable(reason)

    def reasons(self) -> list[str]:
        """Every distinct reason a condition is unresolvable, in order."""
        out = []
        for b in self.boundaries:
            for r in [*b.unresolvable, *(c.unresolvable_because() for c in b.conditions)]:
                if r is not None and r not in out:
                    out.append(r)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "model": self.model, "geometry": self.geometry,
                "state": self.state, "verdict": self.verdict, "pass": self.passed,
                "not_converged": self.not_converged, "unresolvable": self.reasons(),
                "settings": self.settings, "notes": self.notes,
                "boundaries": [b.to_dict() for b in self.boundaries]}

    def table(self) -> str:
        """The text table of ``phasefield-vesicle check``."""
        lines = [f"check {self.source}: {self.model}, {self.geometry}, {self.state}"]
        for note in self.notes:
            lines.append(f"  note: {note}")
        if self.not_converged is not None:
            lines.append(f"  not an equilibrium: {self.not_converged}")
        if not self.boundaries:
            lines.append("  no phase boundary and no cut to check: FAIL")
        head = (f"  {'condition':<11} {'eq.':<5} {'side A':>12} {'side B':>12} "
                f"{'residual':>10} {'tolerance':>10}  status")  # fmt: skip
        for b in self.boundaries:
            loc = ", ".join(f"{k} {v:.5g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in b.location.items())  # fmt: skip
            lines.append(f" {b.kind}: {loc}")
            if not b.conditions:
                lines.append("  not checkable: unresolvable")
                continue
            lines.append(head)
            for c in b.conditions:
                extra = "" if c.mean is None else f"  (mean {c.mean:.2e}, {c.points} pts)"
                lines.append(
                    f"  {c.name:<11} {c.equation:<5} {c.side_a:>12.6g} {c.side_b:>12.6g} "
                    f"{c.residual:>10.2e} {c.tolerance:>10.2e}  "
                    f"{_MARK[c.status]}{extra}"
                )
        for i, r in enumerate(self.reasons(), 1):
            lines.append(f"  unresolvable ({i}): {r}")
        lines.append(f"  result: {self.verdict.upper()}")
        return "\n".join(lines)


_MARK = {"pass": "yes", "FAIL": "NO", "unresolvable": "unresolvable"}
#: exit codes of ``phasefield-vesicle check`` by verdict
EXIT_CODES = {"pass": 0, "FAIL": 1, "unresolvable": 4}


def combine_points(per_point: list[list[Condition]]) -> list[Condition]:
    """3D: one Condition per name from the per-point conditions along a boundary curve:
    worst point's residual and tolerance, the mean |residual|, pass if every point
    passes."""
    out = []
    for i, first in enumerate(per_point[0]):
        row = [p[i] for p in per_point]
        res = np.array([c.residual for c in row])
        worst = int(np.argmax(np.abs(res) - np.array([c.tolerance for c in row])))
        w = row[worst]
        out.append(Condition(
            first.name, first.equation, first.label,
            float(np.mean([c.side_a for c in row])), float(np.mean([c.side_b for c in row])),
            w.residual, w.error, w.tolerance, all(c.passed for c in row),
            {"worst_point": worst, "scale": w.inputs.get("scale")},
            mean=float(np.mean(np.abs(res))), points=len(row),
        ))  # fmt: skip
    return out


# =================================================================== drivers
#: one-sided fits exclude a band of BAND_WIDTHS interface widths w = max(eps, xi)
BAND_WIDTHS = 3.0
#: arclength fractions of the cuts at which a one-phase meridian is checked
CUTS = (0.25, 0.5, 0.75)


#: a neck, or a curvature radius at a boundary, below this many eps is not resolved:
#: delta_eps falls below 1 % of its peak only 2.6 eps from the membrane, so the layers of
#: a neck's two sides overlap across the axis below 2.6 eps, and the diffuse profile
#: follows a surface only where its curvature radii span several eps (docs/theory.md,
#: "Certifying an equilibrium"; the summary's ``neck_resolved``)
NECK_WIDTHS = 4.0


@dataclass(frozen=True)
class Resolution:
    """What a phase-field state resolves: eps, w = max(eps, xi), the excluded band."""

    eps: float
    width: float
    band: float
    ndim: int = 2

    def finer(self, name: str, now: float, needed: float) -> str:
        """'name <= needed (about N x the cells at the same eps / h)'."""
        factor = (now / needed) ** self.ndim if needed > 0 else float("inf")
        return f"{name} <= {needed:.3g} (about {factor:.1f} x the cells at the same eps / h)"

    def neck(self, radius: float, what: str) -> str | None:
        """The reason a neck (or boundary circle) of ``radius`` is not resolved."""
        least = NECK_WIDTHS * self.eps
        if radius >= least:
            return None
        return (f"{what} {radius:.3g} < {NECK_WIDTHS:g} eps = {least:.3g}: the phase field "
                f"cannot resolve it; " + self.finer("eps", self.eps, radius / NECK_WIDTHS))

    def room(self, side: str, extent: float) -> str | None:
        """The reason a side too short for the fits beyond the band is not resolved."""
        from .boundary import SPANS

        need = 2 * self.band + 0.9 * min(SPANS)
        if extent >= need:
            return None
        w_needed = (extent - 0.9 * min(SPANS)) / (2 * self.band / self.width)
        return (f"phase {side} extends {extent:.3g} from the boundary, the one-sided fits "
                f"need 2 bands + {0.9 * min(SPANS):.3g} = {need:.3g} (band {self.band:.3g} = "
                f"{self.band / self.width:g} max(eps, xi)); "
                + self.finer("max(eps, xi)", self.width, max(w_needed, 0.0)))

    def curvature(self, kappa: float) -> str | None:
        """The reason a boundary whose largest curvature is ``kappa`` is not resolved."""
        if kappa * NECK_WIDTHS * self.eps <= 1.0:
            return None
        return (f"curvature radius 1/kappa = {1 / kappa:.3g} < {NECK_WIDTHS:g} eps = "
                f"{NECK_WIDTHS * self.eps:.3g} at the boundary: the diffuse profile does "
                "not follow the surface there; "
                + self.finer("eps", self.eps, 1 / (NECK_WIDTHS * kappa)))


def _unresolved(m, loc, a, b, resolution: Resolution) -> list[str]:
    """Why a fitted boundary of a phase-field meridian cannot be decided (none: [])."""
    from .boundary import side_extents

    reasons = [resolution.room(n, e) for n, e in zip("AB", side_extents(m, loc), strict=True)]
    if a is not None:  # both principal curvatures; 1/kappa_tau is at most the radius r
        kappa = max(max(abs(v["kappa_tau"]), abs(2 * v["H"] - v["kappa_tau"])) for v in (a, b))
        reasons.append(resolution.curvature(kappa))
    return [r for r in reasons if r is not None]


def check_meridian(
    m,
    mat_a: PhaseMaterial,
    mat_b: PhaseMaterial,
    sigma: float,
    tolerance: Tolerance,
    band: float,
    exact: bool = False,
    cuts: tuple[float, ...] = CUTS,
    resolution: Resolution | None = None,
    pressure: float | None = None,
) -> list[BoundaryReport]:
    """The conditions at every phase boundary of a meridian (``MeridianData``), or, if
    it has none, at ``cuts`` (fractions of its length) with one material and sigma = 0.

    ``exact``: a sharp meridian's boundary values are read at its duplicated node (no
    fit); cuts are always fitted (band ``band``, 0 for a sharp meridian). With
    ``pressure`` (phase-field states free of external forces near the boundary) the
    one-sided limits of a phase boundary are those of each side's outer solution
    continued by the sharp equations (:func:`~.boundary.continued_limits`, with the
    phases' tensions and this pressure), else, and where a side has no room for it,
    the polynomial fits (:func:`~.boundary.one_sided_limits`). With ``resolution``
    (phase-field states) a boundary the state cannot resolve (:class:`Resolution`)
    is marked unresolvable with the reason.
    """
    from .boundary import BoundaryLocation, locate_boundaries, one_sided_limits, sharp_limits

    reports = []
    locs = locate_boundaries(m)
    ks = (mat_a.k, mat_b.k)
    kind = "boundary"
    if not locs:
        kind, total = "cut", float(m.s[-1])
        locs = [BoundaryLocation(f * total, 1, int(np.searchsorted(m.s, f * total)) - 1)
                for f in cuts]  # fmt: skip
        mat_a, sigma = mat_b, 0.0
    for loc in locs:
        method = "fits"
        try:
            if exact and kind == "boundary":
                (a, b), method = sharp_limits(m, loc, ks), "exact"
            else:
                mats = None if m.u is None else tuple((q.k, q.C, q.kG) for q in (mat_a, mat_b))
                a = None
                if mats is not None and pressure is not None and kind == "boundary":
                    a, b, method = _continued(m, loc, band, mats, mat_a, mat_b, pressure)
                if a is None:
                    a, b = one_sided_limits(m, loc, band, k=ks if m.L is not None else None,
                                            materials=mats)  # fmt: skip
        except ValueError as err:  # a phase too small to fit beyond the band
            why = _unresolved(m, loc, None, None, resolution) if resolution else []
            reports.append(BoundaryReport(kind, {"s": float(loc.s), "band": float(band)}, [],
                                          unresolvable=why or [str(err)]))  # fmt: skip
            continue
        # kappa_g = cos(psi) / r from the sides' limits (_raw), never from the meridian
        # inside the layer: there psi carries the inner layer's O(xi [kappa_nu]) turn
        extra = {}
        conds = evaluate_conditions(a, b, mat_a, mat_b, sigma, tolerance, extra)
        report = BoundaryReport(kind, {**_location(m, loc, band), "limits": method}, conds,
                                conds[0].inputs)  # fmt: skip
        if resolution is not None and kind == "boundary":
            for reason in _unresolved(m, loc, a.values, b.values, resolution):
                report.mark_unresolvable(reason)
        reports.append(report)
    return reports


def _continued(m, loc, band, mats, mat_a, mat_b, pressure):
    """(side A, side B, "continuation") by :func:`~.boundary.continued_limits`, or
    (None, None, "fits") where a side has no room for its starts."""
    from .boundary import continued_limits

    try:
        return (*continued_limits(m, loc, band, mats, (mat_a.tension, mat_b.tension),
                                  pressure), "continuation")  # fmt: skip
    except ValueError:
        return None, None, "fits"


def _location(m, loc, band: float) -> dict[str, Any]:
    """Where a boundary lies: arclength from the top pole, r and z there (interpolated
    on the meridian), which side phase A is on, and the excluded band."""
    i = max(0, min(loc.index, len(m.s) - 2))
    w = 0.0 if m.s[i + 1] == m.s[i] else (loc.s - m.s[i]) / (m.s[i + 1] - m.s[i])
    return {"s": float(loc.s), "r": float(m.r[i] + w * (m.r[i + 1] - m.r[i])),
            "z": float(m.z[i] + w * (m.z[i + 1] - m.z[i])),
            "A_side": "s < s_b" if loc.orientation > 0 else "s > s_b", "band": float(band)}


def check_sharp(
    arrays: dict[str, np.ndarray],
    materials: tuple[tuple[float, float, float], tuple[float, float, float]],
    sigma: float,
    *,
    source: str = "sharp solution",
    state: str = "final",
    band: float = 0.0,
    exact: bool = True,
) -> JumpReport:
    """Check a sharp-solver meridian (``SharpSolution.arrays()`` or the stored group):
    arrays s r z psi H lam L phase; ``materials`` ((k, C, kG) of A, of B)."""
    from .boundary import sharp_meridian

    ph = np.asarray(arrays["phase"])
    two = bool(np.any(ph == 0) and np.any(ph == 1))
    m = sharp_meridian(arrays["s"], arrays["r"], arrays["z"], arrays["psi"], arrays["H"],
                       arrays["L"], arrays["lam"], ph if two else None)  # fmt: skip
    lam = np.asarray(arrays["lam"], float)
    if two:
        ia = int(np.nonzero(ph == 0)[0][-1])
        ib = int(np.nonzero(ph == 1)[0][0])
        tens = (float(lam[ia]), float(lam[ib]))
    else:
        mid = len(lam) // 2
        tens = (float(lam[mid]), float(lam[mid]))
    (ka, ca, ga), (kb, cb, gb) = materials
    mat_a, mat_b = PhaseMaterial(ka, ca, ga, tens[0]), PhaseMaterial(kb, cb, gb, tens[1])
    tol = sharp_tolerance()
    boundaries = check_meridian(m, mat_a, mat_b, sigma, tol, band, exact=exact and two)
    notes = [] if two else [
        "one phase: no phase boundary; the conditions are evaluated at cuts of the "
        "meridian (one material, sigma = 0), where they test its smoothness"]
    return JumpReport(source, "sharp", "axisymmetric", state, boundaries,
                      {"band": band, "exact_boundary_values": exact and two,
                       "tolerance": tol.describe()}, notes)  # fmt: skip


def check_solution(sol, materials=None, sigma: float | None = None, **kw) -> JumpReport:
    """Check a :class:`~phasefield_vesicle.sharp.solution.SharpSolution` directly."""
    if sigma is None:
        sigma = float(sol.params.get("line_tension", 0.0))
    if materials is None:
        raise ValueError("give materials ((k, C, kG) of A, of B)")
    return check_sharp(sol.arrays(), materials, sigma, **kw)


def summary_tensions(tension: float, phase_area_multiplier: float) -> tuple[float, float]:
    """(lambda_A, lambda_B) of the sharp model from summary.json's ``tension``, which is
    already lambda_B, and mu_A: lambda_A = lambda_B + mu_A (the jump [lambda] = -mu_A;
    the multipliers of the flow are turned into lambda_B by
    ``model.constraints.phase_tensions``)."""
    return tension + phase_area_multiplier, tension


def check_phase_field(
    grid,
    state: np.ndarray,
    *,
    eps: float,
    tension: float,
    phases=None,
    membrane: tuple[float, float] = (1.0, 0.0),
    phase_area_multiplier: float = 0.0,
    band: float | None = None,
    source: str = "phase field",
    state_label: str = "final",
    points: int = 24,
    pressure: float | None = None,
) -> JumpReport:
    """Check a phase-field state (phi[, u]) on the cylindrical grid or in 3D.

    ``phases``: the scene's [phases] section (None for one phase, then ``membrane`` =
    (k, C)); multipliers as in summary.json (``tension``, ``multipliers.phase_area``).
    ``band`` defaults to BAND_WIDTHS * max(eps, xi) (0 for one phase: cuts of a smooth
    membrane need no band). ``pressure`` (the state's p; None where external forces act,
    adhesion): the axisymmetric one-sided limits are continued by the sharp equations
    (:func:`check_meridian`).
    """
    state = np.asarray(state, float)
    h = float(np.max(grid.spacing))
    if phases is not None:
        xi = float(phases.interface_width)
        lam = summary_tensions(tension, phase_area_multiplier)
        mat_a, mat_b = (PhaseMaterial(*m, t) for m, t in zip(phase_materials(phases), lam,
                                                             strict=True))  # fmt: skip
        sigma = float(phases.line_tension)
    else:
        xi = 0.0
        mat_a = mat_b = PhaseMaterial(float(membrane[0]), float(membrane[1]), 0.0, tension)
        sigma = 0.0
    w = max(eps, xi)
    if band is None:  # a one-phase membrane has no diffuse layer along it to exclude
        band = BAND_WIDTHS * w if phases is not None else 0.0
    band = float(band)
    tol = phase_field_tolerance(eps, xi, h)
    settings = {"band": band, "eps": eps, "xi": xi, "h": h, "tolerance": tol.describe(),
                "tensions": [mat_a.tension, mat_b.tension]}  # fmt: skip
    notes = []
    if phases is None:
        notes.append("one phase: no phase boundary; the conditions are evaluated at cuts "
                     "of the meridian (sigma = 0), where they test its smoothness")
    if grid.geometry == "axisymmetric":
        from .boundary import phase_field_meridian

        m = phase_field_meridian(grid, state[0], state[1] if phases is not None else None)
        resolution = Resolution(eps, w, band, 2)
        bounds = check_meridian(m, mat_a, mat_b, sigma, tol, band, resolution=resolution,
                                pressure=pressure if phases is not None else None)
        if phases is not None and not bounds:
            notes.append("no phase boundary (u = 0) on the phi = 0 meridian")
        report = JumpReport(source, "phase-field", "axisymmetric", state_label, bounds,
                            settings, notes)  # fmt: skip
        neck = None if m.neck_radius is None else resolution.neck(m.neck_radius, "neck radius")
        if neck is not None:
            report.mark_unresolvable(neck)
        return report
    if phases is None:
        raise ValueError("the 3D check needs a two-phase state (a boundary curve)")
    bounds = [check_curve_3d(grid, state[0], state[1], mat_a, mat_b, sigma, tol, band,
                             points)]  # fmt: skip
    settings["points"] = points
    return JumpReport(source, "phase-field", "3d", state_label, bounds, settings, notes)


def check_curve_3d(grid, phi, u, mat_a, mat_b, sigma, tol, band, points=24,
                   step: float | None = None) -> BoundaryReport:  # fmt: skip
    """The conditions at ``points`` stations of the boundary curve of a 3D state, each
    from one-sided fits along the normal section there (analysis/boundary.py)."""
    from .boundary import (
        SPANS_3D,
        boundary_points_3d,
        geodesic_curvature,
        normal_sections,
        section_limits,
    )

    pts, tang, curv, ip, iu, length = boundary_points_3d(grid, phi, u, points)
    step = step or float(np.min(grid.spacing)) / 3.0
    reach = 2 * band + max(SPANS_3D) + 2 * step
    sections = normal_sections(ip, iu, pts, tang, reach, step)
    kappa_g, _ = geodesic_curvature(ip, iu, pts)
    per_point, kgs = [], []
    materials = tuple((m.k, m.C, m.kG) for m in (mat_a, mat_b))
    for sec, kg in zip(sections, kappa_g, strict=True):
        a, b = section_limits(sec, band, materials=materials)
        _plane_geometry(sec, band, a, b)
        kg = float(kg)
        kgs.append(kg)
        per_point.append(evaluate_conditions(a, b, mat_a, mat_b, sigma, tol,
                                             {"kappa_g": kg}))  # fmt: skip
    conds = combine_points(per_point)
    loc = {"points": len(pts), "length": length, "band": float(band),
           "kappa_g_mean": float(np.mean(kgs)),
           "kappa_g_curve_mean": float(np.mean([-c @ s["nu"] for c, s in zip(curv, sections,
                                                                             strict=True)])),
           "radius_mean": float(np.mean(np.hypot(pts[:, 0], pts[:, 1])))}  # fmt: skip
    return BoundaryReport("boundary curve", loc, conds, per_point[0][0].inputs)


def _plane_geometry(sec: dict, band: float, a: Side, b: Side) -> None:
    """Position (in-plane coordinates along nu and n at the station) and tangent angle
    theta of the section, fitted one-sided like the curvatures."""
    from .boundary import DEGREES_3D, SPANS_3D, fit_one_sided

    p = sec["points"] - sec["points"][np.argmin(np.abs(sec["x"]))]
    xn, xc = p @ sec["nu"], p @ sec["normal"]
    d = np.gradient(p, sec["x"], axis=0)
    theta = np.unwrap(np.arctan2(d @ sec["normal"], d @ sec["nu"]))
    for side, target in ((-1, a), (1, b)):
        for q, y in (("xn", xn), ("xc", xc), ("theta", theta)):
            f = fit_one_sided(sec["x"], y, side, band, SPANS_3D, DEGREES_3D)
            target.values[q], target.errors[q] = f.value, f.error
