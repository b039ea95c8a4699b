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
    """sigmabar = 4, p = 0: energy, tension and reduced volume against the sharp
    zero-load solution at eps = 0.08, 0.06, 0.045 (about 4 min on the loaded machine);
    measured (benchmarks/results/adhesion_convergence.csv): energy error 0.30, 0.17,
    0.075 of 8.90, tension within 2-3 %, reduced volume within 0.2e-3 to 5e-3."""
    ref = _sharp_zero_load()
    e_ref = ref.parts["bending"] + ref.parts["adhesion"]
    errors = []
    for n, eps in enumerate([0.08, 0.06, 0.045]):
        s = run(_adhesion_scene(scene_factory, eps, steps=2000), tmp_path / str(n))
        assert s["converged"]
        errors.append(s["energy"] - e_ref)
        assert s["tension"] == pytest.approx(ref.tension, rel=0.05)
        assert s["reduced_volume"] == pytest.approx(ref.reduced_volume, abs=1e-2)
    errors = np.array(errors)
    assert np.all(np.diff(np.abs(errors)) < 0)
    assert abs(errors[-1]) < 0.015 * e_ref
