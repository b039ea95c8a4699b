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


def tiny_toml(name: str, steps: int, every: int = 1, tolerance: float | None = 1e-14,
              **output) -> str:
    """The scene file of the fault, signal and storage tests: a small prolate (25 x 64
    cells) taking ``steps`` cheap steps (dt_max 0.01; ``tolerance`` so small that it runs
    to max_steps), recorded ``every`` steps; ``output`` adds [output] keys."""
    import tomli_w

    dynamics = {"dt_max": 0.01, **({"tolerance": tolerance} if tolerance else {}),
                "max_steps": steps}
    return tomli_w.dumps({
        "scene": {"name": name},
        "membrane": {"initial": "prolate", "reduced_volume": 0.9},
        "grid": {"cells": [25, 64], "box": [1.5, 3.84], "interface_width": 0.12},
        "dynamics": dynamics,
        "output": {"every": every, **output, "progress": False},
    })


@pytest.fixture(scope="session")
def scene_factory():
    return make_scene
