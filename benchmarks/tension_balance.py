"""The 2D Young-Laplace balance at a domain boundary, read off stored two-phase runs
(one material, no spontaneous curvature: W-E (54) reduces to [lambda] = sigma kappa_g,
docs/theory.md), with the discrete measures that enter it.

Per run: eps, eps / h, the phase-A fraction of the phi = 0 surface, the tension jump
[lambda] = -mu (the phase-share multiplier), the membrane measure of the share per unit
phi = 0 area (rho_g, model/constraints.py) and of delta_eps (the line energy's), the
tangent angle psi_b and radius r_b of the phi = 0 meridian at u = 0, and
([lambda] - sigma cos(psi_b) / r_b) / (sigma kappa_g). With ``--sharp`` the sharp
solver's boundary angle, radius and [lambda] at each run's own fraction and reduced
volume (about 30 s each).

    PYTHONPATH=. python benchmarks/tension_balance.py [--sharp] RUN_DIR [RUN_DIR ...]
"""

import math
import sys

import numpy as np

from phasefield_vesicle.analysis.boundary import locate_boundaries, phase_field_meridian
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.model.base import Workspace
from phasefield_vesicle.model.composition import surface_delta
from phasefield_vesicle.model.constraints import PhaseAreaConstraint


def measures(res) -> tuple[float, float]:
    """(int rho_g, int delta_eps) per unit area of phi = 0."""
    grid, eps = res.grid_backend(), res.scene().grid.interface_width
    state = np.asarray(res.state(), float)
    whole = state.copy()
    whole[1] = 1.0  # psi(u) = 1: the share of fraction 0 is the measure itself
    rho_g = PhaseAreaConstraint(eps, 0.0).value(Workspace(grid, whole))
    delta = surface_delta(state[0], eps)[0]
    area = res.summary["area"]
    return rho_g / area, float((delta * grid.cell_volumes).sum()) / area


def boundary(res) -> tuple[float, float]:
    """psi and r of the phi = 0 meridian at its first u = 0 crossing."""
    m = phase_field_meridian(res.grid_backend(), *np.asarray(res.state(), float))
    s_b = locate_boundaries(m)[0].s
    return float(np.interp(s_b, m.s, m.psi)), float(np.interp(s_b, m.s, m.r))


def sharp(res) -> tuple[float, float, float]:
    """The sharp solution's psi_b, r_b and [lambda] at the run's own f and v."""
    from phasefield_vesicle.config import scene_from_dict, scene_to_dict
    from phasefield_vesicle.sharp.scene import solve_scene

    data = scene_to_dict(res.scene())
    data["scene"]["model"] = "sharp"
    data["phases"]["fraction"] = res.summary["fraction"]
    data["membrane"]["reduced_volume"] = res.summary["reduced_volume"]
    sol = solve_scene(scene_from_dict(data, "sharp"))[0][0]
    lam_a, lam_b = sol.tension
    return sol.params["boundary_angle"], sol.boundary_radius, lam_b - lam_a


args = [a for a in sys.argv[1:] if a != "--sharp"]
print("run  eps  eps/h  f(phi=0)  [lambda]  rho_g/A  delta/A  psi_b  r_b  balance"
      + ("  | sharp psi_b  r_b  [lambda]" if "--sharp" in sys.argv else ""))
for d in args:
    res = load_result(d)
    scene = res.scene()
    eps = scene.grid.interface_width
    h = float(max(res.grid_backend().spacing))
    sigma = float(scene.phases.line_tension)
    jump = -res.summary["multipliers"]["phase_area"]
    rho, delta = measures(res)
    psi, r = boundary(res)
    line_force = sigma * math.cos(psi) / r
    out = (f"{d}  {eps:.4g}  {eps / h:.2f}  {res.summary['fraction']:.6f}  {jump:.4f}  "
           f"{rho:.5f}  {delta:.5f}  {psi:.5f}  {r:.5f}  {(jump - line_force) / line_force:+.4f}")
    if "--sharp" in sys.argv:
        ps, rs, js = sharp(res)
        out += f"  | {ps:.5f}  {rs:.5f}  {js:.4f}"
    print(out, flush=True)
