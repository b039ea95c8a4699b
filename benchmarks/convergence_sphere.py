"""Sphere (v = 1): diffuse energy error against eps at fixed eps / h, and against h.

The exact answer is 4 pi k for every eps (the tanh profile gives it exactly in the
continuum), so the error of the relaxed state is the discretization's. Writes
benchmarks/results/convergence_sphere.csv and prints a markdown table with the measured
orders (used in docs/numerics.md).

    python benchmarks/convergence_sphere.py
"""

from __future__ import annotations

import csv
import itertools
import math
from pathlib import Path

from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run

OUT = Path(__file__).parent / "results" / "convergence_sphere.csv"


def sphere(eps: float, ratio: float) -> dict:
    h = eps / ratio
    box = 1.3 + 8 * eps
    n = round(box / h)
    scene = scene_from_dict({
        "scene": {"name": f"sphere-eps{eps}-r{ratio}"},
        "grid": {"cells": [n, 2 * n], "interface_width": eps, "box": [n * h, 2 * n * h]},
        "dynamics": {"tolerance": 1e-12},
        "output": {"progress": False},
    })
    s = run(scene)
    return {"eps": eps, "eps_over_h": ratio, "h": h, "cells": f"{n}x{2 * n}",
            "energy_over_4pi": s["energy_diffuse"] / (4 * math.pi),
            "error": abs(s["energy_diffuse"] / (4 * math.pi) - 1), "steps": s["steps"],
            "wall_seconds": s["wall_seconds"]}


def order(rows, key):
    out = []
    for a, b in itertools.pairwise(rows):
        out.append(math.log(a["error"] / b["error"]) / math.log(a[key] / b[key]))
    return out


def main() -> None:
    rows = []
    print("| eps | eps/h | cells | E / 4 pi k | error | order |")
    print("|---|---|---|---|---|---|")
    for ratio in (2.5, 4.0):
        series = [sphere(eps, ratio) for eps in (0.12, 0.08, 0.06)]
        orders = [float("nan"), *order(series, "eps")]
        for r, p in zip(series, orders, strict=True):
            print(f"| {r['eps']} | {ratio} | {r['cells']} | {r['energy_over_4pi']:.6f} | "
                  f"{r['error']:.2e} | {p:.2f} (in eps) |")
        rows += series
    series = [sphere(0.12, ratio) for ratio in (2.5, 4.0, 6.0)]
    orders = [float("nan"), *order(series, "h")]
    for r, p in zip(series, orders, strict=True):
        print(f"| {r['eps']} | {r['eps_over_h']} | {r['cells']} | {r['energy_over_4pi']:.6f} | "
              f"{r['error']:.2e} | {p:.2f} (in h) |")
    rows += series
    OUT.parent.mkdir(exist_ok=True)
    with open(OUT, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
