"""Shared helpers of the benchmark scripts: scene dictionaries, timing, the machine."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def machine() -> str:
    """One line naming the machine the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if "model name" in line)
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def axisymmetric(v: float, eps: float, h: float, *, phases: dict | None = None,
                 length: float = 1.8, **sections) -> dict:
    """A prolate scene on a cylindrical box that holds the shape with 8 eps to spare."""
    box = [1.3 + 8 * eps, 2 * (length + 8 * eps)]
    data = {
        "scene": {"name": f"bench-v{v}-eps{eps}-h{h}"},
        "membrane": {"initial": "prolate", "reduced_volume": v},
        "grid": {"cells": [round(b / h) for b in box], "interface_width": eps, "box": box},
        "output": {"progress": False},
    }
    if phases:
        data["phases"] = phases
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return data


def time_per_call(fn, repeat: int = 5, warmup: int = 1) -> float:
    """Median wall time of fn() in seconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))
