"""The continuation driver every sharp case uses.

Each point starts from the previous converged solution (its mesh, states and
parameters). A failed step is halved until it converges or the step falls below
``min_fraction`` of the requested spacing; then :class:`ContinuationFailed` reports
why the last try failed and the last parameter value reached; after a success the
step doubles again (up to the requested spacing). Folds are passed by choosing the
parameter: the two-phase budding path follows the boundary radius r_b, along which
the line tension, the natural parameter, has folds (:func:`.twophase.budding_path`).

A step is ``step(value, previous) -> result``: a chain result (failure: ``success``
is False) or a :class:`~.solution.SharpSolution` (failure: it raises
:class:`~phasefield_vesicle.errors.RunFailed`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import RunFailed


class ContinuationFailed(RunFailed):
    """A continuation path that stopped; ``reached`` holds the converged points."""

    def __init__(self, message: str, reached: list[tuple[float, Any]], value: float):
        super().__init__(message)
        self.reached = reached
        self.value = value


def follow(
    step: Callable[[float, Any], Any],
    start: Any,
    start_value: float,
    values: Sequence[float],
    name: str,
    min_fraction: float = 1 / 64,
) -> list[tuple[float, Any]]:
    """Converged results at each of ``values``, stepping from ``start``.

    ``step(value, previous)`` solves at ``value`` from the guess ``previous``.
    """
    out: list[tuple[float, Any]] = []
    prev, prev_value = start, start_value
    for target in values:
        span = target - prev_value
        if span == 0:
            out.append((target, prev))
            continue
        h = span
        while True:
            trial_value = prev_value + h
            if (h > 0 and trial_value > target) or (h < 0 and trial_value < target):
                trial_value = target
            res, why = _attempt(step, trial_value, prev)
            if why is None:
                prev, prev_value = res, trial_value
                h = min(abs(h) * 2, abs(span)) * np.sign(span)
                if trial_value == target:
                    break
            else:
                h = h / 2
                if abs(h) < min_fraction * abs(span) or abs(h) < 1e-12:
                    raise ContinuationFailed(
                        f"sharp solver did not converge: {why} at "
                        f"{name} = {trial_value:.6g}; "
                        f"last converged {name} = {prev_value:.6g}",
                        out,
                        prev_value,
                    )
        out.append((target, prev))
    return out


def _attempt(step, value: float, prev) -> tuple[Any, str | None]:
    """(result, None) on success, (None, why it failed) otherwise."""
    try:
        res = step(value, prev)
    except RunFailed as err:
        return None, str(err).removeprefix("sharp solver did not converge: ")
    if getattr(res, "success", True):
        return res, None
    return None, f"residual {res.residual:.2e} ({res.message})"


def grid(start: float, stop: float, n: int) -> np.ndarray:
    """n evenly spaced continuation values from start to stop (both included)."""
    return np.linspace(start, stop, n)
