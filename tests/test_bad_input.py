"""Bad input, one case each: ``run`` and ``plan`` answer with one line naming the key and
exit 2, and a result already in the output directory is left as it was."""

from __future__ import annotations

import contextlib
import hashlib
import io

import pytest

from phasefield_vesicle import cli
from phasefield_vesicle.config import load_scene
from phasefield_vesicle.run import run

GOOD = """\
[scene]
name = "bad-input"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [25, 64]
box = [1.5, 3.84]
interface_width = 0.12
[dynamics]
max_steps = 2
[output]
progress = false
"""
PHASES = "[phases]\nfraction = 0.2\ninterface_width = 0.15\n"

CASES = {
    # name: (scene text, words in the message, extra command-line arguments)
    "malformed TOML": (GOOD.replace("[grid]", "[grid"), "malformed TOML", []),
    "unknown section": (GOOD + "[colour]\nred = 1\n", "[colour]: unknown section", []),
    "unknown key": (GOOD.replace("[grid]", "[grid]\nsize = 3"), "grid.size: unknown key", []),
    "wrong type": (GOOD.replace("max_steps = 2", 'max_steps = "two"'),
                   "dynamics.max_steps: expected an integer", []),
    "wrong type in a list": (GOOD.replace("[25, 64]", '[25, "64"]'),
                             "grid.cells: expected an integer", []),
    "v > 1": (GOOD.replace("0.9", "1.2"), "membrane.reduced_volume: got 1.2", []),
    "v unreachable by a spheroid": (GOOD.replace("0.9", "0.01"),
                                    "membrane.reduced_volume: 0.01 needs", []),
    "fraction 0": (GOOD + PHASES.replace("0.2", "0.0"), "phases.fraction: got 0.0", []),
    "fraction 1": (GOOD + PHASES.replace("0.2", "1.0"), "phases.fraction: got 1.0", []),
    "fraction > 1": (GOOD + PHASES.replace("0.2", "1.5"), "phases.fraction: got 1.5", []),
    "fraction < 0": (GOOD + PHASES.replace("0.2", "-0.1"), "phases.fraction: got -0.1", []),
    "epsilon below two spacings": (GOOD.replace("interface_width = 0.12",
                                                "interface_width = 0.1"),
                                   "grid.interface_width: 0.1 is below two grid spacings", []),
    "domain larger than the box": (GOOD.replace("[1.5, 3.84]", "[0.8, 3.84]").replace(
        "[25, 64]", "[14, 64]"), "grid.box", []),
    "composition width below two spacings": (GOOD + PHASES.replace("0.15", "0.08"),
                                             "phases.interface_width", []),
    "inconsistent v and aspect ratio": (GOOD.replace("reduced_volume = 0.9",
                                                     "reduced_volume = 0.9\naspect_ratio = 3"),
                                        "membrane.aspect_ratio", []),
    "cells for another geometry": (GOOD.replace('name = "bad-input"',
                                                'name = "bad-input"\ngeometry = "3d"'),
                                   "grid.cells: 3d geometry needs 3 entries", []),
    "negative wall limit": (GOOD.replace("max_steps = 2", "wall_limit = -1.0"),
                            "dynamics.wall_limit", []),
    "non-finite number": (GOOD.replace("max_steps = 2", "t_end = nan"),
                          "dynamics.t_end: expected a finite number", []),
    "arrays nested 1000 deep": (GOOD.replace("max_steps = 2", "max_steps = " + "[" * 1000
                                             + "]" * 1000), "nested deeper than 8", []),
    "arrays nested 300 deep": (GOOD.replace("max_steps = 2", "max_steps = " + "[" * 300
                                            + "]" * 300), "nested deeper than 8", []),
    "tables nested 900 deep": (GOOD + "[phases]\nx = " + "{a = " * 900 + "1" + "}" * 900,
                               "nested deeper than 8", []),
    "integer beyond 1.8e308 in an expression": (
        GOOD.replace("[membrane]", '[membrane]\nspontaneous_curvature_profile = "1'
                     + "0" * 400 + ' * s"'), "non-finite literal", []),
    "integer beyond 1.8e308 for a number": (GOOD.replace("max_steps = 2", "t_end = 1"
                                                         + "0" * 400),
                                            "dynamics.t_end: expected a finite number", []),
    "integer of 5000 digits": (GOOD.replace("max_steps = 2", "t_end = 1" + "0" * 5000),
                               "malformed TOML", []),
    "profile value out of range": (GOOD.replace(
        "[membrane]", '[membrane]\nspontaneous_curvature_profile = "1e300"'),
        "membrane.spontaneous_curvature_profile: takes values in [1e+300, 1e+300]", []),
    "profile value just out of range": (GOOD.replace(
        "[membrane]", '[membrane]\nspontaneous_curvature_profile = "20.5 * s / (s + 1e-9)"'),
        "allowed: [-20, 20]", []),
    "NUL in the scene name": (GOOD.replace('"bad-input"', '"a\\u0000b"'), "scene.name", []),
    "empty scene name": (GOOD.replace('"bad-input"', '""'), "scene.name", []),
    "box of 1e-300 (numpy warnings silenced)": (GOOD.replace("[1.5, 3.84]", "[1e-300, 1e-300]"),
                                                "grid.box", []),
    "deep --set": (GOOD, "nested deeper than 8", ["--set", "grid.cells=" + "[" * 20 + "1"
                                                  + "]" * 20]),
    "bad --set": (GOOD, "expected section.key=value", ["--set", "membrane.reduced_volume"]),
    "--set of an unknown section": (GOOD, "unknown section", ["--set", "colour.red=1"]),
    "--set out of range": (GOOD, "membrane.reduced_volume: got 7", ["--set",
                                                                    "membrane.reduced_volume=7"]),
}


def _digest(directory):
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def existing(tmp_path_factory):
    """A result directory with a finished run in it."""
    base = tmp_path_factory.mktemp("existing")
    (base / "good.toml").write_text(GOOD)
    run(load_scene(base / "good.toml"), base / "out")
    return base / "out"


def _main(*args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    lines = err.getvalue().splitlines()
    assert not [ln for ln in lines if "Warning" in ln or "Traceback" in ln], lines
    return code, [line for line in lines if "error" in line]


def test_the_good_scene_is_good(tmp_path):
    (tmp_path / "s.toml").write_text(GOOD)
    assert _main("plan", tmp_path / "s.toml")[0] == 0


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_damages_nothing(case, existing, tmp_path):
    text, words, extra = CASES[case]
    path = tmp_path / "scene.toml"
    path.write_text(text)
    before = _digest(existing)
    for command in (["run", path, "--out", existing, "--quiet", *extra], ["plan", path, *extra]):
        code, errors = _main(*command)
        assert code == 2, (case, errors)
        assert len(errors) == 1 and words in errors[0], errors
        assert str(path) in errors[0]
    assert _digest(existing) == before, "the existing result was touched"
