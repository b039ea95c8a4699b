"""Jump-condition residuals of phase-field equilibria under refinement (issue 5).

Three two-phase scenes (table SCENES) are relaxed on the cylindrical grid at interface
widths eps = 0.08, 0.06, 0.045, 0.034 with xi = 1.25 eps and h = eps / 2.7 (eps, xi and
h refined together, the box following the default margin 0.3 + 8 eps), checked with
``check.check_result`` (band 3 max(eps, xi)), and every residual, its fit error
and tolerance is written to ``benchmarks/results/jumps_convergence.csv``. The measured
order of each condition is the least-squares slope of log |residual| against log w,
w = max(eps, xi); the figure ``docs/figures/jumps_convergence.png`` shows |residual|
against w, with the fit errors as bars.

    PYTHONPATH=. python benchmarks/jumps_convergence.py [--runs DIR] [--levels 0.08 0.06]

``--runs DIR`` keeps the result directories (``DIR/<scene>_<eps>``) and reuses those
that already hold a finished run of the same scene. A full set from scratch takes about
an hour on 2 shared cores (the eps = 0.034 runs ~7-15 min each).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from phasefield_vesicle.analysis.jumps import CONDITIONS  # noqa: E402
from phasefield_vesicle.check import check_result  # noqa: E402
from phasefield_vesicle.config import scene_from_dict  # noqa: E402
from phasefield_vesicle.io.results import load_result  # noqa: E402
from phasefield_vesicle.run import run  # noqa: E402
from phasefield_vesicle.shapes import initial_meridian  # noqa: E402

SCENES = {
    # S1: one material, H continuous; the line tension shows in the jumps of H' and lambda
    "S1": {"v": 0.9, "phases": {"fraction": 0.3, "line_tension": 2.0}},
    # S2: k_A = 2 k_B: H jumps (moment balance), sigma = 1
    "S2": {"v": 0.9, "phases": {"fraction": 0.3, "line_tension": 1.0,
                                "bending_modulus": [2.0, 1.0]}},
    # S3: k and C differ, small domain on a v = 0.95 vesicle, sigma = 1.5
    "S3": {"v": 0.95, "phases": {"fraction": 0.2, "line_tension": 1.5,
                                 "bending_modulus": [1.5, 1.0],
                                 "spontaneous_curvature": [0.5, 0.0]}},
    # S4: S1 with kG_A - kG_B = -0.5: H jumps through the Gaussian modulus (eq. 53)
    "S4": {"v": 0.9, "phases": {"fraction": 0.3, "line_tension": 2.0,
                                "gaussian_modulus": [-0.5, 0.0]}},
}
LEVELS = (0.08, 0.06, 0.045, 0.034)
EPS_PER_H = 2.7
XI_PER_EPS = 1.25
NAMES = [n for n in CONDITIONS if n != "twist"]
#: h refinement at fixed eps and xi: (scene, eps, eps / h values)
H_STUDY = ("S2", 0.06, (2.7, 3.5, 4.5))


def scene(name: str, eps: float, eps_per_h: float = EPS_PER_H):
    """The scene at interface width eps: box = the initial prolate + 0.3 + 8 eps on every
    side, cubic cells of h = eps / eps_per_h, xi = 1.25 eps."""
    c = SCENES[name]
    mer, _ = initial_meridian("prolate", c["v"], None)
    margin = 0.3 + 8 * eps
    h = eps / eps_per_h
    cells = (math.ceil((mer[:, 0].max() + margin) / h),
             math.ceil((np.ptp(mer[:, 1]) + 2 * margin) / h))
    phases = dict(c["phases"], interface_width=XI_PER_EPS * eps)
    return scene_from_dict({
        "scene": {"name": f"jumps-{name}-eps{eps}", "geometry": "axisymmetric"},
        "membrane": {"initial": "prolate", "reduced_volume": c["v"]},
        "grid": {"cells": list(cells), "interface_width": eps,
                 "box": [cells[0] * h, cells[1] * h]},
        "phases": phases,
        "output": {"progress": False},
    })


def _key(sc) -> tuple:
    """What makes two scenes the same physical run (names and output aside)."""
    g, m, p = sc.grid, sc.membrane, sc.phases
    return (tuple(g.cells), tuple(round(b, 12) for b in g.box), g.interface_width,
            m.initial, m.reduced_volume, p.fraction, p.line_tension, tuple(p.bending_modulus),
            tuple(p.spontaneous_curvature), p.interface_width, sc.dynamics.tolerance)


def _finished(directory: Path, sc) -> bool:
    from phasefield_vesicle.config import scene_from_text

    try:
        res = load_result(directory)
        stored = scene_from_text(res.attrs["scene_toml"], str(directory))
    except Exception:
        return False
    return bool(res.summary.get("converged")) and _key(stored) == _key(sc)


def relax(name: str, eps: float, runs: Path, eps_per_h: float = EPS_PER_H) -> tuple[Path, float]:
    """Result directory of the relaxed scene (run unless a finished run of the same scene
    is there) and the run's wall time."""
    sc = scene(name, eps, eps_per_h)
    tag = f"{name}_{eps}" if eps_per_h == EPS_PER_H else f"{name}_{eps}_r{eps_per_h}"
    out = runs / tag
    if not _finished(out, sc):
        t = time.perf_counter()
        run(sc, out, overwrite=True)  # a different or unfinished run is replaced
        return out, time.perf_counter() - t
    return out, float(load_result(out).summary.get("wall_seconds", float("nan")))


def order(ws, rs) -> float:
    """Least-squares slope of log |r| against log w."""
    ws, rs = np.asarray(ws, float), np.abs(np.asarray(rs, float))
    ok = rs > 0
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(ws[ok]), np.log(rs[ok]), 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", default=str(ROOT / "runs" / "jumps"), help="result directories")
    ap.add_argument("--levels", type=float, nargs="+", default=list(LEVELS))
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--csv", default=str(ROOT / "benchmarks" / "results" / "jumps_convergence.csv"))
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "jumps_convergence.png"))
    ap.add_argument("--no-h-study", action="store_true",
                    help="skip the h refinement at fixed eps (H_STUDY)")
    args = ap.parse_args(argv)
    runs = Path(args.runs)
    runs.mkdir(parents=True, exist_ok=True)
    rows = []
    jobs = [(name, eps, EPS_PER_H) for name in args.scenes for eps in args.levels]
    if not args.no_h_study:
        jobs += [(H_STUDY[0], H_STUDY[1], r) for r in H_STUDY[2]]
    for name, eps, ratio in jobs:
        out, wall = relax(name, eps, runs, ratio)
        t = time.perf_counter()
        rep = check_result(out)
        check_s = time.perf_counter() - t
        res = load_result(out)
        b = rep.boundaries[0]
        for c in b.conditions:
            rows.append({
                "scene": name, "eps": eps, "eps_per_h": ratio, "xi": XI_PER_EPS * eps,
                "h": rep.settings["h"], "w": max(eps, XI_PER_EPS * eps),
                "cells": "x".join(map(str, res.grid["cells"])),
                "steps": res.summary.get("steps"), "run_seconds": round(wall, 1),
                "check_seconds": round(check_s, 2), "condition": c.name,
                "side_A": c.side_a, "side_B": c.side_b, "residual": c.residual,
                "error": c.error, "tolerance": c.tolerance, "status": c.status,
            })
        print(f"{name} eps {eps} eps/h {ratio}: {'PASS' if rep.passed else 'FAIL'} "
              f"(run {wall:.0f} s, check {check_s:.1f} s)", flush=True)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    with open(args.csv, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    main_rows = [r for r in rows if r["eps_per_h"] == EPS_PER_H]
    print(summarize(main_rows, args.scenes))
    if not args.no_h_study:
        print(h_table(rows))
    plot(main_rows, args.scenes, args.figure)
    plot_fits("S2", 0.045, runs, Path(args.figure).with_name("jumps_fits.png"))
    print(json.dumps({"csv": args.csv, "figure": args.figure}))
    return 0


def h_table(rows) -> str:
    """Markdown table of the h study: |residual| (fit error) per eps / h."""
    name, eps, ratios = H_STUDY
    sel = [r for r in rows if r["scene"] == name and r["eps"] == eps]
    lines = [f"| {name}, eps = {eps} | " + " | ".join(f"eps/h = {q}" for q in ratios) + " |",
             "|" + "---|" * (len(ratios) + 1)]
    for cond in NAMES:
        by = {r["eps_per_h"]: r for r in sel if r["condition"] == cond}
        lines.append(f"| {cond} | " + " | ".join(
            f"{abs(by[q]['residual']):.1e} ({by[q]['error']:.0e})" if q in by else "-"
            for q in ratios) + " |")
    return "\n".join(lines)


def summarize(rows, scenes) -> str:
    """Markdown table: |residual| per level (in parentheses where it is below its own fit
    error) and the fitted order over the levels where it is above it."""
    levels = sorted({r["eps"] for r in rows}, reverse=True)
    head = "| scene | condition | " + " | ".join(f"eps {e}" for e in levels) + " | order |"
    lines = [head, "|" + "---|" * (len(levels) + 3)]
    for name in scenes:
        for cond in NAMES:
            sel = [r for r in rows if r["scene"] == name and r["condition"] == cond]
            if not sel:
                continue
            by = {r["eps"]: r for r in sel}
            cells = []
            for e in levels:
                if e not in by:
                    cells.append("-")
                    continue
                r = by[e]
                v = f"{abs(r['residual']):.1e}"
                cells.append(v if abs(r["residual"]) > r["error"] else f"({v})")
            sig = [r for r in sel if abs(r["residual"]) > r["error"]]
            o = order([r["w"] for r in sig], [r["residual"] for r in sig]) if len(sig) > 2 \
                else float("nan")
            lines.append(f"| {name} | {cond} | " + " | ".join(cells) +
                         (f" | {o:.2f} |" if np.isfinite(o) else " | - |"))
        # the root mean square over the conditions, and of their fit errors
        for label, key in (("RMS residual", "residual"), ("RMS fit error", "error")):
            vals, ws = [], []
            for e in levels:
                sel = [r for r in rows if r["scene"] == name and r["eps"] == e]
                if sel:
                    vals.append(float(np.sqrt(np.mean([r[key] ** 2 for r in sel]))))
                    ws.append(sel[0]["w"])
            o = order(ws, vals)
            lines.append(f"| {name} | **{label}** | " + " | ".join(f"{v:.1e}" for v in vals)
                         + f" | {o:.2f} |")
    return "\n".join(lines)


def plot(rows, scenes, path) -> None:
    """|residual| (filled where above its fit error, open where below) and the fit errors
    against w, one column per scene."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(scenes), figsize=(5 * len(scenes), 7.5), sharex=True,
                             sharey="row")  # fmt: skip
    axes = np.atleast_2d(axes).reshape(2, -1)
    for j, name in enumerate(scenes):
        top, bot = axes[0, j], axes[1, j]
        for i, cond in enumerate(NAMES):
            sel = sorted((r for r in rows if r["scene"] == name and r["condition"] == cond),
                         key=lambda r: r["w"])
            if not sel:
                continue
            w = np.array([r["w"] for r in sel])
            res = np.maximum(np.abs([r["residual"] for r in sel]), 1e-6)
            err = np.maximum([r["error"] for r in sel], 1e-6)
            color = f"C{i}"
            top.loglog(w, res, "-", color=color, lw=1, label=cond)
            sig = res > err
            top.loglog(w[sig], res[sig], "o", color=color, ms=5)
            top.loglog(w[~sig], res[~sig], "o", mfc="none", color=color, ms=5)
            bot.loglog(w, err, "s--", color=color, ms=3, lw=0.8)
        wl = np.array([0.04, 0.1])
        for ax in (top, bot):
            ax.loglog(wl, 0.3 * wl, "k:", lw=1)
            ax.grid(True, which="both", alpha=0.3)
        top.set_title(f"{name}: |residual|")
        bot.set_title(f"{name}: propagated fit error")
        bot.set_xlabel("w = max(eps, xi)  (R0)")
    axes[0, 0].set_ylabel("|residual| (open: below its fit error)")
    axes[1, 0].set_ylabel("fit error of the residual")
    axes[0, -1].legend(fontsize=7, ncol=2, title="dotted: order 1", title_fontsize=7)
    fig.suptitle("Jump-condition residuals of phase-field equilibria\n(eps, xi, h refined "
                 "together; xi = 1.25 eps, h = eps / 2.7)", fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_fits(name: str, eps: float, runs: Path, path) -> None:
    """docs/figures/jumps_fits.png: the one-sided fits at the boundary of one equilibrium:
    H and psi along the meridian (phase field and sharp solver), the excluded band, and
    on each side the chosen polynomial over its window, extrapolated to the boundary,
    with the one-sided value and its error bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from phasefield_vesicle.analysis import boundary as bd
    from phasefield_vesicle.grids import make_grid
    from phasefield_vesicle.sharp import solve_two_phase

    out, _ = relax(name, eps, runs)
    res = load_result(out)
    ph = scene(name, eps).phases
    grid = make_grid("axisymmetric", tuple(res.grid["cells"]), tuple(res.grid["box"]))
    m = bd.phase_field_meridian(grid, res.final_state[0], res.final_state[1])
    loc = bd.locate_boundaries(m)[0]
    band = 3.0 * max(eps, ph.interface_width)
    sides = bd.one_sided_limits(m, loc, band)
    s_ext, field, _ = bd._through_poles(m)
    sh = solve_two_phase(SCENES[name]["v"], ph.fraction, ph.line_tension,
                         bending_modulus=tuple(ph.bending_modulus),
                         spontaneous_curvature=tuple(ph.spontaneous_curvature))
    ms = bd.sharp_meridian(sh.s, sh.r, sh.z, sh.psi, sh.H, sh.L, sh.lam, sh.phase)
    ls = bd.locate_boundaries(ms)[0]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, q in zip(axes, ("H", "psi"), strict=True):
        ax.axvspan(-band, band, color="0.88", label=f"excluded band 3w = {band:.3g}")
        ax.plot(ms.s - ls.s, ms.field(q), "k-", lw=1.2, label="sharp solver")
        ax.plot(m.s - loc.s, m.field(q), ".", color="C0", ms=2,
                label=f"phase field, eps = {eps:g}")
        x = s_ext - loc.s
        for sgn, side, col in ((-1, sides[0], "C3"), (1, sides[1], "C2")):
            f = side.fits[q]
            lo, hi = f.window
            d = sgn * x
            fit = bd._window(d, field(q), lo, hi - lo, f.degree)
            dd = np.linspace(0.0, hi, 200)
            vals = [bd._at(fit, v)[0] for v in dd]
            ax.plot(sgn * dd, vals, "-", color=col, lw=1.0)
            ax.plot(sgn * np.array([lo, hi]), [bd._at(fit, lo)[0], bd._at(fit, hi)[0]], "|",
                    color=col, ms=10)
            ax.errorbar([0.0], [f.value], yerr=[f.error], fmt="o", color=col, ms=4,
                        capsize=3, label=f"side {'A' if sgn < 0 else 'B'}: degree {f.degree} "
                        f"on |x| in [{lo:.2f}, {hi:.2f}]")
        lim = 1.2
        ax.set_xlim(-lim, lim)
        sel = np.abs(m.s - loc.s) < lim
        yv = m.field(q)[sel]
        pad = 0.15 * np.ptp(yv)
        ax.set_ylim(yv.min() - pad, yv.max() + pad)
        ax.set_xlabel("arclength from the boundary, s - s_b (R0)")
        ax.set_title(f"{name}: {q} at the phase boundary")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
