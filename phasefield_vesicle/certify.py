"""``phasefield-vesicle check DIR --refine``: an equilibrium certified by refinement.

The stored equilibrium, at interface widths (eps, xi), is carried to (eps, xi) / sqrt 2
and (eps, xi) / 2 at the same eps / h (the signed distances atanh(phi) sqrt2 eps and
atanh(u) sqrt2 xi are interpolated and the profiles rebuilt at the new widths), relaxed
there from that warm start to the scene's steady state (each level starts from the
equilibrium of the level before it, the nearest in width), and checked at every level
(:mod:`phasefield_vesicle.check`, eq. 52-54). Against w = max(eps, xi), each
condition's residual gives a measured order, the least-squares slope of log |r| against
log w over the levels where the state resolves it.

Verdict: **certified** (exit 0) when every condition passes at the finest level and
every residual resolvable at two or more levels falls at order >= MIN_ORDER (a residual
within SIGNIFICANT = 3 fit errors, or below SETTLED = 0.1 of its tolerance, at every
such level is at the noise floor and needs no order);
**FAIL** (exit 1) when a condition fails at the finest level or its residual does not
fall; **unresolvable** (exit 4) when the finest level still cannot decide a condition,
or a refined run stopped short of its steady state (its residuals decide nothing).
The refined runs are kept in ``DIR/refine/`` and reused by a later call, and the
certificate is written to ``DIR/refine/certificate.json``.

For an axisymmetric two-phase scene the sharp solver's solution of the same scene
(``DIR/refine/sharp``, solved once) is the independent truth: per level and condition,
:func:`~.analysis.jumps.distance_bound` bounds |r| by the distance of the one-sided
values and tensions from the sharp ones (exactly, not to first order), and the bound's
order is measured like the residual's. A residual that does not fall at MIN_ORDER is
certified if its bound does: then it is O(w^p) with p the bound's order. This decides
a row that balances terms converging at different orders, whose sum falls slowly or
changes sign before it reaches its asymptotic order (budding's conormal row: each of
its terms approaches the sharp value at order >= 1, the row at 0.61 over the levels
this machine holds; docs/theory.md). A state that approaches another equilibrium than
the sharp one keeps a bound that does not fall, and its FAIL; a row that passes
otherwise while its bound does not fall keeps its pass, with a note saying so.

At fixed eps / h a residual holds an O((h / eps)^2) part of the discrete profile that
does not fall with w: it stalls once the O(w) part is below it. ``spacing`` (``check
--refine --spacing S``) adds one level, the finest width on S times the cells (eps / h
times S), relaxed from the finest level. A residual that does not fall at MIN_ORDER
with w is then certified if it falls from the finest level to this one at order
MIN_ORDER or more in h, beyond its fit errors: its stall is the grid's. The spacing
level is then the finest level: every condition must pass there.

``h_exponent`` P (``check --refine --h-exponent P``, 1 <= P <= 2) refines the cells
faster than the widths, h proportional to w^P: eps / h grows as w^(1 - P), and the
grid's part falls as (h / eps)^2 ~ w^(2 (P - 1)), at order 1 for P = 1.5 (the cells
grow 2^(P d / 2) a level in d dimensions instead of 2^(d / 2)). The levels' orders then
measure the approach to the sharp limit itself, not to the discrete model at one
eps / h; on a scene whose multipliers are steep in the constraints (the nearly spherical
coat, docs/theory.md) that is the refinement that converges.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .analysis.jumps import EXIT_CODES, JumpReport, distance_bound
from .check import check_result
from .config import Scene, scene_from_dict, scene_to_dict
from .errors import ResultError

#: interface widths of the levels, relative to the stored state's
FACTORS = (1.0, 1.0 / math.sqrt(2.0), 0.5)
def level_factors(count: int) -> tuple[float, ...]:
    """The first ``count`` width factors 1, 1/sqrt2, 1/2, 1/(2 sqrt2), ... (FACTORS for
    3; computed the same way, so that a stored level is recognised and reused)."""
    return tuple(0.5 ** (i // 2) * (1.0 / math.sqrt(2.0) if i % 2 else 1.0)
                 for i in range(count))  # fmt: skip


#: the least measured order at which a residual counts as falling with w
MIN_ORDER = 0.8
#: a residual below this fraction of its tolerance (or within SIGNIFICANT fit errors)
#: at every level is below what the check resolves, and needs no order: at fixed
#: eps / h an O((h / eps)^2) discretization part does not fall with w
SETTLED = 0.1
#: fit errors within which a residual is indistinguishable from zero: the check's own
#: fit_factor (analysis.jumps.Tolerance), so that no order is read off noise
SIGNIFICANT = 3.0


@dataclass
class Level:
    """One refinement level: its widths, grid, run directory and check."""

    factor: float
    eps: float
    xi: float
    cells: tuple[int, ...]
    directory: Path
    report: JumpReport
    steps: int | None = None  # None: the stored state itself
    wall: float = 0.0
    spacing: float = 1.0  # cells relative to the levels' path (certify's spacing)

    @property
    def width(self) -> float:
        return max(self.eps, self.xi)


@dataclass
class Certificate:
    """Residuals of every condition against w over the levels, their orders, the verdict."""

    source: str
    levels: list[Level]
    rows: list[dict[str, Any]] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    h_exponent: float = 1.0  # h ~ w^P along the levels (1: the same eps / h)
    sharp: str = "not sought"  # the sharp solution the distance bounds are taken from

    @property
    def verdict(self) -> str:
        """"pass" (certified), "FAIL" or "unresolvable" (module docstring)."""
        if self.levels[0].report.not_converged is not None:
            return "FAIL"
        if any(lv.report.not_converged is not None for lv in self.levels[1:]):
            return "unresolvable"  # a refined run short of its steady state decides nothing
        statuses = {r["verdict"] for r in self.rows}
        if "FAIL" in statuses or not self.rows:
            return "FAIL"
        return "unresolvable" if "unresolvable" in statuses else "pass"

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.verdict]

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source, "verdict": self.verdict, "min_order": MIN_ORDER,
            "h_exponent": self.h_exponent, "sharp": self.sharp,
            "levels": [{"factor": lv.factor, "eps": lv.eps, "xi": lv.xi, "width": lv.width,
                        "spacing": lv.spacing, "cells": list(lv.cells),
                        "directory": str(lv.directory),
                        "steps": lv.steps, "wall_seconds": lv.wall,
                        "verdict": lv.report.verdict} for lv in self.levels],
            "conditions": self.rows, "reasons": self.reasons,
        }  # fmt: skip

    def table(self) -> str:
        """The text of ``check --refine``."""
        spaced = self.levels[-1].spacing != 1.0
        path = ("at the same eps / h" if self.h_exponent == 1.0 else
                f"with h ~ w^{self.h_exponent:g} (eps / h grows as w^{1 - self.h_exponent:g})")
        lines = [f"certify {self.source}: the stored equilibrium refined {path}"
                 + (f", and its finest width on {self.levels[-1].spacing:g} x the cells"
                    if spaced else "")]
        if self.levels[0].report.not_converged is not None:
            lines.append(f"  not an equilibrium: {self.levels[0].report.not_converged}")
        names = [_level_name(lv.factor, lv.spacing) for lv in self.levels]
        wide = max(7, *map(len, names))
        lines.append(f"  {'level':<{wide}} {'eps':>8} {'xi':>8}  {'cells':<14} {'steps':>6} "
                     f"{'wall':>7}  check")
        for lv, name in zip(self.levels, names, strict=True):
            steps = "stored" if lv.steps is None else str(lv.steps)
            wall = "" if lv.steps is None else f"{lv.wall:.0f} s"
            lines.append(f"  {name:<{wide}} {lv.eps:>8.4g} {lv.xi:>8.4g}  "
                         f"{list(lv.cells)!s:<14} {steps:>6} {wall:>7}  "
                         f"{lv.report.verdict}")
        head = "".join(f"{_head(lv):>12}" for lv in self.levels)
        against = any("order_sharp" in r for r in self.rows)
        lines.append(f"  {'condition':<11}{head}  {'order':>6}"
                     + (f"  {'in h':>6}" if spaced else "")
                     + (f"  {'bound':>6}" if against else "") + "  verdict")
        for r in self.rows:
            if r["condition"] == "boundaries":  # counts, not residuals
                cells = "".join(f"{int(n):>11} " for n in r["residuals"])
            else:
                cells = "".join(f"{_cell(res, st):>12}" for res, st in
                                zip(r["residuals"], r["statuses"], strict=True))
            order = f"{_order(r.get('order')):>6}"
            if spaced:
                order += f"  {_order(r.get('order_h')):>6}"
            if against:
                order += f"  {_order(r.get('order_sharp')):>6}"
            lines.append(f"  {r['condition']:<11}{cells}  {order}  {r['verdict']}"
                         + (f" ({r['note']})" if r.get("note") else ""))
        lines.append("  (u: unresolvable at that level, F: FAIL; residuals are relative"
                     + ("; in h: the order from the finest width to h / S, where the finest"
                        " residual lies beyond 3 fit errors" if spaced else "")
                     + ("; bound: the order of the residual's bound by the distance of its "
                        "inputs from the sharp solution" if against else "") + ")")
        lines.append(f"  sharp solution: {self.sharp}")
        for i, reason in enumerate(self.reasons, 1):
            lines.append(f"  unresolvable ({i}): {reason}")
        word = {"pass": "CERTIFIED", "FAIL": "FAIL", "unresolvable": "UNRESOLVABLE"}
        lines.append(f"  result: {word[self.verdict]}")
        return "\n".join(lines)


def _order(order: float | None) -> str:
    return "-" if order is None else f"{order:.2f}"


def _level_name(factor: float, spacing: float) -> str:
    return _factor(factor) + ("" if spacing == 1.0 else f", h/{spacing:g}")


def _head(lv: Level) -> str:
    """A residual column's head: its width, or h / S for the spacing level."""
    return f"w = {lv.width:.3g}" if lv.spacing == 1.0 else f"h / {lv.spacing:g}"


def _factor(f: float) -> str:
    return {1.0: "1", 0.5: "1/2"}.get(round(f, 12), "1/sqrt2" if abs(f - 0.5**0.5) < 1e-12
                                      else f"{f:.3g}")


def _cell(residual: float, status: str) -> str:
    mark = {"pass": " ", "FAIL": "F", "unresolvable": "u"}[status]
    return f"{abs(residual):.2e}{mark}"


def measured_order(widths: list[float], residuals: list[float]) -> float | None:
    """Least-squares slope of log |r| against log w (None with fewer than two levels)."""
    w, r = np.asarray(widths, float), np.abs(np.asarray(residuals, float))
    ok = r > 0
    if ok.sum() < 2:
        return None
    return float(np.polyfit(np.log(w[ok]), np.log(r[ok]), 1)[0])


def _position(b) -> float:
    """Where a boundary (or cut) lies: its radius, or the mean radius of a 3D curve."""
    loc = b.location
    return float(loc.get("r", loc.get("radius_mean", 0.0)))


def _same_boundaries(levels: list[Level]) -> tuple[list, list[str]]:
    """Per level the boundary that continues the stored state's first one (the nearest in
    radius), and a reason for each level whose number of boundaries differs from the
    stored state's: the refinement relaxed into another composition, so the levels do
    not refine one equilibrium."""
    first = levels[0].report.boundaries
    if not first:
        return [None] * len(levels), []
    ref = _position(first[0])
    chosen, changed = [], []
    for lv in levels:
        bs = lv.report.boundaries
        chosen.append(min(bs, key=lambda b: abs(_position(b) - ref)) if bs else None)
        if len(bs) != len(first):
            where = ", ".join(f"{_position(b):.4g}" for b in bs)
            changed.append(f"level {_factor(lv.factor)} (eps = {lv.eps:.4g}) has {len(bs)} "
                           f"phase boundaries (radii {where}) where the stored state has "
                           f"{len(first)}: the refined run relaxed into another composition, "
                           "so the levels do not refine one equilibrium")
    return chosen, changed


def summarize(levels: list[Level], h_exponent: float = 1.0, sharp: JumpReport | None = None
              ) -> tuple[list[dict[str, Any]], list[str]]:  # fmt: skip
    """Per condition (the boundary that continues the stored state's first one):
    residuals, statuses, order, verdict; a change in the number of boundaries between
    levels is a row of its own that fails (:func:`_same_boundaries`). With ``sharp``
    (the check of the scene's sharp solution) each row also holds its distance bounds
    (:func:`~.analysis.jumps.distance_bound`) and their order."""
    chosen, changed = _same_boundaries(levels)
    against = _sharp_boundary(sharp, chosen)
    bounds_at = None if against is None else [
        distance_bound(b.inputs, against.inputs) if b is not None and "A" in b.inputs
        else None for b in chosen]  # fmt: skip
    per_level = [{c.name: c for c in b.conditions} if b is not None else {}
                 for b in chosen]
    rows, reasons = [], []
    if changed:
        counts = [float(len(lv.report.boundaries)) for lv in levels]
        rows.append({"condition": "boundaries", "residuals": counts, "errors": [0.0] * len(counts),
                     "tolerances": [0.0] * len(counts), "statuses": ["pass"] * len(counts),
                     "order": None, "verdict": "FAIL", "note": "; ".join(changed)})
    for lv in levels[1:]:
        if lv.report.not_converged is not None:
            reasons.append(f"level {_level_name(lv.factor, lv.spacing)} (eps = {lv.eps:.4g}) "
                           f"is not an equilibrium: {lv.report.not_converged}")
    path = [i for i, lv in enumerate(levels) if lv.spacing == 1.0]  # the levels' path
    for name in per_level[-1]:
        conds = [p.get(name) for p in per_level]
        if any(c is None for c in conds):
            continue
        status = [c.status for c in conds]
        resolved = [i for i in path if status[i] != "unresolvable"]
        order = measured_order([levels[i].width for i in resolved],
                               [conds[i].residual for i in resolved])
        noise = all(abs(conds[i].residual) <= max(SIGNIFICANT * conds[i].error,
                                                  SETTLED * conds[i].tolerance)
                    for i in resolved)
        row = {"condition": name, "residuals": [c.residual for c in conds],
               "errors": [c.error for c in conds], "tolerances": [c.tolerance for c in conds],
               "statuses": status, "order": order}
        h_order = _spacing_order(levels, conds, path)
        if h_order is not None:
            row["order_h"] = h_order
        sharp_order = None
        if bounds_at is not None:
            row["bounds"] = bounds = [None if b is None else b[name] for b in bounds_at]
            known = [i for i in resolved if bounds[i] is not None]
            sharp_order = measured_order([levels[i].width for i in known],
                                         [bounds[i] for i in known])
            row["order_sharp"] = sharp_order
        if status[-1] == "unresolvable":
            row["verdict"] = "unresolvable"
            reasons.append(conds[-1].unresolvable_because())
        elif status[-1] == "FAIL":
            row["verdict"] = "FAIL"
        elif len(resolved) < 2:
            row["verdict"], row["note"] = "unresolvable", "resolved at the finest level only"
            reasons.append(f"{name}: resolved at one level only, no order to measure; a "
                           "further level (a smaller factor) decides it")
        elif noise:
            row["verdict"], row["note"] = "pass", "at the noise floor"
        elif order is not None and order >= MIN_ORDER:
            row["verdict"] = "pass"
        elif h_order is not None and h_order >= MIN_ORDER:
            row["verdict"] = "pass"
            row["note"] = (f"stalls at fixed eps / h (order {order or 0.0:.2f}) and falls at "
                           f"order {h_order:.2f} in h at the finest width: the grid's floor")
        elif sharp_order is not None and sharp_order >= MIN_ORDER:
            row["verdict"] = "pass"
            row["note"] = (f"its own order {order or 0.0:.2f}; bounded by its inputs' distance "
                           f"from the sharp solution, which falls at order {sharp_order:.2f}")
        else:
            row["verdict"], row["note"] = "FAIL", f"order below {MIN_ORDER:g}"
            if levels[-1].spacing == 1.0 and h_exponent == 1.0:
                row["note"] += ("; --spacing 1.5 tells whether the stall is the grid's "
                                "(eps / h is fixed along the levels), --h-exponent 1.5 "
                                "refines past it")
        if row["verdict"] == "pass" and sharp_order is not None and sharp_order < MIN_ORDER:
            row["note"] = ", ".join(filter(None, [row.get("note"), (
                f"its bound falls at order {sharp_order:.2f} only: its inputs have not been "
                "seen to approach the sharp solution")]))  # fmt: skip
        rows.append(row)
    return rows, [r for i, r in enumerate(reasons) if r and r not in reasons[:i]]


def _sharp_boundary(sharp: JumpReport | None, chosen: list):
    """The sharp solution's phase boundary nearest to the stored state's, if phase A
    lies on the same side of both (None without a sharp check or a stored boundary)."""
    ref = chosen[0] if chosen else None
    if sharp is None or ref is None or ref.kind != "boundary" or not sharp.boundaries:
        return None
    best = min(sharp.boundaries, key=lambda b: abs(_position(b) - _position(ref)))
    same = best.location.get("A_side") == ref.location.get("A_side")
    return best if same and best.kind == "boundary" and "A" in best.inputs else None


def _spacing_order(levels: list[Level], conds: list, path: list[int]) -> float | None:
    """Order in h of a residual from the finest fixed-eps/h level to the spacing level
    (the last level, at the same width), if both decide it and the finest one's residual
    lies beyond SIGNIFICANT fit errors; None otherwise."""
    last, finest = len(levels) - 1, path[-1]
    if levels[last].spacing == 1.0 or levels[last].width != levels[finest].width:
        return None
    a, b = conds[finest], conds[last]
    if "unresolvable" in (a.status, b.status) or abs(a.residual) <= SIGNIFICANT * a.error:
        return None
    h = [1.0, levels[finest].spacing / levels[last].spacing]  # cell sizes, relative
    return measured_order(h, [a.residual, max(abs(b.residual), 1e-300)])


# ------------------------------------------------------------------ refined levels
def refined_scene(scene: Scene, factor: float, cells: tuple[int, ...],
                  box: tuple[float, ...], factorization: str | None = None,
                  h_exponent: float = 1.0) -> Scene:  # fmt: skip
    """The scene at widths (eps, xi) x factor on the same box with cells / factor^P
    (P = ``h_exponent``; and the LU ``factorization``, if given: it does not change the
    equilibrium)."""
    data = scene_to_dict(scene)
    if factorization is not None:
        data.setdefault("dynamics", {})["factorization"] = factorization
    grid = data.setdefault("grid", {})
    grid["interface_width"] = scene.grid.interface_width * factor
    grid["cells"] = refined_cells(cells, factor, h_exponent)
    grid["box"] = list(box)
    if scene.phases is not None:
        data["phases"]["interface_width"] = scene.phases.interface_width * factor
    data.setdefault("output", {})["progress"] = True
    return scene_from_dict(data, scene.source)


def refined_cells(cells: tuple[int, ...], factor: float, h_exponent: float = 1.0
                  ) -> list[int]:  # fmt: skip
    """The cells of a level at width factor ``factor``: h ~ w^P, P = ``h_exponent``."""
    return [max(4, round(n / factor**h_exponent)) for n in cells]


def carry_state(grid_from, state: np.ndarray, widths_from: tuple[float, ...], grid_to,
                widths_to: tuple[float, ...]) -> np.ndarray:
    """Each field tanh(d / (sqrt2 w)) rebuilt at a new width on a new grid: its signed
    distance sqrt2 w atanh(field) interpolated (linearly, extrapolated at the edges)."""
    from scipy.interpolate import RegularGridInterpolator

    axes = [np.asarray(a) for a in grid_from.pde_grid.axes_coords]
    points = np.asarray(grid_to.pde_grid.cell_coords).reshape(-1, len(axes))
    out = []
    for f, w0, w1 in zip(state, widths_from, widths_to, strict=True):
        d = math.sqrt(2.0) * w0 * np.arctanh(np.clip(f, -1 + 1e-12, 1 - 1e-12))
        ip = RegularGridInterpolator(axes, d, bounds_error=False, fill_value=None)
        out.append(np.tanh(ip(points).reshape(grid_to.shape) / (math.sqrt(2.0) * w1)))
    return np.stack(out)


def sharp_reference(scene: Scene, out: Path) -> tuple[JumpReport | None, str]:
    """The check of the sharp solution of a two-phase axisymmetric scene, solved into
    ``out`` (reused when it holds the same scene), and what it is; (None, why not) for
    other scenes or where the sharp solver finds none that passes its own check."""
    from .errors import VesicleError
    from .run import run
    from .sharp.scene import case_of

    if scene.scene.geometry != "axisymmetric" or scene.phases is None:
        return None, "none: the sharp solver covers axisymmetric two-phase scenes"
    data = scene_to_dict(scene)
    data["scene"]["model"] = "sharp"
    try:
        sharp = scene_from_dict(data)
        if case_of(sharp) != "two-phase":
            return None, f"none: the sharp case of this scene is {case_of(sharp)!r}"
        if not _reusable(out, sharp):
            run(sharp, out, progress=False, overwrite=True)
        report = check_result(out)
    except (VesicleError, ValueError) as err:  # no sharp solution of this scene
        return None, f"none: {err}"
    if report.verdict != "pass":
        return None, f"none: the sharp solution in {out} does not pass its own check"
    return report, f"{out} (its check passes)"


def _reusable(directory: Path, scene: Scene) -> bool:
    """A finished steady-state run of the same scene is in ``directory``."""
    from .io.results import load_result

    try:
        res = load_result(directory)
        stored = res.scene()
    except Exception:
        return False
    return bool(res.summary.get("converged")) and _physics(stored) == _physics(scene)


def _physics(scene: Scene) -> dict:
    """The scene less the choice of LU, which does not change the equilibrium."""
    data = scene_to_dict(scene)
    data.get("dynamics", {}).pop("factorization", None)
    return data


def certify(directory: str | Path, factors: tuple[float, ...] = FACTORS,
            band: float | None = None, progress: bool = True, stream=sys.stderr,
            spacing: float | None = None, h_exponent: float = 1.0) -> Certificate:
    """Refine, relax and check the stored equilibrium in ``directory`` (module docstring);
    ``spacing`` > 1 adds the finest width on ``spacing`` times its cells; the levels'
    cells grow as w^-P, P = ``h_exponent``."""
    from .dynamics.linear import pardiso_available
    from .io.atomic import _jsonable, write_json
    from .io.results import load_result
    from .plan import step_cost
    from .run import run
    from .scene import build

    directory = Path(directory)
    res = load_result(directory)
    if res.attrs.get("model") != "phase-field":
        raise ResultError(f"{res.path}: --refine certifies phase-field results (a sharp "
                          "result is checked exactly by check alone)")
    if res.checkpoint is None:
        raise ResultError(f"{res.path}: holds no final state to refine")
    scene, grid0 = res.scene(), res.grid_backend()
    widths = _widths(scene)
    cells, box = tuple(grid0.shape), tuple(float(b) for b in res.grid["box"])
    base = check_result(directory, band=band)
    levels = [Level(factors[0], *_eps_xi(widths), cells, directory, base)]
    cert = Certificate(str(directory), levels, h_exponent=h_exponent)
    if base.not_converged is not None:
        cert.rows, cert.reasons = summarize(levels, h_exponent)
        return cert
    pardiso = pardiso_available()
    plans = [(f, 1.0, _plan(scene, f, cells, box, pardiso, h_exponent))
             for f in factors[1:]]  # fmt: skip
    if spacing is not None:  # the finest width on more cells
        denser = tuple(round(n * spacing) for n in cells)
        plans.append((factors[-1], spacing,
                      _plan(scene, factors[-1], denser, box, pardiso, h_exponent)))
    stored_steps = int(res.summary.get("steps") or res.checkpoint["step"] or 50)
    if progress and stream is not None:
        which = ("PARDISO from 50 000 unknowns" if pardiso else
                 "SuperLU (pip install 'phasefield-vesicle[pardiso]' is faster)")
        print(f"  linear solve of the refined levels: {which}", file=stream)
        total = 0.0
        for f, h, sc in plans:
            cost = step_cost(build(sc))[0]
            total += cost * stored_steps
            print(f"  level {_level_name(f, h)}: eps = {sc.grid.interface_width:.4g}, cells "
                  f"{list(sc.grid.cells)}, about {cost:.2f} s a step", file=stream)
        print(f"  estimate: up to {total:.0f} s (at most the stored run's {stored_steps} "
              "steps per level from the warm start)", file=stream)
    source = (grid0, np.asarray(res.state(), float), widths)
    for f, h, sc in plans:
        out = directory / "refine" / level_directory(f, h, h_exponent)
        t0 = time.perf_counter()
        if not _reusable(out, sc):
            setup = build(sc)
            warm = setup.model.onto_constraints(carry_state(*source, setup.grid,
                                                            _widths(sc)))
            run(sc, out, progress=progress, state=warm, overwrite=True)
        done = load_result(out)
        summary = done.summary
        source = (done.grid_backend(), np.asarray(done.state(), float), _widths(sc))
        levels.append(Level(f, *_eps_xi(_widths(sc)), tuple(sc.grid.cells), out,
                            check_result(out, band=None if band is None else band * f),
                            int(summary.get("steps", 0)), time.perf_counter() - t0, h))
    if progress and stream is not None and scene.phases is not None:
        print("  the sharp solution of the same scene, for the distance bounds: "
              f"{directory / 'refine' / 'sharp'}", file=stream)
    sharp, cert.sharp = sharp_reference(scene, directory / "refine" / "sharp")
    cert.rows, cert.reasons = summarize(levels, h_exponent, sharp)
    write_json(directory / "refine" / "certificate.json", _jsonable(cert.to_dict()))
    return cert


#: unknowns from which a refined level is factorized by PARDISO (when installed): on
#: the two-field grids of benchmarks/results/factorization.csv its LDL^T is 1.4x faster
#: than SuperLU at 31 104 unknowns (0.28 s against 0.40 s) and 2.0x at 62 220, where
#: the solves' overheads no longer weigh
PARDISO_FROM = 50_000


def level_directory(factor: float, spacing: float = 1.0, h_exponent: float = 1.0) -> str:
    """A level's run directory under DIR/refine: w<factor>[_p<P>][_h<S>]."""
    return (f"w{factor:.4f}" + ("" if h_exponent == 1.0 else f"_p{h_exponent:g}")
            + ("" if spacing == 1.0 else f"_h{spacing:g}"))


def _plan(scene: Scene, factor: float, cells: tuple[int, ...], box: tuple[float, ...],
          pardiso: bool, h_exponent: float) -> Scene:  # fmt: skip
    """A level's scene, factorized by PARDISO from PARDISO_FROM unknowns if installed
    (otherwise by the scene's own choice)."""
    fields = 1 if scene.phases is None else 2
    unknowns = fields * math.prod(refined_cells(cells, factor, h_exponent))
    lu = "pardiso" if pardiso and unknowns >= PARDISO_FROM else None
    return refined_scene(scene, factor, cells, box, lu, h_exponent)


def _eps_xi(widths: tuple[float, ...]) -> tuple[float, float]:
    return widths[0], (widths[1] if len(widths) > 1 else 0.0)


def _widths(scene: Scene) -> tuple[float, ...]:
    """(eps[, xi]): the widths of the state's fields."""
    eps = scene.grid.interface_width
    return (eps,) if scene.phases is None else (eps, scene.phases.interface_width)
