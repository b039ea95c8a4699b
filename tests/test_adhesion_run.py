"""Adhesion under the gradient flow: energy monotone with both linear parts, the pressure
option, and (slow) the equilibria against the sharp solver (sec. 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run


def _adhesion_scene(scene_factory, eps, linear="jacobian", steps=30, **extra):
    h = eps / 2
    cells = (math.ceil(1.8 / h), math.ceil(3.2 / h))
    return scene_factory(cells=cells, eps=eps, grid={"box": [1.8, 3.2]},
                         substrate={"adhesion": 4.0}, load={"pressure": 0.0},
                         dynamics={"linear": linear, "max_steps": steps}, **extra)


@pytest.mark.parametrize("linear", ["jacobian", "stabilized"])
def test_energy_falls_and_the_area_holds(scene_factory, linear, tmp_path):
    """The spreading vesicle's energy never rises and its area stays at its target."""
    summary = run(_adhesion_scene(scene_factory, 0.12, linear), tmp_path)
    series = load_result(tmp_path).series
    energy = np.asarray(series["energy"])
    assert energy[-1] < energy[0] - 0.05  # it spreads on the plane
    assert np.all(np.diff(energy) <= 1e-12 * np.abs(energy[:-1]))
    assert summary["constraint_drift"] < 1e-9


def test_fixed_pressure_frees_the_volume(scene_factory, tmp_path):
    """p fixed instead of V: the energy has the -p V term, the volume moves and the
    summary reports it; the row's pressure is the given one."""
    scene = scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                          load={"pressure": 2.0}, dynamics={"max_steps": 15})
    summary = run(scene, tmp_path)
    volume = np.asarray(load_result(tmp_path).series["volume"])
    assert summary["pressure"] == 2.0
    assert volume[-1] > volume[0] + 1e-3  # a positive pressure inflates
    pressure_work = summary["energy_parts_diffuse"]["pressure"]
    assert pressure_work == pytest.approx(-2.0 * volume[-1], rel=1e-12)
    assert "volume" in summary and summary["reduced_volume"] > 0.9


def _sharp_zero_load():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    from adhesion_convergence import sharp_point

    return sharp_point(4.0)


@pytest.mark.slow
def test_adhered_equilibrium_converges_to_the_sharp_one(scene_factory, tmp_path):
    """sigmabar = 4, p = 0: the diffuse energy (the functional the flow minimizes),
    tension and reduced volume against the sharp zero-load solution at eps = 0.08, 0.06,
    0.045 on eps / h = 2 grids (about 4 min on the loaded machine); measured
    (benchmarks/results/adhesion_convergence_h2.csv, box 1.8 x 2.8): diffuse energy
    error 0.30, 0.17, 0.075 of 8.90, tension within 2-3 %, reduced volume within 0.2e-3
    to 5e-3. (Written when the summary's `energy` was the diffuse one; it is now the
    phi = 0 surface's bending plus the adhesion, which converges more slowly: the
    derived-grid test below checks both.)"""
    ref = _sharp_zero_load()
    e_ref = ref.parts["bending"] + ref.parts["adhesion"]
    errors = []
    for n, eps in enumerate([0.08, 0.06, 0.045]):
        s = run(_adhesion_scene(scene_factory, eps, steps=2000), tmp_path / str(n))
        assert s["converged"]
        errors.append(s["energy_diffuse"] - e_ref)
        assert s["tension"] == pytest.approx(ref.tension, rel=0.05)
        assert s["reduced_volume"] == pytest.approx(ref.reduced_volume, abs=1e-2)
    errors = np.array(errors)
    assert np.all(np.diff(np.abs(errors)) < 0)
    assert abs(errors[-1]) < 0.015 * e_ref


def _benchmark():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    import adhesion_convergence

    return adhesion_convergence


@pytest.mark.slow
def test_contact_line_and_pole_force_converge_on_derived_grids(tmp_path):
    """w = 4 at eps = 0.08, 0.06, 0.045 on grids derived at eps / h >= 2.5 (about 6 min
    on the loaded machine), against the sharp solver (sec. 6): the energy (order at
    least 0.6, measured 0.88; the diffuse energy at least 1.5, measured 1.9), the
    contact radius (A11a), the residual of the contact condition (eq. 42, A13) and the
    outer meridian's distance fall towards the sharp solution's, and so does the pole
    force held at the sharp height of alpha_c = 0.3 (A12). Measured
    (benchmarks/results/adhesion_convergence*.csv): E - E_sharp = 0.376, 0.277, 0.227
    (diffuse: 0.416, 0.242, 0.143); r_c - x_p = -0.0115, -0.0033, -0.0006; rho =
    -0.112, -0.062, -0.045; outer distance 0.017, 0.0047, 0.0023; Fbar error -8.4, -5.2,
    -1.6 %; tension within 3.3 %, reduced volume within 2e-3."""
    bench = _benchmark()
    widths = [0.08, 0.06, 0.045]
    free, loaded = bench.sharp_point(4.0), bench.sharp_point(4.0, 0.3)
    radius, rho, outer, force, energy, diffuse = [], [], [], [], [], []
    e_ref = free.parts["bending"] + free.parts["adhesion"]
    for eps in widths:
        out = tmp_path / f"free-{eps}"
        s = bench.phase_field(4.0, eps, None, (1.8, 2.8), out, 2.5)
        assert s["converged"]
        energy.append(s["energy_parts"]["bending"] + s["energy_parts"]["adhesion"] - e_ref)
        diffuse.append(s["energy_diffuse"] - e_ref)
        assert s["tension"] == pytest.approx(free.tension, rel=0.05)
        assert s["reduced_volume"] == pytest.approx(free.reduced_volume, abs=5e-3)
        m = bench.measure_meridian(out, free, 4.0, eps)
        radius.append(m["r_contact"] - m["contact_radius_sharp"])
        rho.append(m["contact_residual"])
        outer.append(m["outer_distance"])
        s = bench.phase_field(4.0, eps, loaded.params["height"], (1.8, 2.8),
                              tmp_path / f"load-{eps}", 2.5)
        assert s["converged"]
        force.append(s["pole_force"] / loaded.params["pole_force"] - 1.0)
    for series in (energy, diffuse, radius, rho, outer, force):
        assert np.all(np.diff(np.abs(series)) < 0), series
    assert np.polyfit(np.log(widths), np.log(np.abs(energy)), 1)[0] > 0.6
    assert np.polyfit(np.log(widths), np.log(np.abs(diffuse)), 1)[0] > 1.5
    assert abs(radius[-1]) < 1.5e-3
    assert abs(rho[-1]) < 0.06
    assert outer[-1] < 4e-3
    assert abs(force[-1]) < 0.025
