"""Time-step control: grow after accepted steps, shrink after rejected ones, give up
after too many rejections in a row (the run then stops, keeping its last checkpoint)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import RunFailed


@dataclass
class DtController:
    dt: float
    dt_max: float
    dt_min: float = 1e-14
    grow: float = 2.0
    shrink: float = 0.25
    max_rejections: int = 12
    rejections: int = 0
    total_rejections: int = 0
    last_reason: str = ""

    def accepted(self, easy: bool = True) -> None:
        """After an accepted step; dt grows only if its projection was ``easy``."""
        self.rejections = 0
        factor = self.grow if easy else 1.0
        self.dt = min(self.dt * factor, self.dt_max)

    def rejected(self, reason: str, t: float) -> None:
        self.rejections += 1
        self.total_rejections += 1
        self.last_reason = reason
        self.dt *= self.shrink
        if self.rejections > self.max_rejections or self.dt < self.dt_min:
            raise RunFailed(
                f"step rejected {self.rejections} times in a row at t = {t:.6g} "
                f"(dt = {self.dt:.3g}): {reason}"
            )
