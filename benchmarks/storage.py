"""Storage: time to write one snapshot (with its checkpoint) against the number of
snapshots already stored, and the peak memory of a 500-snapshot run, for the
append-only writer (io/results.py) and the format-1 writer it replaced (kept below,
verbatim in what it does: every snapshot in memory, the whole file rewritten).

    python benchmarks/storage.py                 # 96^3 two-phase, counts 1 10 100 1000
    python benchmarks/storage.py --quick         # 32^3, counts 1 10 100 (a minute)
    python benchmarks/storage.py --memory-only --memory-cells 96 --memory-writers append-only

Writes benchmarks/results/storage.csv (and storage_memory.csv).
"""

from __future__ import annotations

import argparse
import csv
import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from phasefield_vesicle.io.atomic import atomic_path
from phasefield_vesicle.io.results import ResultWriter

RESULTS = Path(__file__).parent / "results"


@dataclass
class OldWriter:
    """The format-1 ResultWriter (before the append-only layout), its write path only."""

    out_dir: Path
    snapshots: list = field(default_factory=list)
    checkpoint: dict | None = None
    min_interval: float = 5.0
    _last_flush: float = 0.0

    def add_snapshot(self, step, t, state):
        self.snapshots.append((step, t, np.array(state, dtype=np.float32)))

    def set_checkpoint(self, state, **attrs):
        self.checkpoint = {"state": np.array(state, dtype=np.float64), **attrs}

    def flush(self, force=False):
        now = time.monotonic()
        if not force and now - self._last_flush < self.min_interval:
            return
        with atomic_path(Path(self.out_dir) / "result.h5") as tmp, h5py.File(tmp, "w") as f:
            sn = f.create_group("snapshots")
            sn.create_dataset("step", data=[x[0] for x in self.snapshots])
            sn.create_dataset("t", data=[x[1] for x in self.snapshots])
            sn.create_dataset("state", data=np.stack([x[2] for x in self.snapshots]),
                              compression="gzip", compression_opts=4, shuffle=True)
            c = f.create_group("checkpoint")
            c.create_dataset("state", data=self.checkpoint["state"])
            c.attrs.update({k: v for k, v in self.checkpoint.items() if k != "state"})
        self._last_flush = now


def vesicle_state(n: int, shift: float = 0.0) -> np.ndarray:
    """A two-phase state on n^3 cells of a box of side 3: a sphere of radius 1 with a
    cap of phase A, the interfaces resolved by 4 cells (compresses as a run's would)."""
    x = np.linspace(-1.5, 1.5, n)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    eps = 3.0 / n * 2
    phi = np.tanh((1.0 - np.sqrt(X**2 + Y**2 + Z**2)) / (np.sqrt(2) * eps))
    u = np.tanh((Z - 0.3 - shift) / (np.sqrt(2) * eps))
    return np.stack([phi, u])


def new_writer(directory: Path, n: int) -> ResultWriter:
    x = np.linspace(-1.5, 1.5, n)
    grid = {"geometry": "3d", "cells": [n, n, n], "box": [3.0] * 3,
            "spacing": [3.0 / n] * 3, "axis_0": x, "axis_1": x, "axis_2": x}
    attrs = {"model": "phase-field", "geometry": "3d", "fields": ["phi", "u"],
             "scene_toml": ""}
    return ResultWriter(directory, attrs, grid)


def write(writer, step: int, state: np.ndarray) -> tuple[float, float]:
    """One snapshot as trackers.Storage stores it: the snapshot, then the checkpoint and a
    forced flush (a run flushes at most every 5 s unless a checkpoint is due).
    Returns the seconds of the two parts."""
    t0 = time.perf_counter()
    writer.add_snapshot(step, 0.1 * step, state)
    t1 = time.perf_counter()
    writer.set_checkpoint(state, t=0.1 * step, step=step)
    if hasattr(writer, "add_row"):
        writer.add_row({"step": step, "t": 0.1 * step, "energy": 1.0})
    writer.flush(force=True)
    return t1 - t0, time.perf_counter() - t1


def timing(kind: str, n: int, counts: list[int], repeats: int = 3) -> list[dict]:
    """Seconds per write when ``count`` snapshots are stored (median of ``repeats``)."""
    rows = []
    state = vesicle_state(n)
    with tempfile.TemporaryDirectory(dir=RESULTS.parent) as tmp:
        w = new_writer(Path(tmp), n) if kind == "append-only" else OldWriter(Path(tmp))
        stored = 0
        for count in counts:
            while stored < count - 1:  # fill up to count - 1 (a run flushes every 5 s)
                w.add_snapshot(stored, 0.1 * stored, state)
                w.flush()
                stored += 1
            times = []
            for r in range(repeats):  # the count-th write, repeated on the same count
                times.append(write(w, stored, state))  # (append-only: replaces that step)
                if kind == "old" and r < repeats - 1:
                    w.snapshots.pop()
            stored += 1
            snap, flush = np.median(times, axis=0)
            rows.append({"writer": kind, "cells": f"{n}^3", "fields": 2, "stored": count,
                         "snapshot_seconds": round(float(snap), 4),
                         "checkpoint_flush_seconds": round(float(flush), 4),
                         "seconds_per_write": round(float(snap + flush), 4)})
            print(rows[-1], flush=True)
        if kind == "append-only":
            w.close()
    return rows


def peak_rss_kib() -> int:
    """This process's peak resident memory (VmHWM; ru_maxrss would carry the parent's
    peak over the exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def peak_memory(kind: str, n: int, snapshots: int) -> dict:
    """Peak resident memory (MiB) of a fresh process writing ``snapshots`` snapshots the
    way a run does (flush at most every 5 s, forced at the end)."""
    code = f"""
import sys, tempfile
from pathlib import Path
sys.path.insert(0, {str(Path(__file__).parent)!r})
import storage as b
state = b.vesicle_state({n})
base = b.peak_rss_kib()
with tempfile.TemporaryDirectory(dir={str(RESULTS.parent)!r}) as tmp:
    w = b.new_writer(Path(tmp), {n}) if {kind!r} == "append-only" else b.OldWriter(Path(tmp))
    for i in range({snapshots}):
        w.add_snapshot(i, 0.1 * i, state)
        w.set_checkpoint(state, t=0.1 * i, step=i)
        w.flush()
    w.flush(force=True)
    print(base, b.peak_rss_kib())
"""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    base, peak = (int(v) / 1024 for v in out)
    row = {"writer": kind, "cells": f"{n}^3", "fields": 2, "snapshots": snapshots,
           "peak_MiB": round(peak, 1), "before_writing_MiB": round(base, 1),
           "wall_seconds": round(time.perf_counter() - t0, 1)}
    print(row, flush=True)
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="32^3, counts 1 10 100")
    p.add_argument("--old-counts", default="1,10,30",
                   help="stored counts for the old writer (each flush rewrites them all)")
    p.add_argument("--memory-cells", type=int, default=48,
                   help="cells per side of the 500-snapshot memory runs (both writers)")
    p.add_argument("--memory-only", action="store_true", help="only the memory runs")
    p.add_argument("--memory-writers", default="append-only,old",
                   help="which writers the memory runs use")
    args = p.parse_args()
    n = 32 if args.quick else 96
    counts = [1, 10, 100] if args.quick else [1, 10, 100, 1000]
    old_counts = [int(c) for c in args.old_counts.split(",")]
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    RESULTS.mkdir(exist_ok=True)
    suffix = "_quick" if args.quick else ""
    if not args.memory_only:
        rows = timing("append-only", n, counts) + timing("old", n, old_counts)
        with open(RESULTS / f"storage{suffix}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    mem = [peak_memory(kind, args.memory_cells, 500)
           for kind in args.memory_writers.split(",")]
    path = RESULTS / f"storage_memory{suffix}.csv"
    new = not path.exists()
    with open(path, "a", newline="") as fh:  # rows of several invocations accumulate
        w = csv.DictWriter(fh, fieldnames=list(mem[0]))
        if new:
            w.writeheader()
        w.writerows(mem)
    print(json.dumps({"load_average_at_start": load}))


if __name__ == "__main__":
    main()
