"""Guards: trackers that end a run which cannot go on (RunFailed, exit 3); the last good
state stays the checkpoint."""

from __future__ import annotations

import numpy as np

from ..errors import RunFailed
from ..grids import GridBackend
from .base import Step, Tracker


class FiniteGuard(Tracker):
    """Watches the energy and every value of the state: NaN or inf fails the run."""

    def handle(self, step: Step) -> None:
        if not (np.isfinite(step.evaluation.energy) and np.all(np.isfinite(step.state))):
            raise RunFailed(f"the state became NaN or inf at t = {step.t:.6g} "
                            f"(step {step.step})")


class WallGuard(Tracker):
    """Watches phi on the box wall (grid.wall_mask): the membrane reaching it (phi >
    -0.9 there) fails the run, which needs a larger grid.box."""

    def __init__(self, grid: GridBackend):
        self.mask = grid.wall_mask()

    def handle(self, step: Step) -> None:
        wall = step.state[0][self.mask]
        if wall.max() > -0.9:
            raise RunFailed(
                f"the membrane reached the box wall at t = {step.t:.6g} (step {step.step}; "
                f"phi = {wall.max():.2f} there): enlarge grid.box"
            )


__all__ = ["FiniteGuard", "WallGuard"]
