"""Natural-parameter continuation shared by all cases.

Each point starts from the previous converged solution (its mesh, states and
parameters). A failed step is halved until it converges or the step falls below
``min_fraction`` of the requested spacing; then :class:`RunFailed` reports the
residual and the last parameter value reached. Nothing is returned for a failed path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import RunFailed
from .bvp import ChainResult


class ContinuationFailed(RunFailed):
    """A continuation path that stopped; ``reached`` holds the converged points."""

    def __init__(self, message: str, reached: list[tuple[float, Any]], value: float):
        super().__init__(message)
        self.reached = reached
        self.value = value


def follow(
    step: Callable[[float, ChainResult], ChainResult],
    start: ChainResult,
    start_value: float,
    values: Sequence[float],
    name: str,
    min_fraction: float = 1 / 64,
) -> list[tuple[float, ChainResult]]:
    """Converged chain results at each of ``values``, stepping from ``start``.

    ``step(value, previous)`` solves at ``value`` from the guess ``previous``.
    """
    out: list[tuple[float, ChainResult]] = []
    prev, prev_value = start, start_value
    for target in values:
        span = target - prev_value
        if span == 0:
            out.append((target, prev))
            continue
        h = span
        last = prev
        while True:
            trial_value = prev_value + h
            if (h > 0 and trial_value > target) or (h < 0 and trial_value < target):
                trial_value = target
            res = step(trial_value, prev)
            if res.success:
                prev, prev_value = res, trial_value
                h = min(abs(h) * 2, abs(span)) * np.sign(span)
                if trial_value == target:
                    break
            else:
                last = res
                h = h / 2
                if abs(h) < min_fraction * abs(span) or abs(h) < 1e-12:
                    raise ContinuationFailed(
                        f"sharp solver did not converge: residual {last.residual:.2e} at "
                        f"{name} = {trial_value:.6g}; "
                        f"last converged {name} = {prev_value:.6g} "
                        f"({last.message})",
                        out,
                        prev_value,
                    )
        out.append((target, prev))
    return out


def grid(start: float, stop: float, n: int) -> np.ndarray:
    """n evenly spaced continuation values from start to stop (both included)."""
    return np.linspace(start, stop, n)


DIRECT_LOW = 0.7  # lowest v where a spheroid guess lands on the prolate/oblate branch


def closed_path(v, branch, mat, pressure, tol):
    """Reach a closed vesicle of reduced volume v (or pressure p) on ``branch``.

    prolate/oblate: the spheroid of the target v is tried first for v in [0.7, 1]
    (there it converges onto the branch: energies equal those of the continuation from
    0.95 to 1e-9, docs/sharp.md); otherwise continuation in v from 0.7 (below) or 0.95
    (from the spheroid there). Nonzero C is reached by continuation in C
    when the direct start fails. (The stomatocyte branch has its own start,
    :func:`.closed.stomatocyte_path`.)
    """
    from . import closed as cl

    def attempt(v_start, material):
        merid = cl.spheroid_guess(v_start if v_start is not None else 1.0, branch)
        t, Y, P = cl.initial_closed(merid, material, pressure, lam=0.5 * (pressure or 0.0))
        return cl.solve_chain_closed(material, v_start, pressure, t, Y, P, tol)

    def v_step(val, prev):
        return cl.solve_chain_closed(mat, val, pressure, *prev.guess(), tol)

    if pressure is not None:
        res = attempt(None, mat)
        if not res.success:
            raise cl._fail(branch, res, f"p = {pressure}")
        return cl.closed_solution(res, branch)

    if DIRECT_LOW <= v <= 1.0:
        res = attempt(v, mat)
        if res.success:
            return cl.closed_solution(res, branch)
    v_start = DIRECT_LOW if v < DIRECT_LOW else 0.95
    res0 = attempt(v_start, mat)
    c_target = float(mat.C.value(0.0))
    if not res0.success and c_target != 0.0:
        res0 = attempt(v_start, cl.Material.of(mat.k, 0.0, mat.kG))

        def c_step(val, prev):
            m = cl.Material.of(mat.k, val, mat.kG)
            return cl.solve_chain_closed(m, v_start, None, *prev.guess(), tol)

        if res0.success:
            res0 = follow(c_step, res0, 0.0, [c_target], "C")[-1][1]
    if not res0.success:
        raise cl._fail(branch, res0, f"v = {v_start} (start)")
    n = max(2, int(np.ceil(abs(v - v_start) / 0.1)) + 1)
    path = follow(v_step, res0, v_start, grid(v_start, v, n)[1:], "v")
    return cl.closed_solution(path[-1][1], branch)
