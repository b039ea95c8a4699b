"""Bad [substrate] and [load] input: one line naming the file and key, exit 2."""

from __future__ import annotations

import contextlib
import io

import pytest

from phasefield_vesicle import cli

GOOD = """\
[scene]
name = "substrate-input"
[membrane]
initial = "sphere"
[grid]
cells = [25, 60]
box = [1.5, 3.6]
interface_width = 0.12
[substrate]
adhesion = 4.0
[load]
pressure = 0.0
[output]
progress = false
"""

CASES = {
    "substrate cuts the initial shape": (GOOD.replace("adhesion = 4.0", "adhesion = 4.0\n"
                                                      "height = -0.5"),
                                         "substrate.height: -0.5 cuts the initial shape"),
    "negative range": (GOOD.replace("adhesion = 4.0", "adhesion = 4.0\nrange = -0.1"),
                       "substrate.range: got -0.1"),
    "expression outside the whitelist": (
        GOOD.replace("adhesion = 4.0", "adhesion_profile = \"__import__('os').getcwd()\""),
        "substrate.adhesion_profile"),
    "unknown variable": (GOOD.replace("adhesion = 4.0", 'adhesion_profile = "4 * z"'),
                         "substrate.adhesion_profile"),
    "negative pattern": (GOOD.replace("adhesion = 4.0", 'adhesion_profile = "1 - r"'),
                         "substrate.adhesion_profile: must be finite and >= 0"),
    "phase adhesion without phases": (GOOD.replace("adhesion = 4.0",
                                                   "adhesion_phases = [1.0, 2.0]"),
                                      "substrate.adhesion_phases: needs a [phases]"),
    "tilted axisymmetric substrate": (GOOD.replace("adhesion = 4.0", 'normal = "x"'),
                                      "substrate.normal"),
    "substrate at the box end": (GOOD.replace("adhesion = 4.0", "height = -1.7"),
                                 "substrate.height: -1.7 lies within 4 interface widths"),
    "pole far from the start": (GOOD.replace("pressure = 0.0", "pole_height = 1.2"),
                                "load.pole_height: 1.2 is not within one interface width"),
    "negative pole height": (GOOD.replace("pressure = 0.0", "pole_height = -1.0"),
                             "load.pole_height: got -1.0"),
}


def _main(*args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, [line for line in err.getvalue().splitlines() if "error" in line]


def test_the_good_scene_is_good(tmp_path):
    (tmp_path / "s.toml").write_text(GOOD)
    assert _main("plan", tmp_path / "s.toml")[0] == 0


@pytest.mark.parametrize("case", list(CASES))
def test_bad_substrate_input_is_one_line(case, tmp_path):
    text, words = CASES[case]
    path = tmp_path / "scene.toml"
    path.write_text(text)
    code, errors = _main("plan", path)
    assert code == 2, (case, errors)
    assert len(errors) == 1 and words in errors[0] and str(path) in errors[0], errors
