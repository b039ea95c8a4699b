"""The stepper reacts to failure: rejected steps shrink dt; repeated rejection stops the
run with exit code 3 and keeps the last good checkpoint."""

import subprocess
import sys

import numpy as np
import pytest

from phasefield_vesicle.dynamics import linear as linear_module
from phasefield_vesicle.errors import RunFailed
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run

KW = dict(cells=(40, 100), eps=0.12, initial="prolate", v=0.9)


def test_energy_rise_is_rejected_and_dt_shrinks(scene_factory, tmp_path):
    """A huge first step overshoots (the energy rises): it is rejected, dt shrinks, and
    the accepted energies still decrease monotonically."""
    s = run(scene_factory(**KW, dynamics={"dt": 1e4, "tolerance": 1e-10},
                          output={"every": 1, "progress": False}), tmp_path)
    assert s["rejected_steps"] > 0 and s["converged"]
    series = load_result(tmp_path).series
    assert series["dt"][1] < 1e4
    assert np.all(np.diff(series["energy"]) <= 1e-12 * series["energy"][0])


def test_constraint_error_stops_the_run(scene_factory, tmp_path, monkeypatch):
    """If the projection cannot meet the constraint tolerance, every step is rejected
    and the run stops with RunFailed after the allowed number of rejections."""
    from phasefield_vesicle.dynamics import imex

    monkeypatch.setattr(imex.IMEXStepper, "_project",
                        lambda self, base, dirs, scale, mu: (base, mu, 0, 1.0))
    with pytest.raises(RunFailed, match="constraint error"):
        run(scene_factory(**KW, output={"every": 1, "progress": False}), tmp_path)
    res = load_result(tmp_path)
    assert res.summary["stop_reason"].startswith("failed")
    assert res.checkpoint["step"] == 0 and np.all(np.isfinite(res.checkpoint["state"]))


def test_nan_is_rejected_then_repeated_nan_stops(scene_factory, tmp_path, monkeypatch):
    """One NaN solve is rejected and the run goes on; NaN on every later solve stops it,
    with the last accepted state as the checkpoint."""
    original = linear_module.JacobianLinear.solver
    calls = {"n": 0}

    def flaky(self, tau):
        solve = original(self, tau)
        calls["n"] += 1
        if calls["n"] == 2 or calls["n"] > 12:
            def nan_solve(b, out=None, fields=None):
                out = np.empty_like(b) if out is None else out
                out.fill(np.nan)
                return out
            return nan_solve
        return solve

    monkeypatch.setattr(linear_module.JacobianLinear, "solver", flaky)
    with pytest.raises(RunFailed, match="NaN"):
        run(scene_factory(**KW, output={"every": 1, "progress": False}), tmp_path)
    res = load_result(tmp_path)
    assert res.series["rejected"].max() >= 1  # the single NaN was absorbed
    step = int(res.checkpoint["step"])
    assert step >= 2 and np.all(np.isfinite(res.checkpoint["state"]))
    assert res.summary["steps"] == step


def test_cli_exit_code_3(tmp_path):
    """A run that cannot continue exits 3 with one line (explicit Euler far above its
    stability limit: the energy rises)."""
    config = tmp_path / "s.toml"
    config.write_text("""
[scene]
name = "unstable"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [40, 100]
interface_width = 0.12
[dynamics]
stepper = "explicit"
dt = 1e-4
[output]
every = 5
progress = false
""")
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", "run", str(config),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert proc.returncode == 3
    assert "unstable" in proc.stderr and "Traceback" not in proc.stderr
    assert load_result(tmp_path / "out").checkpoint is not None
