"""Bad input that is not a scene's values (issue 17, item 7): FIFOs and devices are
refused before any read, an empty or NUL path is an error, not the default scene, and a
scene name that is invalid mathtext still plots; each is one line, exit 2, in seconds."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from phasefield_vesicle import cli

ROOT = Path(__file__).resolve().parents[1]
SCENE = """\
[scene]
name = {name}
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [25, 64]
box = {box}
interface_width = 0.12
[dynamics]
max_steps = 2
[output]
every = 1
progress = false
"""


def _cli(*args, timeout=30):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    env.pop("PHASEFIELD_VESICLE_TRACEBACK", None)
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=timeout)
    return proc, time.monotonic() - start


def _one_line(proc, code=2) -> str:
    assert proc.returncode == code, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0], proc.stderr
    return lines[0]


def _main(*args) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, [ln for ln in err.getvalue().splitlines() if "error" in ln]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A finished 2-step run whose scene name is invalid mathtext."""
    base = tmp_path_factory.mktemp("paths")
    (base / "s.toml").write_text(SCENE.format(name='"$\\\\frac{$"', box="[1.5, 3.84]"))
    assert _main("run", base / "s.toml", "--out", base / "run", "--quiet")[0] == 0
    return base / "run"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_fifo_or_device_as_config_is_refused_before_reading(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/zero"):
        if not Path(path).exists():
            continue
        for args in (["plan", path], ["run", path, "--out", tmp_path / "out"]):
            proc, seconds = _cli(*args, timeout=60)
            assert "not a regular file" in _one_line(proc), proc.stderr
            assert seconds < 20, seconds  # startup only (a read would block or not end)
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
@pytest.mark.parametrize("name", ["result.h5", "summary.json"])
def test_a_fifo_in_the_result_directory_is_refused(result, tmp_path, name):
    d = tmp_path / "run"
    shutil.copytree(result, d)
    (d / name).unlink()
    os.mkfifo(d / name)
    for args in (["info", d], ["plot", d], ["movie", d, "--out", d / "m.gif"],
                 ["run", "--resume", d]):
        code, errors = _main(*args)  # in-process: a blocking open would hang the test
        assert code == 2 and len(errors) == 1 and "not a regular file" in errors[0], errors


def test_empty_and_nul_paths_are_errors_not_the_default_scene(tmp_path):
    for args in (["run", "", "--out", tmp_path / "out"], ["plan", ""], ["movie", ""],
                 ["plan", "a\0b"], ["run", "--out", f"{tmp_path}/x\0y"]):
        code, errors = _main(*args)
        assert code == 2 and len(errors) == 1, (args, errors)
    assert not (tmp_path / "out").exists() and not Path("runs/prolate-0.9").exists()


def test_invalid_mathtext_in_the_scene_name_plots(result, tmp_path):
    assert _main("plot", result, "--out", tmp_path / "a.png")[0] == 0
    assert _main("plot", result, "--snapshots", 2, "--out", tmp_path / "b.png")[0] == 0
    assert _main("movie", result, "--out", tmp_path / "m.gif", "--frames", 2)[0] == 0
    assert (tmp_path / "a.png").stat().st_size and (tmp_path / "m.gif").stat().st_size


def test_numpy_warnings_do_not_precede_the_error_line(tmp_path):
    """A box of 1e-300 divides by zero while the grid is checked: one line, no warning."""
    (tmp_path / "s.toml").write_text(SCENE.format(name='"tiny"', box="[1e-300, 1e-300]"))
    proc, _ = _cli("plan", tmp_path / "s.toml")
    assert "grid.box" in _one_line(proc)
    assert "Warning" not in proc.stderr
