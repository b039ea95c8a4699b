"""Topology: the pieces, Euler characteristic and axis crossings of phi = 0
(analysis/topology.py), watched for a change (pinch-off, fusion, a hole opening)."""

from __future__ import annotations

import numpy as np

from ..analysis.topology import Topology, topology
from ..scene import Setup
from .base import Events, Step, Tracker


class TopologyWatch(Tracker):
    """Watches the topology of phi = 0: at every accepted step on the cylindrical grid
    (1 ms), at every snapshot (``output.every``) and the final state in 3D (20-50 ms at
    48^3-64^3). A change records a ``topology`` event (before, after); its stop rule
    ``topology change`` fires unless ``dynamics.on_topology = "continue"``, and a steady
    state reached after a change says so."""

    def __init__(self, setup: Setup, events: Events):
        self.setup, self.events = setup, events
        self.interval = 1 if setup.grid.geometry == "axisymmetric" else setup.scene.output.every
        self.now: Topology | None = None

    @property
    def changed(self) -> bool:
        return self.events.has("topology")

    def restore(self, checkpoint: dict) -> None:
        self.now = topology(self.setup.grid, np.asarray(checkpoint["state"])[0])

    def handle(self, step: Step) -> None:
        now = topology(self.setup.grid, step.state[0])
        if self.now is not None and now != self.now:
            self.events.add("topology", step, before=self.now.as_dict(), after=now.as_dict())
        self.now = now

    def stop_reason(self, t: float, step: int) -> str | None:
        if self.changed and self.setup.scene.dynamics.on_topology == "stop":
            return "topology change"
        return None

    def conclude(self, last: Step, reason: str) -> str:
        """The final state too, where the schedule skipped it (3D)."""
        if not self.due(last):
            self.handle(last)
            if self.changed and reason == "steady state":
                reason = "steady state after a topology change"
        return reason


__all__ = ["TopologyWatch"]
