"""Every step is checked, not only recorded ones (issue 17, item 4): a blow-up between
records ends in exit 3 with the last good checkpoint and a summary, and a stop rule
that fires before the first record still records and checks the final state."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

from phasefield_vesicle import cli
from phasefield_vesicle.dynamics import imex
from phasefield_vesicle.errors import RunFailed
from phasefield_vesicle.io.results import check_resumable, load_result
from phasefield_vesicle.run import run

SCENE = """\
[scene]
name = "every-step"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [25, 64]
box = [1.5, 3.84]
interface_width = 0.12
[dynamics]
stepper = "explicit"
dt = {dt}
max_steps = {steps}
[output]
every = 50
progress = false
"""


def _main(*args) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, [ln for ln in err.getvalue().splitlines() if "error" in ln or "Warn" in ln]


def test_explicit_blow_up_between_records_is_exit_3_with_the_last_good_checkpoint(tmp_path):
    """dt = 1e-3 is 1000 times the explicit limit: the energy rises on the first step,
    far from the next record (every 50); once exit 3 and a summary, also on resume."""
    config = tmp_path / "s.toml"
    config.write_text(SCENE.format(dt=1e-3, steps=200))
    out = tmp_path / "out"
    for args in (["run", config, "--out", out, "--quiet"], ["run", "--resume", out, "--quiet"]):
        code, errors = _main(*args)
        assert code == 3 and len(errors) == 1 and "unstable" in errors[0], errors
        res = load_result(out)
        assert res.summary["stop_reason"].startswith("failed: explicit Euler is unstable")
        assert res.checkpoint["step"] == 0 and not res.summary["converged"]
        check_resumable(res)  # the last good state, finite


def test_explicit_stop_before_the_first_record_records_the_final_state(tmp_path):
    config = tmp_path / "s.toml"
    config.write_text(SCENE.format(dt=1e-6, steps=3))
    out = tmp_path / "out"
    assert _main("run", config, "--out", out, "--quiet") == (0, [])
    res = load_result(out)
    assert res.summary["stop_reason"] == "max_steps" and res.summary["steps"] == 3
    assert res.summary["t_final"] == pytest.approx(3e-6, rel=1e-12)
    np.testing.assert_array_equal(res.series["step"], [0, 3])
    assert list(res.snapshot_step) == [0, 3] and res.checkpoint["step"] == 3
    assert res.series["energy"][1] < res.series["energy"][0]  # the final state, checked


def test_explicit_nan_between_records_is_caught_on_its_step(tmp_path, monkeypatch):
    """A state that turns NaN on step 7 (records every 50) stops the run on that step."""
    from phasefield_vesicle.dynamics import explicit

    original, calls = explicit.VesiclePDE.evolution_rate, {"n": 0}

    def poisoned(self, state, t=0):
        calls["n"] += 1
        if calls["n"] == 8:
            state.data[..., 3] = np.nan
        return original(self, state, t)

    monkeypatch.setattr(explicit.VesiclePDE, "evolution_rate", poisoned)
    config = tmp_path / "s.toml"
    config.write_text(SCENE.format(dt=1e-6, steps=200))
    with pytest.raises(RunFailed, match="NaN or inf by t = 7e-06"):
        from phasefield_vesicle.config import load_scene

        run(load_scene(config), tmp_path / "out")
    res = load_result(tmp_path / "out")
    assert res.summary["stop_reason"].startswith("failed") and res.checkpoint["step"] == 0


def test_imex_nan_on_a_step_that_is_not_recorded(scene_factory, tmp_path, monkeypatch):
    """IMEX: a NaN accepted state on step 7 (snapshots every 5) ends the run with the
    state of step 6 as the checkpoint."""
    original, calls = imex.IMEXStepper.step, {"n": 0}

    def poisoned(self, x, ev, dt):
        res = original(self, x, ev, dt)
        calls["n"] += res.ok
        if calls["n"] == 7 and res.ok:
            res.state[0, 0, 0] = np.nan
        return res

    monkeypatch.setattr(imex.IMEXStepper, "step", poisoned)
    scene = scene_factory(cells=(25, 64), eps=0.12, initial="prolate", v=0.9,
                          grid={"box": [1.5, 3.84]}, dynamics={"dt_max": 0.01},
                          output={"every": 5, "progress": False})
    with pytest.raises(RunFailed, match="NaN or inf"):
        run(scene, tmp_path)
    res = load_result(tmp_path)
    assert res.checkpoint["step"] == 6 and np.all(np.isfinite(res.checkpoint["state"]))
    assert res.summary["steps"] == 6 and res.summary["stop_reason"].startswith("failed")
