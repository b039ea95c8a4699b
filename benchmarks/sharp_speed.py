"""Sharp solver speed, the code before the compiled collocation Newton (commit c11b087)
and today's side by side in one run.

    PYTHONPATH=. python benchmarks/sharp_speed.py [--repeats 3]

The old package is exported with ``git archive c11b087`` into a temporary directory;
each version runs the same cases in its own process (``--worker``, one thread: numba,
OpenBLAS, OpenMP), after one warm-up round (numba's cached kernels load, scipy
imports), and the versions alternate per repeat so that both see the same machine load.
The CSV gives, for wall-clock and for the process's CPU time (on a shared machine the
CPU time is the closer estimate of an unloaded wall time), the fastest repeat and the
median of each case and version, the speed-up of the fastest repeats, the energies of
both versions (the same answer), and the machine's 1-minute load average during the
run: benchmarks/results/sharp_speed.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

OLD_COMMIT = "c11b087"
ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks" / "results" / "sharp_speed.csv"


def _timed(fn: Callable[[], object]) -> tuple[tuple[float, float], object]:
    """((wall s, CPU s of this process), fn())."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return (time.perf_counter() - t0, time.process_time() - c0), out


def _per(dt: tuple[float, float], n: int) -> tuple[float, float]:
    return dt[0] / n, dt[1] / n


def cases() -> dict[str, tuple[str, Callable[[], tuple[tuple[float, float], float]]]]:
    """name -> (what is timed, fn() -> ((wall s, CPU s) per solve, energy))."""
    from phasefield_vesicle.sharp import (
        adhesion_path,
        budding_path,
        endocytosis_path,
        solve_closed,
        solve_edge,
        solve_two_phase,
    )

    def scratch(fn):
        def run():
            dt, sol = _timed(fn)
            return dt, sol.energy

        return run

    def points(start, step, values):
        """Mean time of one continuation point: each solve starts from the last."""

        def run():
            sol = start()

            def walk():
                s = sol
                for v in values:
                    s = step(v, s)
                return s

            dt, last = _timed(walk)
            return _per(dt, len(values)), last.energy

        return run

    def path(fn, n):
        def run():
            dt, sols = _timed(fn)
            return _per(dt, n), sols[-1].energy

        return run

    def budding(sigma0, radii):
        def run():
            dt, sols = _timed(
                lambda: budding_path(0.85, 0.1, radii, start_line_tension=sigma0)
            )
            return dt, sols[-1].energy

        return run

    return {
        "closed v=0.9": ("from scratch", scratch(lambda: solve_closed(0.9))),
        "closed v=0.8": ("from scratch", scratch(lambda: solve_closed(0.8))),
        "closed v=0.7": ("from scratch", scratch(lambda: solve_closed(0.7))),
        "closed v 0.80->0.75": (
            "per point (5)",
            points(
                lambda: solve_closed(0.8),
                lambda v, s: solve_closed(v, guess=s),
                np.linspace(0.8, 0.75, 6)[1:],
            ),
        ),
        "oblate v=0.7": ("from scratch", scratch(lambda: solve_closed(0.7, "oblate"))),
        "two-phase v=0.85 f=0.1 sigma=0.5": (
            "from scratch",
            scratch(lambda: solve_two_phase(0.85, 0.1, 0.5)),
        ),
        "two-phase sigma 0.5->0.6": (
            "per point (5)",
            points(
                lambda: solve_two_phase(0.85, 0.1, 0.5),
                lambda x, s: solve_two_phase(0.85, 0.1, x, guess=s),
                np.linspace(0.5, 0.6, 6)[1:],
            ),
        ),
        "budding from a flat domain (sigma=0), r_b 0.45->0.05": (
            "whole path (9 points)",
            budding(0.0, np.linspace(0.45, 0.05, 9)),
        ),
        "budding, shipped scene (sigma=0.5), r_b 0.50->0.05": (
            "whole path (21 points)",
            budding(0.5, np.linspace(0.5035, 0.05, 20)),
        ),
        "endocytosis sbar0=0.8": (
            "from scratch",
            path(lambda: endocytosis_path([0.8]), 1),
        ),
        "endocytosis sbar0 0.3->1.6": (
            "path mean (20)",
            path(lambda: endocytosis_path(np.linspace(0.3, 1.6, 20)), 20),
        ),
        "adhesion alpha_c=0.2": ("from scratch", path(lambda: adhesion_path([0.2]), 1)),
        "adhesion alpha_c 0.4->0.02": (
            "path mean (20)",
            path(lambda: adhesion_path(np.linspace(0.4, 0.02, 20)), 20),
        ),
        "edge gamma=60deg v=cap+0.1": (
            "from scratch",
            scratch(
                lambda: solve_edge(
                    _cap(math.radians(60)) + 0.1, math.radians(60), 0.0
                )
            ),
        ),
    }


def _cap(gamma: float) -> float:
    from phasefield_vesicle.sharp.edge import cap_volume

    return cap_volume(gamma)


def worker(repeats: int) -> None:
    todo = cases()
    for _, fn in todo.values():  # warm-up: caches, imports
        fn()
    out = {}
    for name, (what, fn) in todo.items():
        runs = [fn() for _ in range(repeats)]
        out[name] = {
            "what": what,
            "wall": [r[0][0] for r in runs],
            "cpu": [r[0][1] for r in runs],
            "energy": runs[-1][1],
        }
    print(json.dumps(out))


def _run_worker(pythonpath: Path, repeats: int) -> dict:
    one = {k: "1" for k in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    env = dict(os.environ, PYTHONPATH=str(pythonpath), **one)
    res = subprocess.run(
        [sys.executable, __file__, "--worker", "--repeats", str(repeats)],
        env=env,
        cwd=pythonpath,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def _export_old(tmp: Path) -> Path:
    """The package at OLD_COMMIT, exported (no worktree, nothing left in .git)."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", OLD_COMMIT, "phasefield_vesicle"],
        capture_output=True,
        check=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
    return tmp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.worker:
        worker(1)
        return
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    loads = []
    with tempfile.TemporaryDirectory() as tmp:
        old_root = _export_old(Path(tmp))
        for i in range(args.repeats):
            for version, root in (("old", old_root), ("new", ROOT)):
                runs[version].append(_run_worker(root, 1))
                loads.append(os.getloadavg()[0])
                print(f"repeat {i + 1}/{args.repeats}: {version} done", flush=True)
    rows = []
    for name, first in runs["new"][0].items():
        row = {"case": name, "timed": first["what"]}
        for clock in ("wall", "cpu"):
            t = {v: [r[name][clock][0] for r in runs[v]] for v in runs}
            row[f"old_{clock}_min_s"] = round(min(t["old"]), 4)
            row[f"new_{clock}_min_s"] = round(min(t["new"]), 4)
            row[f"old_{clock}_median_s"] = round(statistics.median(t["old"]), 4)
            row[f"new_{clock}_median_s"] = round(statistics.median(t["new"]), 4)
            row[f"speedup_{clock}"] = round(min(t["old"]) / min(t["new"]), 1)
        row["old_energy"] = runs["old"][-1][name]["energy"]
        row["new_energy"] = runs["new"][-1][name]["energy"]
        row["load_avg_1min"] = f"{min(loads):.1f}-{max(loads):.1f}"
        rows.append(row)
        print(rows[-1], flush=True)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with OUT.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
