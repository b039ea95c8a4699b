"""Pinch-off: the neck of an axisymmetric shape falling below what the grid resolves."""

from __future__ import annotations

import math

from ..scene import Setup
from .base import Events, Step, Tracker


class PinchWatch(Tracker):
    """Watches the neck radius of every accepted step (analysis.phases.
    neck_radius_estimate; the series column ``neck``, NaN without a neck). The first
    time it falls below the resolvable width, 1.5 eps (the 10-90 % width of the profile
    is 3.1 eps), it records a ``pinch-off`` event: a pinch is never passed silently. Its
    stop rule ``pinch-off`` fires unless ``phases.on_pinch = "continue"``."""

    def __init__(self, setup: Setup, events: Events):
        self.setup, self.events = setup, events
        self.threshold = 1.5 * setup.scene.grid.interface_width

    @property
    def pinched(self) -> bool:
        return self.events.has("pinch-off")

    def handle(self, step: Step) -> None:
        from ..analysis.phases import neck_radius_estimate

        neck = neck_radius_estimate(self.setup.grid, step.state[0])
        if neck is not None and neck < self.threshold and not self.pinched:
            self.events.add("pinch-off", step, neck_radius=neck, threshold=self.threshold)
        step.row["neck"] = math.nan if neck is None else neck

    def stop_reason(self, t: float, step: int) -> str | None:
        phases = self.setup.scene.phases
        if self.pinched and (phases is None or phases.on_pinch == "stop"):
            return "pinch-off"
        return None


__all__ = ["PinchWatch"]
