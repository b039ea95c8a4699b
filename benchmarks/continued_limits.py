"""One-sided limits at the phase boundary of stored phase-field equilibria, by the
polynomial fits and by the continuation with the sharp equations, against the sharp
solver's boundary values of the same scene (docs/theory.md, "Continued one-sided
limits"). Per level and side: psi, H and dH/dnu with their error estimates, and the
terms of the conormal balance [F_nu] = sigma kappa_g.

    PYTHONPATH=. python benchmarks/continued_limits.py SHARP_DIR LEVEL_DIR [LEVEL_DIR ...] \
        [--csv benchmarks/results/continued_limits.csv]

SHARP_DIR: ``run CONFIG --set scene.model=sharp``; LEVEL_DIR: phase-field results of
the same scene (e.g. the levels of ``check --refine``, ``DIR/refine/w*``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common import write_csv  # noqa: E402

from phasefield_vesicle.analysis import boundary as bd  # noqa: E402
from phasefield_vesicle.analysis import jumps  # noqa: E402
from phasefield_vesicle.check import check_result  # noqa: E402
from phasefield_vesicle.io.results import load_result  # noqa: E402
from phasefield_vesicle.sharp.scene import load_result as load_sharp  # noqa: E402

QUANTITIES = ("psi", "H", "dH")


def sharp_values(directory: str):
    """(side A, side B) of the sharp solver's stored boundary node, the materials, the
    tensions (A, B), sigma and the pressure."""
    res = load_result(directory)
    mer = load_sharp(directory)["final"]
    m = bd.sharp_meridian(mer["s"], mer["r"], mer["z"], mer["psi"], mer["H"], mer["L"],
                          mer["lam"], np.asarray(mer["phase"]))  # fmt: skip
    loc = bd.locate_boundaries(m)[0]
    mats = jumps.phase_materials(res.scene().phases)
    a, b = bd.sharp_limits(m, loc, (mats[0][0], mats[1][0]))
    lam = np.asarray(mer["lam"], float)
    ph = np.asarray(mer["phase"])
    tensions = (float(lam[ph == 0][-1]), float(lam[ph == 1][0]))
    return (a, b, mats, tensions, float(res.scene().phases.line_tension),
            float(res.summary["pressure"]))


def level_values(directory: str):
    """w, the fitted and the continued (side A, side B) of a phase-field result, its
    tensions (A, B) and its pressure."""
    res = load_result(directory)
    scene = res.scene()
    ph = scene.phases
    w = max(scene.grid.interface_width, ph.interface_width)
    state = np.asarray(res.state(), float)
    m = bd.phase_field_meridian(res.grid_backend(), state[0], state[1])
    loc = bd.locate_boundaries(m)[0]
    report = check_result(directory)
    tensions = tuple(report.settings["tensions"])
    pressure = report.settings["multipliers"]["pressure"]
    band = jumps.BAND_WIDTHS * w
    mats = jumps.phase_materials(ph)
    fitted = bd.one_sided_limits(m, loc, band, materials=mats)
    continued = bd.continued_limits(m, loc, band, mats, tensions, pressure)
    return w, fitted, continued, tensions, pressure


def conormal_terms(a, b, mats, tensions, sigma):
    """F_nu of side A, of side B and sigma kappa_g (analysis/jumps.py's conormal row)."""
    ma, mb = (jumps.PhaseMaterial(*mats[i], tensions[i]) for i in (0, 1))
    raw = jumps._raw(dict(a.values), dict(b.values), ma, mb, sigma, {})
    _, _, fa, fb = raw["conormal"]
    return fa, fb, fb - fa - raw["conormal"][0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sharp")
    ap.add_argument("levels", nargs="+")
    ap.add_argument("--csv", type=Path, default=None)
    args = ap.parse_args()
    sa, sb, mats, sharp_tensions, sigma, sharp_p = sharp_values(args.sharp)
    rows = []
    print(f"sharp: {args.sharp}")
    for q in QUANTITIES:
        print(f"  {q:4s} A {sa[q]:+.5f}  B {sb[q]:+.5f}")
    sf = conormal_terms(sa, sb, mats, sharp_tensions, sigma)
    print(f"  F_nu A {sf[0]:+.4f}  F_nu B {sf[1]:+.4f}  sigma kappa_g {sf[2]:+.4f}")
    for d in args.levels:
        w, fitted, continued, tensions, p = level_values(d)
        print(f"{d}: w = {w:.4g}")
        print(f"  multipliers: p {p:.4f} (sharp {sharp_p:.4f}), lambda_A {tensions[0]:.4f} "
              f"({sharp_tensions[0]:.4f}), lambda_B {tensions[1]:.4f} "
              f"({sharp_tensions[1]:.4f}), p/2 - lambda_B {p / 2 - tensions[1]:.5f} "
              f"({sharp_p / 2 - sharp_tensions[1]:.5f})")
        for q in QUANTITIES:
            for side, f, c, s in (("A", fitted[0], continued[0], sa),
                                  ("B", fitted[1], continued[1], sb)):  # fmt: skip
                print(f"  {q:4s} {side}: fit {f[q]:+.5f} +- {f.error(q):.2e}   continued "
                      f"{c[q]:+.5f} +- {c.error(q):.2e}   sharp {s[q]:+.5f}")
                rows.append({"level": d, "w": w, "quantity": q, "side": side,
                             "fit": f[q], "fit_error": f.error(q), "continued": c[q],
                             "continued_error": c.error(q), "sharp": s[q]})  # fmt: skip
        terms = conormal_terms(*continued, mats, tensions, sigma)
        print("  conormal terms (continued - sharp): "
              + "  ".join(f"{n} {v:+.4f} ({v - s:+.4f})" for n, v, s in
                          zip(("F_nu A", "F_nu B", "sigma kappa_g"), terms, sf, strict=True)))
        for n, v, s in zip(("F_nu_A", "F_nu_B", "sigma_kappa_g"), terms, sf, strict=True):
            rows.append({"level": d, "w": w, "quantity": n, "side": "", "fit": "",
                         "fit_error": "", "continued": v, "continued_error": "", "sharp": s})
    if args.csv is not None:
        write_csv(rows, args.csv)
        print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
