"""Reading ``phasefield-vesicle/1`` result files (one file, every snapshot stacked in
``snapshots/state``, written by versions up to 0.1) and the sharp model's files."""

from __future__ import annotations

import h5py
import numpy as np

from .attributes import py_value
from .layout import AXES


def read_legacy(f: h5py.File) -> dict:
    """The parts of a :class:`~phasefield_vesicle.io.results.Result` from an open file."""
    attrs = {k: py_value(v) for k, v in f.attrs.items()}
    grid = {}
    if "grid" in f:
        grid = {k: py_value(v) for k, v in f["grid"].attrs.items()}
        grid.update({k: f["grid"][k][()] for k in f["grid"]})
        for i, name in enumerate(AXES.get(grid.get("geometry"), ())):
            if f"axis_{i}" in grid:
                grid[name] = grid[f"axis_{i}"]
    series = {k: f["series"][k][()] for k in f["series"]} if "series" in f else {}
    snaps = f.get("snapshots")
    checkpoint = None
    if "checkpoint" in f:
        c = f["checkpoint"]
        checkpoint = {"state": c["state"][()], **{k: py_value(v) for k, v in c.attrs.items()}}
    for k, v in f.items():  # other models' groups (e.g. the sharp meridian)
        if k not in {"grid", "series", "snapshots", "checkpoint"} and isinstance(v, h5py.Group):
            attrs[f"group:{k}"] = {n: v[n][()] for n in v if isinstance(v[n], h5py.Dataset)}
    return {
        "attrs": attrs, "grid": grid, "series": series, "checkpoint": checkpoint,
        "snapshot_t": snaps["t"][()] if snaps is not None else np.zeros(0),
        "snapshot_step": snaps["step"][()] if snaps is not None else np.zeros(0, int),
        "snapshots": snaps["state"][()] if snaps is not None else None,
    }

