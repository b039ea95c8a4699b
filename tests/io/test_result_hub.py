"""The result object is the hub (issue 16, item 2): plots, movies, check, --resume and
the regression harness take the scene, the grid and the states of a stored run from its
:class:`~phasefield_vesicle.io.results.Result` (``scene()``, ``grid_backend()``,
``coordinates``, ``state(i)``), none rebuilds them from the stored attributes itself."""

from __future__ import annotations

import sys
from collections import Counter

import numpy as np
import pytest

import phasefield_vesicle.config as config
import phasefield_vesicle.grids as grids
from phasefield_vesicle.io.results import Result, load_result
from phasefield_vesicle.run import resume_run, run


@pytest.fixture(scope="module")
def stored(tmp_path_factory, scene_factory):
    """A small adhesion run (its plots draw the substrate from the stored scene)."""
    out = tmp_path_factory.mktemp("hub") / "run"
    scene = scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                          substrate={"adhesion": 1.0}, load={"pressure": 0.0},
                          dynamics={"max_steps": 4}, output={"every": 2, "progress": False})
    run(scene, out)
    return out


@pytest.fixture
def hub(monkeypatch):
    """Counts the calls of the Result's hub methods, and fails any parse of a scene text
    or build of a grid that does not go through them."""
    calls: Counter = Counter()
    for name in ("scene", "grid_backend", "state"):
        real = getattr(Result, name)

        def spy(self, *args, _real=real, _name=name, **kw):
            calls[_name] += 1
            return _real(self, *args, **kw)

        monkeypatch.setattr(Result, name, spy)
    real_coordinates = Result.coordinates.fget

    def coordinates(self):
        calls["coordinates"] += 1
        return real_coordinates(self)

    monkeypatch.setattr(Result, "coordinates", property(coordinates))

    def only_from(allowed: set[str], real):
        def guarded(*args, **kw):
            caller = sys._getframe(1).f_code.co_name
            assert caller in allowed, f"{real.__name__} called from {caller}"
            return real(*args, **kw)
        return guarded

    monkeypatch.setattr(config, "scene_from_text",
                        only_from({"scene", "_real"}, config.scene_from_text))
    monkeypatch.setattr(grids, "make_grid",
                        only_from({"grid_backend", "_real"}, grids.make_grid))
    return calls


def test_plots_take_scene_coordinates_and_states_from_the_result(stored, tmp_path, hub):
    from phasefield_vesicle.viz.plots import plot_result, plot_snapshots

    plot_result(stored, tmp_path / "shape.png")
    assert hub["state"] == 1 and hub["coordinates"] == 1 and hub["scene"] >= 1
    plot_snapshots(stored, 2, tmp_path / "snapshots.png")
    assert hub["state"] == 3  # the two picked snapshots


def test_the_movie_reads_only_the_frames_it_draws(stored, tmp_path, hub):
    from phasefield_vesicle.viz.movie import make_movie

    make_movie(stored, tmp_path / "m.gif", max_frames=2, dpi=30, width=4.0)
    assert hub["grid_backend"] == 1 and hub["state"] == 2


def test_check_takes_scene_grid_and_state_from_the_result(stored, hub):
    from phasefield_vesicle.check import check_result

    check_result(stored)
    assert hub["scene"] >= 1 and hub["grid_backend"] == 1 and hub["state"] == 1
    check_result(stored, snapshot=0)
    assert hub["state"] == 2


def test_resume_takes_the_scene_from_the_result(stored, tmp_path, hub):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(stored, copy)
    summary = resume_run(copy, progress=False, overrides=["dynamics.max_steps=6"])
    assert summary["steps"] == 6 and hub["scene"] >= 1


def test_a_regression_compare_from_a_result(stored, hub):
    from phasefield_vesicle import regression
    from phasefield_vesicle.regression import Snapshot, compare_result, downsample, figures

    res = load_result(stored)
    snap = Snapshot(stored / "snap.json", {"model": "phase-field",
                                           "figures": figures(res.summary)},
                    downsample(res.state()))
    assert compare_result(snap, res) == []
    assert hub["state"] == 2
    moved = Snapshot(snap.path, {**snap.meta, "figures": {**snap.meta["figures"],
                                                          "energy": 1.0}},
                     snap.fields + np.float32(0.1))
    lines = compare_result(moved, res)
    assert any(line.startswith("energy:") for line in lines)
    assert any(line.startswith("fields:") for line in lines)
    assert regression.compare_result is compare_result
