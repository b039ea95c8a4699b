"""Phase-field adhesion against the sharp solver (sec. 6, docs/theory.md "Adhesion").

For each adhesion strength w (the sharp solver's sigmabar) and interface width eps, a
sphere touching the substrate relaxes at zero pressure (the sharp model's p = 0) to its
adhered equilibrium; the sharp reference is the point of zero pole force on the
contact-area continuation. With ``--load`` the pole is held at the sharp shape's height
of a given contact area and the multiplier's force is compared with the sharp Fbar.
Writes benchmarks/results/adhesion_convergence.csv (or _load.csv).

    PYTHONPATH=. python benchmarks/adhesion_convergence.py --w 2 4 8 --eps 0.08 0.06 0.045
    PYTHONPATH=. python benchmarks/adhesion_convergence.py --load 0.3 --w 4 --eps 0.08 0.06 0.045
    PYTHONPATH=. python benchmarks/adhesion_convergence.py --load 0.06 0.09 0.117 0.15 0.2 \
        --eps 0.08 0.06 --box 1.8 3.4 --out adhesion_detachment.csv
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run
from phasefield_vesicle.sharp.adhesion import adhesion_path, adhesion_solution, solve_chain_adhesion

RESULTS = Path(__file__).parent / "results"


def sharp_point(sigmabar: float, contact_area: float | None = None):
    """The sharp solution of zero pole force (or of the given contact area)."""
    areas = np.linspace(0.1, 0.42, 17)
    path = []
    try:
        path = adhesion_path(areas, sigmabar)
    except Exception:  # the continuation stops at strong compressive loads
        pass
    if contact_area is not None:
        seed = min(path, key=lambda s: abs(s.params["contact_area"] - contact_area)).raw
        res = solve_chain_adhesion(contact_area, sigmabar, *seed.guess())
        return adhesion_solution(res, contact_area, sigmabar)
    force = np.array([s.params["pole_force"] for s in path])
    i = int(np.nonzero(np.diff(np.sign(force)))[0][0])
    seed = path[i].raw

    def f(a):
        return -solve_chain_adhesion(a, sigmabar, *seed.guess()).P[2]

    a0 = brentq(f, path[i].params["contact_area"], path[i + 1].params["contact_area"],
                xtol=1e-10)
    return adhesion_solution(solve_chain_adhesion(a0, sigmabar, *seed.guess()), a0, sigmabar)


def phase_field(w: float, eps: float, pole_height: float | None = None,
                box: tuple[float, float] = (1.8, 2.8), out: Path | None = None) -> dict:
    cells = [math.ceil(b / (eps / 2)) for b in box]
    membrane = {"initial": "sphere"}
    load = {"pressure": 0.0}
    if pole_height is not None:
        from phasefield_vesicle.scene import spheroid_of_height

        q = float(spheroid_of_height(pole_height).rsplit("=", 1)[1])
        membrane = {"initial": "oblate" if q < 1 else "prolate", "aspect_ratio": q}
        load["pole_height"] = pole_height
    scene = scene_from_dict({
        "scene": {"name": f"adhesion-w{w:g}-eps{eps:g}"},
        "membrane": membrane,
        "grid": {"cells": cells, "interface_width": eps, "box": list(box)},
        "substrate": {"adhesion": w},
        "load": load,
        "dynamics": {"max_steps": 2000},
        "output": {"progress": False},
    })
    return run(scene, out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--w", type=float, nargs="+", default=[4.0])
    ap.add_argument("--eps", type=float, nargs="+", default=[0.08, 0.06])
    ap.add_argument("--load", type=float, nargs="+", default=None,
                    help="contact areas alpha_c of the sharp shapes whose heights are held")
    ap.add_argument("--out", default=None, help="CSV name in benchmarks/results")
    ap.add_argument("--box", type=float, nargs=2, default=[1.8, 2.8])
    args = ap.parse_args()
    rows = []
    cases = [(w, a) for w in args.w for a in (args.load or [None])]
    for w, area in cases:
        ref = sharp_point(w, area)
        height = ref.params["height"] if area is not None else None
        print(f"sharp w = {w:g}: E = {ref.energy:.5f} (bending + adhesion "
              f"{ref.parts['bending'] + ref.parts['adhesion']:.5f}), lambda = "
              f"{ref.tension:.5f}, v = {ref.reduced_volume:.5f}, x_p = "
              f"{ref.params['contact_radius']:.5f}, height {ref.params['height']:.5f}, "
              f"Fbar = {ref.params['pole_force']:.5f}", flush=True)
        for eps in args.eps:
            t0 = time.perf_counter()
            s = phase_field(w, eps, height, tuple(args.box))
            e = s["energy_parts"]
            row = {
                "w": w, "contact_area_sharp": ref.params["contact_area"], "eps": eps,
                "steps": s["steps"], "converged": s["converged"],
                "energy": e["bending"] + e["adhesion"],
                "energy_sharp": ref.parts["bending"] + ref.parts["adhesion"],
                "tension": s["tension"], "tension_sharp": ref.tension,
                "reduced_volume": s["reduced_volume"],
                "reduced_volume_sharp": ref.reduced_volume,
                "pole_force": s.get("pole_force", 0.0),
                "pole_force_sharp": ref.params["pole_force"],
                "wall_s": round(time.perf_counter() - t0, 1),
            }
            rows.append(row)
            print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()},
                  flush=True)
    RESULTS.mkdir(exist_ok=True)
    name = args.out or ("adhesion_convergence" + ("_load" if args.load else "") + ".csv")
    with open(RESULTS / name, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
