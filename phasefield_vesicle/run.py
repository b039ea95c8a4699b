"""The driver: time loop, records, stop rules, progress, results.

A run advances the scene's gradient flow until a stop rule fires:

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

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import signals
from .analysis.topology import Topology, topology
from .config import Scene, scene_to_dict
from .dynamics import TABLEAUX, DtController, IMEXStepper, equilibrium_multipliers
from .errors import Interrupted, RunFailed
from .io.results import Result, ResultWriter
from .model import Evaluation
from .scene import Setup, build, stiffness


class Progress:
    """One status line on stderr, rewritten in place on a terminal, one line every
    ``log_interval`` s into a file. The percentage is the larger of t / t_end and the
    log-rate progress (never receding); the ETA extrapolates what the recent records
    predict: the wall time for log(rate) to reach log(tolerance) at its recent rate of
    fall, or for t to reach t_end at its recent pace, whichever comes first ("--" while
    neither falls towards its limit)."""

    #: records (wall time, t, log rate) the ETA extrapolates from
    WINDOW = 6

    def __init__(self, enabled: bool, t_end: float, tolerance: float, stream=sys.stderr,
                 log_interval: float = 10.0):
        self.enabled = enabled and stream is not None
        self.t_end, self.tol, self.stream = t_end, tolerance, stream
        self.terminal = self.enabled and bool(getattr(stream, "isatty", lambda: False)())
        self.interval = 0.5 if self.terminal else log_interval
        self.start = time.monotonic()
        self.first_rate: float | None = None
        self._last = 0.0
        self._frac = 0.0
        self._recent: list[tuple[float, float, float]] = []

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def fraction(self, t: float, rate: float) -> float:
        """Progress in [0, 1]: the larger of t / t_end and log-rate progress, never receding."""
        by_time = t / self.t_end
        if self.first_rate is None:
            self.first_rate = rate
        by_rate = 0.0
        if self.first_rate > self.tol and rate > 0:
            span = math.log(self.first_rate / self.tol)
            by_rate = math.log(self.first_rate / max(rate, self.tol)) / span
        self._frac = min(max(self._frac, by_time, by_rate), 1.0)
        return self._frac

    def sample(self, t: float, rate: float) -> None:
        """Keep the last WINDOW records for the ETA."""
        if rate > 0 and math.isfinite(rate):
            self._recent = [*self._recent[-(self.WINDOW - 1):],
                            (self.elapsed(), t, math.log(rate))]

    def eta(self, t: float) -> float | None:
        """Seconds left as the recent records predict (class docstring), or None."""
        if len(self._recent) < 3:
            return None
        wall, times, logs = (np.array(c) for c in zip(*self._recent, strict=True))
        span = wall[-1] - wall[0]
        if span <= 0:
            return None
        left = []
        fall = np.polyfit(wall, logs, 1)[0]  # d log(rate) / d wall time
        if fall < 0:
            left.append(max(logs[-1] - math.log(self.tol), 0.0) / -fall)
        pace = (times[-1] - times[0]) / span
        if pace > 0 and np.isfinite(self.t_end):
            left.append(max(self.t_end - t, 0.0) / pace)
        return min(left) if left else None

    def update(self, step: int, t: float, energy: float, rate: float, force: bool = False):
        if not self.enabled:
            return
        now = time.monotonic()
        frac = self.fraction(t, rate)
        self.sample(t, rate)
        if not force and now - self._last < self.interval:
            return
        self._last = now
        elapsed = now - self.start
        left = self.eta(t)
        eta = "--" if left is None else f"{left:.0f} s"
        line = (
            f"  {100 * frac:5.1f}%  step {step}  t = {t:.4g}  E_diffuse = {energy:.6f}  "
            f"rate = {rate:.2e}  elapsed {elapsed:.0f} s  ETA {eta}"
        )
        self.stream.write(f"\r{line}   " if self.terminal else f"{line}\n")
        self.stream.flush()

    def close(self):
        if self.terminal:
            self.stream.write("\n")
            self.stream.flush()


def relative_rate(setup: Setup, ev: Evaluation) -> tuple[np.ndarray, float, float]:
    """Multipliers, relative dissipation rate and residual of a state.

    rate = ||G_proj||^2 / (k_max max(|E|, 4 pi k_max)): the dissipation dE/dt =
    -||G_proj||^2 of the constrained flow relative to the energy, but never to less than
    the bending energy 4 pi k of a sphere (W = k (H - C)^2, eq. 12), per unit of the
    scene's own relaxation time R0^3 / (M k_max). Both scales are the scene's stiffness,
    so the rate cannot vanish with it: it is the same for every k (k = 1: the rate of
    dE/dt / max(|E|, 4 pi) in tau).
    """
    k = stiffness(setup.scene)
    mu, dissipation, residual = equilibrium_multipliers(setup.model, ev, unit=k)
    return mu, dissipation / max(abs(ev.energy) / k, 4.0 * math.pi), residual


@dataclass
class Recorder:
    """Series, snapshots, checkpoints and stop rules of one run."""

    setup: Setup
    writer: ResultWriter | None
    progress: Progress
    steady: int = 0
    rows: list[dict] = field(default_factory=list)
    drift: float = 0.0
    last_rate: float = math.inf
    last: dict = field(default_factory=dict)
    _last_checkpoint: float = field(default_factory=time.monotonic)
    events: list[dict] = field(default_factory=list)
    pinched: bool = False
    topology: Topology | None = None
    topology_changed: bool = False

    def restore(self, checkpoint: dict) -> None:
        """Continue the counters of an interrupted run."""
        self.steady = int(checkpoint.get("steady", 0))
        self.drift = float(checkpoint.get("drift", 0.0))
        self.events = json.loads(checkpoint.get("events", "[]"))
        self.pinched = any(e["event"] == "pinch-off" for e in self.events)
        self.topology_changed = any(e["event"] == "topology" for e in self.events)
        self.topology = topology(self.setup.grid, np.asarray(checkpoint["state"])[0])
        self.progress.start -= float(checkpoint.get("elapsed", 0.0))

    def record(self, step: int, t: float, dt: float, state: np.ndarray, ev: Evaluation,
               rejected: int = 0, loop: dict | None = None) -> float:
        """Record an accepted state; ``loop`` is what a resume needs besides the state
        (the next dt, the stepper's warm-start multipliers)."""
        model, scene = self.setup.model, self.setup.scene
        if not (np.isfinite(ev.energy) and np.all(np.isfinite(state))):
            raise RunFailed(f"the state became NaN or inf at t = {t:.6g} (step {step})")
        wall = state[0][self.setup.grid.wall_mask()]
        if wall.max() > -0.9:
            raise RunFailed(
                f"the membrane reached the box wall at t = {t:.6g} (step {step}; phi = "
                f"{wall.max():.2f} there): enlarge grid.box"
            )
        neck = self._watch_neck(step, t, state)
        if self.setup.grid.geometry == "axisymmetric" or step % scene.output.every == 0:
            self._watch_topology(step, t, state)
        mu, rate, residual = relative_rate(self.setup, ev)
        rel = np.abs(ev.constraints - model.targets) / model.scales
        self.drift = max(self.drift, float(rel.max()))
        values = {c.name: v for c, v in zip(model.constraints, ev.constraints, strict=True)}
        mus = {c.name: v for c, v in zip(model.constraints, mu, strict=True)}
        row = {
            "step": step, "t": t, "dt": dt, "energy": ev.energy,
            **{f"energy_{k}": v for k, v in ev.parts.items()},
            **values, **free_volume(self.setup, state, values),
            "tension": mus.pop("area"), "pressure": self._pressure(mus),
            **{f"multiplier_{k}": v for k, v in mus.items()},
            "rate": rate, "residual": residual, "neck": np.nan if neck is None else neck,
            "rejected": rejected,
        }
        self.steady = self.steady + 1 if rate < scene.dynamics.tolerance else 0
        self.last = {"state": state, "t": t, "step": step, "dt": dt, "mu": mu, "row": row,
                     "loop": loop or {}, "rejected": rejected}
        self.last_rate = rate
        if self.writer is not None:
            self.writer.add_row(row)
            due = time.monotonic() - self._last_checkpoint > scene.output.checkpoint_seconds
            if step % scene.output.every == 0 or due:
                self.writer.add_snapshot(step, t, state)
                self._checkpoint()
                self.writer.flush(force=due)
        self.progress.update(step, t, ev.energy, rate)
        return rate

    def _pressure(self, mus: dict) -> float:
        """-mu of the volume constraint (popped from ``mus``), or the fixed pressure."""
        if "volume" in mus:
            return -mus.pop("volume")
        load = self.setup.scene.load
        return load.pressure if load is not None and load.pressure is not None else 0.0

    def _watch_neck(self, step: int, t: float, state: np.ndarray) -> float | None:
        """Record a pinch-off event when the neck falls below the resolvable width
        (1.5 eps: the 10-90 % width of the profile is 3.1 eps); never pass it silently."""
        from .analysis.phases import neck_radius_estimate

        neck = neck_radius_estimate(self.setup.grid, state[0])
        threshold = 1.5 * self.setup.scene.grid.interface_width
        if neck is not None and neck < threshold and not self.pinched:
            self.pinched = True
            self.events.append({"event": "pinch-off", "step": step, "t": t,
                                "neck_radius": neck, "threshold": threshold})
        return neck

    def _watch_topology(self, step: int, t: float, state: np.ndarray) -> None:
        """Record a topology event when the pieces, Euler characteristic or axis
        crossings of phi = 0 change (analysis/topology.py); every step on the
        cylindrical grid (1 ms), at snapshots and the end in 3D (20-50 ms at 48^3-64^3)."""
        now = topology(self.setup.grid, state[0])
        if self.topology is not None and now != self.topology:
            self.topology_changed = True
            self.events.append({"event": "topology", "step": step, "t": t,
                                "before": self.topology.as_dict(), "after": now.as_dict()})
        self.topology = now

    def _checkpoint(self) -> None:
        last = self.last
        loop = last["loop"]
        self.writer.set_checkpoint(
            last["state"], t=last["t"], step=last["step"], dt=last["dt"],
            multipliers=np.asarray(last["mu"]), rejected=last["rejected"], steady=self.steady,
            events=json.dumps(self.events),
            drift=self.drift, elapsed=self.progress.elapsed(),
            dt_next=loop.get("dt_next", last["dt"]),
            stage_multipliers=np.asarray(loop.get("stage_multipliers", [])),
            multiplier_rates=np.asarray(loop.get("multiplier_rates", [])),
        )
        self._last_checkpoint = time.monotonic()

    def stop_reason(self, t: float, step: int) -> str | None:
        d, phases = self.setup.scene.dynamics, self.setup.scene.phases
        if self.pinched and (phases is None or phases.on_pinch == "stop"):
            return "pinch-off"
        if self.topology_changed and d.on_topology == "stop":
            return "topology change"
        if self.steady >= 3:
            return "steady state after a topology change" if self.topology_changed \
                else "steady state"
        if t >= d.t_end:
            return "t_end"
        if step >= d.max_steps:
            return "max_steps"
        if d.wall_limit is not None and self.progress.elapsed() >= d.wall_limit:
            return "wall_limit"
        return None

    def finish(self, reason: str, wall: float, extra: dict, snapshot: bool = True) -> dict:
        """Final snapshot (unless not ``snapshot``: an interrupted run's resume adds the
        snapshots an uninterrupted run has), checkpoint and summary; returns the summary."""
        self.progress.update(self.last["step"], self.last["t"], self.last["row"]["energy"],
                             self.last_rate, force=True)
        self.progress.close()
        if self.last["step"] % self.setup.scene.output.every:  # 3D: the end state too
            self._watch_topology(self.last["step"], self.last["t"], self.last["state"])
            if self.topology_changed and reason == "steady state":
                reason = "steady state after a topology change"
        extra = {**extra, "events": self.events}
        summary = make_summary(self.setup, self.last, reason, wall, self.drift, extra)
        if self.writer is not None:
            steps = self.writer.snapshots
            if snapshot and (not steps or steps[-1][0] != self.last["step"]):
                self.writer.add_snapshot(self.last["step"], self.last["t"], self.last["state"])
            self._checkpoint()
            self.writer.flush(force=True)
            self.writer.write_summary(summary)
        return summary


def free_volume(setup: Setup, state: np.ndarray, values: dict) -> dict:
    """The diffuse volume where no constraint holds it (a fixed pressure), else {}."""
    if "volume" in values:
        return {}
    from .model import VolumeConstraint, Workspace

    return {"volume": VolumeConstraint().value(Workspace(setup.grid, state))}


def make_summary(setup: Setup, last: dict, reason: str, wall: float, drift: float,
                 extra: dict) -> dict:
    """The run's figures (docs/summary.md lists every key). ``energy`` is the energy of the
    phi = 0 surface, the estimate of the sharp-limit energy; ``energy_diffuse`` is the
    functional the flow decreases."""
    scene, row = setup.scene, last["row"]
    sharp = sharp_summary(setup, last["state"])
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
        "residual": row["residual"],
        "steps": last["step"],
        "t_final": last["t"],
        "wall_seconds": wall,
        "converged": reason == "steady state",
        "stop_reason": reason,
        **extra,
    }
    summary.update(sharp)
    summary.update(substrate_summary(setup, last))
    return summary


def substrate_summary(setup: Setup, last: dict) -> dict:
    """Contact area and radius of an adhering vesicle (the area within the potential's
    range, model/substrate.py), and the pole force Fbar = F / (2 pi), F = -mu (eq. 51)."""
    out = {}
    for term in setup.model.terms:
        if term.name == "adhesion":
            area = term.contact_area(last["state"])
            out.update(contact_area=area, contact_radius=float(np.sqrt(area / np.pi)))
    mu = last["row"].get("multiplier_pole_height")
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
        bending = setup.model.terms[0]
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
        "scene_toml": scene.text or _scene_text(scene),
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


def _scene_text(scene: Scene) -> str:
    from .config import dumps

    return dumps(scene_to_dict(scene))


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
    writer = None
    if out_dir is not None:
        attrs, info = result_attrs(setup)
        writer = ResultWriter(Path(out_dir), attrs, info, overwrite=overwrite,
                              resume=resume is not None)
    show = scene.output.progress if progress is None else progress
    rec = Recorder(setup, writer, Progress(show, scene.dynamics.t_end, scene.dynamics.tolerance))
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
    return (summary, rec.last["state"]) if return_state else summary


def _drive(driver, setup: Setup, rec: Recorder, start: dict | None, out_dir) -> dict:
    """Run the loop; a failed or interrupted run still stores its last state. SIGINT and
    SIGTERM are acted on between steps, never inside a write (signals.py)."""
    with signals.stop_requests():
        try:
            reason, extra = driver(setup, rec, start)
        except RunFailed as err:
            if rec.last:
                rec.finish(f"failed: {err}", rec.progress.elapsed(), {})
            raise
        except Interrupted as err:
            if rec.last:
                rec.finish(f"interrupted ({err.name})", rec.progress.elapsed(), {},
                           snapshot=False)
            raise _interrupted(err, rec, out_dir) from None
        except KeyboardInterrupt:  # raised by a caller's own handler: the same, re-raised
            if rec.last:
                rec.finish("interrupted (SIGINT)", rec.progress.elapsed(), {}, snapshot=False)
            raise
        summary = rec.finish(reason, rec.progress.elapsed(), extra)
        try:
            signals.check()  # a signal while the run was finishing: report it all the same
        except Interrupted as err:
            raise Interrupted(err.signum, f"{err.name} arrived as the run finished: the "
                              f"result in {out_dir} is complete ({reason})") from None
    return summary


def _interrupted(err: Interrupted, rec: Recorder, out_dir) -> Interrupted:
    """The one line of an interrupted run: where it stopped and how to resume."""
    if not rec.last or out_dir is None:
        return err
    return Interrupted(err.signum, f"interrupted by {err.name} at step "
                       f"{rec.last['step']} (t = {rec.last['t']:.6g}); the last checkpoint "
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


def run_imex(setup: Setup, rec: Recorder, start: dict | None = None) -> tuple[str, dict]:
    """The adaptive IMEX loop: step, accept or reject, record, until a stop rule."""
    d = setup.scene.dynamics
    model = setup.model
    linear = linear_part(setup.scene)
    stepper = IMEXStepper(model, TABLEAUX[d.scheme], linear, d.constraint_tolerance)
    ctrl = DtController(d.dt or 1e-4, d.dt_max)
    x, t, step = setup.state, 0.0, 0
    if start is not None:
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
                "multiplier_rates": saved(stepper.multiplier_rates)}

    if start is None:
        rec.record(step, t, 0.0, x, ev, 0, loop())
    else:
        rec.last = {"state": x, "t": t, "step": step, "dt": float(start["dt"]),
                    "mu": start["multipliers"], "row": {k: v[-1] for k, v in
                                                        rec.writer.series.items()}
                    if rec.writer else {}, "loop": loop(), "rejected": ctrl.total_rejections}
    while (reason := rec.stop_reason(t, step)) is None:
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
        rec.record(step, t, dt, x, ev, ctrl.total_rejections, loop())
    return reason, {"rejected_steps": ctrl.total_rejections, "linear": linear,
                    "scheme": d.scheme}


__all__ = ["Progress", "Recorder", "relative_rate", "run", "run_imex"]
