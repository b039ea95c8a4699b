"""docs/python-api.md: every ``python`` block runs, in order, in an empty directory."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

PAGE = Path(__file__).parents[1] / "docs" / "python-api.md"


def test_the_python_api_page_runs(tmp_path, monkeypatch, capsys):
    pytest.importorskip("xarray")
    blocks = re.findall(r"```python\n(.*?)```", PAGE.read_text(), flags=re.S)
    assert len(blocks) >= 5
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(PAGE), "exec"), namespace)
    out = capsys.readouterr().out
    assert "max_steps (1, 25, 64)" in out and "('t', 'r', 'z') R0" in out
    assert namespace["summary"]["steps"] == 10
    assert (tmp_path / "runs" / "notebook" / "result.xmf").exists()


def test_the_package_exposes_its_api():
    import phasefield_vesicle as pv
    from phasefield_vesicle.run import Recorder  # the submodule stays importable

    assert callable(pv.run) and Recorder is not None
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", pv.__version__)
    assert (Path(pv.__file__).parent / "py.typed").exists()
    assert {"run", "load_scene", "open_result", "load_result"} <= set(pv.__all__)


def test_shipped_scenes_by_name_and_version(tmp_path, monkeypatch, capsys):
    from phasefield_vesicle import __version__, cli

    monkeypatch.chdir(tmp_path)  # any directory
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip().endswith(__version__)
    assert cli.main(["plan", "sharp_closed"]) == 0
    assert "sharp-closed-prolate" in capsys.readouterr().out
    assert cli.main(["plan", "no_such_scene"]) == 2
    err = capsys.readouterr().err
    assert "no such shipped config; shipped: adhesion" in err and "budding" in err
    assert len(err.splitlines()) == 1
    import phasefield_vesicle as pv

    assert pv.load_scene("budding").name == pv.load_scene(
        Path(pv.__file__).parent / "configs" / "budding.toml").name


def test_a_closed_pipe_is_not_an_error(tmp_path):
    """``info DIR | head``: the reader leaves before the output is written."""
    import os
    import subprocess
    import sys

    legacy = Path(__file__).parent / "io" / "data" / "legacy-v1"
    read, write = os.pipe()
    os.close(read)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", "info", str(legacy)],
                          stdout=write, stderr=subprocess.PIPE, text=True, env=env, timeout=60)
    os.close(write)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_a_sharp_scene_built_in_python_stores_a_readable_scene(tmp_path):
    """A scene made from a dictionary has no file text; its sharp result still stores
    the scene (written out from the dictionary), so check and info can read it."""
    from phasefield_vesicle.config import builtin_config, load_scene, scene_from_dict, scene_to_dict
    from phasefield_vesicle.io.results import load_result
    from phasefield_vesicle.run import run

    data = scene_to_dict(load_scene(builtin_config("sharp_closed")))
    data["sharp"].update(continuation="none")
    scene = scene_from_dict(data)
    assert not scene.text
    run(scene, tmp_path / "sharp")
    stored = load_result(tmp_path / "sharp").scene()
    assert stored.scene.model == "sharp" and stored.membrane.reduced_volume == 0.95
