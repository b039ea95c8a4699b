"""The status line of a run on stderr."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

import numpy as np

from .base import Clock, Step, Tracker
from .stop import convergence


class Progress(Tracker):
    """Watches every accepted step for one status line on stderr, rewritten in place on
    a terminal, one line every ``log_interval`` s into a file. The percentage is the
    larger of t / t_end and the log-rate progress (never receding); "rate" is the measure
    the tolerance judges (trackers/stop.py: ``convergence``, the L2 rate or the Newton
    decrement, whichever is smaller; the line shows the decrement once it counts). The
    ETA extrapolates what the recent records predict: the wall time for log(rate) to
    reach log(tolerance)
    at its recent rate of fall, or for t to reach t_end at its recent pace, whichever
    comes first ("--" while neither falls towards its limit). The pace of t counts only
    while t / t_end leads the percentage: a relaxation whose t_end is far (10^9) ends by
    its rate, and the pace of its growing dt had predicted 10^10 s for a level that
    ended a minute later. The elapsed time is ``clock``'s (over all resumes)."""

    #: records (wall time, t, log rate) the ETA extrapolates from
    WINDOW = 6

    def __init__(self, enabled: bool, t_end: float, tolerance: float,
                 stream: TextIO | None = sys.stderr, log_interval: float = 10.0,
                 clock: Clock | None = None, k_max: float = 1.0):
        self.enabled = enabled and stream is not None
        self.k_max = k_max
        self.t_end, self.tol, self.stream = t_end, tolerance, stream
        self.terminal = self.enabled and bool(getattr(stream, "isatty", lambda: False)())
        self.interval_s = 0.5 if self.terminal else log_interval
        self.clock = clock or Clock()
        self.first_rate: float | None = None
        self._last = 0.0
        self._frac = 0.0
        self._time_leads = True
        self._recent: list[tuple[float, float, float]] = []

    def elapsed(self) -> float:
        return self.clock.elapsed()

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
        self._time_leads = by_time >= by_rate
        return self._frac

    def sample(self, t: float, rate: float) -> None:
        """Keep the last WINDOW records for the ETA."""
        if rate > 0 and math.isfinite(rate):
            self._recent = [*self._recent[-(self.WINDOW - 1):],
                            (self.elapsed(), t, math.log(rate))]

    def eta(self, t: float) -> float | None:
        """Seconds left as the recent records predict (class docstring), or None."""
        if len(self._recent) < 3:
            return None
        wall, times, logs = (np.array(c) for c in zip(*self._recent, strict=True))
        span = wall[-1] - wall[0]
        if span <= 0:
            return None
        left = []
        fall = np.polyfit(wall, logs, 1)[0]  # d log(rate) / d wall time
        if fall < 0:
            left.append(max(logs[-1] - math.log(self.tol), 0.0) / -fall)
        pace = (times[-1] - times[0]) / span
        if pace > 0 and np.isfinite(self.t_end) and self._time_leads:
            left.append(max(self.t_end - t, 0.0) / pace)
        return min(left) if left else None

    def update(self, step: int, t: float, energy: float, rate: float,
               force: bool = False, name: str = "rate") -> None:
        """The status line; ``rate`` is the measure the tolerance judges, ``name`` its
        name on the line."""
        if not self.enabled:
            return
        now = time.monotonic()
        frac = self.fraction(t, rate)
        self.sample(t, rate)
        if not force and now - self._last < self.interval_s:
            return
        self._last = now
        left = self.eta(t)
        eta = "--" if left is None else f"{left:.0f} s"
        line = (
            f"  {100 * frac:5.1f}%  step {step}  t = {t:.4g}  E_diffuse = {energy:.6f}  "
            f"{name} = {rate:.2e}  elapsed {self.elapsed():.0f} s  ETA {eta}"
        )
        self.stream.write(f"\r{line}   " if self.terminal else f"{line}\n")
        self.stream.flush()

    def close(self) -> None:
        if self.terminal:
            self.stream.write("\n")
            self.stream.flush()

    def handle(self, step: Step) -> None:
        value, name = self._measure(step)
        self.update(step.step, step.t, step.evaluation.energy, value, name=name)

    def conclude(self, last: Step, reason: str) -> str:
        """The final line, whatever the interval, and the end of the line."""
        value, name = self._measure(last)
        self.update(last.step, last.t, last.row["energy"], value, True, name)
        self.close()
        return reason

    def _measure(self, step: Step) -> tuple[float, str]:
        """The measure the tolerance judges, and its name on the line."""
        value, name = convergence(step.row, self.k_max) if step.row else (step.rate, "rate")
        return value, "Newton decrement" if name == "decrement" else "rate"


__all__ = ["Progress"]
