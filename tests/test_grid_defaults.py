"""Grids that work by default: derived cells, and errors that name the cells that pass."""

from __future__ import annotations

import math

import pytest

from phasefield_vesicle.config import builtin_config, load_scene
from phasefield_vesicle.errors import ConfigError
from phasefield_vesicle.scene import build, narrowest_width

PHASE_FIELD = ["default", "budding", "gaussian_budding", "coat_endocytosis", "necking_movie",
               "budding_movie", "coarsening_3d"]
TWO_PHASE = set(PHASE_FIELD) - {"default"}


def _spacing(setup) -> float:
    return float(setup.grid.spacing.max())


ONE_KEY = [(name, o) for name in PHASE_FIELD
           for o in ("membrane.reduced_volume=0.6", "membrane.reduced_volume=1.0",
                     "phases.fraction=0.05", "phases.fraction=0.5")
           if name in TWO_PHASE or not o.startswith("phases")]


@pytest.mark.parametrize(("name", "override"), ONE_KEY)
def test_one_changed_key_on_a_shipped_scene_builds(name, override):
    scene = load_scene(builtin_config(name), [override])
    setup = build(scene)
    assert narrowest_width(scene) / _spacing(setup) >= scene.grid.width_in_cells - 1e-9


@pytest.mark.parametrize(("geometry", "extra"), [("axisymmetric", []),
                                                 ("3d", ["grid.interface_width=0.15"])])
def test_derived_cells_meet_the_accuracy_criterion(geometry, extra):
    scene = load_scene(builtin_config("default"), [f"scene.geometry={geometry!r}", *extra,
                                                   "membrane.reduced_volume=1.0"])
    assert scene.grid.cells is None
    setup = build(scene)
    ratio = scene.grid.interface_width / _spacing(setup)
    assert 2.5 <= ratio < 2.5 * 1.25  # derived: no finer than it needs to be (FFT sizes)
    assert len(setup.grid.shape) == (2 if geometry == "axisymmetric" else 3)


def test_too_coarse_cells_name_the_cells_that_pass():
    with pytest.raises(ConfigError) as err:
        build(load_scene(builtin_config("default"), ["grid.cells=[64, 176]",
                                                     "membrane.reduced_volume=0.75"]))
    text = str(err.value)
    assert "grid.interface_width" in text and "grid.cells = [" in text
    least = [int(x) for x in text.split("grid.cells = [")[1].split("]")[0].split(",")]
    scene = load_scene(builtin_config("default"), [f"grid.cells={least}",
                                                   "membrane.reduced_volume=0.75"])
    build(scene)  # the named cells pass
    smaller = [least[0], least[1] - 8]
    with pytest.raises(ConfigError):
        build(load_scene(builtin_config("default"), [f"grid.cells={smaller}",
                                                     "membrane.reduced_volume=0.75"]))
    assert math.prod(least) < 64 * 176 * 4


@pytest.mark.parametrize(("geometry", "extra"), [
    ("axisymmetric", []),
    ("3d", ["grid.interface_width=0.15", "dynamics.max_steps=15"]),
])
def test_default_cells_give_a_sphere_within_one_percent(geometry, extra):
    """The 1 % criterion of the derived grid, on the diffuse energy of a relaxing sphere
    (4 pi k exactly in the continuum; docs/numerics.md)."""
    from phasefield_vesicle.run import run

    scene = load_scene(builtin_config("default"), [
        f"scene.geometry={geometry!r}", "membrane.reduced_volume=1.0", "output.progress=false",
        *extra])
    summary = run(scene)
    assert abs(summary["energy_diffuse"] / (4 * math.pi) - 1) < 0.01
    assert abs(summary["energy"] / (4 * math.pi) - 1) < 0.01


def test_a_grid_too_large_for_memory_is_refused_and_plan_prints_the_estimate(capsys):
    from phasefield_vesicle.cli import main

    huge = ["scene.geometry='3d'", "grid.cells=[4000, 4000, 4000]",
            "grid.interface_width=0.005"]
    with pytest.raises(ConfigError) as err:
        build(load_scene(builtin_config("default"), huge))
    assert "grid.cells" in str(err.value) and "GiB" in str(err.value)
    sets = [x for h in huge for x in ("--set", h)]
    assert main(["plan", *sets]) == 0
    out = capsys.readouterr().out
    assert "too large to run here" in out and "GiB" in out


def test_a_width_that_derives_more_cells_than_a_c_long_is_refused_not_an_overflow(capsys):
    """phases.interface_width = 1.2e-38 (found by hypothesis): the derived counts pass
    2^63, beyond scipy's next_fast_len; plan prints the estimate, run refuses it."""
    from phasefield_vesicle.cli import main

    tiny = ["phases.interface_width=1.1754943508222875e-38"]
    with pytest.raises(ConfigError, match=r"grid\.cells: .* GiB"):
        build(load_scene(builtin_config("budding"), tiny))
    assert main(["plan", "budding", "--set", tiny[0]]) == 0
    assert "too large to run here" in capsys.readouterr().out
