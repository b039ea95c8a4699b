"""The scene text stored in a result round-trips exactly (config.dumps is tomli-w)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from phasefield_vesicle.config import dumps, load_scene, scene_from_text, scene_to_dict

CONFIGS = sorted((Path(__file__).parents[2] / "phasefield_vesicle" / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_every_shipped_scene_round_trips_through_its_stored_text(path):
    scene = load_scene(path, ["output.every=7"])  # an override: the text is written anew
    again = scene_from_text(scene.text, "stored")
    assert scene_to_dict(again) == scene_to_dict(scene)
    full = dumps(scene_to_dict(scene))  # every key resolved, as run() stores it
    assert scene_to_dict(scene_from_text(full, "stored")) == scene_to_dict(scene)


def test_a_multiline_profile_with_an_override_stores_valid_toml(tmp_path):
    """The case the hand-written writer broke: a triple-quoted string plus --set."""
    config = tmp_path / "s.toml"
    config.write_text('[scene]\nname = "a \\"q\\" \\\\ b"\n[membrane]\n'
                      'spontaneous_curvature_profile = """\n0.5 * (1 + z)\n"""\n')
    scene = load_scene(config, ["output.every=3"])
    stored = tomllib.loads(scene.text)
    assert stored["membrane"]["spontaneous_curvature_profile"] == "0.5 * (1 + z)\n"
    assert stored["scene"]["name"] == 'a "q" \\ b' and stored["output"] == {"every": 3}
    assert scene_to_dict(scene_from_text(scene.text, "stored")) == scene_to_dict(scene)


scalars = st.one_of(
    st.text(), st.booleans(), st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.floats(allow_nan=False),
)
values = st.one_of(scalars, st.lists(st.integers(-1000, 1000), max_size=4),
                   st.lists(st.floats(allow_nan=False), max_size=4),
                   st.lists(st.text(max_size=8), max_size=3))
keys = st.text(min_size=1, max_size=12)
scenes = st.dictionaries(keys, st.dictionaries(keys, values, max_size=5), max_size=4)


@settings(max_examples=200, deadline=None)
@given(scenes)
def test_dumps_round_trips_any_two_level_table(data):
    assert tomllib.loads(dumps(data)) == data
