"""``phasefield-vesicle check DIR``: a stored result checked against the jump conditions.

The directory-level part of the check: it reads a result (phase-field or sharp), picks
the state, the scene's materials and the multipliers recorded with that state, and hands
fields and surfaces to :mod:`phasefield_vesicle.analysis.jumps` (eq. 52-54).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis.jumps import JumpReport, check_phase_field, check_sharp, phase_materials
from .scene import stiffness
from .trackers.stop import is_steady


def check_result(
    directory,
    *,
    time: float | None = None,
    snapshot: int | None = None,
    band: float | None = None,
    points: int = 24,
) -> JumpReport:
    """Check a stored result (phase-field or sharp) at its final state, the snapshot
    ``snapshot`` (index; negative counts from the end) or the stored time nearest
    ``time``. Sharp results: ``snapshot`` selects a continuation point.

    Raises :class:`~phasefield_vesicle.errors.ResultError` for unreadable results and
    :class:`~phasefield_vesicle.errors.UsageError` for a selection that does not exist.
    """
    from .errors import ResultError, UsageError
    from .io.results import load_result

    directory = Path(directory)
    if time is not None and snapshot is not None:
        raise UsageError("give --time or --snapshot, not both")
    res = load_result(directory)
    model = res.attrs.get("model")
    if model == "sharp":
        return _check_sharp_result(directory, res, time, snapshot, band)
    scene, grid = res.scene(), res.grid_backend()
    steps = np.asarray(res.snapshot_step)
    if time is None and snapshot is None:
        if res.checkpoint is None:
            raise ResultError(f"{res.path}: holds no final state")
        state = np.asarray(res.state(), float)
        step = int(_checkpoint_number(res, "step"))
        label = f"final state (step {step}, t = {_checkpoint_number(res, 't'):.6g})"
    else:
        if res.snapshots is None or len(steps) == 0:
            raise UsageError(f"{res.path}: holds no snapshots")
        if snapshot is not None:
            n = len(steps)
            if not -n <= snapshot < n:
                raise UsageError(f"snapshot {snapshot} does not exist (0 .. {n - 1})")
            i = snapshot % n
        else:
            i = int(np.argmin(np.abs(np.asarray(res.snapshot_t) - time)))
        state = np.asarray(res.state(i), float)
        step = int(steps[i])
        label = f"snapshot {i} (step {step}, t = {float(res.snapshot_t[i]):.6g})"
    row = _series_row(res, step)
    phases = scene.phases
    report = check_phase_field(
        grid, state, eps=scene.grid.interface_width, tension=row["tension"], phases=phases,
        membrane=(scene.membrane.bending_modulus, scene.membrane.spontaneous_curvature),
        phase_area_multiplier=row.get("multiplier_phase_area", 0.0), band=band,
        source=str(directory), state_label=label, points=points,
        pressure=row.get("pressure") if scene.substrate is None else None,
    )  # fmt: skip
    report.settings["multipliers"] = {k: row[k] for k in row if k not in CONVERGENCE_KEYS}
    reason = res.summary.get("stop_reason") if step == _final_step(res) else None
    if reason is not None:
        report.settings["stop_reason"] = reason
    report.not_converged = _not_converged(reason, row, stiffness(scene),
                                          scene.dynamics.tolerance)
    return report


#: The figures of a series row that say how converged it is, not multipliers.
CONVERGENCE_KEYS = ("step", "rate", "dt", "decrement")


def _not_converged(stop_reason: str | None, row: dict, k_max: float,
                   tolerance: float) -> str | None:
    """Why a state is not an equilibrium, or None: the run stopped at steady state, or
    the state recorded is steady by the run's criterion (trackers/stop.py: the rate, or
    the Newton decrement of a step of at least one relaxation time, below the scene's
    tolerance)."""
    if stop_reason == "steady state" or is_steady(row, k_max, tolerance):
        return None
    stopped = f"; the run stopped by {stop_reason}" if stop_reason else ""
    rate, decrement = row.get("rate"), row.get("decrement", float("nan"))
    measured = "no recorded rate" if rate is None else f"relative dissipation rate {rate:.2e}"
    if decrement == decrement:  # it counts only after a step of dt k_max >= 1
        measured += (f", Newton decrement {decrement:.2e} after a step of dt k_max = "
                     f"{row.get('dt', 0.0) * k_max:.3g}")
    return (f"{measured}: not below dynamics.tolerance {tolerance:.2g}{stopped} (continue "
            "the run to steady state)")


def _final_step(res) -> int | None:
    return None if res.checkpoint is None else int(_checkpoint_number(res, "step"))


def _checkpoint_number(res, key: str) -> float:
    """A number of the checkpoint, or ResultError naming it (a damaged attribute)."""
    from .errors import ResultError

    value = res.checkpoint.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
        raise ResultError(f"{res.path}: corrupt (checkpoint attribute {key!r} = "
                          f"{str(value)[:60]!r}, expected a number)")
    return float(value)


def _series_row(res, step: int) -> dict[str, float]:
    """tension, pressure and the other multipliers recorded at an accepted step."""
    from .errors import ResultError

    s = res.series
    if "step" not in s or "tension" not in s:
        raise ResultError(f"{res.path}: no multiplier series (tension) to check with")
    idx = np.nonzero(np.asarray(s["step"]) == step)[0]
    if len(idx) == 0:
        raise ResultError(f"{res.path}: no recorded multipliers at step {step}")
    i = int(idx[-1])
    keys = ["tension", "pressure", *CONVERGENCE_KEYS[1:]]
    keys += [k for k in s if k.startswith("multiplier_")]
    return {"step": step, **{k: float(np.asarray(s[k])[i]) for k in keys if k in s}}


def _check_sharp_result(directory, res, time, snapshot, band) -> JumpReport:
    from .errors import UsageError
    from .sharp.scene import case_of
    from .sharp.scene import load_result as load_sharp

    if time is not None:
        raise UsageError("a sharp result has no time axis; use --snapshot N for a "
                         "continuation point")  # fmt: skip
    data = load_sharp(directory)
    scene = res.scene()
    case = case_of(scene)
    if case not in ("closed", "two-phase"):
        raise UsageError(f"the jump check covers closed and two-phase sharp results, not "
                         f"case '{case}'")  # fmt: skip
    if snapshot is None:
        mer, label = data["final"], "final solution"
    else:
        pts = data["points"]
        if not pts:
            raise UsageError("this sharp result has no continuation points")
        n = len(pts)
        if not -n <= snapshot < n:
            raise UsageError(f"continuation point {snapshot} does not exist (0 .. {n - 1})")
        mer, label = pts[snapshot % n], f"continuation point {snapshot % n}"
    fig = mer["figures"]
    if case == "two-phase":
        mats = phase_materials(scene.phases)
        sigma = float(fig.get("line_tension", scene.phases.line_tension))
    else:
        m = scene.membrane
        mats = ((m.bending_modulus, m.spontaneous_curvature, 0.0),) * 2
        sigma = 0.0
    return check_sharp(mer, mats, sigma, source=str(directory), state=label,
                       band=0.0 if band is None else band)  # fmt: skip
