"""The stop rules of the dynamics section: steady state, t_end, max_steps, wall_limit."""

from __future__ import annotations

from ..config import Scene
from .base import Clock, Events, Step, Tracker

#: Accepted steps in a row below the tolerance that make a steady state.
STEADY_STEPS = 3


class StopRules(Tracker):
    """Watches the relative dissipation rate of every accepted step: ``steady state``
    once it is below ``dynamics.tolerance`` for STEADY_STEPS steps in a row (the count is
    the checkpoint's ``steady``; "after a topology change" where an event says so);
    then ``t_end``, ``max_steps``, and ``wall_limit`` (wall-clock seconds over all
    resumes)."""

    def __init__(self, scene: Scene, clock: Clock, events: Events):
        self.dynamics, self.clock, self.events = scene.dynamics, clock, events
        self.steady = 0

    def restore(self, checkpoint: dict) -> None:
        self.steady = int(checkpoint.get("steady", 0))

    def saved(self) -> dict:
        return {"steady": self.steady}

    def handle(self, step: Step) -> None:
        self.steady = self.steady + 1 if step.rate < self.dynamics.tolerance else 0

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


__all__ = ["STEADY_STEPS", "StopRules"]
