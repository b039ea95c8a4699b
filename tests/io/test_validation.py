"""Damage is detected when a result is opened: one line naming the file and the part,
exit 2, never an internal error (the cases of issue 16)."""

from __future__ import annotations

import contextlib
import io
import json
import shutil

import h5py
import pytest

from phasefield_vesicle import cli
from phasefield_vesicle.io.attributes import py_value
from phasefield_vesicle.run import run


@pytest.fixture(scope="module")
def finished(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("valid") / "run"
    run(scene_factory(cells=(25, 64), eps=0.12, initial="prolate", v=0.9,
                      grid={"box": [1.5, 3.84]}, dynamics={"max_steps": 2},
                      output={"every": 1, "progress": False}), out)
    return out


def _drop_grid(d):
    with h5py.File(d / "result.h5", "a") as f:
        del f["grid"]


def _checkpoint_without_t(d):
    with h5py.File(d / "result.h5", "a") as f:
        del f["checkpoint"].attrs["t"]


def _null_stop_reason(d):
    summary = json.loads((d / "summary.json").read_text())
    (d / "summary.json").write_text(json.dumps({**summary, "stop_reason": None}))


def _scene_for_another_grid(d):
    with h5py.File(d / "result.h5", "a") as f:
        text = py_value(f.attrs["scene_toml"])
        f.attrs["scene_toml"] = text.replace("cells = [\n    25,", "cells = [\n    30,")


def _missing_snapshot_file(d):
    (d / "snapshots" / "000000001.h5").unlink()


def _short_cells(d):  # found by benchmarks/fuzz.py (seed 23, trial 383): an IndexError
    with h5py.File(d / "result.h5", "a") as f:
        f["grid"].attrs["cells"] = [25]


def _text_step(d):  # found by benchmarks/fuzz.py (seed 23, trial 7980): int() of text
    with h5py.File(d / "result.h5", "a") as f:
        f["checkpoint"].attrs["step"] = "many"


CASES = {
    "checkpoint step of text": (_text_step, "checkpoint attribute 'step'", ["check"]),
    "grid cells of the wrong length": (_short_cells, "grid attribute 'cells'",
                                       ["info", "check", "resume"]),
    "deleted grid group": (_drop_grid, "grid", ["info", "check", "resume"]),
    "checkpoint without t": (_checkpoint_without_t, "checkpoint attribute 't'",
                             ["info", "check", "resume"]),
    "null stop_reason": (_null_stop_reason, "stop_reason", ["info", "check", "resume"]),
    "scene text for another grid": (_scene_for_another_grid, "grid.cells", ["resume"]),
    "missing snapshot file": (_missing_snapshot_file, "snapshots/000000001.h5",
                              ["info", "check", "resume"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_damage_is_one_line_naming_the_file_and_part(finished, tmp_path, case):
    damage, part, commands = CASES[case]
    d = tmp_path / "copy"
    shutil.copytree(finished, d)
    damage(d)
    for command in commands:
        args = {"info": ["info", d], "check": ["check", d],
                "resume": ["run", "--resume", d, "--set", "dynamics.max_steps=4"]}[command]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main([str(a) for a in args])
        lines = err.getvalue().strip().splitlines()
        assert code == 2, (command, lines)
        assert "internal error" not in lines[-1] and part in lines[-1], (command, lines)
        assert "corrupt" in lines[-1] and str(d) in lines[-1]
