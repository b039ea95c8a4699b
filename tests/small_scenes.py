"""Scene files shared by test modules that run the command line on them (importable
from every test directory: pytest puts tests/ on sys.path for its conftest)."""

from __future__ import annotations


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
