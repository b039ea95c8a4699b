"""What every watcher of the time loop shares, in the manner of py-pde's trackers
(``pde/trackers/base.py``: a tracker initialized, handed the state on its interrupt
schedule, finalized; ``pde/solvers/controller.py``: the controller runs the loop and the
trackers watch it).

The controller (run.py: a stepper's loop and its :class:`~phasefield_vesicle.run.Recorder`)
hands every accepted state to the trackers as one :class:`Step`, in their order. A
:class:`Tracker`

* ``restore(checkpoint)``: continues its counters from a checkpoint (a resumed run);
* ``handle(step)``: watches an accepted step, when ``due`` (every ``interval``-th step);
  a guard raises :class:`~phasefield_vesicle.errors.RunFailed` here;
* ``stop_reason(t, step)``: names the stop rule that fires now, or None;
* ``saved()``: the counters the checkpoint stores (``restore`` reads them back);
* ``conclude(last, reason)``: the last look at the final state before the summary
  (it may refine the stop reason);
* ``finalize(last, summary)``: the end of the run, once the summary is made.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from ..model import Evaluation


@dataclass
class Step:
    """An accepted state of the time loop, as the trackers see it.

    ``loop`` is what a resume needs besides the state (the next dt, the stepper's
    warm-start multipliers). The figures are filled in by
    :class:`~phasefield_vesicle.trackers.measures.Measures`: ``multipliers`` (one per
    constraint, in the model's order: the checkpoint's layout), ``rate`` (the relative
    dissipation rate) and ``row`` (the series row, by column name). ``decrement`` is the
    stepper's Newton decrement of the step that led here (dynamics/imex.py:
    ``newton_decrement``; NaN where the stepper has none)."""

    step: int
    t: float
    dt: float
    state: np.ndarray
    evaluation: Evaluation | None = None  # None: a resume point, not evaluated again
    rejected: int = 0
    loop: dict = field(default_factory=dict)
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rate: float = math.inf
    row: dict = field(default_factory=dict)
    decrement: float = math.nan


class Tracker:
    """A watcher of the time loop (module docstring); every method does nothing unless
    a tracker overrides it. ``interval``: handle every ``interval``-th accepted step."""

    interval: int = 1

    def due(self, step: Step) -> bool:
        return step.step % self.interval == 0

    def restore(self, checkpoint: dict) -> None:
        """Continue the counters stored in ``checkpoint`` (see :meth:`saved`)."""

    def handle(self, step: Step) -> None:
        """Watch an accepted step."""

    def stop_reason(self, t: float, step: int) -> str | None:
        """The stop rule that fires at (t, step), or None."""
        return None

    def saved(self) -> dict:
        """The counters a checkpoint stores for :meth:`restore`."""
        return {}

    def conclude(self, last: Step, reason: str) -> str:
        """The last look at the final state; returns the (possibly refined) stop reason."""
        return reason

    def finalize(self, last: Step, summary: dict) -> None:
        """The end of the run: ``summary`` is its summary."""


class Trackers:
    """The trackers of a run, consulted in their order (py-pde's TrackerCollection):
    ``handle`` hands a step to those due, ``stop_reason`` is the first that fires,
    ``saved`` merges their counters."""

    def __init__(self, trackers: Iterable[Tracker]):
        self.trackers = list(trackers)

    def __iter__(self) -> Iterator[Tracker]:
        return iter(self.trackers)

    def append(self, tracker: Tracker) -> None:
        """Watch with ``tracker`` too, after the others."""
        self.trackers.append(tracker)

    def restore(self, checkpoint: dict) -> None:
        for tracker in self:
            tracker.restore(checkpoint)

    def handle(self, step: Step) -> None:
        for tracker in self:
            if tracker.due(step):
                tracker.handle(step)

    def stop_reason(self, t: float, step: int) -> str | None:
        return next((r for tr in self if (r := tr.stop_reason(t, step)) is not None), None)

    def saved(self) -> dict:
        return {k: v for tracker in self for k, v in tracker.saved().items()}

    def conclude(self, last: Step, reason: str) -> str:
        for tracker in self:
            reason = tracker.conclude(last, reason)
        return reason

    def finalize(self, last: Step, summary: dict) -> None:
        for tracker in self:
            tracker.finalize(last, summary)


class Clock(Tracker):
    """The run's wall-clock seconds, over all its resumes (the checkpoint's
    ``elapsed``)."""

    def __init__(self) -> None:
        self.start = time.monotonic()

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def restore(self, checkpoint: dict) -> None:
        self.start -= float(checkpoint.get("elapsed", 0.0))

    def saved(self) -> dict:
        return {"elapsed": self.elapsed()}


class Events(Tracker):
    """The events of a run (pinch-off, topology), in the order they happened; the
    checkpoint stores them as JSON (``events``), the summary lists them."""

    def __init__(self) -> None:
        self.items: list[dict] = []

    def add(self, name: str, step: Step, **data) -> None:
        self.items.append({"event": name, "step": step.step, "t": step.t, **data})

    def has(self, name: str) -> bool:
        return any(e["event"] == name for e in self.items)

    def restore(self, checkpoint: dict) -> None:
        self.items = json.loads(checkpoint.get("events", "[]"))

    def saved(self) -> dict:
        return {"events": json.dumps(self.items)}


__all__ = ["Clock", "Events", "Step", "Tracker", "Trackers"]
