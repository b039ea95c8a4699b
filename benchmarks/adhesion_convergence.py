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
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.model.substrate import OUTER_PLANE
from phasefield_vesicle.run import run
from phasefield_vesicle.sharp.adhesion import adhesion_path, adhesion_solution, solve_chain_adhesion

RESULTS = Path(__file__).parent / "results"


def sharp_point(sigmabar: float, contact_area: float | None = None):
    """The sharp solution of zero pole force (or of the given contact area)."""
    path, i = [], None
    # the zero-force point lies at a contact area of 0.3-0.42 for w = 3-5, 0.48 for 7,
    # 0.56 for 10; a path too far into compression fails (mesh nodes), so widen in turn
    for high in (0.42, 0.5, 0.55, 0.6):
        try:
            path = adhesion_path(np.linspace(0.1, high, 17), sigmabar)
        except Exception:  # the continuation stops at strong compressive loads
            continue
        if contact_area is not None:
            break
        force = np.array([s.params["pole_force"] for s in path])
        crossings = np.nonzero(np.diff(np.sign(force)))[0]
        if len(crossings):
            i = int(crossings[0])
            break
    if contact_area is not None:
        seed = min(path, key=lambda s: abs(s.params["contact_area"] - contact_area)).raw
        res = solve_chain_adhesion(contact_area, sigmabar, *seed.guess())
        return adhesion_solution(res, contact_area, sigmabar)
    if i is None:
        raise RuntimeError(f"no zero pole force on the sharp path at sigmabar {sigmabar}")
    seed = path[i].raw

    def f(a):
        return -solve_chain_adhesion(a, sigmabar, *seed.guess()).P[2]

    a0 = brentq(f, path[i].params["contact_area"], path[i + 1].params["contact_area"],
                xtol=1e-10)
    return adhesion_solution(solve_chain_adhesion(a0, sigmabar, *seed.guess()), a0, sigmabar)


def phase_field(w: float, eps: float, pole_height: float | None = None,
                box: tuple[float, float] = (1.8, 2.8), out: Path | None = None,
                width_in_cells: float | None = None) -> dict:
    """The phase-field equilibrium; grid derived at eps / h = width_in_cells (None: the
    first version's explicit eps / h = 2)."""
    grid: dict = {"interface_width": eps, "box": list(box)}
    if width_in_cells is None:
        grid["cells"] = [math.ceil(b / (eps / 2)) for b in box]
    else:
        grid["width_in_cells"] = width_in_cells
    membrane = {"initial": "sphere"}
    load: dict = {"pressure": 0.0}
    if pole_height is not None:
        from phasefield_vesicle.scene import spheroid_of_height

        # the start's pole at the target: pole_height above the outer plane (A12)
        q = float(spheroid_of_height(pole_height + OUTER_PLANE * eps).rsplit("=", 1)[1])
        membrane = {"initial": "oblate" if q < 1 else "prolate", "aspect_ratio": q}
        load["pole_height"] = pole_height
    scene = scene_from_dict({
        "scene": {"name": f"adhesion-w{w:g}-eps{eps:g}"},
        "membrane": membrane,
        "grid": grid,
        "substrate": {"adhesion": w},
        "load": load,
        "dynamics": {"max_steps": 4000},
        "output": {"progress": False, "every": 1000},
    })
    return run(scene, out, overwrite=True)


#: the contact line's inner solution (benchmarks/adhesion_inner.py at b*, beta / w = 25):
#: beyond Z = 1 it is the parabola Z = (X - X_v)^2 / sqrt2 + Z_V exactly; Z = 1/2 is
#: reached at X_v + X_HALF (docs/theory.md, A11)
Z_V, X_HALF = OUTER_PLANE, 0.94238
#: arclength of the window of the contact-curvature fit, in units of the layer width a
WINDOW = 1.5


def _densify(r: np.ndarray, z: np.ndarray, n: int = 20) -> np.ndarray:
    """The polyline through (r, z) with n points per segment (for point-curve distances)."""
    t = np.linspace(0.0, 1.0, n, endpoint=False)
    pts = np.column_stack([r, z])
    seg = pts[:-1, None, :] + t[None, :, None] * np.diff(pts, axis=0)[:, None, :]
    return np.vstack([seg.reshape(-1, 2), pts[-1:]])


def _continue_to_contact(start, s_fit, h_fit, tension: float) -> tuple[float, float]:
    """(H, r) where the sharp shape equations (eq. 16-21, p = 0, k = 1), started at
    (r, z, psi) = ``start`` with H and L = r H' (eq. 20) of a quadratic fit of H(s) on
    the window s_fit <= 0, reach psi = -pi (the tangent of the substrate)."""
    from scipy.integrate import solve_ivp

    from phasefield_vesicle.sharp.adhesion import MAT
    from phasefield_vesicle.sharp.equations import LAM, NV, PSI, H, L, R, Z, rhs

    fit = np.polyfit(s_fit, h_fit, 2)
    y0 = np.zeros(NV)
    y0[R], y0[Z], y0[PSI] = start
    y0[H], y0[L], y0[LAM] = fit[-1], start[0] * fit[-2], tension

    def flat(_s, y):
        return y[PSI] + math.pi

    flat.terminal = True
    sol = solve_ivp(lambda t, y: rhs(np.array([t]), y[:, None], MAT, 0.0)[:, 0],
                    (0.0, 2.0), y0, events=flat, rtol=1e-10, atol=1e-12)
    if not sol.t_events[0].size:
        return float("nan"), float("nan")
    y = sol.y_events[0][0]
    return float(y[H]), float(y[R])


def measure_meridian(out: Path, ref, w: float, eps: float) -> dict:
    """The stored equilibrium's phi = 0 meridian against the sharp one (docs/theory.md,
    A11-A12): contact radius, distances, and the contact curvature condition (eq. 42).

    * r_half: where the meridian's height above the plane crosses ell / 2 (the
      attraction's midpoint), outward from the bottom pole; r_contact = r_half - X_HALF a
      removes the inner layer (a = (k ell^2 / (2 w))^(1/4), A4): the outer solution's
      contact line, to O(ell).
    * hausdorff: the Hausdorff distance between the meridian and the sharp one (with its
      contact disk); outer_distance: the largest distance of the meridian's nodes higher
      than 3 ell above the plane, after lifting them by -Z_V ell (the outer solution's
      plane, A11).
    * H_contact: the mean curvature H of the free side, fitted by a quadratic in r on
      [r_1, r_1 + 2a] (r_1: height ell, beyond which the inner solution is an exact
      parabola) and evaluated at r_contact; the contact disk has H = 0, so
      contact_residual = H_contact^2 / (w / k) - 1 = [H]^2 k / w - 1 (eq. 42, A0);
      H_fit_sharp: the same fit on the sharp meridian over the same window, evaluated at
      x_p (the extrapolation's own error; the sharp H there is sqrt(w / k)).
    """
    from scipy.spatial import cKDTree

    from phasefield_vesicle.analysis.surface import measure_axisymmetric

    res = load_result(out)
    grid = res.grid_backend()
    scene = res.scene()
    ell = scene.substrate.range or eps
    m = measure_axisymmetric(grid, np.asarray(res.final_state)[0])
    plane = scene.substrate.height
    if plane is None:
        plane = float(measure_axisymmetric(grid, np.asarray(res.state(0))[0]).z.min())
    r, z = m.r, m.z - plane
    a = (ell * ell / (2.0 * w)) ** 0.25
    # outward from the bottom pole along the contact disk to the first height ell / 2
    up = np.nonzero(z[::-1] > 0.5 * ell)[0][0]
    j = len(z) - 1 - up
    r_half = float(np.interp(0.5 * ell, [z[j + 1], z[j]], [r[j + 1], r[j]]))
    r_contact = r_half - X_HALF * a
    x_p = float(ref.params["contact_radius"])
    # distances
    sharp = _densify(ref.r, ref.z)
    pf = _densify(r, z)
    d_pf = cKDTree(sharp).query(np.column_stack([r, z]))[0]
    d_sh = cKDTree(pf).query(np.column_stack([ref.r, ref.z]))[0]
    high = z > 3 * ell
    d_outer = cKDTree(sharp).query(np.column_stack([r[high], z[high] - Z_V * ell]))[0]
    # contact curvature: the outer solution continued from just beyond the layer (height
    # ell, where the inner solution becomes the parabola) to its contact point
    j1 = len(z) - 1 - np.nonzero(z[::-1] > ell)[0][0]
    window = (m.s <= m.s[j1]) & (m.s >= m.s[j1] - WINDOW * a)
    dr, dz = np.gradient(r, m.s), np.gradient(z, m.s)
    start = (r[j1], z[j1], math.atan2(dz[j1], dr[j1]))
    h_c, r_c = _continue_to_contact(start, m.s[window] - m.s[j1], m.H[window],
                                    float(res.summary["tension"]))
    # the same continuation from the sharp meridian's own samples at the same distance
    i1 = int(np.argmin(np.abs(ref.z[: np.nonzero(ref.z < 1e-12)[0][0]] - z[j1])))
    sw = (ref.s <= ref.s[i1]) & (ref.s >= ref.s[i1] - WINDOW * a)
    h_cs, _ = _continue_to_contact((ref.r[i1], ref.z[i1], ref.psi[i1]),
                                   ref.s[sw] - ref.s[i1], ref.H[sw], ref.tension)
    return {
        "contact_radius_sharp": x_p,
        "r_half": r_half,
        "r_contact": r_contact,
        "hausdorff": float(max(d_pf.max(), d_sh.max())),
        "outer_distance": float(d_outer.max()),
        "H_contact": h_c,
        "r_contact_shooting": r_c,
        "H_contact_from_sharp": h_cs,
        "contact_residual": h_c**2 / w - 1.0,
        "pole_height": float(z.max()),
        "pole_height_sharp": float(ref.params["height"]),
    }


def run_dir(runs: Path, w: float, eps: float, area: float | None, tag: str = "") -> Path:
    return runs / (f"w{w:g}-eps{eps:g}" + ("" if area is None else f"-a{area:g}") + tag)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--w", type=float, nargs="+", default=[4.0])
    ap.add_argument("--eps", type=float, nargs="+", default=[0.08, 0.06])
    ap.add_argument("--load", type=float, nargs="+", default=None,
                    help="contact areas alpha_c of the sharp shapes whose heights are held")
    ap.add_argument("--out", default=None, help="CSV name in benchmarks/results")
    ap.add_argument("--box", type=float, nargs=2, default=[1.8, 2.8])
    ap.add_argument("--width-in-cells", type=float, default=None,
                    help="eps / h of a derived grid (default: the explicit eps / h = 2)")
    ap.add_argument("--runs", type=Path, default=None,
                    help="store each run here (w<w>-eps<eps>[-a<area>]) and measure its "
                    "phi = 0 meridian against the sharp one (contact radius, distance, "
                    "contact curvature)")
    ap.add_argument("--plane", choices=("outer", "attached"), default="outer",
                    help="hold the pole at the sharp height above the outer solution's "
                    "plane (the model's definition, A12) or above the attached membrane "
                    "(the first version's, for comparison)")
    ap.add_argument("--analyse", action="store_true",
                    help="do not run: measure the runs already stored under --runs")
    args = ap.parse_args()
    rows = []
    cases = [(w, a) for w in args.w for a in (args.load or [None])]
    for w, area in cases:
        ref = sharp_point(w, area)
        height = ref.params["height"] if area is not None else None
        tag = "" if args.plane == "outer" else "-attached"
        print(f"sharp w = {w:g}: E = {ref.energy:.5f} (bending + adhesion "
              f"{ref.parts['bending'] + ref.parts['adhesion']:.5f}), lambda = "
              f"{ref.tension:.5f}, v = {ref.reduced_volume:.5f}, x_p = "
              f"{ref.params['contact_radius']:.5f}, height {ref.params['height']:.5f}, "
              f"Fbar = {ref.params['pole_force']:.5f}", flush=True)
        for eps in args.eps:
            t0 = time.perf_counter()
            out = None if args.runs is None else run_dir(args.runs, w, eps, area, tag)
            held = height
            if height is not None and args.plane == "attached":
                held = height - OUTER_PLANE * eps  # its target: the plane + height
            if args.analyse:
                if not (out / "summary.json").exists():
                    print(f"no stored run {out}: skipped", flush=True)
                    continue
                s = load_result(out).summary
            else:
                s = phase_field(w, eps, held, tuple(args.box), out, args.width_in_cells)
            e = s.get("energy_parts_surface", s["energy_parts"])  # phi = 0 (an interim 0.1 summary)
            row = {
                "w": w, "contact_area_sharp": ref.params["contact_area"], "eps": eps,
                "cells": "" if out is None else "x".join(
                    str(int(n)) for n in load_result(out).grid["cells"]),
                "steps": s["steps"], "converged": s["converged"],
                "energy": e["bending"] + e["adhesion"],
                "energy_diffuse": s["energy_parts_diffuse"]["bending"]
                + s["energy_parts_diffuse"]["adhesion"],
                "energy_sharp": ref.parts["bending"] + ref.parts["adhesion"],
                "tension": s["tension"], "tension_sharp": ref.tension,
                "reduced_volume": s["reduced_volume"],
                "reduced_volume_sharp": ref.reduced_volume,
                "pole_force": s.get("pole_force", 0.0),
                "pole_force_sharp": ref.params["pole_force"],
                "plane": args.plane,
                "wall_s": s["wall_seconds"] if args.analyse
                else round(time.perf_counter() - t0, 1),
            }
            if out is not None and args.analyse:
                row.update(measure_meridian(out, ref, w, eps))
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
