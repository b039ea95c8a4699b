r"""The stop rules of the dynamics section: steady state, t_end, max_steps, wall_limit.

A state is steady (:func:`is_steady`) when either measure of how far it is from the
equilibrium is below ``dynamics.tolerance``:

* the relative L2 dissipation rate r = sum_i r_i (trackers/measures.py: ``relative_rate``;
  r_i the share of the eigenmode i of the Hessian, eigenvalue lambda_i in units of the
  scene's relaxation time R0^3 / (M k_max));
* or, after a step of at least one relaxation time (dt k_max >= 1), the step's relative
  Newton decrement (dynamics/imex.py: ``newton_decrement``)

  .. math::
      d = \sum_i \frac{r_i}{\lambda_i + 1/(dt\, k_{max})}.

  Each mode slower than the relaxation time (lambda_i <= 1) then has r_i <= 2 d: the
  rate criterion to a factor 2; each faster mode holds r_i / (2 lambda_i) <= d of the
  energy scale, the energy it would still release. The stiff modes' round-off noise
  (lambda ~ eps / h^4), which floors r on fine grids, drops out of d (docs/numerics.md,
  "The Newton decrement").
"""

from __future__ import annotations

import math

from ..config import Scene
from ..scene import stiffness
from .base import Clock, Events, Step, Tracker

#: Accepted steps in a row below the tolerance that make a steady state.
STEADY_STEPS = 3


def convergence(row: dict, k_max: float) -> tuple[float, str]:
    """The measure of a series row that the tolerance judges, and its name: the smaller
    of the ``rate`` and, after a step of dt k_max >= 1, the |``decrement``|."""
    rate = row.get("rate", math.inf)
    decrement, dt = abs(row.get("decrement", math.nan)), row.get("dt", 0.0)
    if dt * k_max >= 1.0 and decrement < rate:
        return decrement, "decrement"
    return rate, "rate"


def is_steady(row: dict, k_max: float, tolerance: float) -> bool:
    """Whether a series row is steady: its :func:`convergence` below ``tolerance``."""
    return convergence(row, k_max)[0] < tolerance


class StopRules(Tracker):
    """Watches every accepted step: ``steady state`` once it is steady (:func:`is_steady`)
    for STEADY_STEPS steps in a row (the count is the checkpoint's ``steady``; "after a
    topology change" where an event says so); then ``t_end``, ``max_steps``, and
    ``wall_limit`` (wall-clock seconds over all resumes)."""

    def __init__(self, scene: Scene, clock: Clock, events: Events):
        self.dynamics, self.clock, self.events = scene.dynamics, clock, events
        self.k_max = stiffness(scene)
        self.steady = 0

    def restore(self, checkpoint: dict) -> None:
        self.steady = int(checkpoint.get("steady", 0))

    def saved(self) -> dict:
        return {"steady": self.steady}

    def handle(self, step: Step) -> None:
        steady = is_steady({"rate": step.rate, **step.row}, self.k_max,
                           self.dynamics.tolerance)
        self.steady = self.steady + 1 if steady else 0

    def restart(self) -> None:
        """Count the steady steps anew (the constraint targets moved)."""
        self.steady = 0

    def stop_reason(self, t: float, step: int) -> str | None:
        d = self.dynamics
        if self.steady >= STEADY_STEPS:
            return "steady state after a topology change" if self.events.has("topology") \
                else "steady state"
        if t >= d.t_end:
            return "t_end"
        if step >= d.max_steps:
            return "max_steps"
        if d.wall_limit is not None and self.clock.elapsed() >= d.wall_limit:
            return "wall_limit"
        return None


__all__ = ["STEADY_STEPS", "StopRules", "convergence", "is_steady"]
