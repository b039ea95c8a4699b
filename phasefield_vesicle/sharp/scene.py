"""``model = "sharp"`` scenes: check the keys, dispatch to the case's solver, write the
result (:mod:`.results`) and ``summary.json``. Plots: :mod:`phasefield_vesicle.viz.sharp`.

Every continuation goes through :func:`.continuation.follow` (step halving on failure).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Scene, scene_text
from ..errors import ConfigError
from ..io.atomic import _jsonable, write_json
from .continuation import follow
from .results import load_result, write_result
from .solution import SharpSolution

__all__ = ["case_of", "load_result", "run_scene", "solve_scene"]


def _need(scene: Scene, ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(scene.source, key, message)


def _branch(scene: Scene) -> str:
    b = scene.sharp.branch
    if b is None:
        b = scene.membrane.initial if scene.membrane.initial != "sphere" else "prolate"
    return b


def _values(scene: Scene, default_start: float) -> list[float]:
    sh = scene.sharp
    _need(
        scene,
        sh.stop is not None,
        "sharp.stop",
        f"continuation in {sh.continuation} needs a stop value",
    )
    start = default_start if sh.start is None else sh.start
    return [float(x) for x in np.linspace(start, sh.stop, sh.points)]


def _allowed(scene: Scene, choices: tuple[str, ...]) -> None:
    sh = scene.sharp
    _need(
        scene,
        sh.continuation in ("none", *choices),
        "sharp.continuation",
        f"case '{case_of(scene)}' continues in one of {', '.join(choices)}, not "
        f"'{sh.continuation}'",
    )


def _cut_at_neck(sols: list[SharpSolution], stop_neck: float) -> list[SharpSolution]:
    if stop_neck <= 0:
        return sols
    for i, s in enumerate(sols):
        if s.neck_radius is not None and s.neck_radius < stop_neck:
            return sols[: i + 1]
    return sols


def case_of(scene: Scene) -> str:
    """The sharp case: [sharp] case, or 'two-phase' for a scene with [phases]."""
    if scene.phases is not None and scene.sharp.case == "closed":
        return "two-phase"
    return scene.sharp.case


def _closed(scene: Scene) -> tuple[list[SharpSolution], list[float] | None, dict]:
    from .closed import solve_closed

    m, sh = scene.membrane, scene.sharp
    _allowed(scene, ("reduced_volume",))
    kw = dict(
        spontaneous_curvature=m.spontaneous_curvature,
        bending_modulus=m.bending_modulus,
        tol=sh.tolerance,
    )
    if sh.continuation == "none":
        if sh.pressure is None:
            _need(
                scene,
                m.reduced_volume is not None,
                "membrane.reduced_volume",
                "a closed sharp vesicle needs reduced_volume (or sharp.pressure)",
            )
        v = None if sh.pressure is not None else m.reduced_volume
        return [solve_closed(v, _branch(scene), pressure=sh.pressure, **kw)], None, {}
    values = _values(scene, m.reduced_volume or 0.95)
    sols = _continue(
        solve_closed(values[0], _branch(scene), **kw),
        lambda v, prev: solve_closed(v, _branch(scene), guess=prev, **kw),
        values,
        "reduced_volume",
    )
    return _cut_at_neck(sols, sh.stop_neck), values, {}


def _continue(
    first: SharpSolution,
    step: Callable[[float, SharpSolution], SharpSolution],
    values: list[float],
    name: str,
) -> list[SharpSolution]:
    """``first`` (at values[0]) and the solutions at values[1:], each started from the
    previous one by :func:`.continuation.follow`."""
    path = follow(step, first, values[0], values[1:], name)
    return [first, *(sol for _, sol in path)]


def _two_phase(scene: Scene):
    from .twophase import budding_path, solve_two_phase

    m, sh, ph = scene.membrane, scene.sharp, scene.phases
    _allowed(scene, ("line_tension", "boundary_radius"))
    _need(scene, ph is not None, "[phases]", "a two-phase sharp scene needs a [phases] section")
    k, c = ph.bending_modulus, ph.spontaneous_curvature
    v = None if sh.pressure is not None else m.reduced_volume
    if sh.pressure is None:
        _need(
            scene,
            v is not None,
            "membrane.reduced_volume",
            "a two-phase vesicle needs reduced_volume (or sharp.pressure)",
        )
    kw = dict(
        bending_modulus=tuple(k),
        spontaneous_curvature=tuple(c),
        gaussian_modulus=tuple(ph.gaussian_modulus),
        branch=_branch(scene),
    )
    if sh.continuation == "none":
        return (
            [
                solve_two_phase(
                    v,
                    ph.fraction,
                    ph.line_tension,
                    pressure=sh.pressure,
                    tol=sh.tolerance,
                    **kw,
                )
            ],
            None,
            {},
        )
    _need(
        scene,
        sh.pressure is None,
        "sharp.pressure",
        "two-phase continuation runs at fixed volume; drop sharp.pressure",
    )
    if sh.continuation == "boundary_radius":
        _need(
            scene,
            sh.start is None,
            "sharp.start",
            "a boundary_radius path starts at "
            "the radius of the sharp.line_tension shape; give only sharp.stop",
        )
        first = solve_two_phase(v, ph.fraction, ph.line_tension, tol=sh.tolerance, **kw)
        values = _values(scene, first.boundary_radius)
        sols = budding_path(
            v,
            ph.fraction,
            values[1:],
            start_line_tension=ph.line_tension,
            tol=sh.tolerance,
            **kw,
        )
        sols = [first, *sols]
    else:
        values = _values(scene, ph.line_tension)
        sols = _continue(
            solve_two_phase(v, ph.fraction, values[0], tol=sh.tolerance, **kw),
            lambda sig, prev: solve_two_phase(
                v, ph.fraction, sig, guess=prev, tol=sh.tolerance, **kw
            ),
            values,
            "line_tension",
        )
    return _cut_at_neck(sols, sh.stop_neck), values[: len(sols)], {}


def _endocytosis(scene: Scene):
    from .endocytosis import endocytosis_path

    sh = scene.sharp
    _allowed(scene, ("sbar0",))
    values = [sh.sbar0] if sh.continuation == "none" else _values(scene, sh.sbar0)
    sols = endocytosis_path(
        values,
        sh.alpha,
        sh.beta,
        sh.total_arclength,
        sh.tolerance,
        stop_neck=sh.stop_neck or None,
    )
    extra = {}
    if sh.continuation != "none":
        extra["closing_sbar0"] = (
            sols[-1].params["sbar0"]
            if sols[-1].neck_radius is not None
            and sh.stop_neck
            and sols[-1].neck_radius < sh.stop_neck
            else None
        )
    return sols, (values[: len(sols)] if sh.continuation != "none" else None), extra


def _adhesion(scene: Scene):
    from .adhesion import adhesion_path, detachment_force

    sh = scene.sharp
    _allowed(scene, ("contact_area",))
    if sh.continuation == "none":
        return adhesion_path([sh.contact_area], sh.sigmabar, sh.tolerance), None, {}
    values = _values(scene, sh.contact_area)
    sols = adhesion_path(values, sh.sigmabar, sh.tolerance)
    fmax, amax = detachment_force(sols, sh.sigmabar, sh.tolerance)
    forces = [s.params["pole_force"] for s in sols]
    interior = 0 < int(np.argmax(forces)) < len(forces) - 1
    return (
        sols,
        values,
        {
            "detachment_force": fmax if interior else None,
            "detachment_contact_area": amax if interior else None,
            "max_pole_force_on_path": max(forces),
        },
    )


def _edge(scene: Scene):
    from .edge import solve_edge

    m, sh = scene.membrane, scene.sharp
    _allowed(scene, ("reduced_volume", "wetting"))
    gamma = math.radians(sh.anchoring_angle)
    kw = dict(
        bending_modulus=m.bending_modulus,
        spontaneous_curvature=m.spontaneous_curvature,
        tol=sh.tolerance,
    )
    if sh.continuation == "none":
        return [solve_edge(sh.edge_volume, gamma, sh.wetting, **kw)], None, {}
    if sh.continuation == "wetting":
        values = _values(scene, sh.wetting)
        sols = _continue(
            solve_edge(sh.edge_volume, gamma, values[0], **kw),
            lambda w, prev: solve_edge(sh.edge_volume, gamma, w, guess=prev, **kw),
            values,
            "wetting",
        )
        return sols, values, {}
    from .edge import cap_volume

    values = _values(scene, sh.edge_volume or cap_volume(gamma))
    sols = _continue(
        solve_edge(values[0], gamma, sh.wetting, **kw),
        lambda v, prev: solve_edge(v, gamma, sh.wetting, guess=prev, **kw),
        values,
        "reduced_volume",
    )
    return sols, values, {}


CASES = {
    "closed": _closed,
    "two-phase": _two_phase,
    "endocytosis": _endocytosis,
    "adhesion": _adhesion,
    "edge": _edge,
}


def solve_scene(scene: Scene) -> tuple[list[SharpSolution], list[float] | None, dict]:
    """The solutions of a sharp scene: one, or one per continuation point."""
    return CASES[case_of(scene)](scene)


def run_scene(scene: Scene, out_dir: str | Path) -> dict:
    """Solve a ``model = "sharp"`` scene; write out_dir/result.h5 and summary.json.

    Raises :class:`~phasefield_vesicle.errors.RunFailed` (nothing written) when a BVP
    does not converge, :class:`ConfigError` for inconsistent keys.
    """
    t0 = time.perf_counter()
    sols, values, extra = solve_scene(scene)
    wall = time.perf_counter() - t0
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    final = sols[-1]
    fig = final.figures()
    summary: dict[str, Any] = {
        "scene": scene.name,
        "model": "sharp",
        "geometry": "axisymmetric",
        "case": case_of(scene),
        "energy": final.energy,
        "energy_unit": "k",
        "reduced_volume": final.reduced_volume,
        "area": final.area,
        "volume": final.volume,
        "converged": True,
        "wall_seconds": wall,
        **{k: v for k, v in fig.items() if k not in ("case", "energy")},
        **extra,
    }
    if values is not None:
        summary["continuation"] = {
            "parameter": scene.sharp.continuation,
            "values": list(values[: len(sols)]),
            "energy": [s.energy for s in sols],
            "neck_radius": [s.neck_radius for s in sols],
        }
        if case_of(scene) == "adhesion":
            summary["continuation"]["pole_force"] = [s.params["pole_force"] for s in sols]
        if case_of(scene) == "two-phase":
            summary["continuation"]["line_tension"] = [
                s.params["line_tension"] for s in sols
            ]
            summary["continuation"]["boundary_radius"] = [s.boundary_radius for s in sols]
    parameter = None if values is None else (scene.sharp.continuation, values)
    write_result(out / "result.h5", scene_text(scene), case_of(scene), sols, parameter)
    write_json(out / "summary.json", summary)
    return json.loads(json.dumps(_jsonable(summary)))
