"""Budding threshold: line-tension scans of the phase field against the sharp solver.

Domain-induced budding of a cap domain (fraction f) on a vesicle of reduced volume v.
The onset of budding is taken as the line tension at which a neck first appears (the
meridian radius gets an interior local minimum near the domain boundary). The sharp
solver gives sigma* by continuation in sigma; each phase-field resolution (eps, xi, h
refined together) gives it by a scan with continuation (each point starts from the
previous equilibrium) and linear interpolation of the boundary radius at which the
sharp neck appears. Writes benchmarks/results/budding_threshold.csv and prints a table.

    python benchmarks/budding_threshold.py [--quick]
"""

from __future__ import annotations

import csv
import itertools
import sys
import time
from pathlib import Path

import numpy as np

from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run
from phasefield_vesicle.sharp import solve_two_phase

OUT = Path(__file__).parent / "results" / "budding_threshold.csv"
V, F = 0.9, 0.1


def sharp_scan(sigmas):
    rows, guess = [], None
    for sig in sigmas:
        sol = solve_two_phase(V, F, sig, guess=guess)
        guess = sol
        rows.append({"model": "sharp", "eps": 0.0, "sigma": sig, "energy": sol.energy,
                     "boundary_radius": sol.boundary_radius,
                     "neck_radius": sol.neck_radius or np.nan})
    return rows


def phase_field_scan(sigmas, eps, xi):
    h = eps / 2.5
    box = [1.3 + 8 * eps, 2 * (2.0 + 8 * eps)]
    cells = [round(box[0] / h), round(box[1] / h)]
    rows, state = [], None
    for sig in sigmas:
        scene = scene_from_dict({
            "scene": {"name": f"bud-{sig}"},
            "membrane": {"initial": "prolate", "reduced_volume": V},
            "phases": {"fraction": F, "line_tension": sig, "interface_width": xi},
            "grid": {"cells": cells, "interface_width": eps, "box": box},
            "dynamics": {"tolerance": 1e-10, "max_steps": 400},
            "output": {"progress": False},
        })
        t0 = time.perf_counter()
        s, state = run(scene, state=state, return_state=True)
        rows.append({"model": "phase-field", "eps": eps, "xi": xi, "sigma": sig,
                     "energy": s["energy_diffuse"], "energy_sharp": s["energy"],
                     "boundary_radius": s["boundary_radius"],
                     "neck_radius": s["neck_radius"] or np.nan, "steps": s["steps"],
                     "stop_reason": s["stop_reason"], "wall": time.perf_counter() - t0})
        print(rows[-1], flush=True)
        if s["stop_reason"] == "pinch-off":
            break
    return rows


def onset(rows):
    """sigma at which the neck appears: midpoint of the bracketing scan points."""
    for a, b in itertools.pairwise(rows):
        if np.isnan(a["neck_radius"]) and not np.isnan(b["neck_radius"]):
            return 0.5 * (a["sigma"] + b["sigma"]), 0.5 * (b["sigma"] - a["sigma"])
    return np.nan, np.nan


def main() -> None:
    quick = "--quick" in sys.argv
    sigmas = np.round(np.arange(2.5, 6.01, 0.5 if quick else 0.25), 3)
    sharp = sharp_scan(sigmas)
    rows = list(sharp)
    results = [("sharp", *onset(sharp))]
    for eps, xi in ((0.08, 0.1), (0.06, 0.075)) if quick else ((0.1, 0.125), (0.08, 0.1),
                                                                (0.06, 0.075)):
        pf = phase_field_scan(sigmas, eps, xi)
        rows += pf
        results.append((f"phase field eps={eps} xi={xi}", *onset(pf)))
    OUT.parent.mkdir(exist_ok=True)
    keys = sorted({k for r in rows for k in r})
    with open(OUT, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    print("| model | sigma at neck onset | bracket +- |")
    print("|---|---|---|")
    for name, sig, err in results:
        print(f"| {name} | {sig:.3f} | {err:.3f} |")


if __name__ == "__main__":
    main()
