"""The result directory as the run goes (io/results.py: ResultWriter)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..config import Scene
from ..io.results import ResultWriter
from .base import Step, Tracker


class Storage(Tracker):
    """Watches every accepted step for the result directory: its series row; every
    ``output.every``-th step, or once ``output.checkpoint_seconds`` have passed, a
    snapshot and the checkpoint (the step, its loop quantities and the other trackers'
    counters, ``counters()``), and the index rewritten (forced when due by time). At the
    end: the final snapshot (not for an interrupted run: its resume adds the snapshots
    an uninterrupted run has), the checkpoint, the index and the summary."""

    def __init__(self, writer: ResultWriter, scene: Scene, counters: Callable[[], dict]):
        self.writer, self.output, self.counters = writer, scene.output, counters
        self._last_checkpoint = time.monotonic()

    def handle(self, step: Step) -> None:
        self.writer.add_row(step.row)
        due = time.monotonic() - self._last_checkpoint > self.output.checkpoint_seconds
        if step.step % self.output.every == 0 or due:
            self.writer.add_snapshot(step.step, step.t, step.state)
            self.checkpoint(step)
            self.writer.flush(force=due)

    def checkpoint(self, last: Step) -> None:
        """Store ``last`` as the state to resume from."""
        loop = last.loop
        self.writer.set_checkpoint(
            last.state, t=last.t, step=last.step, dt=last.dt,
            multipliers=np.asarray(last.multipliers), rejected=last.rejected,
            **self.counters(),
            dt_next=loop.get("dt_next", last.dt),
            stage_multipliers=np.asarray(loop.get("stage_multipliers", [])),
            multiplier_rates=np.asarray(loop.get("multiplier_rates", [])),
            surface_targets=np.asarray(loop.get("surface_targets", [])),
        )
        self._last_checkpoint = time.monotonic()

    def finalize(self, last: Step, summary: dict) -> None:
        steps = self.writer.snapshots
        interrupted = summary["stop_reason"].startswith("interrupted")
        if not interrupted and (not steps or steps[-1][0] != last.step):
            self.writer.add_snapshot(last.step, last.t, last.state)
        self.checkpoint(last)
        self.writer.flush(force=True)
        self.writer.write_summary(summary)


__all__ = ["Storage"]
