"""Nothing lost: an existing result is never replaced unless asked, a finished run
continues with new stop rules to the state of one longer run, two runs never write one
directory at once."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from small_scenes import tiny_toml

from phasefield_vesicle import cli
from phasefield_vesicle.config import load_scene
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run


def _digest(directory: Path) -> dict[str, str]:
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _main(capsys, *args) -> tuple[int, list[str]]:
    code = cli.main([str(a) for a in args])
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.fixture
def config(tmp_path):
    def make(steps: int) -> Path:
        path = tmp_path / f"tiny{steps}.toml"
        path.write_text(tiny_toml("lost", steps, every=2))
        return path
    return make


def test_out_onto_a_result_is_refused_and_left_byte_identical(config, tmp_path, capsys):
    out = tmp_path / "out"
    assert _main(capsys, "run", config(3), "--out", out, "--quiet")[0] == 0
    before = _digest(out)
    code, err = _main(capsys, "run", config(4), "--out", out, "--quiet")
    assert code == 2 and "holds a result already" in err[-1] and "--overwrite" in err[-1]
    assert sum("error" in line for line in err) == 1
    assert _digest(out) == before
    code, _ = _main(capsys, "run", config(4), "--out", out, "--quiet", "--overwrite")
    res = load_result(out)
    assert code == 0 and res.summary["steps"] == 4
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == [
        f"{s:09d}.h5" for s in (0, 2, 4)]


def test_a_sharp_result_is_not_replaced_either(tmp_path, capsys):
    from phasefield_vesicle.config import builtin_config

    out = tmp_path / "sharp"
    assert _main(capsys, "run", builtin_config("sharp_closed"), "--out", out, "--quiet")[0] == 0
    before = _digest(out)
    code, err = _main(capsys, "run", builtin_config("sharp_closed"), "--out", out, "--quiet")
    assert code == 2 and "holds a result already" in err[-1]
    assert _digest(out) == before


def test_resume_with_a_new_max_steps_reaches_one_longer_run(config, tmp_path, capsys):
    long = run(load_scene(config(8)), tmp_path / "long")
    out = tmp_path / "legs"
    run(load_scene(config(4)), out)
    code, err = _main(capsys, "run", "--resume", out, "--quiet")
    assert code == 2 and "already finished" in err[-1] and "max_steps" in err[-1]
    code, _ = _main(capsys, "run", "--resume", out, "--set", "dynamics.max_steps=8",
                    "--quiet")
    assert code == 0
    a, b = load_result(tmp_path / "long"), load_result(out)
    np.testing.assert_array_equal(b.final_state, a.final_state)
    np.testing.assert_array_equal(b.series["step"], a.series["step"])
    np.testing.assert_array_equal(b.series["energy"], a.series["energy"])
    assert b.summary["energy"] == long["energy"] and b.summary["steps"] == 8
    legs = b.summary["legs"]
    assert [leg["steps"] for leg in legs] == [4, 8]
    assert legs[1]["set"] == ["dynamics.max_steps=8"]
    assert "max_steps = 8" in b.attrs["scene_toml"]


def test_resume_may_not_change_the_physics(config, tmp_path, capsys):
    out = tmp_path / "r"
    run(load_scene(config(2)), out)
    before = _digest(out)
    code, err = _main(capsys, "run", "--resume", out, "--set", "membrane.reduced_volume=0.8")
    assert code == 2 and "only the stop rules and output keys" in err[-1]
    assert _digest(out) == before


def test_a_second_run_into_a_directory_in_use_is_refused(config, tmp_path, capsys):
    out = tmp_path / "busy"
    run(load_scene(config(2)), out)
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from phasefield_vesicle.io.lock import DirectoryLock; "
         f"lock = DirectoryLock(Path({str(out)!r})); print('held', flush=True); "
         "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        before = _digest(out)
        for args in (["run", "--resume", out, "--set", "dynamics.max_steps=4", "--quiet"],
                     ["run", config(4), "--out", out, "--overwrite", "--quiet"]):
            code, err = _main(capsys, *args)
            assert code == 2 and "another run is writing there" in err[-1], err
        assert _digest(out) == before
    finally:
        holder.kill()
        holder.wait()
    code, _ = _main(capsys, "run", "--resume", out, "--set", "dynamics.max_steps=4", "--quiet")
    assert code == 0 and load_result(out).summary["steps"] == 4
