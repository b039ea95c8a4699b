"""Speed against accuracy: wall time to equilibrium and error against the sharp reference.

Scenes: the sphere (exact: E = 4 pi k, the unit sphere), the prolate at v = 0.9, the
two-phase budding scene just below its threshold (v = 0.9, fraction 0.1, sigma = 3;
the sharp solver buds at 3.375) and the prolate at v = 0.9 on the 3D grid. Methods:
the sharp BVP solver (tolerance swept), the cylindrical phase field with the IMEX
stepper (interface width, grid spacing h = eps / 2.5 and tolerance swept), the
same with py-pde's explicit Euler (the two coarsest points: finer ones take hours) and
the 3D phase field (stabilized IMEX). Errors: relative energy error (the energy of the
phi = 0 surface, measured sharp, against the sharp energy) and the largest distance of
the phi = 0 meridian to the sharp one, both centred on their volume centroid.

Writes benchmarks/results/speed_accuracy.csv and speed_accuracy.png (log-log error
against wall time, one curve per method, the Pareto front over all methods marked).
Single-threaded (NUMBA_NUM_THREADS=1).

    python benchmarks/speed_accuracy.py [--quick]
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from common import RESULTS, axisymmetric, machine, meridian_distance, write_csv
from skimage.measure import find_contours

from phasefield_vesicle.analysis.surface import meridian_contours
from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build
from phasefield_vesicle.sharp import solve_closed, solve_two_phase

BUDDING = {"fraction": 0.1, "line_tension": 3.0}


def meridian(setup, state: np.ndarray) -> np.ndarray:
    """The phi = 0 meridian (r, z) from the top pole: the cylindrical contour, or in 3D
    the contour of the x-z section through the axis (x >= 0 half)."""
    grid = setup.grid
    if setup.scene.scene.geometry == "axisymmetric":
        return max(meridian_contours(grid, state[0]), key=len)
    phi = state[0]
    j = phi.shape[1] // 2
    section = 0.5 * (phi[:, j - 1] + phi[:, j]) if phi.shape[1] % 2 == 0 else phi[:, j]
    c = max(find_contours(section, 0.0), key=len)
    coords = grid.pde_grid.axes_bounds
    h = grid.spacing
    x = coords[0][0] + (c[:, 0] + 0.5) * h[0]
    z = coords[2][0] + (c[:, 1] + 0.5) * h[2]
    x -= 0.5 * (coords[0][0] + coords[0][1])
    half = x >= 0
    rz = np.stack([x[half], z[half]], 1)
    return rz[np.argsort(-rz[:, 1])]


def shape_distance(rz: np.ndarray, ref: np.ndarray) -> float:
    return meridian_distance(rz, ref)[0]


def reference(scene: str, tol: float = 1e-10):
    """(energy, meridian, wall seconds): the exact sphere, or the sharp solver at tol."""
    if scene == "sphere":
        t = np.linspace(0, np.pi, 400)
        return 4 * np.pi, np.stack([np.sin(t), np.cos(t)], 1), 0.0
    t0 = time.perf_counter()
    sol = (solve_two_phase(0.9, BUDDING["fraction"], BUDDING["line_tension"], tol=tol)
           if scene == "budding" else solve_closed(0.9, tol=tol))
    return sol.energy, np.stack([sol.r, sol.z], 1), time.perf_counter() - t0


def phase_field(scene: str, eps: float, method: str, tolerance: float = 1e-6) -> dict:
    h = eps / 2.5
    v = None if scene == "sphere" else 0.9
    phases = ({**BUDDING, "interface_width": 1.25 * eps, "initial": "cap"}
              if scene == "budding" else None)
    data = axisymmetric(v or 1.0, eps, h, phases=phases,
                        dynamics={"tolerance": tolerance, "max_steps": 20000})
    if v is None:
        data["membrane"] = {"initial": "sphere"}
    if method == "explicit":
        data["dynamics"].update(stepper="explicit", max_steps=400000)
        data["output"]["every"] = 1000
    if method == "3d":  # a tighter box than the cylindrical one: 4 eps to spare
        box = [2 * (0.9 + 4 * eps)] * 2 + [2 * (1.6 + 4 * eps)]
        data["scene"]["geometry"] = "3d"
        data["grid"].update(box=box, cells=[round(b / h) for b in box])
        data["dynamics"].update(linear="stabilized", dt_max=1.0)
        data["output"]["every"] = 1000
    scene_obj = scene_from_dict(data)
    t0 = time.perf_counter()
    summary, state = run(scene_obj, return_state=True)
    wall = time.perf_counter() - t0
    return {"summary": summary, "state": state, "setup": build(scene_obj), "wall": wall,
            "cells": int(np.prod(data["grid"]["cells"]))}


def main() -> None:
    quick = "--quick" in sys.argv
    plan = {
        "sphere": {"imex": (0.2, 0.12, 0.08, 0.06)},
        "prolate": {"imex": (0.2, 0.12, 0.08, 0.06), "explicit": (0.4, 0.3), "3d": (0.24, 0.2)},
        "budding": {"imex": (0.12, 0.1, 0.08)},
    }
    tolerances = (1e-4, 1e-6)
    if quick:
        plan = {"prolate": {"imex": (0.2,)}, "budding": {"imex": (0.16,)}}
        tolerances = (1e-4,)
    rows = []
    for scene, methods in plan.items():
        energy_ref, rz_ref, _ = reference(scene)
        if scene != "sphere":
            for tol in (1e-2, 1e-4, 1e-6, 1e-8):
                energy, rz, wall = reference(scene, tol)
                rows.append({"scene": scene, "method": "sharp", "eps": 0, "h": 0,
                             "tolerance": tol, "cells": len(rz), "steps": 0,
                             "wall_seconds": wall,
                             "energy_error": abs(energy / energy_ref - 1),
                             "shape_distance": shape_distance(rz, rz_ref)})
                print(rows[-1], flush=True)
        for method, widths in methods.items():
            for eps in widths:
                for tol in (tolerances if method == "imex" else (1e-6,)):
                    r = phase_field(scene, eps, method, tol)
                    s = r["summary"]
                    rows.append({
                        "scene": scene, "method": f"phase field {method}", "eps": eps,
                        "h": eps / 2.5, "tolerance": tol, "cells": r["cells"],
                        "steps": s["steps"], "wall_seconds": r["wall"],
                        "energy_error": abs(s["energy"] / energy_ref - 1),
                        "energy_error_diffuse": abs(s["energy_diffuse"] / energy_ref - 1),
                        "shape_distance": shape_distance(meridian(r["setup"], r["state"]),
                                                         rz_ref),
                        "stop_reason": s["stop_reason"],
                    })
                    print(rows[-1], flush=True)
    name = "speed_accuracy_quick" if quick else "speed_accuracy"
    write_csv(rows, RESULTS / f"{name}.csv")
    chart(rows, RESULTS / f"{name}.png")


def pareto(points: np.ndarray) -> np.ndarray:
    """Indices of the (time, error) points no other point beats in both."""
    order = np.argsort(points[:, 0])
    front, best = [], np.inf
    for i in order:
        if points[i, 1] < best:
            front.append(i)
            best = points[i, 1]
    return np.array(front, dtype=int)


def chart(rows: list[dict], path) -> None:
    """Error against wall time: markers per method, a line along each refinement path
    (one method, one tolerance, eps decreasing), the Pareto front over all methods."""
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(2, len(scenes), figsize=(4.4 * len(scenes), 7.8), squeeze=False)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    style = {m: (c, mk) for m, c, mk in zip(methods, ("C0", "C1", "C2", "C3", "C4"), "o^sDv",
                                            strict=False)}
    for col, scene in enumerate(scenes):
        sel = [r for r in rows if r["scene"] == scene]
        for row, (key, label) in enumerate((("energy_error", "relative energy error"),
                                            ("shape_distance", "shape distance / R0"))):
            ax = axes[row, col]
            for method in methods:
                colour, marker = style[method]
                for n, tol in enumerate(dict.fromkeys(r["tolerance"] for r in sel
                                                      if r["method"] == method)):
                    path_rows = sorted((r for r in sel if r["method"] == method
                                        and r["tolerance"] == tol), key=lambda r: -r["eps"])
                    if method == "sharp":  # one path: the tolerance is the refinement
                        path_rows = sorted((r for r in sel if r["method"] == method),
                                           key=lambda r: -r["tolerance"])
                        if n:
                            continue
                    ax.loglog([r["wall_seconds"] for r in path_rows],
                              [max(r[key], 1e-16) for r in path_rows],
                              marker=marker, color=colour, ls="-" if n == 0 else ":",
                              alpha=0.85, label=method if n == 0 else None)
            allpts = np.array([(r["wall_seconds"], max(r[key], 1e-16)) for r in sel])
            front = allpts[pareto(allpts)]
            ax.step(front[:, 0], front[:, 1], "k--", where="post", lw=2.5, alpha=0.3,
                    label="Pareto front")
            ax.set_xlabel("wall time to equilibrium / s")
            ax.set_ylabel(label)
            ax.set_title(scene)
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.grid(True, which="major", alpha=0.3)
        axes[0, col].legend(fontsize=7)
    fig.suptitle(f"speed against accuracy ({machine()}, 1 thread); phase field: solid "
                 "tolerance 1e-4, dotted 1e-6, eps falling along each line; sharp: "
                 "BVP tolerance 1e-2 ... 1e-8 against 1e-10", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()
