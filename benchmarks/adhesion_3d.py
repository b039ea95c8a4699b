r"""The axisymmetric adhesion scene in 3D against the cylindrical one (docs/theory.md,
"Adhesion", 3D check).

Both solve the same diffuse model (sigmabar = w = 4, p = 0, ell = eps) on grids of the
same spacing: the cylindrical grid [n_r, n_z] over [r_max, L_z] and the periodic box
[2 r_max, 2 r_max, L_z] with the substrate normal to z. The 3D flow (stabilized linear
part, the only one in 3D) starts either from the sphere touching the plane, as the
cylindrical run does, or (``--from-cylinder``) from the cylindrical equilibrium
rotated about the axis; it runs to its own steady state (relative dissipation rate
below the tolerance), and the summary's energies (bending of the phi = 0 surface plus
the diffuse adhesion) are compared.

    PYTHONPATH=. python benchmarks/adhesion_3d.py --eps 0.1 --cells 41 75 --box 1.6 2.9 \
        --from-cylinder --runs /work/runs/adhesion/3d
    PYTHONPATH=. python benchmarks/adhesion_3d.py --eps 0.1 --cells 41 75 --box 1.6 2.9 \
        --continue-from /work/runs/adhesion/3d/box-from-cylinder --tolerance 1e-4 \
        --runs /work/runs/adhesion/3d
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run


def scene(geometry: str, eps: float, cells: list[int], box: list[float], w: float,
          tolerance: float, max_steps: int = 40000):
    return scene_from_dict({
        "scene": {"name": f"adhesion-{geometry}", "geometry": geometry},
        "membrane": {"initial": "sphere"},
        "grid": {"cells": cells, "interface_width": eps, "box": box},
        "substrate": {"adhesion": w, **({"normal": "z"} if geometry == "3d" else {})},
        "load": {"pressure": 0.0},
        "dynamics": {"tolerance": tolerance, "max_steps": max_steps,
                     **({"linear": "stabilized"} if geometry == "3d" else {})},
        "output": {"progress": False, "every": 500},
    })


def rotate(cyl_dir: Path, grid3d) -> np.ndarray:
    """phi(x, y, z) = phi_cyl(sqrt(x^2 + y^2), z) on the box's cells (-1 beyond r_max)."""
    res = load_result(cyl_dir)
    g = res.grid_backend()
    phi = np.asarray(res.final_state)[0]
    r, z = (np.asarray(c, dtype=float) for c in g.pde_grid.axes_coords)
    # mirror across the axis so that r = 0 lies inside the interpolation range
    rr = np.r_[-r[::-1], r]
    pp = np.vstack([phi[::-1], phi])
    f = RegularGridInterpolator((rr, z), pp, method="cubic", bounds_error=False,
                                fill_value=-1.0)
    x, y, zz = grid3d.pde_grid.cell_coords.transpose(3, 0, 1, 2)
    return f(np.column_stack([np.hypot(x, y).ravel(), zz.ravel()])).reshape(x.shape)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--eps", type=float, default=0.1)
    ap.add_argument("--w", type=float, default=4.0)
    ap.add_argument("--cells", type=int, nargs=2, default=[36, 75], help="[n_r, n_z]")
    ap.add_argument("--box", type=float, nargs=2, default=[1.4, 2.9], help="[r_max, L_z]")
    ap.add_argument("--tolerance", type=float, default=1e-6)
    ap.add_argument("--from-cylinder", action="store_true")
    ap.add_argument("--max-steps", type=int, default=40000)
    ap.add_argument("--continue-from", type=Path, default=None,
                    help="start the box from the last stored state of this box run (its "
                    "snapshot; the constraint targets are the scene's own, as before)")
    ap.add_argument("--runs", type=Path, required=True)
    args = ap.parse_args()
    (nr, nz), (rmax, lz) = args.cells, args.box
    cyl_dir, d3_dir = args.runs / "cylinder", args.runs / (
        "box-from-cylinder" if args.from_cylinder else "box-from-sphere")
    t0 = time.perf_counter()
    cyl = run(scene("axisymmetric", args.eps, [nr, nz], [rmax, lz], args.w, args.tolerance,
                    args.max_steps), cyl_dir, overwrite=True)
    t_cyl = time.perf_counter() - t0
    sc3 = scene("3d", args.eps, [2 * nr, 2 * nr, nz], [2 * rmax, 2 * rmax, lz], args.w,
                args.tolerance, args.max_steps)
    state = None
    if args.continue_from is not None:
        stored = load_result(args.continue_from)
        state = np.asarray(stored.state(-1))
        d3_dir = args.runs / "box-continued"
    elif args.from_cylinder:
        from phasefield_vesicle.scene import build

        state = rotate(cyl_dir, build(sc3).grid)[None]
    t0 = time.perf_counter()
    box = run(sc3, d3_dir, state=state, overwrite=True)
    t_box = time.perf_counter() - t0
    first = load_result(d3_dir).series["energy"][0]
    start = "sphere"
    if args.from_cylinder:
        start = "cylinder"
    if args.continue_from is not None:
        start = f"continued from step {int(stored.snapshot_step[-1])} of {args.continue_from}"
    out = {
        "eps": args.eps, "w": args.w, "cells_cylinder": [nr, nz],
        "cells_box": [2 * nr, 2 * nr, nz], "start": start, "tolerance": args.tolerance,
    }
    for name, s, t in (("cylinder", cyl, t_cyl), ("box", box, t_box)):
        out[name] = {k: s[k] for k in ("energy", "energy_parts", "energy_diffuse", "area",
                                       "volume", "reduced_volume", "tension", "steps",
                                       "converged", "rate", "contact_area")}
        out[name]["wall_s"] = round(t, 1)
    out["box"]["energy_diffuse_first_step"] = float(first)
    out["relative_difference_energy"] = box["energy"] / cyl["energy"] - 1.0
    out["relative_difference_energy_diffuse"] = (box["energy_diffuse"]
                                                 / cyl["energy_diffuse"] - 1.0)
    text = json.dumps(out, indent=2, default=float)
    print(text)
    name = f"adhesion_3d_{start.split()[0]}.json"
    (Path(__file__).parent / "results" / name).write_text(text + "\n")


if __name__ == "__main__":
    main()
