"""The dilation virial of stored two-phase equilibria, a check of their multipliers that
needs no one-sided fit (docs/theory.md, "Certifying an equilibrium", the coat).

Under a dilation x -> (1 + d) x of an equilibrium surface the Lagrangian is stationary:

    -2 int k C (H - C) dA + sigma L + 2 sum_i lambda_i A_i - 3 p V = 0

(the bending energy int k (H - C)^2 dA changes by -2 int k C (H - C) dA, the line energy
by sigma L, the multipliers' constraints by 2 A_i and 3 V). A phase-field result is
evaluated on its phi = 0 surface with k(u), C(u) and its multipliers (lambda_B =
``tension``, lambda_A = lambda_B + mu_A); a sharp result on its stored meridian.

    PYTHONPATH=. python benchmarks/virial.py RESULT_DIR [RESULT_DIR ...]
"""

import sys

import numpy as np

from phasefield_vesicle.analysis.interpolate import sample_on_surface
from phasefield_vesicle.analysis.jumps import summary_tensions
from phasefield_vesicle.analysis.phases import measure_phases
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.model.composition import interpolate
from phasefield_vesicle.sharp.results import load_result as load_sharp


def surface(res):
    """(s, r, H, k, C, fraction, line length) along the meridian of a result."""
    p = res.scene().phases
    if res.attrs.get("model") == "sharp":
        m = load_sharp(res.path.parent)["final"]
        s, r, H, ph = (np.asarray(m[q]) for q in ("s", "r", "H", "phase"))
        k = np.where(ph == 0, p.bending_modulus[0], p.bending_modulus[1])
        c = np.where(ph == 0, p.spontaneous_curvature[0], p.spontaneous_curvature[1])
        a = 2 * np.pi * r
        frac = np.trapezoid(np.where(ph == 0, a, 0.0), s) / np.trapezoid(a, s)
        return s, r, H, k, c, frac, 2 * np.pi * res.summary["boundary_radius"]
    grid, state = res.grid_backend(), np.asarray(res.state(), float)
    m, figures = measure_phases(grid, state, p, res.scene().grid.interface_width)
    u = sample_on_surface(grid, state[1], np.stack([m.r, m.z], axis=1))
    k = interpolate(tuple(p.bending_modulus), u)[0]
    c = interpolate(tuple(p.spontaneous_curvature), u)[0]
    return m.s, m.r, m.H, k, c, figures["fraction"], figures["line_length"]


for d in sys.argv[1:]:
    res = load_result(d)
    S, sigma = res.summary, res.scene().phases.line_tension
    s, r, H, k, c, frac, length = surface(res)
    area = np.trapezoid(2 * np.pi * r, s)
    if isinstance(S["tension"], list):  # sharp: [lambda_A, lambda_B]
        lam_a, lam_b = S["tension"]
    else:
        lam_a, lam_b = summary_tensions(S["tension"], S["multipliers"]["phase_area"])
    terms = (-2 * np.trapezoid(2 * np.pi * r * k * c * (H - c), s), sigma * length,
             2 * (lam_a * frac + lam_b * (1 - frac)) * area, -3 * S["pressure"] * S["volume"])
    print(f"{d}: bending {terms[0]:+.4f}  line {terms[1]:+.4f}  tensions {terms[2]:+.4f}  "
          f"pressure {terms[3]:+.4f}  virial {sum(terms):+.3e}")
