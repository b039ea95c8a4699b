"""The controller: the time loop, and the summary of a run.

The loop (:func:`run_imex`; the explicit stepper's in dynamics/explicit.py) steps and
hands every accepted state to the :class:`Recorder`, whose trackers (trackers/) watch
it: guards, measures, pinch-off, topology, stop rules, storage, progress
(docs/numerics.md, "The time loop"). A run advances the scene's gradient flow until a
stop rule fires:

* ``steady state``: the relative dissipation rate ||G_proj||^2 / E_scale of the
  constrained flow (dynamics/imex.py: ``equilibrium_multipliers``) is below the scene's
  ``tolerance`` for three accepted steps in a row — the same measure for every stepper.
  E_scale = k_max max(|E|, 4 pi k_max) (:func:`relative_rate`): relative to the energy,
  never to less than the 4 pi k of a sphere of the stiffest phase, in the scene's own
  time unit, so that it cannot vanish with k (max(|E|, 1) made k = 1e-300 "converged"
  at once);
* ``t_end``, ``max_steps`` or ``wall_limit`` (wall-clock seconds, over all resumes) reached
  (``resume_run`` continues such a run with new stop rules);
* ``interrupted (SIGINT)`` / ``(SIGTERM)`` or ``failed`` (repeated rejection, NaN): the
  last good state is kept as the checkpoint and the run exits non-zero. A signal is
  acted on between steps, never inside a write (signals.py); the interrupted run's
  resume reaches the uninterrupted end state bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import signals
from .config import Scene, scene_text
from .dynamics import TABLEAUX, DtController, IMEXStepper
from .errors import ConfigError, Interrupted, RunFailed
from .io.results import Result, ResultWriter
from .model import Evaluation
from .scene import Setup, build, stiffness
from .surface_targets import SurfaceTargets
from .trackers import (
    Events,
    FiniteGuard,
    Measures,
    PinchWatch,
    Progress,
    Step,
    StopRules,
    Storage,
    TopologyWatch,
    Trackers,
    WallGuard,
    relative_rate,
)


class Recorder:
    """The controller's side of the trackers (trackers/): every accepted state becomes a
    :class:`~phasefield_vesicle.trackers.Step` that the trackers watch in their order
    (guards, measures, pinch-off, topology, stop rules, storage, progress); the stop
    rules are theirs, and so is the end of the run (:meth:`finish`)."""

    def __init__(self, setup: Setup, writer: ResultWriter | None, progress: Progress):
        self.setup, self.writer, self.progress = setup, writer, progress
        self.clock = progress.clock
        self.events = Events()
        self.measures = Measures(setup)
        self.trackers = Trackers([
            self.clock, self.events, FiniteGuard(), WallGuard(setup.grid), self.measures,
            PinchWatch(setup, self.events), TopologyWatch(setup, self.events),
            StopRules(setup.scene, self.clock, self.events),
        ])
        if writer is not None:  # the checkpoint holds every tracker's counters
            self.trackers.append(Storage(writer, setup.scene, self.trackers.saved))
        self.trackers.append(progress)
        self.last: Step | None = None

    def restore(self, checkpoint: dict) -> None:
        """Continue the counters of an interrupted run."""
        self.trackers.restore(checkpoint)

    def resume_from(self, checkpoint: dict, dt: float, loop: dict, rejected: int) -> None:
        """The checkpoint as the last accepted step (with the last row of the series)."""
        row = {k: v[-1] for k, v in self.writer.series.items()} if self.writer else {}
        self.last = Step(int(checkpoint["step"]), float(checkpoint["t"]), dt,
                         checkpoint["state"], rejected=rejected, loop=loop,
                         multipliers=checkpoint["multipliers"], row=row)

    def record(self, step: int, t: float, dt: float, state: np.ndarray, ev: Evaluation,
               rejected: int = 0, loop: dict | None = None,
               decrement: float = np.nan) -> float:
        """Hand an accepted state to the trackers; ``loop`` is what a resume needs besides
        the state (the next dt, the stepper's warm-start multipliers), ``decrement`` the
        Newton decrement of the step that led to it. Returns its rate."""
        accepted = Step(step, t, dt, state, ev, rejected, loop or {}, decrement=decrement)
        self.trackers.handle(accepted)
        self.last = accepted
        return accepted.rate

    def stop_reason(self, t: float, step: int) -> str | None:
        return self.trackers.stop_reason(t, step)

    def restart_steady(self) -> None:
        """Count the steady steps anew (the targets moved: surface_targets.py)."""
        for tracker in self.trackers:
            if isinstance(tracker, StopRules):
                tracker.restart()

    def finish(self, reason: str, wall: float, extra: dict) -> dict:
        """The trackers' last look, the summary, and the stored end (final snapshot,
        checkpoint, summary); returns the summary."""
        reason = self.trackers.conclude(self.last, reason)
        extra = {**extra, "events": self.events.items}
        summary = make_summary(self.setup, self.last, reason, wall, self.measures.drift, extra)
        self.trackers.finalize(self.last, summary)
        return summary


def make_summary(setup: Setup, last: Step, reason: str, wall: float, drift: float,
                 extra: dict) -> dict:
    """The run's figures (docs/summary.md lists every key). ``energy`` is the energy of the
    phi = 0 surface, the estimate of the sharp-limit energy; ``energy_diffuse`` is the
    functional the flow decreases."""
    scene, row = setup.scene, last.row
    sharp = sharp_summary(setup, last.state)
    if "energy_adhesion" in row:  # the diffuse adhesion term: -w x contact area in the limit
        sharp["energy_parts"]["adhesion"] = row["energy_adhesion"]
        sharp["energy"] += row["energy_adhesion"]
    summary = {
        "scene": scene.name,
        "model": scene.scene.model,
        "geometry": scene.scene.geometry,
        "stepper": scene.dynamics.stepper,
        "energy": sharp.pop("energy"),
        "energy_parts": sharp.pop("energy_parts"),
        "energy_diffuse": row["energy"],
        "energy_parts_diffuse": {k[7:]: v for k, v in row.items() if k.startswith("energy_")},
        "reduced_volume_target": setup.reduced_volume,
        "area_diffuse": row["area"],
        "volume_diffuse": row["volume"],
        "constraint_drift": drift,
        "tension": row["tension"],
        "pressure": row["pressure"],
        "multipliers": {k[11:]: v for k, v in row.items() if k.startswith("multiplier_")},
        "rate": row["rate"],
        "decrement": _finite_or_none(row.get("decrement", np.nan)),
        "residual": row["residual"],
        "steps": last.step,
        "t_final": last.t,
        "wall_seconds": wall,
        "converged": reason == "steady state",
        "stop_reason": reason,
        **extra,
    }
    summary.update(sharp)
    summary.update(substrate_summary(setup, last))
    return summary


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def substrate_summary(setup: Setup, last: Step) -> dict:
    """Contact area and radius of an adhering vesicle (the area within the potential's
    range, model/substrate.py), and the pole force Fbar = F / (2 pi), F = -mu (eq. 51)."""
    out = {}
    for term in setup.model.terms:
        if term.name == "adhesion":
            area = term.contact_area(last.state)
            out.update(contact_area=area, contact_radius=float(np.sqrt(area / np.pi)))
    mu = last.row.get("multiplier_pole_height")
    if mu is not None:
        out["pole_force"] = -float(mu) / (2 * np.pi)
    return out


def sharp_summary(setup: Setup, state: np.ndarray) -> dict:
    """Energy (and its parts), area, volume, reduced volume of the phi = 0 surface (and,
    with two phases, the domain boundaries on it: fraction, boundary radius, line length),
    the neck radius and whether the phase field resolves it."""
    from .analysis import surface
    from .analysis.jumps import NECK_WIDTHS
    from .analysis.phases import measure_phases

    scene, grid = setup.scene, setup.grid
    if scene.phases is None:
        measure = (surface.measure_axisymmetric if grid.geometry == "axisymmetric"
                   else surface.measure_3d)
        bending = setup.model.term("bending")
        c = bending.c.reshape(grid.shape) if np.ptp(bending.c) else float(bending.c[0])
        m = measure(grid, state[0], bending_modulus=scene.membrane.bending_modulus,
                    spontaneous_curvature=c)
        out, parts = {}, {"bending": m.bending_energy}
    else:
        m, out = measure_phases(grid, state, scene.phases, scene.grid.interface_width)
        parts = {"bending": m.bending_energy, "line": out.pop("energy_line")}
        if "energy_gaussian" in out:
            parts["gaussian"] = out.pop("energy_gaussian")
    neck = m.neck_radius
    resolvable = NECK_WIDTHS * scene.grid.interface_width
    return {
        "energy": float(sum(parts.values())),
        "energy_parts": parts,
        **out,
        "area": m.area,
        "volume": m.volume,
        "reduced_volume": m.reduced_volume,
        "components": m.components,
        "neck_radius": neck,
        "neck_resolved": None if neck is None else bool(neck >= resolvable),
    }


def result_attrs(setup: Setup) -> tuple[dict, dict]:
    """HDF5 root attributes and grid description of a run."""
    scene, grid = setup.scene, setup.grid
    attrs = {
        "model": scene.scene.model,
        "geometry": scene.scene.geometry,
        "fields": list(setup.model.fields),
        "scene_toml": scene_text(scene),
    }
    info = {
        "geometry": scene.scene.geometry,
        "cells": list(grid.shape),
        "spacing": list(grid.spacing),
        "box": [float(b[1] - b[0]) for b in grid.pde_grid.axes_bounds],
    }
    for i, c in enumerate(grid.pde_grid.axes_coords):
        info[f"axis_{i}"] = np.asarray(c)
    return attrs, info


def linear_part(scene: Scene) -> str:
    linear = scene.dynamics.linear
    if linear == "auto":
        return "jacobian" if scene.scene.geometry == "axisymmetric" else "stabilized"
    return linear


def run(scene: Scene, out_dir: str | Path | None = None, progress: bool | None = None,
        resume: Result | None = None, state: np.ndarray | None = None,
        return_state: bool = False, overwrite: bool = False):
    """Run a scene to its stop rule; write ``out_dir`` if given; return the summary.

    With ``resume`` (a stored result with a checkpoint) the run continues from the
    checkpoint, appending to the same result, and ends where an uninterrupted run would.
    ``state`` starts the flow from a given state instead of the scene's initial one (for
    continuation in a parameter); the constraints keep the values of the scene's own
    initial field. With ``return_state`` the final state is returned too. A directory
    that holds a result is refused unless ``overwrite`` (or ``resume``) is given.
    """
    if scene.scene.model == "sharp":
        return _run_sharp(scene, out_dir, return_state, overwrite)
    setup = build(scene)
    if state is not None:
        setup.state = np.array(state, dtype=float)
    with signals.stop_requests():  # from the first write on (the writer's grid file)
        writer = None
        if out_dir is not None:
            attrs, info = result_attrs(setup)
            writer = ResultWriter(Path(out_dir), attrs, info, overwrite=overwrite,
                                  resume=resume is not None)
        show = scene.output.progress if progress is None else progress
        rec = Recorder(setup, writer,
                       Progress(show, scene.dynamics.t_end, scene.dynamics.tolerance,
                                k_max=stiffness(scene)))
        start = None
        if resume is not None:
            start = resume.checkpoint
            if writer is not None:
                writer.restore(resume)
            rec.restore(start)
        if scene.dynamics.stepper == "explicit":
            from .dynamics.explicit import run_explicit

            driver = run_explicit
        else:
            driver = run_imex
        try:
            summary = _drive(driver, setup, rec, start, out_dir)
        finally:
            if writer is not None:
                writer.close()  # the directory lock
    return (summary, rec.last.state) if return_state else summary


def _drive(driver, setup: Setup, rec: Recorder, start: dict | None, out_dir) -> dict:
    """Run the loop; a failed or interrupted run still stores its last state. SIGINT and
    SIGTERM (noted since :func:`run` entered ``signals.stop_requests``) are acted on
    between steps, never inside a write (signals.py)."""
    try:
        reason, extra = driver(setup, rec, start)
    except RunFailed as err:
        if rec.last is not None:
            rec.finish(f"failed: {err}", rec.clock.elapsed(), {})
        raise
    except Interrupted as err:
        if rec.last is not None:
            rec.finish(f"interrupted ({err.name})", rec.clock.elapsed(), {})
        raise _interrupted(err, rec, out_dir) from None
    except KeyboardInterrupt:  # raised by a caller's own handler: the same, re-raised
        if rec.last is not None:
            rec.finish("interrupted (SIGINT)", rec.clock.elapsed(), {})
        raise
    summary = rec.finish(reason, rec.clock.elapsed(), extra)
    try:
        signals.check()  # a signal while the run was finishing: report it all the same
    except Interrupted as err:
        raise Interrupted(err.signum, f"{err.name} arrived as the run finished: the "
                          f"result in {out_dir} is complete ({reason})") from None
    return summary


def _interrupted(err: Interrupted, rec: Recorder, out_dir) -> Interrupted:
    """The one line of an interrupted run: where it stopped and how to resume."""
    if rec.last is None or out_dir is None:
        return err
    return Interrupted(err.signum, f"interrupted by {err.name} at step "
                       f"{rec.last.step} (t = {rec.last.t:.6g}); the last checkpoint "
                       f"is kept: resume with 'phasefield-vesicle run --resume {out_dir}'")


def _run_sharp(scene: Scene, out_dir: str | Path | None, return_state: bool,
               overwrite: bool):
    """The sharp model's run (sharp/scene.py), into a temporary directory without
    ``out_dir``; its "state" is the final meridian."""
    import tempfile

    from .errors import ResultError
    from .io.results import holds_result
    from .sharp import load_result as load_sharp
    from .sharp import run_scene

    if out_dir is not None and holds_result(out_dir) and not overwrite:
        raise ResultError(f"{out_dir}: holds a result already (pass --overwrite to replace it)")
    with tempfile.TemporaryDirectory() as tmp:
        where = tmp if out_dir is None else out_dir
        summary = run_scene(scene, where)
        return (summary, load_sharp(where)["final"]) if return_state else summary


#: What ``run --resume DIR --set`` may change: the stop rules and the output keys.
RESUMABLE_SETTINGS = {"dynamics.max_steps", "dynamics.t_end", "dynamics.wall_limit",
                      "dynamics.tolerance", "output.every", "output.checkpoint_seconds",
                      "output.progress"}


def resume_run(directory: str | Path, progress: bool | None = None,
               overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """Continue the run stored in ``directory`` (``run --resume DIR``): an interrupted
    one as it was, a finished one with new stop rules (``overrides``, only the keys in
    ``RESUMABLE_SETTINGS``). The summary lists each leg."""
    import tomllib

    from .config import apply_overrides, dumps, scene_from_dict
    from .errors import ResultError, UsageError
    from .io.atomic import write_json
    from .io.results import load_result

    result = load_result(directory)
    if result.checkpoint is None:
        raise ResultError(f"{result.path}: holds no checkpoint to resume from")
    bad = [o for o in overrides if o.partition("=")[0].strip() not in RESUMABLE_SETTINGS]
    if bad:
        raise UsageError(f"--resume --set {bad[0]}: only the stop rules and output keys may "
                         f"change ({', '.join(sorted(RESUMABLE_SETTINGS))})")
    previous = result.summary
    reason = previous.get("stop_reason") or ""
    if previous and not reason.startswith(("failed", "interrupted")) and not overrides:
        raise ResultError(f"{directory}: the run already finished ({reason}); continue it "
                          "with new stop rules, e.g. --set dynamics.max_steps=N")
    source = str(result.path)
    scene = result.scene()
    if overrides:
        data = apply_overrides(tomllib.loads(scene.text), overrides, source)
        scene = scene_from_dict(data, source, dumps(data))
        if any(o.startswith("dynamics.tolerance") for o in overrides):
            result.checkpoint["steady"] = 0  # counted against the old tolerance
    summary = run(scene, directory, progress=progress, resume=result)
    if previous:
        legs = previous.get("legs") or [_leg(previous, [])]
        summary["legs"] = [*legs, _leg(summary, list(overrides))]
        write_json(Path(directory) / "summary.json", summary)
    return summary


def _leg(summary: dict, overrides: list[str]) -> dict:
    return {"steps": summary.get("steps"), "t_final": summary.get("t_final"),
            "stop_reason": summary.get("stop_reason"),
            "wall_seconds": summary.get("wall_seconds"), "set": overrides}


def _require_pardiso(scene: Scene) -> None:
    from .dynamics.linear import pardiso_available

    if not pardiso_available():
        raise ConfigError(scene.source, "dynamics.factorization", "'pardiso' needs pypardiso "
                          "and Intel MKL (pip install 'phasefield-vesicle[pardiso]'); "
                          "allowed without them: 'superlu'")


def run_imex(setup: Setup, rec: Recorder, start: dict | None = None) -> tuple[str, dict]:
    """The adaptive IMEX loop: step, accept or reject, record, until a stop rule."""
    d = setup.scene.dynamics
    model = setup.model
    linear = linear_part(setup.scene)
    if linear == "jacobian" and d.factorization == "pardiso":
        _require_pardiso(setup.scene)
    stepper = IMEXStepper(model, TABLEAUX[d.scheme], linear, d.constraint_tolerance,
                          factorization=d.factorization)
    ctrl = DtController(d.dt or 1e-4, d.dt_max)
    surface = SurfaceTargets(setup) if d.surface_constraints else None
    x, t, step = setup.state, 0.0, 0
    if start is not None:
        if surface is not None:
            surface.restore(start.get("surface_targets", []))
        x, t, step = start["state"], float(start["t"]), int(start["step"])
        ctrl.dt, ctrl.total_rejections = float(start["dt_next"]), int(start["rejected"])
        if np.size(start["stage_multipliers"]):
            stepper.stage_multipliers = np.array(start["stage_multipliers"], dtype=float)
        if np.size(start.get("multiplier_rates", [])):  # absent in older checkpoints
            stepper.multiplier_rates = np.array(start["multiplier_rates"], dtype=float)
    ev = model.evaluate(x)

    def loop():
        def saved(a: np.ndarray | None) -> np.ndarray:
            return np.zeros(0) if a is None else a.copy()

        return {"dt_next": ctrl.dt, "stage_multipliers": saved(stepper.stage_multipliers),
                "multiplier_rates": saved(stepper.multiplier_rates),
                "surface_targets": np.zeros(0) if surface is None else surface.saved()}

    if start is None:
        rec.record(step, t, 0.0, x, ev, 0, loop())
    else:
        rec.resume_from(start, float(start["dt"]), loop(), ctrl.total_rejections)
    while True:
        reason = rec.stop_reason(t, step)
        if reason is not None:
            if not (reason.startswith("steady state") and surface is not None
                    and surface.correct(x)):
                break
            x = model.onto_constraints(x)  # the moved targets; then relax again
            ev = model.evaluate(x)
            rec.restart_steady()
        signals.check()
        dt = ctrl.dt
        res = stepper.step(x, ev, dt)
        if not res.ok:
            ctrl.rejected(res.reason, t)
            continue
        t += dt
        step += 1
        x, ev = res.state, res.evaluation
        ctrl.accepted(res.easy)
        rec.record(step, t, dt, x, ev, ctrl.total_rejections, loop(), res.decrement)
    extra = {} if surface is None else surface.summary()
    return reason, {**extra, "rejected_steps": ctrl.total_rejections, "linear": linear,
                    "factorization": d.factorization if linear == "jacobian" else None,
                    "scheme": d.scheme}


__all__ = ["Progress", "Recorder", "relative_rate", "run", "run_imex"]
