"""Shared fixtures: small scenes built from dictionaries."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from phasefield_vesicle.config import scene_from_dict


def make_scene(geometry="axisymmetric", cells=(40, 80), eps=0.1, initial="sphere", v=None,
               **sections):
    data = {
        "scene": {"name": "test", "geometry": geometry},
        "membrane": {"initial": initial, **({"reduced_volume": v} if v else {})},
        "grid": {"cells": list(cells), "interface_width": eps},
        "output": {"progress": False},
    }
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return scene_from_dict(data)


@pytest.fixture(scope="session")
def scene_factory():
    return make_scene


@pytest.fixture
def interrupted_run(monkeypatch):
    """run(scene, out) stopped by a KeyboardInterrupt (SIGINT) right after accepted step
    ``step`` is recorded: the run stores its checkpoint there, as Ctrl-C would."""
    from phasefield_vesicle.run import Recorder, run

    def cut(scene, out, step: int) -> None:
        original = Recorder.record

        def record(self, at, *args, **kw):
            rate = original(self, at, *args, **kw)
            if at == step:
                raise KeyboardInterrupt
            return rate

        monkeypatch.setattr(Recorder, "record", record)
        with pytest.raises(KeyboardInterrupt):
            run(scene, out)
        monkeypatch.setattr(Recorder, "record", original)

    return cut
