"""Long physics runs for the jump-condition check (``pytest -m slow``).

* phase-field equilibria of the three benchmark scenes at two resolutions pass, and
  their residuals fall under refinement (benchmarks/jumps_convergence.py has the study);
* a budding run: its early snapshots fail, its equilibrium passes;
* the cylindrical equilibrium revolved onto a 3D box gives its residuals in 3D;
* a 3D two-phase run of the same scene against the cylindrical one (hours on 2 cores:
  the 3D stepper is the constant-coefficient one; see docs/theory.md for what ran).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from phasefield_vesicle import check
from phasefield_vesicle.analysis import boundary as bd
from phasefield_vesicle.analysis import jumps
from phasefield_vesicle.config import scene_from_dict, scene_to_dict
from phasefield_vesicle.grids import CartesianBackend
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import jumps_convergence as jc

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Result directories; PHASEFIELD_JUMPS_RUNS=DIR reuses the benchmark's finished runs."""
    import os

    keep = os.environ.get("PHASEFIELD_JUMPS_RUNS")
    return Path(keep) if keep else tmp_path_factory.mktemp("jumps-runs")


def _rms(report) -> float:
    return float(np.sqrt(np.mean([c.residual**2 for c in report.boundaries[0].conditions])))


@pytest.mark.parametrize("name", ["S1", "S2", "S3"])
def test_phase_field_equilibria_pass_and_residuals_fall(runs, name):
    coarse, fine = (check.check_result(jc.relax(name, eps, runs)[0]) for eps in (0.06, 0.045))
    assert fine.passed
    assert _rms(fine) < _rms(coarse)


def test_gaussian_modulus_equilibrium_residuals_fall(runs):
    """S4 (kG_A - kG_B = -0.5): the residuals fall and every condition but the conormal
    force balance passes at eps = 0.045; the conormal residual falls at first order
    (0.143, 0.105, 0.073 at eps 0.08, 0.06, 0.045) but its tolerance, set by the fit
    errors, falls faster (docs/two-phase.md)."""
    coarse, fine = (check.check_result(jc.relax("S4", eps, runs)[0]) for eps in (0.06, 0.045))
    assert _rms(fine) < _rms(coarse)
    status = {c.name: c.passed for c in fine.boundaries[0].conditions}
    assert all(ok for name, ok in status.items() if name != "conormal")


def test_budding_run_fails_early_and_not_at_equilibrium(runs):
    """At eps = 0.045 the relaxed bud passes every condition but the normal force, which
    is unresolvable (the bud's steep H' is extrapolated over 3 w to +-15 %); the initial
    state fails decisively."""
    from .test_jumps import _budding_scene

    out = runs / "budding"
    summary = run(_budding_scene(0.045), out)
    assert summary["converged"]
    final = {c.name: c for c in check.check_result(out).boundaries[0].conditions}
    assert all(c.status == "pass" for n, c in final.items() if n != "normal")
    assert final["normal"].status in ("pass", "unresolvable")
    early = check.check_result(out, snapshot=0)
    assert not early.passed
    assert any(c.status == "FAIL" for c in early.boundaries[0].conditions)


def test_revolved_cylindrical_equilibrium_gives_the_same_residuals_in_3d(runs):
    out, _ = jc.relax("S2", 0.06, runs)
    res = load_result(out)
    scene = jc.scene("S2", 0.06)
    from phasefield_vesicle.grids import make_grid

    grid = make_grid("axisymmetric", tuple(res.grid["cells"]), tuple(res.grid["box"]))
    h = float(grid.spacing[0])
    n, nz = int(2 * 1.25 / h), int(2 * float(grid.z[-1]) / h)
    g3 = CartesianBackend((n, n, nz), (n * h, n * h, nz * h))
    state3 = bd.revolve(grid, res.final_state, g3)
    row = check._series_row(res, int(res.checkpoint["step"]))
    kw = dict(eps=0.06, tension=row["tension"], phases=scene.phases,
              phase_area_multiplier=row["multiplier_phase_area"])  # fmt: skip
    r2 = check.check_result(out)
    r3 = jumps.check_phase_field(g3, state3, points=12, **kw)
    assert r3.passed
    c3 = {c.name: c for c in r3.boundaries[0].conditions}
    for c in r2.boundaries[0].conditions:
        assert abs(c3[c.name].mean - abs(c.residual)) <= c.error + c3[c.name].error + 1e-4


def test_3d_run_of_an_axisymmetric_scene_matches_the_cylindrical_run(runs):
    """A real 3D two-phase run (S1 at eps = 0.12, h = 0.048, 52 x 52 x 81) from the
    spheroid: 8000 stabilized steps, about 50 min on one core, ending at a relative
    dissipation rate of 4e-6 (docs/theory.md, "A real 3D run"). Energy within 2 % of the
    cylindrical run (measured: 0.23 %) and every residual equal within the fit errors."""
    eps, h = 0.12, 0.048
    cyl = jc.scene("S1", eps, eps / h)
    box = [2.5, 2.5, 3.9]
    data = scene_to_dict(cyl)
    data["scene"]["geometry"] = "3d"
    data["grid"].update({"cells": [round(b / h) for b in box], "box": box})
    data["dynamics"].update({"dt_max": 1.0, "max_steps": 8000})
    out3 = runs / "S1_3d"
    s3 = run(scene_from_dict(data), out3)
    out2, _ = jc.relax("S1", eps, runs, eps / h)
    s2 = load_result(out2).summary
    assert s3["converged"] or s3["rate"] < 1e-5
    assert s3["constraint_drift"] < 1e-6
    assert abs(s3["energy"] / s2["energy"] - 1) < 0.02
    r2, r3 = check.check_result(out2), check.check_result(out3, points=12)
    c3 = {c.name: c for c in r3.boundaries[0].conditions}
    for c in r2.boundaries[0].conditions:
        assert abs(c3[c.name].mean - abs(c.residual)) <= c.error + c3[c.name].error
