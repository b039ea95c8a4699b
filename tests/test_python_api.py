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
