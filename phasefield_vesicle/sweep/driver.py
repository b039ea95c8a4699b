"""Run a sweep: skip what is done, hand the rest to an engine, record as tasks finish."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .engines import LocalEngine
from .spec import Sweep
from .store import SweepStore
from .tasks import compute


@dataclass
class SweepProgress:
    """One status line on stderr: points done, failed, elapsed and an ETA from the
    mean time per point so far."""

    total: int
    done: int
    enabled: bool = True
    stream: object = sys.stderr
    failed: int = 0
    start: float = field(default_factory=time.monotonic)
    _first: int = 0

    def __post_init__(self):
        self._first = self.done

    def update(self, n: int, failed: int) -> None:
        self.done += n
        self.failed += failed
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        new = self.done - self._first
        left = self.total - self.done
        eta = f"{elapsed / new * left:.0f} s" if new else "--"
        self.stream.write(f"\r  {self.done}/{self.total} points  {self.failed} failed or "
                          f"skipped  elapsed {elapsed:.0f} s  ETA {eta}   ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def run_sweep(sweep: Sweep, out: str | Path, engine=None, progress: bool = True) -> dict:
    """Compute the points of ``sweep`` not yet recorded in ``out``; write the table.

    Returns counts: ``points``, ``computed`` (this call), ``ok``, ``failed``, ``skipped``,
    ``lost`` (tasks whose worker died: computed again by the next run), ``wall_seconds``
    and ``cpu_seconds`` (the workers' CPU time in the points computed now).
    """
    engine = engine or LocalEngine()
    store = SweepStore(out, sweep)
    done = store.records()
    todo = [t for t in sweep.tasks() if any(p.index not in done for p in t.points)]
    bar = SweepProgress(len(sweep.points), len(done), progress)
    t0, computed, cpu, lost = time.perf_counter(), 0, 0.0, []
    try:
        for task, result in engine.run(compute, todo, str(store.points_dir)):
            if isinstance(result, BaseException):
                lost.append(f"{task.id}: {' '.join(str(result).split())[:200]}")
                continue
            store.append(result)
            computed += len(result)
            cpu += sum(r.get("cpu_seconds") or 0.0 for r in result)
            bar.update(len(result), sum(r["status"] != "ok" for r in result))
    finally:
        bar.close()
        store.write_table()
    records = store.records()
    status = [r["status"] for r in records.values()]
    return {"points": len(sweep.points), "computed": computed, "ok": status.count("ok"),
            "failed": status.count("failed"), "skipped": status.count("skipped"),
            "lost": lost, "engine": engine.label,
            "wall_seconds": time.perf_counter() - t0, "cpu_seconds": cpu}
