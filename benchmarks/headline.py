"""Headline figures of the README, each measured side by side in one run.

1. Time to equilibrium (relative dissipation rate below 1e-6) of the IMEX phase field
   against py-pde's explicit Euler baseline on the single-phase v = 0.8 prolate
   (64 x 176, eps = 0.06, configs/default.toml) and the budding scene
   (configs/budding.toml). The explicit run cannot finish on this machine (it needs
   ~10^7 steps), so its time is ``T_eq / dt_explicit`` steps times its measured cost
   per step, where T_eq, the *physical* time the flow needs to equilibrate, comes from a
   time-accurate IMEX run (RK222, dt <= dt_acc, checked by halving dt_acc). The method
   is validated on a coarse grid where the explicit run does finish. On the budding
   scene even the time-accurate run is too long (its slowest mode, the domain settling
   into the bud, takes T >> 10): it runs for a wall-clock budget, and the physical time
   it reached, still short of equilibrium, gives a lower bound on T_eq and so on the
   explicit time and the speed-up (``lower_bound`` in the JSON).
2. 3D step time against its floor: the bare FFT time of the same size times the number
   of transforms per step (counted by instrumenting scipy.fft), the bare transforms
   timed right after every step (this machine's FFT speed drifts by up to 2x within a
   minute while memory-bound passes do not, so a floor timed apart from its steps moves
   the ratio by more than any optimization); the ratio is the median over the steps.
3. The sharp solver against the cylindrical phase field for the same equilibrium.
4. Cost growth: wall time per step against cell count in both geometries.

Writes benchmarks/results/headline.json. ``--quick`` skips the slow parts (for a test
of the script); ``--table`` prints the README's table from the JSON.
Timings are single-threaded (NUMBA_NUM_THREADS=1 is set here; BLAS by the package).

    python benchmarks/headline.py [--quick | --table]
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np
import scipy.fft
from common import RESULTS, axisymmetric, machine, merged, time_per_call
from pde import CahnHilliardPDE, ScalarField
from pde.solvers import EulerSolver

from phasefield_vesicle.config import load_scene, scene_from_dict, scene_to_dict
from phasefield_vesicle.dynamics import TABLEAUX, IMEXStepper
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build
from phasefield_vesicle.sharp import solve_closed

TOL = 1e-6
CONFIGS = RESULTS.parent.parent / "configs"


def config(name: str, **overrides) -> dict:
    data = merged(scene_to_dict(load_scene(CONFIGS / name)), **overrides)
    data["dynamics"]["tolerance"] = TOL
    data["output"]["progress"] = False
    return data


def run_series(data: dict) -> tuple[dict, dict]:
    """Run a scene into a temporary directory; (summary, time series)."""
    with tempfile.TemporaryDirectory() as tmp:
        summary = run(scene_from_dict(data), tmp)
        series = {k: np.asarray(v) for k, v in load_result(tmp).series.items()}
    return summary, series


def equilibration_time(data: dict, dt_acc: float, wall: float | None = None
                       ) -> tuple[float, bool]:
    """Physical time at which the relative dissipation rate first falls below TOL, from
    a time-accurate RK222 run (dt adapted up to dt_acc); (time, reached). A run stopped
    by the wall-clock limit ``wall`` first gives the time it reached: a lower bound."""
    _, series = run_series(merged(data, dynamics={"scheme": "RK222", "dt_max": dt_acc,
                                                 "linear": "jacobian", "wall_limit": wall}))
    below = np.flatnonzero(series["rate"] < TOL)
    if len(below):
        return float(series["t"][below[0]]), True
    if wall is None:
        raise RuntimeError(f"{data['scene']['name']}: no steady state at dt_acc = {dt_acc}")
    return float(series["t"][-1]), False


def bare_explicit_step(data: dict, steps: int = 5000) -> float:
    """Seconds per step of py-pde's own explicit Cahn-Hilliard solver (numba, two
    Laplacians and a cubic per step) on the scene's grid: what any explicit py-pde
    fourth-order flow costs per step at least, whatever its energy."""
    grid = build(scene_from_dict(data)).grid.pde_grid
    eq, dt = CahnHilliardPDE(), 1e-9
    state = ScalarField.random_uniform(grid, -0.1, 0.1, rng=np.random.default_rng(0))
    stepper = EulerSolver(eq, backend="numba").make_stepper(state, dt)
    stepper(state, 0.0, 10 * dt)  # compiled once, here
    t0 = time.perf_counter()
    stepper(state, 0.0, steps * dt)
    return (time.perf_counter() - t0) / steps


def imex_against_explicit(data: dict, dt_acc: float, explicit_seconds: float,
                          accurate_wall: float | None = None) -> dict:
    """IMEX time to equilibrium, and the explicit baseline's measured cost per step times
    the steps it needs (T_eq / dt). T_eq is checked by halving dt_acc; with
    ``accurate_wall`` it is the lower bound the time-accurate run reached in that time,
    and so are the explicit time and the speed-up."""
    t0 = time.perf_counter()
    imex = run(scene_from_dict(data))
    imex_wall = time.perf_counter() - t0
    if accurate_wall is None:
        (t_2dt, _), (t_eq, reached) = (equilibration_time(data, dt) for dt in
                                       (dt_acc, dt_acc / 2))
    else:
        t_2dt, (t_eq, reached) = None, equilibration_time(data, dt_acc / 2, accurate_wall)
    expl = merged(data, output={"every": 1000},
                 dynamics={"stepper": "explicit", "wall_limit": explicit_seconds})
    expl_summary, series = run_series(expl)
    dt = float(series["dt"][-1])
    per_step = expl_summary["wall_seconds"] / expl_summary["steps"]
    steps = t_eq / dt
    bare = bare_explicit_step(data)
    return {
        "scene": data["scene"]["name"], "cells": data["grid"]["cells"],
        "interface_width": data["grid"]["interface_width"],
        "imex_seconds": round(imex_wall, 2), "imex_steps": imex["steps"],
        "imex_rejected": imex["rejected_steps"], "imex_energy": imex["energy_diffuse"],
        "imex_energy_sharp_surface": imex["energy"],
        "physical_equilibration_time": t_eq, "lower_bound": not reached,
        "physical_equilibration_time_at_2dt": t_2dt, "dt_accurate": dt_acc / 2,
        "explicit_dt": dt, "explicit_seconds_per_step": per_step,
        "explicit_steps_needed": steps, "explicit_seconds_projected": steps * per_step,
        "speedup": steps * per_step / imex_wall,
        "bare_explicit_seconds_per_step": bare,
        "explicit_seconds_projected_at_bare_cost": steps * bare,
        "speedup_at_bare_cost": steps * bare / imex_wall,
        "explicit_rate_reached": float(series["rate"][-1]),
        "explicit_steps_measured": expl_summary["steps"],
    }


def validate_projection() -> dict:
    """On a coarse grid the explicit run finishes: its measured time to equilibrium
    against the projection the headline uses."""
    data = axisymmetric(0.8, 0.3, 0.15, dynamics={"tolerance": TOL})
    t_eq, _ = equilibration_time(data, 0.1)
    expl = merged(data, dynamics={"stepper": "explicit"}, output={"every": 1000})
    summary, series = run_series(expl)
    below = np.flatnonzero(series["rate"] < TOL)
    t_measured = float(series["t"][below[0]]) if len(below) else float("nan")
    dt = float(series["dt"][-1])
    return {
        "cells": data["grid"]["cells"], "interface_width": 0.3,
        "explicit_steps": summary["steps"], "explicit_seconds": summary["wall_seconds"],
        "explicit_equilibration_time": t_measured,
        "projected_equilibration_time": t_eq,
        "projected_steps": t_eq / dt, "relative_error": t_eq / t_measured - 1,
        "explicit_stop_reason": summary["stop_reason"],
    }


class FFTCounter:
    """Counts the scipy.fft transforms called while active."""

    names = ("rfftn", "irfftn", "fftn", "ifftn", "dctn", "idctn")

    def __enter__(self):
        self.counts = dict.fromkeys(self.names, 0)
        self._orig = {n: getattr(scipy.fft, n) for n in self.names}
        for name in self.names:
            def wrapped(*a, _n=name, **k):
                self.counts[_n] += 1
                return self._orig[_n](*a, **k)
            setattr(scipy.fft, name, wrapped)
        return self

    def __exit__(self, *exc):
        for name, fn in self._orig.items():
            setattr(scipy.fft, name, fn)


def step_timer(data: dict, linear: str, steps: int = 8, probe=None):
    """(median seconds per IMEX RK111 step attempt, mean FFT calls per step, setup, the
    step times, the FFT calls of each step, the probe times) from the initial state at
    dt = 1e-3, after one warm-up step (accepted steps advance the state, rejected ones are
    timed too; the median keeps one slow step, e.g. the other core's load, from setting
    the figure). ``probe()``, if given, runs right after every timed step and returns a
    time measured then, so that a reference (the bare FFTs) is measured under the same
    machine load as its step."""
    setup = build(scene_from_dict(data))
    stepper = IMEXStepper(setup.model, TABLEAUX["RK111"], linear)
    x, ev = setup.state, setup.model.evaluate(setup.state)
    dt = 1e-3
    stepper.step(x, ev, dt)  # compile and warm caches
    times, counts, probes = [], [], []
    for _ in range(steps):
        with FFTCounter() as counter:
            t0 = time.perf_counter()
            res = stepper.step(x, ev, dt)
            times.append(time.perf_counter() - t0)
        counts.append(counter.counts)
        if probe is not None:
            probes.append(probe())
        if res.ok:
            x, ev = res.state, res.evaluation
    ffts = {k: float(np.mean([c[k] for c in counts])) for k in FFTCounter.names
            if any(c[k] for c in counts)}
    return float(np.median(times)), ffts, setup, np.array(times), counts, np.array(probes)


def three_d_floor(n: int, phases: bool, steps: int = 15) -> dict:
    """Step time against the FFT floor at n^3: after every timed step the bare rfftn and
    irfftn of the same size are timed (median of 3 calls each) and that step's floor is
    their times the transforms that step made; the ratio is the median of step / floor over the
    steps (this machine's speed drifts by 2x within a minute, so the two are measured
    side by side, not minutes apart)."""
    eps = max(0.14, 2.5 * 4.0 / n)
    data = {
        "scene": {"name": f"3d-{n}", "geometry": "3d"},
        "membrane": {"initial": "sphere"},
        "grid": {"cells": [n, n, n], "interface_width": eps, "box": [4.0, 4.0, 4.0]},
        "dynamics": {"linear": "stabilized"},
        "output": {"progress": False},
    }
    if phases:
        data["phases"] = {"fraction": 0.25, "line_tension": 5.0, "interface_width": 1.2 * eps,
                          "initial": "random", "noise": 0.3, "seed": 1}
    a = np.random.default_rng(0).standard_normal((n, n, n))
    fa = scipy.fft.rfftn(a)

    def probe():
        return (time_per_call(lambda: scipy.fft.rfftn(a), 3, 0),
                time_per_call(lambda: scipy.fft.irfftn(fa, a.shape), 3, 0))

    seconds, ffts, _, times, counts, probes = step_timer(data, "stabilized", steps, probe)
    t_r, t_i = np.median(probes, axis=0)
    floors = np.array([c["rfftn"] * p[0] + c["irfftn"] * p[1]
                       for c, p in zip(counts, probes, strict=True)])
    floor = float(np.median(floors))
    return {"cells": n**3, "fields": 2 if phases else 1, "step_seconds": seconds,
            "ffts_per_step": ffts, "rfftn_seconds": float(t_r), "irfftn_seconds": float(t_i),
            "fft_floor_seconds": floor, "step_over_floor": float(np.median(times / floors)),
            "step_over_floor_quartiles": [float(q) for q in
                                          np.percentile(times / floors, [25, 75])],
            "steps_per_5_minutes": 300 / seconds}


def cost_growth(quick: bool) -> list[dict]:
    """Seconds per step against cells: cylindrical with both linear parts, 3D stabilized;
    the exponent is the least-squares slope of log time against log cells."""
    rows = []
    for scale in ((0.5, 1.0) if quick else (0.5, 1.0, 1.5, 2.0)):
        data = config("default.toml", grid={"cells": [round(64 * scale),
                                                      round(176 * scale)]})
        data["grid"]["interface_width"] = 0.07 / scale  # >= 2 h at every scale
        for linear in ("jacobian", "stabilized"):
            seconds, _, setup, *_ = step_timer(data, linear)
            rows.append({"geometry": "axisymmetric", "linear": linear,
                         "cells": int(np.prod(setup.grid.shape)), "step_seconds": seconds})
    for n in ((32, 40) if quick else (32, 40, 48, 64)):
        r = three_d_floor(n, phases=False)
        rows.append({"geometry": "3d", "linear": "stabilized", "cells": r["cells"],
                     "step_seconds": r["step_seconds"]})
    for key in dict.fromkeys((r["geometry"], r["linear"]) for r in rows):
        sel = [r for r in rows if (r["geometry"], r["linear"]) == key]
        slope = np.polyfit(np.log([r["cells"] for r in sel]),
                           np.log([r["step_seconds"] for r in sel]), 1)[0]
        for r in sel:
            r["exponent"] = float(slope)
    return rows


def sharp_against_phase_field(imex: dict) -> dict:
    """The sharp solver on the prolate v = 0.8 against the IMEX run already timed."""
    t0 = time.perf_counter()
    sol = solve_closed(0.8)
    sharp_wall = time.perf_counter() - t0
    return {"reduced_volume": 0.8, "sharp_seconds": sharp_wall, "sharp_energy": sol.energy,
            "phase_field_seconds": imex["imex_seconds"],
            "phase_field_energy_diffuse": imex["imex_energy"],
            "phase_field_energy_sharp_surface": imex["imex_energy_sharp_surface"],
            "relative_error_sharp_surface": imex["imex_energy_sharp_surface"] / sol.energy - 1,
            "relative_error_diffuse": imex["imex_energy"] / sol.energy - 1,
            "ratio": imex["imex_seconds"] / sharp_wall}


def table(out: dict) -> str:
    """The README's table of the headline figures, from headline.json."""
    lines = [f"Measured on {out['machine']}, one thread, by one run of "
             "`python benchmarks/headline.py`.", "",
             "| figure | measured | against | target |", "|---|---|---|---|"]
    for r in out["imex_vs_explicit"]:
        bound = ">= " if r["lower_bound"] else ""
        lines.append(
            f"| {r['scene']} {r['cells'][0]} x {r['cells'][1]}, eps {r['interface_width']}: "
            f"IMEX to rate 1e-6 | {r['imex_seconds']:.1f} s ({r['imex_steps']} steps) | "
            f"explicit py-pde {bound}{r['explicit_seconds_projected']:.3g} s projected "
            f"({bound}{r['explicit_steps_needed']:.2g} steps x "
            f"{1e3 * r['explicit_seconds_per_step']:.2f} ms): {bound}"
            f"{r['speedup']:.0f}x; at py-pde's bare Cahn-Hilliard step cost "
            f"({1e6 * r['bare_explicit_seconds_per_step']:.0f} us): {bound}"
            f"{r['speedup_at_bare_cost']:.0f}x | >= 100x |")
    for r in out["three_d"]:
        n = round(r["cells"] ** (1 / 3))
        lines.append(
            f"| 3D two-phase step, {n}^3 | {1e3 * r['step_seconds']:.0f} ms | FFT floor "
            f"{1e3 * r['fft_floor_seconds']:.1f} ms ({r['ffts_per_step']['rfftn']:.0f} + "
            f"{r['ffts_per_step']['irfftn']:.0f} transforms): {r['step_over_floor']:.1f}x; "
            f"1000 steps in {1000 * r['step_seconds']:.0f} s | 2x floor; 64^3: 1000 steps "
            "< 300 s |")
    r = out["sharp_vs_phase_field"]
    lines.append(
        f"| prolate v = 0.8: sharp solver | {r['sharp_seconds']:.2f} s, E = "
        f"{r['sharp_energy']:.4f} | phase field {r['phase_field_seconds']:.1f} s, E(phi = 0) "
        f"off by {r['relative_error_sharp_surface']:.1e}: {r['ratio']:.0f}x slower | |")
    for key in dict.fromkeys((c["geometry"], c["linear"]) for c in out["cost_growth"]):
        sel = [c for c in out["cost_growth"] if (c["geometry"], c["linear"]) == key]
        lines.append(
            f"| step time against cells, {key[0]} {key[1]} | N^{sel[0]['exponent']:.2f} "
            f"({sel[0]['cells']} -> {sel[-1]['cells']} cells: {1e3 * sel[0]['step_seconds']:.1f}"
            f" -> {1e3 * sel[-1]['step_seconds']:.0f} ms) | | N or N log N |")
    return "\n".join(lines)


def main() -> None:
    if "--table" in sys.argv:
        print(table(json.loads((RESULTS / "headline.json").read_text())))
        return
    quick = "--quick" in sys.argv
    out = {"machine": machine(), "threads": 1, "tolerance": TOL}
    # the grids and widths the README's figures were measured on (the shipped scenes now
    # derive their grids from eps, and budding.toml ships eps = 0.0424 since 2026-12-24)
    prolate = config("default.toml", membrane={"reduced_volume": 0.8},
                     grid={"cells": [64, 176]})
    prolate["scene"]["name"] = "prolate-v0.8"
    budding = config("budding.toml", grid={"cells": [72, 220], "box": [1.6, 4.888888889],
                                           "interface_width": 0.06})
    budding["phases"]["interface_width"] = 0.08
    if quick:
        prolate["grid"].update(cells=[40, 110], interface_width=0.12)
        budding["grid"].update(cells=[36, 110], interface_width=0.12)
        budding["phases"]["interface_width"] = 0.16
    out["imex_vs_explicit"] = [imex_against_explicit(prolate, 0.2 if quick else 0.1,
                                                     5 if quick else 30)]
    print(out["imex_vs_explicit"][-1], flush=True)
    out["imex_vs_explicit"].append(imex_against_explicit(budding, 0.2, 5 if quick else 30,
                                                         30 if quick else 300))
    print(out["imex_vs_explicit"][-1], flush=True)
    if not quick:
        out["projection_check"] = validate_projection()
        print(out["projection_check"], flush=True)
    out["three_d"] = [three_d_floor(n, True) for n in ((32,) if quick else (48, 64))]
    print(out["three_d"], flush=True)
    out["sharp_vs_phase_field"] = sharp_against_phase_field(out["imex_vs_explicit"][0])
    print(out["sharp_vs_phase_field"], flush=True)
    out["cost_growth"] = cost_growth(quick)
    print(out["cost_growth"], flush=True)
    if not quick:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "headline.json").write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()
