"""Stored results for the tools users already have: xarray and py-pde.

``open_result(DIR)`` is xarray's own ``open_dataset(DIR/result.h5, engine="h5netcdf")``
(the index's dimension scales name every axis), so the snapshots stay on disk until
used; format-1 results are converted in memory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ResultError, UsageError
from .layout import AXES, COORDINATES, FIELDS, FORMAT, series_info
from .results import Result, load_result


def _xarray():
    try:
        import xarray
    except ImportError:
        raise UsageError("open_result needs xarray and h5netcdf: pip install "
                         "'phasefield-vesicle[xarray]'") from None
    return xarray


def open_result(directory: str | Path, group: str | None = None):
    """A result as an ``xarray.Dataset``: phi(t, r, z) or phi(t, x, y, z) (and u) with
    their coordinates, units and long names; ``group="series"`` gives the time series
    over ``step``. The summary is in ``attrs["summary"]`` (JSON text)."""
    import json

    xr = _xarray()
    result = load_result(directory)  # validates the layout first
    if result.attrs.get("model") == "sharp":
        raise ResultError(f"{result.path}: a sharp result holds meridians, not fields "
                          "(phasefield_vesicle.sharp.load_result reads it)")
    if result.attrs.get("format") == FORMAT:
        ds = xr.open_dataset(result.path, engine="h5netcdf", group=group)
    else:
        ds = _legacy_dataset(xr, result, group)
    ds.attrs["summary"] = json.dumps(result.summary)
    return ds


def _legacy_dataset(xr, result: Result, group: str | None):
    if group == "series":
        step = np.asarray(result.series["step"])
        return xr.Dataset({k: ("step", np.asarray(v), _attrs(*series_info(k)))
                           for k, v in result.series.items() if k != "step"},
                          coords={"step": ("step", step, _attrs(*series_info("step")))})
    axes = AXES[result.attrs["geometry"]]
    coords = {name: (name, np.asarray(result.grid[f"axis_{i}"]), _attrs(*COORDINATES[name]))
              for i, name in enumerate(axes)}
    coords["t"] = ("t", np.asarray(result.snapshot_t), _attrs(*COORDINATES["t"]))
    states = np.asarray(result.snapshots)
    data = {name: (("t", *axes), states[:, i], _attrs(*FIELDS[name]))
            for i, name in enumerate(result.attrs["fields"])}
    data["step"] = ("t", np.asarray(result.snapshot_step), _attrs(*COORDINATES["step"]))
    return xr.Dataset(data, coords=coords, attrs={k: v for k, v in result.attrs.items()
                                                  if isinstance(v, str | int | float)})


def _attrs(units: str, long_name: str) -> dict:
    return {"units": units, "long_name": long_name}


def field_collection(result: Result, snapshot: int | None = None):
    """A stored state as a py-pde ``FieldCollection`` on its py-pde grid (snapshot
    ``snapshot``, or the float64 final state when None), one labelled field each."""
    from pde import FieldCollection, ScalarField

    grid = result.grid_backend().pde_grid
    state = result.state(snapshot)
    return FieldCollection([ScalarField(grid, np.asarray(state[i], dtype=float), label=name)
                            for i, name in enumerate(result.attrs["fields"])])


def export_pde_storage(result: Result, path: str | Path) -> Path:
    """Every snapshot into a py-pde ``FileStorage`` at ``path`` (``pde.FileStorage(path)``
    reads it back: ``.times``, ``.data``, one FieldCollection per snapshot)."""
    from pde import FileStorage

    path = Path(path)
    if path.exists():
        raise UsageError(f"{path}: exists already (choose a new file)")
    storage = FileStorage(path, write_mode="truncate_once")
    first = field_collection(result, 0)
    storage.start_writing(first, info={"source": str(result.path)})
    for i, t in enumerate(result.snapshot_t):
        first.data[...] = np.asarray(result.state(i), dtype=float)
        storage.append(first, float(t))
    storage.end_writing()
    return path
