"""Property: no generated scene file, however wrong (values nested 1500 deep, integers
of 400 digits, control characters and unicode included), raises anything but ConfigError
from ``load_scene``, nor from ``plan`` (which builds the grid, model and initial state)
when it loads; the command line answers every one with exit 0 or 2 and at most one
error line."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import typing
import warnings

from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from phasefield_vesicle import cli
from phasefield_vesicle.config import SECTIONS, _toml_value, load_scene
from phasefield_vesicle.errors import ConfigError

BASE = {
    "scene": {"name": "fuzz"},
    "membrane": {"initial": "prolate", "reduced_volume": 0.9},
    "grid": {"cells": [25, 64], "box": [1.5, 3.84], "interface_width": 0.12},
    "output": {"progress": False},
}
KEYS = {name: [f.name for f in dataclasses.fields(cls)] for name, cls in SECTIONS.items()}

scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.integers(0, 300),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-2.0, 2.0),
    st.floats(0.0, 1.0),
    st.booleans(),
    st.text(max_size=8),
    st.text(st.characters(max_codepoint=0x1F), min_size=1, max_size=4),  # control chars
    st.text(st.characters(min_codepoint=0x80, exclude_categories=("Cs",)), max_size=6),
    st.integers(10**18, 10**400) | st.integers(-(10**400), -(10**18)),  # beyond floats
    st.tuples(st.just("deep"), st.integers(2, 1500), st.sampled_from(["array", "table"])),
    st.sampled_from(["sphere", "prolate", "oblate", "cap", "random", "imex", "explicit",
                     "axisymmetric", "3d", "sharp", "phase-field", "RK222", "jacobian"]),
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=4),
    st.lists(st.integers(2, 80), min_size=1, max_size=4),
    st.lists(st.floats(0.0, 6.0), min_size=1, max_size=4),
    st.dictionaries(st.text(max_size=4), scalars, max_size=2),
)
section_names = st.one_of(st.sampled_from(list(SECTIONS)), st.text(min_size=1, max_size=8))


def _in_range(spec, hint) -> st.SearchStrategy:
    """Values a key's Spec admits, or nearly (edges, a little outside)."""
    if spec.choices is not None:
        return st.sampled_from(list(spec.choices))
    lo = -5.0 if spec.low is None else spec.low
    hi = (lo + 10.0 if spec.low is not None else 5.0) if spec.high is None else spec.high
    span = hi - lo
    scalar = st.one_of(st.floats(lo, hi), st.sampled_from([lo, hi]),
                       st.floats(lo - 0.1 * span, hi + 0.1 * span))
    if "int" in str(hint):
        scalar = st.integers(math.floor(lo), math.ceil(min(hi, lo + 200)))
    if "bool" in str(hint):
        return st.booleans()
    if "tuple" in str(hint):
        lengths = spec.length or (1, 2, 3)
        return st.sampled_from(lengths).flatmap(
            lambda n: st.lists(scalar, min_size=n, max_size=n))
    return scalar


IN_RANGE = {
    name: {f.name: _in_range(f.metadata["spec"], typing.get_type_hints(cls)[f.name])
           for f in dataclasses.fields(cls)}
    for name, cls in SECTIONS.items()
}


@st.composite
def mutation(draw):
    kind = draw(st.sampled_from(["near", "near", "near", "near", "set", "set",
                                 "unknown key", "drop key", "drop section",
                                 "section not a table", "new section"]))
    section = draw(st.sampled_from(list(SECTIONS)))
    if kind == "near":
        key = draw(st.sampled_from(KEYS[section]))
        return "set", section, key, draw(IN_RANGE[section][key])
    if kind == "set":
        return kind, section, draw(st.sampled_from(KEYS[section])), draw(values)
    if kind == "unknown key":
        return kind, section, draw(st.text(min_size=1, max_size=8)), draw(values)
    if kind == "drop key":
        return kind, section, draw(st.sampled_from(KEYS[section])), None
    if kind == "new section":
        return kind, draw(section_names), draw(st.text(min_size=1, max_size=6)), draw(values)
    return kind, section, None, draw(scalars)


def _apply(data: dict, mutations) -> dict:
    data = {k: dict(v) for k, v in data.items()}
    for kind, section, key, value in mutations:
        if kind in ("set", "unknown key", "new section"):
            table = data.setdefault(section, {})
            if isinstance(table, dict):
                table[key] = value
        elif kind == "drop key" and isinstance(data.get(section), dict):
            data[section].pop(key, None)
        elif kind == "drop section":
            data.pop(section, None)
        elif kind == "section not a table":
            data[section] = value
    return data


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "-_" for c in k) else _toml_value(k)


def _dumps(data: dict) -> str:
    """TOML text of generated data (top-level non-tables as plain keys first)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{_key(section)}]")
            lines.extend(f"{_key(k)} = {_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"


def _value(v) -> str:
    if isinstance(v, tuple):  # ("deep", n, kind): an array or inline table n levels deep
        _, n, kind = v
        return "[" * n + "1" + "]" * n if kind == "array" else "{a = " * n + "1" + "}" * n
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return _toml_value(v)


def _cells(scene) -> int:
    """Cells of the scene's grid: given, or derived from its box and widths."""
    if scene.grid.cells is not None:
        return math.prod(scene.grid.cells)
    from phasefield_vesicle.errors import ConfigError
    from phasefield_vesicle.scene import grid_layout
    from phasefield_vesicle.shapes import initial_meridian

    m = scene.membrane
    try:
        meridian = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)[0]
        return math.prod(grid_layout(scene, meridian, memory=False)[0])
    except ConfigError:
        return 0  # build raises the same ConfigError, which the test accepts


SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


@SETTINGS
@given(st.lists(mutation(), max_size=5))
def test_generated_scenes_raise_only_config_error(tmp_path_factory, mutations):
    path = tmp_path_factory.mktemp("fuzz") / "scene.toml"
    path.write_text(_dumps(_apply(BASE, mutations)))
    try:
        scene = load_scene(path)
    except ConfigError as err:
        assert "\n" not in str(err) and str(err).startswith(str(path))
        event("rejected by load_scene")
        return
    # it loads: plan it (grid, model, initial state), where that is cheap
    assume(scene.scene.model != "sharp" and _cells(scene) <= 12_000)
    from phasefield_vesicle.plan import describe

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            describe(scene)
        event("planned")
    except ConfigError as err:
        assert "\n" not in str(err)
        event("rejected by plan")


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_is_a_config_error(text):
    from phasefield_vesicle.config import scene_from_text

    try:
        scene_from_text(text, "fuzz.toml")
    except ConfigError as err:
        assert "\n" not in str(err)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10_000), st.text(max_size=3)), max_size=4))
def test_damaged_valid_files_are_config_errors(edits):
    """Characters of a valid file deleted or replaced."""
    from phasefield_vesicle.config import scene_from_text

    text = _dumps(BASE)
    for pos, new in edits:
        pos %= len(text) + 1
        text = text[:pos] + new + text[pos + 1:]
    try:
        scene_from_text(text, "fuzz.toml")
    except ConfigError as err:
        assert "\n" not in str(err)


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(mutation(), max_size=4))
def test_cli_plan_never_prints_a_traceback(tmp_path_factory, mutations):
    data = _apply(BASE, mutations)
    grid = data.get("grid")
    if isinstance(grid, dict):  # keep any plan cheap
        cells = grid.get("cells")
        if isinstance(cells, list) and all(isinstance(c, int) for c in cells) and \
                math.prod(max(c, 1) for c in cells) > 12_000:
            grid["cells"] = [25, 64]
    path = tmp_path_factory.mktemp("cli") / "scene.toml"
    path.write_text(_dumps(data))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = cli.main(["plan", str(path)])
    assert code in (0, 2), err.getvalue()
    assert len(err.getvalue().strip().splitlines()) <= 1, err.getvalue()
    assert "Traceback" not in err.getvalue()


def test_the_generator_reaches_every_key():
    """Sanity: every declared key is a mutation target (so new keys get fuzzed)."""
    for name, cls in SECTIONS.items():
        assert set(KEYS[name]) == {f.name for f in dataclasses.fields(cls)}
        assert typing.get_type_hints(cls)
