"""Two-phase phase-field equilibria converging to the sharp solver as eps -> 0.

For five (v, fraction, sigma, kG_A, C_A) points (kG_B = C_B = 0), one of them near
budding, one with a Gaussian modulus difference and the coat of
configs/coat_endocytosis.toml (C_A = 3), the phase field is
relaxed at eps = 0.1, 0.08, 0.06 (xi = 1.25 eps, h = eps / 2.5: all refined together)
and compared with `sharp.solve_two_phase`: the energy of the phi = 0 surface (bending
with k(u), C(u) + sigma x boundary length + the Gaussian term), the diffuse energy, the
boundary radius, the Gaussian energy (kG_A != 0), and
the distance between the phi = 0 meridian and the sharp one (largest and mean of the
signed distance of the contour points to the sharp meridian). Orders are fitted between
successive eps. Writes benchmarks/results/two_phase_convergence.csv and prints markdown.

    python benchmarks/two_phase_convergence.py [--only 4]

``--only`` reruns the points of those indices and keeps the other rows of the CSV.
``--xi-study`` instead relaxes the Gaussian point at eps = 0.1 with xi = 1.25 eps and
0.82 eps and prints the Gaussian energy's error at each (its first order in xi).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from common import meridian_distance

from phasefield_vesicle.analysis.surface import meridian_contours
from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build
from phasefield_vesicle.sharp import solve_two_phase

OUT = Path(__file__).parent / "results" / "two_phase_convergence.csv"
POINTS = [(0.95, 0.2, 1.0, 0.0, 0.0), (0.9, 0.3, 2.0, 0.0, 0.0), (0.9, 0.1, 3.0, 0.0, 0.0),
          (0.9, 0.3, 2.0, -0.5, 0.0), (0.95, 0.05, 0.5, 0.0, 3.0)]
KEYS = ("v", "fraction", "sigma", "kG_A", "C_A")
EPSILONS = (0.1, 0.08, 0.06)


def phase_field(v, f, sigma, eps, kg=0.0, c=0.0, xi_per_eps=1.25):
    h = eps / 2.5
    box = [1.3 + 8 * eps, 2 * (2.0 + 8 * eps)]
    scene = scene_from_dict({
        "scene": {"name": f"conv-{v}-{f}-{sigma}-{kg}-{c}-{eps}"},
        "membrane": {"initial": "prolate", "reduced_volume": v},
        "phases": {"fraction": f, "line_tension": sigma, "interface_width": xi_per_eps * eps,
                   "gaussian_modulus": [kg, 0.0], "spontaneous_curvature": [c, 0.0]},
        "grid": {"cells": [round(box[0] / h), round(box[1] / h)], "interface_width": eps,
                 "box": box},
        "dynamics": {"tolerance": 1e-10, "max_steps": 400},
        "output": {"progress": False},
    })
    summary, state = run(scene, return_state=True)
    return scene, summary, state


def phase_field_meridian_distance(scene, state, sol) -> tuple[float, float]:
    """Largest and mean distance of the phi = 0 meridian to the sharp one."""
    c = max(meridian_contours(build(scene).grid, state[0]), key=len)
    return meridian_distance(c, np.stack([sol.r, sol.z], 1))


def measure(point) -> list[dict]:
    v, f, sigma, kg, c = point
    sol = solve_two_phase(v, f, sigma, spontaneous_curvature=(c, 0.0),
                          gaussian_modulus=(kg, 0.0))
    rows = []
    for eps in EPSILONS:
        scene, s, state = phase_field(v, f, sigma, eps, kg, c)
        dmax, dmean = phase_field_meridian_distance(scene, state, sol)
        rows.append({**dict(zip(KEYS, point, strict=True)), "eps": eps,
                     "energy_sharp_ref": sol.energy, "energy_sharp": s["energy"],
                     "energy_diffuse": s["energy_diffuse"],
                     "boundary_radius_ref": sol.boundary_radius,
                     "boundary_radius": s["boundary_radius"],
                     "distance_max": dmax, "distance_mean": dmean,
                     "energy_gaussian_ref": sol.parts["gaussian"],
                     "energy_gaussian": s["energy_parts"].get("gaussian", 0.0),
                     "steps": s["steps"], "wall_seconds": s["wall_seconds"]})
        print(rows[-1], flush=True)
    return rows


def xi_study() -> None:
    """The Gaussian point at eps = 0.1: its error against xi at fixed eps."""
    v, f, sigma, kg, c = POINTS[3]
    ref = solve_two_phase(v, f, sigma, gaussian_modulus=(kg, 0.0)).parts["gaussian"]
    print("| xi / eps | xi | Gaussian energy (phi = 0) | sharp | error |\n|---|---|---|---|---|")
    for ratio in (1.25, 0.82):
        s = phase_field(v, f, sigma, 0.1, kg, c, ratio)[1]
        e = s["energy_parts"]["gaussian"]
        print(f"| {ratio} | {0.1 * ratio:.3f} | {e:.4f} | {ref:.4f} | {abs(e / ref - 1):.2e} |")


def stored_rows() -> list[dict]:
    """Rows of the existing CSV, numbers as floats (points without C_A get C_A = 0)."""
    if not OUT.exists():
        return []
    with open(OUT, newline="") as fh:
        rows = [{"C_A": 0.0, **{k: float(x) for k, x in r.items()}} for r in csv.DictReader(fh)]
    return [{**r, "steps": int(r["steps"])} for r in rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", type=int, nargs="+", help="indices into POINTS to rerun")
    parser.add_argument("--xi-study", action="store_true", help="xi at fixed eps instead")
    args = parser.parse_args()
    if args.xi_study:
        xi_study()
        return
    chosen = range(len(POINTS)) if args.only is None else args.only
    old = stored_rows()
    rows = []
    for n, point in enumerate(POINTS):
        if n in chosen:
            rows += measure(point)
        else:
            rows += [r for r in old if tuple(r[k] for k in KEYS) == point]
    OUT.parent.mkdir(exist_ok=True)
    with open(OUT, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| v, f, sigma, kG_A, C_A | eps | energy error | order | r_b error | order "
          "| max dist | order |")
    print("|---|---|---|---|---|---|---|---|")
    for i, r in enumerate(rows):
        e = abs(r["energy_sharp"] / r["energy_sharp_ref"] - 1)
        b = abs(r["boundary_radius"] - r["boundary_radius_ref"])
        d = r["distance_max"]
        cells = [f"{e:.2e}", "", f"{b:.2e}", "", f"{d:.2e}", ""]
        if i % len(EPSILONS):
            p = rows[i - 1]
            ratio = math.log(p["eps"] / r["eps"])
            pe = abs(p["energy_sharp"] / p["energy_sharp_ref"] - 1)
            pb = abs(p["boundary_radius"] - p["boundary_radius_ref"])
            cells[1] = f"{math.log(pe / e) / ratio:.2f}"
            cells[3] = f"{math.log(pb / b) / ratio:.2f}"
            cells[5] = f"{math.log(p['distance_max'] / d) / ratio:.2f}"
        head = "| " + ", ".join(f"{r[k]:g}" for k in KEYS) + f" | {r['eps']:g} | "
        print(head + " | ".join(cells) + " |")
    print("\n| v, f, sigma, kG_A | eps | Gaussian energy | sharp | error | order |")
    print("|---|---|---|---|---|---|")
    gauss = [r for r in rows if r["kG_A"]]
    for i, r in enumerate(gauss):
        e = abs(r["energy_gaussian"] / r["energy_gaussian_ref"] - 1)
        order = ""
        if i and gauss[i - 1]["kG_A"] == r["kG_A"]:
            p = gauss[i - 1]
            pe = abs(p["energy_gaussian"] / p["energy_gaussian_ref"] - 1)
            order = f"{math.log(pe / e) / math.log(p['eps'] / r['eps']):.2f}"
        print(f"| {r['v']}, {r['fraction']}, {r['sigma']}, {r['kG_A']} | {r['eps']} | "
              f"{r['energy_gaussian']:.4f} | {r['energy_gaussian_ref']:.4f} | {e:.2e} | {order} |")


if __name__ == "__main__":
    main()
