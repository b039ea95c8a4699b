"""Shared helpers of the benchmark scripts: scene dictionaries, timing, the machine."""

from __future__ import annotations

import copy
import csv
import os
import platform
import time
from pathlib import Path

import numpy as np

from phasefield_vesicle.shapes import MeridianDistance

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


def merged(data: dict, **sections) -> dict:
    """A copy of the scene dictionary with each section updated by the given keys."""
    out = copy.deepcopy(data)
    for name, values in sections.items():
        out.setdefault(name, {}).update(values)
    return out


def axisymmetric(v: float, eps: float, h: float, *, phases: dict | None = None,
                 **sections) -> dict:
    """A prolate scene on a cylindrical box that holds the shape with 8 eps to spare."""
    box = [1.3 + 8 * eps, 2 * (1.8 + 8 * eps)]
    data = {
        "scene": {"name": f"bench-v{v}-eps{eps}-h{h}"},
        "membrane": {"initial": "prolate", "reduced_volume": v},
        "grid": {"cells": [round(b / h) for b in box], "interface_width": eps, "box": box},
        "output": {"progress": False},
    }
    if phases:
        data["phases"] = phases
    return merged(data, **sections)


def write_csv(rows: list[dict], path: Path) -> None:
    """Rows as CSV, the columns the union of their keys in first-seen order."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)


def centroid(r: np.ndarray, z: np.ndarray) -> float:
    """z of the volume centroid of a meridian polyline (slabs pi r^2 dz)."""
    rm, zm, dz = 0.5 * (r[1:] + r[:-1]), 0.5 * (z[1:] + z[:-1]), np.diff(z)
    return float(np.sum(rm**2 * zm * dz) / np.sum(rm**2 * dz))


def meridian_distance(rz: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Largest and mean distance of the meridian rz (points (r, z)) to the reference
    polyline, both centred on their volume centroid (the phase field holds its centre
    fixed, the sharp solver its own)."""
    shift = np.array([0.0, centroid(*ref.T)])
    dist = np.abs(MeridianDistance(ref - shift)(rz[:, 0], rz[:, 1] - centroid(*rz.T)))
    return float(dist.max()), float(dist.mean())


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
