"""The driver: time loop, records, stop rules, progress, results.

A run advances the scene's gradient flow until a stop rule fires:

* ``steady state``: the relative dissipation rate ||G_proj||^2 / E_scale of the
  constrained flow (dynamics/imex.py: ``equilibrium_multipliers``) is below the scene's
  ``tolerance`` for three accepted steps in a row — the same measure for every stepper.
  E_scale = k_max max(|E|, 4 pi k_max) (:func:`relative_rate`): relative to the energy,
  never to less than the 4 pi k of a sphere of the stiffest phase, in the scene's own
  time unit, so that it cannot vanish with k (max(|E|, 1) made k = 1e-300 "converged"
  at once);
* ``t_end``, ``max_steps`` or ``wall_limit`` (wall-clock seconds, over all resumes) reached;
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
    """One status line on stderr with an ETA from t / t_end or the decay of the rate."""

    def __init__(self, enabled: bool, t_end: float, tolerance: float, stream=sys.stderr):
        self.enabled = enabled and stream is not None
        self.t_end, self.tol, self.stream = t_end, tolerance, stream
        self.start = time.monotonic()
        self.first_rate: float | None = None
        self._last = 0.0
        self._frac = 0.0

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

    def update(self, step: int, t: float, energy: float, rate: float, force: bool = False):
        if not self.enabled:
            return
        now = time.monotonic()
        frac = self.fraction(t, rate)
        if not force and now - self._last < 0.5:
            return
        self._last = now
        elapsed = now - self.start
        eta = f"{elapsed * (1 - frac) / frac:.0f} s" if frac > 0.02 else "--"
        line = (
            f"\r  {100 * frac:5.1f}%  step {step}  t = {t:.4g}  E = {energy:.6f} k  "
            f"rate = {rate:.2e}  elapsed {elapsed:.0f} s  ETA {eta}   "
        )
        self.stream.write(line)
        self.stream.flush()

    def close(self):
        if self.enabled:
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
        row = {
            "step": step, "t": t, "dt": dt, "energy": ev.energy,
            **{f"energy_{k}": v for k, v in ev.parts.items()},
            **{c.name: v for c, v in zip(model.constraints, ev.constraints, strict=True)},
            "tension": mu[0], "pressure": -mu[1],
            **{f"multiplier_{c.name}": v for c, v in zip(model.constraints[2:], mu[2:],
                                                          strict=True)},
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


def make_summary(setup: Setup, last: dict, reason: str, wall: float, drift: float,
                 extra: dict) -> dict:
    scene, row = setup.scene, last["row"]
    summary = {
        "scene": scene.name,
        "model": scene.scene.model,
        "geometry": scene.scene.geometry,
        "stepper": scene.dynamics.stepper,
        "energy": row["energy"],
        "energy_parts": {k[7:]: v for k, v in row.items() if k.startswith("energy_")},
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
    summary.update(sharp_summary(setup, last["state"]))
    return summary


def sharp_summary(setup: Setup, state: np.ndarray) -> dict:
    """Area, volume, reduced volume and energy of the phi = 0 surface (and, with two
    phases, the domain boundaries on it: fraction, boundary radius, line length)."""
    from .analysis import surface
    from .analysis.phases import measure_phases

    scene, grid = setup.scene, setup.grid
    out = {}
    if scene.phases is None:
        measure = (surface.measure_axisymmetric if grid.geometry == "axisymmetric"
                   else surface.measure_3d)
        bending = setup.model.terms[0]
        c = bending.c.reshape(grid.shape) if np.ptp(bending.c) else float(bending.c[0])
        m = measure(grid, state[0], bending_modulus=scene.membrane.bending_modulus,
                    spontaneous_curvature=c)
        out["energy_sharp"] = m.bending_energy
    else:
        m, out = measure_phases(grid, state, scene.phases, scene.grid.interface_width)
        out["energy_bending_sharp"] = m.bending_energy
        out["energy_sharp"] = (m.bending_energy + out["energy_line_sharp"]
                               + out.get("energy_gaussian_sharp", 0.0))
    return {
        **out,
        "area": m.area,
        "volume": m.volume,
        "reduced_volume": m.reduced_volume,
        "components": m.components,
        "neck_radius": m.neck_radius,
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
        return_state: bool = False):
    """Run a scene to its stop rule; write ``out_dir`` if given; return the summary.

    With ``resume`` (a stored result with a checkpoint) the run continues from the
    checkpoint, appending to the same result, and ends where an uninterrupted run would.
    ``state`` starts the flow from a given state instead of the scene's initial one (for
    continuation in a parameter); the constraints keep the values of the scene's own
    initial field. With ``return_state`` the final state is returned too.
    """
    if scene.scene.model == "sharp":
        from .sharp import run_scene

        return run_scene(scene, out_dir)
    setup = build(scene)
    if state is not None:
        setup.state = np.array(state, dtype=float)
    writer = None
    if out_dir is not None:
        attrs, info = result_attrs(setup)
        writer = ResultWriter(Path(out_dir), attrs, info)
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
    return (summary, rec.last["state"]) if return_state else summary


def _interrupted(err: Interrupted, rec: Recorder, out_dir) -> Interrupted:
    """The one line of an interrupted run: where it stopped and how to resume."""
    if not rec.last or out_dir is None:
        return err
    return Interrupted(err.signum, f"interrupted by {err.name} at step "
                       f"{rec.last['step']} (t = {rec.last['t']:.6g}); the last checkpoint "
                       f"is kept: resume with 'phasefield-vesicle run --resume {out_dir}'")


def resume_run(directory: str | Path, progress: bool | None = None) -> dict:
    """Continue the interrupted run stored in ``directory`` (``run --resume DIR``)."""
    from .config import scene_from_text
    from .errors import ResultError
    from .io.results import load_result

    result = load_result(directory)
    if result.checkpoint is None:
        raise ResultError(f"{result.path}: holds no checkpoint to resume from")
    reason = result.summary.get("stop_reason", "")
    if result.summary and not reason.startswith(("failed", "interrupted")):
        raise ResultError(f"{directory}: the run already finished ({reason}); nothing to resume")
    scene = scene_from_text(result.attrs["scene_toml"], str(result.path))
    return run(scene, directory, progress=progress, resume=result)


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
