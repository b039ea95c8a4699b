"""Names are names: a scene name never becomes a path outside ``runs/`` (issue 17,
item 3), and a name that is not a printable label is refused in the config."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from phasefield_vesicle import cli

SCENE = """\
[scene]
name = {name}
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [25, 64]
box = [1.5, 3.84]
interface_width = 0.12
[dynamics]
max_steps = 1
[output]
progress = false
"""


def _main(*args) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, err.getvalue()


@pytest.mark.parametrize("name, expected", [
    ("prolate", "prolate"),
    ("../../x", "_.._x"),
    ("/abs/path", "_abs_path"),
    ("..", None),
    (".", None),
    ("a/../../b", "a_.._.._b"),
    ("C:\\win", "C__win"),
    ("bud $x^2$ ünï", "bud__x_2___n_"),
    ("/", None),
])
def test_default_run_dir_is_one_component_inside_runs(name, expected):
    if expected is None:
        with pytest.raises(cli.UsageError, match="--out"):
            cli.default_run_dir(name)
        return
    out = cli.default_run_dir(name)
    assert out == Path("runs") / expected
    assert out.parent == Path("runs") and out.name not in ("", ".", "..")


@pytest.mark.parametrize("name", ['"../../escaped"', '"/tmp/abs-escaped"', '".."'])
def test_run_and_movie_never_write_outside_runs(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    config = tmp_path / "work" / "s.toml"
    config.write_text(SCENE.format(name=name))
    code, err = _main("run", config, "--quiet")
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    outside = [p for p in written if p.parts[:2] != ("work", "runs") and p.name != "s.toml"]
    assert not outside, outside
    assert not Path("/tmp/abs-escaped").exists()
    if name == '".."':
        assert code == 2 and "give --out" in err and err.count("\n") == 1, err
        code, err = _main("movie", config, "--quiet")
        assert code == 2 and "give --out" in err, err
    else:
        assert code == 0, err
        assert len(list((tmp_path / "work" / "runs").iterdir())) == 1


@pytest.mark.parametrize("name", ['""', '"   "', '"a\\u0000b"', '"tab\\tname"',
                                  '"' + "n" * 201 + '"'])
def test_names_that_are_not_labels_are_refused(name, tmp_path):
    config = tmp_path / "s.toml"
    config.write_text(SCENE.format(name=name))
    code, err = _main("plan", config)
    assert code == 2 and "scene.name" in err and err.count("\n") == 1, err
