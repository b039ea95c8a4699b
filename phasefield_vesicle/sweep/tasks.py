"""What a worker computes: a phase-field point into its own result directory, or a
sharp line (each point from the previous solution). Returns one record per point.

A point that fails records its one-line reason; nothing a point raises escapes the task,
so one impossible point never stops the sweep.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Scene
from ..errors import RunFailed, VesicleError
from .spec import Point, Task

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMBA_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
#: The figures a point reports (NaN where a model or case has none).
FIGURES = ("energy", "reduced_volume", "boundary_radius", "neck_radius", "pressure")


def pin_threads() -> None:
    """One BLAS / OpenMP / numba thread in this worker process (workers share the cores).

    The variables take effect in libraries imported afterwards; numba, if already
    imported, is limited through its API (its variable must not change once its
    threads run)."""
    imported = "numba" in sys.modules
    for name in THREAD_VARIABLES:
        if not (imported and name == "NUMBA_NUM_THREADS"):
            os.environ[name] = "1"
    import numba

    numba.set_num_threads(1)


def one_line(err: BaseException) -> str:
    """An error as one line of at most 300 characters."""
    text = " ".join(str(err).split()) or type(err).__name__
    if not isinstance(err, VesicleError):
        text = f"internal error: {type(err).__name__}: {text}"
    return text[:300]


def branch_of(scene: Scene) -> str:
    """The shape branch a point is on: [sharp] branch, else the initial shape."""
    if scene.scene.model == "sharp" and scene.sharp.branch is not None:
        return scene.sharp.branch
    initial = scene.membrane.initial
    return "prolate" if initial == "sphere" and scene.scene.model == "sharp" else initial


def record(task: Task, point: Point, status: str, *, reason: str = "", wall: float = 0.0,
           cpu: float = 0.0, figures: dict | None = None, converged: bool = False,
           stop_reason: str = "", directory: str | None = None) -> dict[str, Any]:
    """The row of a point in the sweep's table (``cpu``: this process's CPU seconds,
    which a loaded machine does not inflate as it does the wall time)."""
    figures = figures or {}
    return {
        "point": point.index, "task": task.id, "status": status, "reason": reason,
        **{k: _number(figures.get(k)) for k in FIGURES},
        "branch": branch_of(point.scene), "converged": converged,
        "stop_reason": stop_reason or status, "wall_seconds": wall, "cpu_seconds": cpu,
        "directory": directory,
    }


def _number(x) -> float | None:
    if x is None or isinstance(x, bool | str | list | tuple | dict):
        return None
    return float(x)


# --------------------------------------------------------------------------- phase field


def run_point(task: Task, root: str) -> list[dict]:
    """Run a phase-field point into ``root/<point id>`` (resuming its own checkpoint
    when an earlier, killed sweep left one); the summary gives the record."""
    from ..io.results import load_result
    from ..run import resume_run, run

    (point,) = task.points
    directory = Path(root) / point.id
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        summary = _finished_summary(directory)
        if summary is None:
            try:
                resumable = load_result(directory).checkpoint is not None
            except VesicleError:
                resumable = False
            summary = (resume_run(directory, progress=False) if resumable
                       else run(point.scene, directory, progress=False))
    except RunFailed as err:
        summary = _finished_summary(directory) or {}
        return [record(task, point, "failed", reason=one_line(err), figures=summary,
                       wall=time.perf_counter() - t0, cpu=time.process_time() - c0,
                       stop_reason="failed", directory=point.id)]
    except Exception as err:
        return [record(task, point, "failed", reason=one_line(err),
                       wall=time.perf_counter() - t0, cpu=time.process_time() - c0,
                       directory=point.id)]
    return [record(task, point, "ok", figures=summary, wall=time.perf_counter() - t0,
                   cpu=time.process_time() - c0, converged=bool(summary.get("converged")),
                   stop_reason=str(summary.get("stop_reason", "")), directory=point.id)]


def _finished_summary(directory: Path) -> dict | None:
    import json

    path = directory / "summary.json"
    if not path.exists():
        return None
    summary = json.loads(path.read_text())
    reason = str(summary.get("stop_reason", ""))
    return None if reason.startswith(("failed", "interrupted")) else summary


# --------------------------------------------------------------------------- sharp


def solve_sharp(scene: Scene, guess=None):
    """The sharp solution of a point scene, from ``guess`` (the previous point of the
    line) where the case's solver takes one (closed, two-phase), else from scratch."""
    from ..sharp import solve_closed, solve_two_phase
    from ..sharp.scene import case_of, solve_scene

    case = case_of(scene)
    if guess is None or case not in ("closed", "two-phase"):
        return solve_scene(scene)[0][-1]
    m, sh, ph = scene.membrane, scene.sharp, scene.phases
    v = None if sh.pressure is not None else m.reduced_volume
    if case == "closed":
        return solve_closed(v, branch_of(scene), m.spontaneous_curvature,
                            bending_modulus=m.bending_modulus, pressure=sh.pressure,
                            guess=guess, tol=sh.tolerance)
    return solve_two_phase(v, ph.fraction, ph.line_tension, tuple(ph.bending_modulus),
                           tuple(ph.spontaneous_curvature), tuple(ph.gaussian_modulus),
                           branch_of(scene), pressure=sh.pressure, guess=guess,
                           tol=sh.tolerance)


def run_line(task: Task) -> list[dict]:
    """Follow a sharp line point by point, each from the previous converged solution.

    A failed step is retried in halved steps, ``task.halvings`` times, by the shared
    continuation driver (sharp/continuation.follow). With ``on_failure = 'end-line'`` a
    failure after a converged point ends the line (the branch ended there: its remaining
    points are recorded as skipped); failures before the first converged point are each
    tried from scratch.
    """
    out, prev, ended = [], None, ""
    for point in task.points:
        if ended:
            out.append(record(task, point, "skipped", reason=ended))
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sol = (solve_sharp(point.scene) if prev is None
                   else _continue(task, point, *prev))
        except Exception as err:
            out.append(record(task, point, "failed", reason=one_line(err),
                              wall=time.perf_counter() - t0, cpu=time.process_time() - c0))
            if prev is not None and task.on_failure == "end-line":
                where = value_of(point, task.line_key)
                ended = f"not tried: the line ended at {task.line_key} = {where:g}"
            continue
        out.append(record(task, point, "ok", wall=time.perf_counter() - t0,
                          cpu=time.process_time() - c0, converged=True, stop_reason="solved",
                          figures={k: getattr(sol, k) for k in FIGURES}))
        prev = (sol, value_of(point, task.line_key)) if task.line_key else None
    return out


@dataclass
class _Step:
    """A line step as the continuation driver sees it."""

    solution: Any = None
    error: Exception | None = None

    residual = float("nan")  # the error's message carries the solver's residual

    @property
    def success(self) -> bool:
        return self.error is None

    @property
    def message(self) -> str:
        return one_line(self.error) if self.error else ""


def _continue(task: Task, point: Point, guess, start: float):
    """The point's solution reached from ``guess`` at line value ``start``."""
    from ..sharp.continuation import ContinuationFailed, follow

    errors = []

    def step(value: float, prev: _Step) -> _Step:
        try:
            return _Step(solve_sharp(with_value(point.scene, task.line_key, value),
                                     prev.solution))
        except RunFailed as err:
            errors.append(err)
            return _Step(error=err)

    try:
        path = follow(step, _Step(guess), start, [value_of(point, task.line_key)],
                      task.line_key, min_fraction=0.5 ** task.halvings * (1 - 1e-9))
    except ContinuationFailed as err:
        raise RunFailed(f"{one_line(errors[-1])} (from {task.line_key} = {err.value:g}, "
                        f"step halved {task.halvings}x)") from None
    return path[-1][1].solution


def value_of(point: Point, key: str) -> float:
    section, _, name = key.partition(".")
    return float(getattr(getattr(point.scene, section), name))


def with_value(scene: Scene, key: str, value: float) -> Scene:
    """The scene with one key changed (a value between two validated ones of a line)."""
    section, _, name = key.partition(".")
    table = dataclasses.replace(getattr(scene, section), **{name: value})
    return dataclasses.replace(scene, **{section: table})


def compute(task: Task, root: str | None) -> list[dict]:
    """The records of a task: a sharp line, or a phase-field point under ``root``."""
    if task.points[0].scene.scene.model == "sharp":
        return run_line(task)
    return run_point(task, root)
