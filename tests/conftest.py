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
