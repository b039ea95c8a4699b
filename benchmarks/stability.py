"""Largest stable time step against grid spacing (and interface width) for each stepper.

Every trial starts from the same non-equilibrium state (the initial spheroid of a
v = 0.9 prolate scene) and takes a fixed number of steps at a fixed dt, with no dt
adaptation and no rejection; a trial fails by

* ``blow-up``: NaN or |phi| > 2,
* ``energy increase``: the energy rises between two steps (by more than 1e-12 relative),
* ``constraint drift``: the IMEX step's Newton projection no longer holds area and
  volume to its tolerance (the explicit trial projects after every step),
* ``pinch-off``: the phi = 0 surface splits (components != 1).

The largest dt that passes is found by bisection in log dt (factor 1.25). Steppers:
py-pde explicit Euler (the baseline), IMEX RK111 with the stabilized linear part, and
with the frozen-Jacobian linear part; swept over h at eps = 0.12 and over eps at
h = 0.04. The explicit limit should scale as h^4 (at fixed eps).

Stability is not accuracy: the second sweep (``accuracy``) marches each IMEX variant to
the physical time T = 0.05 with n equal steps and compares the energy and the phi field
with a converged reference (RK222, stabilized, dt = 1e-5), so that it shows where a
stable dt stops being a time-accurate one.

Writes benchmarks/results/stability.csv, stability_accuracy.csv and stability.png.

    python benchmarks/stability.py [--quick]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from common import RESULTS, axisymmetric, write_csv

from phasefield_vesicle.analysis.surface import meridian_contours
from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.dynamics import TABLEAUX, IMEXStepper
from phasefield_vesicle.dynamics.explicit import VesiclePDE, as_array, as_field
from phasefield_vesicle.scene import build, explicit_dt_estimate


def setup_for(eps: float, h: float):
    return build(scene_from_dict(axisymmetric(0.9, eps, h)))


def trial_explicit(setup, dt: float, steps: int) -> str:
    """Explicit Euler with the rate and the post-step projection of the py-pde baseline
    (`VesiclePDE`), stepped here so that every step's energy can be checked."""
    eq = VesiclePDE(setup)
    hook, _ = eq.make_post_step_hook(None)
    grid, model = setup.grid.pde_grid, setup.model
    x = setup.state.copy()
    e_old = model.evaluate(x).energy
    for _ in range(steps):
        x = x + dt * as_array(eq.evolution_rate(as_field(grid, x)))
        x, _ = hook(x, 0.0, None)
        if not np.all(np.isfinite(x)) or np.abs(x).max() > 2:
            return "blow-up"
        e = model.evaluate(x).energy
        if e > e_old + 1e-12 * abs(e_old):
            return "energy increase"
        e_old = e
    return "ok"


def march(setup, dt: float, steps: int, linear: str, scheme: str = "RK111"):
    """(state, failure or "ok") after ``steps`` IMEX steps of a fixed dt."""
    stepper = IMEXStepper(setup.model, TABLEAUX[scheme], linear, energy_slack=1e-12)
    x, ev = setup.state, setup.model.evaluate(setup.state)
    for _ in range(steps):
        res = stepper.step(x, ev, dt)
        if not res.ok:
            if "NaN" in res.reason or "blow-up" in res.reason:
                return x, "blow-up"
            return x, "energy increase" if "energy" in res.reason else "constraint drift"
        x, ev = res.state, res.evaluation
    return x, "ok"


def trial_imex(setup, dt: float, steps: int, linear: str) -> str:
    x, mode = march(setup, dt, steps, linear)
    if mode == "ok" and len(meridian_contours(setup.grid, x[0])) != 1:
        return "pinch-off"
    return mode


def accuracy(setup, t_final: float = 0.05) -> list[dict]:
    """Energy and field error at t_final against dt, for both IMEX linear parts."""
    ref_steps = round(t_final / 1e-5)
    ref, _ = march(setup, t_final / ref_steps, ref_steps, "stabilized", "RK222")
    e_ref = setup.model.evaluate(ref).energy
    rows = []
    for linear, most in (("stabilized", 4096), ("jacobian", 128)):
        for n in 2 ** np.arange(int(np.log2(most)) + 1):
            x, mode = march(setup, t_final / n, n, linear)
            rows.append({"linear": linear, "dt": t_final / n, "steps": int(n), "failure": mode,
                         "energy_error": abs(setup.model.evaluate(x).energy / e_ref - 1),
                         "field_error": float(np.abs(x[0] - ref[0]).max())})
            print(rows[-1], flush=True)
    return rows


def largest_dt(trial, lo: float, hi: float) -> tuple[float, str]:
    """Bisection in log dt between a passing lo and a failing hi; returns (dt, failure)."""
    mode = trial(hi)
    if mode == "ok":
        return hi, "none up to the scan limit"
    while hi / lo > 1.25:
        mid = np.sqrt(lo * hi)
        m = trial(mid)
        if m == "ok":
            lo = mid
        else:
            hi, mode = mid, m
    return lo, mode


def stability_rows(eps: float, h: float) -> list[dict]:
    setup = setup_for(eps, h)
    estimate = explicit_dt_estimate(setup.grid, 1.0, eps)
    cases = {
        "explicit (py-pde Euler)": (lambda dt: trial_explicit(setup, dt, 300),
                                    estimate / 8, estimate * 8),
        "imex stabilized": (lambda dt: trial_imex(setup, dt, 30, "stabilized"), estimate, 1e6),
        "imex jacobian": (lambda dt: trial_imex(setup, dt, 30, "jacobian"), estimate, 1e6),
    }
    rows = []
    for name, (trial, lo, hi) in cases.items():
        t0 = time.perf_counter()
        dt, mode = largest_dt(trial, lo, hi)
        rows.append({"stepper": name, "eps": eps, "h": h, "dt_max": dt,
                     "dt_over_explicit_estimate": dt / estimate, "failure": mode,
                     "explicit_estimate": estimate,
                     "seconds": round(time.perf_counter() - t0, 1)})
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    quick = "--quick" in sys.argv
    spacings = [0.06, 0.048, 0.04] if quick else [0.06, 0.048, 0.04, 0.03]
    widths = [0.12, 0.18] if quick else [0.09, 0.12, 0.18, 0.24]
    rows = [r for h in spacings for r in stability_rows(0.12, h)]
    rows += [r for eps in widths if eps != 0.12 for r in stability_rows(eps, 0.04)]
    acc = accuracy(setup_for(0.12, 0.06))
    name = "stability_quick" if quick else "stability"
    write_csv(rows, RESULTS / f"{name}.csv")
    write_csv(acc, RESULTS / f"{name}_accuracy.csv")
    chart(rows, acc, RESULTS / f"{name}.png")


def chart(rows: list[dict], acc: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    steppers = list(dict.fromkeys(r["stepper"] for r in rows))
    for ax, (var, fixed, label) in zip(axes[:2], (("h", "eps", "grid spacing h / R0"),
                                                  ("eps", "h", "interface width eps / R0")),
                                       strict=True):
        value = 0.12 if var == "h" else 0.04
        for name in steppers:
            sel = sorted((r for r in rows if r["stepper"] == name and r[fixed] == value),
                         key=lambda r: r[var])
            xs = np.array([r[var] for r in sel])
            ax.loglog(xs, [r["dt_max"] for r in sel], "o-", label=name)
            for r in sel:
                if not r["failure"].startswith("none"):
                    ax.annotate(r["failure"], (r[var], r["dt_max"]), fontsize=6,
                                xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(f"{label} ({fixed} = {value})")
        ax.set_ylabel("largest stable dt / tau")
        ax.grid(True, which="both", alpha=0.2)
    ref = sorted((r for r in rows if r["stepper"].startswith("explicit") and r["eps"] == 0.12),
                 key=lambda r: r["h"])
    hh = np.array([ref[0]["h"], ref[-1]["h"]])
    axes[0].loglog(hh, ref[-1]["dt_max"] * (hh / hh[-1]) ** 4, "k:", label="h^4")
    axes[0].set_title("stable dt against h (1e6: no failure up to the scan limit)",
                      fontsize=9)
    axes[1].set_title("stable dt against eps", fontsize=9)
    axes[0].legend(fontsize=8, loc="center right")
    ax = axes[2]
    for linear in dict.fromkeys(r["linear"] for r in acc):
        sel = [r for r in acc if r["linear"] == linear and r["failure"] == "ok"]
        for key, style in (("energy_error", "o-"), ("field_error", "s--")):
            ax.loglog([r["dt"] for r in sel], [max(r[key], 1e-16) for r in sel], style,
                      label=f"{linear}: {key.replace('_', ' ')}")
    dts = np.array([min(r["dt"] for r in acc), max(r["dt"] for r in acc)])
    ax.loglog(dts, 0.3 * dts / dts[-1], "k:", label="dt^1")
    ax.set_xlabel("dt / tau (march to t = 0.05, eps = 0.12, h = 0.06)")
    ax.set_ylabel("error against converged reference")
    ax.set_title("accuracy of the stable steps (RK111)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    main()
