"""Interrupted runs resume from their checkpoint and end where an uninterrupted run ends."""

import numpy as np
import pytest

from phasefield_vesicle.errors import ResultError
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import resume_run, run


class _Interrupt(Exception):
    pass


def _scene(scene_factory):
    return scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                         dynamics={"tolerance": 1e-12},
                         output={"every": 3, "progress": False})


def test_resume_reproduces_the_uninterrupted_run(scene_factory, tmp_path, interrupted_run):
    scene = _scene(scene_factory)
    full = run(scene, tmp_path / "full")
    interrupted_run(scene, tmp_path / "cut", 10)
    cut = load_result(tmp_path / "cut")
    assert cut.summary["stop_reason"] == "interrupted (SIGINT)"
    assert cut.checkpoint["step"] == 10
    resumed = resume_run(tmp_path / "cut", progress=False)
    assert resumed["steps"] == full["steps"] and resumed["converged"]
    a = load_result(tmp_path / "full").final_state
    b = load_result(tmp_path / "cut").final_state
    assert np.abs(a - b).max() < 1e-12
    assert resumed["energy"] == pytest.approx(full["energy"], rel=1e-13)


def test_finished_runs_are_not_resumed(scene_factory, tmp_path):
    run(_scene(scene_factory), tmp_path)
    with pytest.raises(ResultError, match="already finished"):
        resume_run(tmp_path)


def test_a_fixed_pressure_run_resumes_through_the_command_line(scene_factory, tmp_path):
    """At a fixed pressure (load.pressure, as every shipped adhesion scene) the volume is
    no constraint: the checkpoint holds one multiplier fewer, and the multipliers are
    counted by constraint name, not as 'tension, pressure and the rest' (issue 16: it
    was refused as corrupt)."""
    from phasefield_vesicle import cli
    from phasefield_vesicle.io.results import check_resumable

    def scene(steps):
        return scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                             load={"pressure": 0.5}, dynamics={"max_steps": steps},
                             output={"every": 2, "progress": False})

    run(scene(8), tmp_path / "full")
    run(scene(5), tmp_path / "cut")
    cut = load_result(tmp_path / "cut")
    assert np.size(cut.checkpoint["multipliers"]) == 2  # area, centre_z
    check_resumable(cut)
    code = cli.main(["run", "--resume", str(tmp_path / "cut"), "--set",
                     "dynamics.max_steps=8", "--quiet"])
    assert code == 0
    a = load_result(tmp_path / "full").final_state
    b = load_result(tmp_path / "cut").final_state
    assert np.array_equal(a, b)


def test_the_multiplier_count_error_names_the_constraints(scene_factory, tmp_path):
    from phasefield_vesicle.io.results import check_resumable

    run(_scene(scene_factory), tmp_path)
    res = load_result(tmp_path)
    res.checkpoint["multipliers"] = np.zeros(2)
    res.summary = {}
    with pytest.raises(ResultError, match="expected 3, one per constraint: area, volume, "
                                          "centre_z"):
        check_resumable(res)
