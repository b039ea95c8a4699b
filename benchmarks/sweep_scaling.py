"""Dask scale-out of a sweep: the same 8-line sharp budding sweep on a LocalCluster of
1 and of 2 worker processes (loopback, one thread each), one run after the other in one
process, and on the local process executor; the tables must be identical.

Writes benchmarks/results/sweep_scaling.csv (one row per engine) and prints the
speed-up. The load average of the machine before and after each run is recorded: on a
shared machine other processes take cores from the workers.

    PYTHONPATH=. python benchmarks/sweep_scaling.py [--lines 8] [--points 6]
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CSV = ROOT / "benchmarks" / "results" / "sweep_scaling.csv"


def sweep_file(directory: Path, lines: int, points: int) -> Path:
    path = directory / "scaling.toml"
    path.write_text(f"""
[sweep]
name = "scaling"
base = "{ROOT / 'configs' / 'sharp_two-phase.toml'}"
line = "phases.line_tension"

[[sweep.axis]]
key = "membrane.reduced_volume"
start = 0.8
stop = 0.94
num = {lines}

[[sweep.axis]]
key = "phases.line_tension"
start = 0.5
stop = 3.0
num = {points}

[sharp]
continuation = "none"
""")
    return path


def timed(name: str, sweep, out: Path, engine) -> dict:
    from phasefield_vesicle.sweep import read_table, run_sweep

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    result = run_sweep(sweep, out, engine, progress=False)
    wall = time.perf_counter() - t0
    rows = read_table(out).rows()
    print(f"{name}: {wall:.1f} s wall, {result['cpu_seconds']:.1f} s CPU in the points, "
          f"{result['ok']} ok, load {load0:.1f} -> {os.getloadavg()[0]:.1f}", flush=True)
    return {"engine": name, "wall_seconds": round(wall, 2),
            "cpu_seconds": round(result["cpu_seconds"], 2), "ok": result["ok"],
            "failed": result["failed"], "load_before": round(load0, 2),
            "load_after": round(os.getloadavg()[0], 2),
            "energies": [r["energy"] for r in rows]}


def dask_run(workers: int, sweep, out: Path) -> dict:
    from distributed import Client, LocalCluster

    from phasefield_vesicle.sweep import DaskEngine

    with LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                      host="127.0.0.1", dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.run(lambda: __import__("phasefield_vesicle.sharp"))  # imports before timing
        return timed(f"dask-{workers}", sweep, out, DaskEngine(client))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, default=8)
    ap.add_argument("--points", type=int, default=6)
    args = ap.parse_args()
    from phasefield_vesicle.sweep import LocalEngine, load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sweep = load_sweep(sweep_file(tmp, args.lines, args.points))
        runs = [dask_run(1, sweep, tmp / "d1"), dask_run(2, sweep, tmp / "d2"),
                timed("local-2", sweep, tmp / "local", LocalEngine(2))]
    same = all(r["energies"] == runs[0]["energies"] for r in runs)
    speedup = runs[0]["wall_seconds"] / runs[1]["wall_seconds"]
    print(f"{len(sweep.tasks())} tasks of {args.points} points: Dask 2 workers / 1 worker "
          f"speed-up {speedup:.2f}x; tables identical across engines: {same}")
    CSV.parent.mkdir(parents=True, exist_ok=True)
    with CSV.open("w", newline="") as fh:
        keys = ["engine", "wall_seconds", "cpu_seconds", "ok", "failed", "load_before",
                "load_after", "speedup_vs_dask_1", "identical_to_dask_1"]
        w = csv.DictWriter(fh, keys, extrasaction="ignore")
        w.writeheader()
        for r in runs:
            w.writerow({**r, "speedup_vs_dask_1": round(runs[0]["wall_seconds"]
                                                        / r["wall_seconds"], 3),
                        "identical_to_dask_1": r["energies"] == runs[0]["energies"]})
    print(f"wrote {CSV.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
