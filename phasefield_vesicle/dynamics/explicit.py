r"""The baseline: the same constrained flow on py-pde's explicit Euler solver.

.. math::
    \partial_t\phi = -G_\mathrm{proj},\qquad
    G_\mathrm{proj} = \frac{\delta E}{\delta\phi} + \lambda\frac{\delta A}{\delta\phi}
        - p\,\frac{\delta V}{\delta\phi}

with (lambda, -p) the least-squares multipliers that make the flow tangent to the
constraints; a post-step hook projects the state back onto A = A0, V = V0 (two Newton
iterations along the constraint gradients) so the O(dt^2) drift per step cannot
accumulate. The step is fixed, 0.9 times the estimate 2 / rho(A) unless the scene sets
``dt``; it is bound by dt ~ h^4 / eps (scene.explicit_dt_estimate).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator

import numpy as np
from pde import FieldCollection, PDEBase, ScalarField
from pde.trackers.base import FinishedSimulation, TrackerBase

from .. import signals
from ..errors import RunFailed
from ..scene import Setup, explicit_dt_estimate, stiffness
from .imex import combine, equilibrium_multipliers


def as_field(grid, data: np.ndarray) -> ScalarField | FieldCollection:
    """The state (fields, *cells) as py-pde sees it: one ScalarField per field."""
    if len(data) == 1:
        return ScalarField(grid, data[0])
    return FieldCollection([ScalarField(grid, d) for d in data])


def as_array(field: ScalarField | FieldCollection) -> np.ndarray:
    """Inverse of :func:`as_field`: the state array (fields, *cells), a copy."""
    return np.array(field.data).reshape(-1, *field.grid.shape)


class VesiclePDE(PDEBase):
    """py-pde wrapper of a :class:`~phasefield_vesicle.model.Model` (phi, or phi and u)."""

    def __init__(self, setup: Setup, dt: float):
        super().__init__()
        self.model, self.dt = setup.model, dt
        self._w = setup.grid.cell_volumes
        self.energy = np.inf  # of the previous step's state
        self._floor = 4 * np.pi * stiffness(setup.scene)

    def evolution_rate(self, state, t: float = 0):
        signals.check()
        x = as_array(state)
        if not np.all(np.isfinite(x)):
            raise RunFailed(f"the state became NaN or inf by t = {t:.6g} (explicit Euler "
                            f"at dt = {self.dt:.3g}; lower dynamics.dt)")
        ev = self.model.evaluate(x)
        self._check_energy(ev.energy, t)
        mu, _, _ = equilibrium_multipliers(self.model, ev)
        rate = -(ev.gradient + combine(mu, ev.constraint_gradients))
        return as_field(state.grid, rate)

    def _check_energy(self, energy: float, t: float) -> None:
        """Every step: the energy is finite and did not rise (to round-off, 1e-12 of
        max(|E|, 4 pi k)); an explicit step that raises it is unstable."""
        previous = self.energy
        if not np.isfinite(energy) or energy > previous + 1e-12 * max(abs(previous),
                                                                      self._floor):
            raise RunFailed(
                f"explicit Euler is unstable at dt = {self.dt:.3g}: the energy rose from "
                f"{previous:.8g} to {energy:.8g} by t = {t:.4g} (lower dynamics.dt)"
            )
        self.energy = energy

    def make_post_step_hook(self, state, backend="numpy"):
        model, w = self.model, self._w

        nf = len(model.fields)
        weights = np.tile(w.ravel(), nf)

        def project(state_data, t, post_step_data):
            x = state_data.reshape(nf, *w.shape)
            if not np.all(np.isfinite(x)):
                raise RunFailed(f"the state became NaN or inf by t = {t:.6g} (explicit "
                                f"Euler at dt = {self.dt:.3g}; lower dynamics.dt)")
            for _ in range(2):
                values, grads = model.constraint_values_gradients(x)
                flat = grads.reshape(len(grads), -1)
                gram = (flat * weights) @ flat.T
                delta = np.linalg.solve(gram, -(values - model.targets))
                x = x + combine(delta, grads)
            state_data[...] = x.reshape(state_data.shape)
            return state_data, post_step_data

        return project, None


#: py-pde's loggers: its controller warns "Spent more time on handling trackers (...)
#: than on the actual simulation (...)" whenever the tracker below (which records,
#: measures and writes) costs more than the cheap explicit steps, and logs its own
#: stop at INFO; the run reports all of that itself.
PDE_LOGGER = "pde"


@contextlib.contextmanager
def quiet_pde(level: int = logging.ERROR) -> Iterator[None]:
    """Within: py-pde logs only at ``level`` and above (its logger's level restored
    after), so that its messages about the solve do not reach the command line."""
    logger = logging.getLogger(PDE_LOGGER)
    old = logger.level
    logger.setLevel(max(level, old))
    try:
        yield
    finally:
        logger.setLevel(old)


class _RecordTracker(TrackerBase):
    """Feeds the run's Recorder every ``every`` steps and stops at its stop rules."""

    def __init__(self, setup: Setup, rec, dt: float):
        super().__init__(interrupts=setup.scene.output.every * dt)
        self.setup, self.rec, self.dt = setup, rec, dt

    def handle(self, field, t: float) -> None:
        step = round(t / self.dt)
        x = as_array(field)
        self.rec.record(step, t, self.dt, x, self.setup.model.evaluate(x))
        if (reason := self.rec.stop_reason(t, step)) is not None:
            self.reason = reason
            raise FinishedSimulation(reason)


def run_explicit(setup: Setup, rec, start: dict | None = None) -> tuple[str, dict]:
    """Run the flow with py-pde's fixed-step explicit Euler solver (from ``start``, a
    checkpoint, when resuming)."""
    scene = setup.scene
    m, d = scene.membrane, scene.dynamics
    eps = scene.grid.interface_width
    dt = d.dt or 0.9 * explicit_dt_estimate(setup.grid, m.bending_modulus, eps)
    eq = VesiclePDE(setup, dt)
    tracker = _RecordTracker(setup, rec, dt)
    tracker.reason = "t_end"
    x0, t0 = (setup.state, 0.0) if start is None else (start["state"], float(start["t"]))
    state = as_field(setup.grid.pde_grid, x0.copy())
    t_end = min(d.t_end, d.max_steps * dt)
    if start is not None:
        rec.resume_from(start, dt, {}, 0)
    with quiet_pde():
        final = eq.solve(state, t_range=(t0, t_end), dt=dt, solver="euler", adaptive=False,
                         tracker=[tracker], backend="numpy")
    t = float(eq.diagnostics["controller"]["t_final"])
    if round(t / dt) > rec.last.step:  # stopped between records: record, check the end
        x = as_array(final)
        rec.record(round(t / dt), t, dt, x, setup.model.evaluate(x))
    return rec.stop_reason(rec.last.t, rec.last.step) or "t_end", {"dt_explicit": dt}
