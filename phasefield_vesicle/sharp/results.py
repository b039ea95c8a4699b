"""The result files of a sharp scene: ``result.h5`` written atomically, and read back.

Layout (docs/sharp.md, "Result files"), with the phase field's conventions (docs/
results.md): attrs ``format = "phasefield-vesicle-sharp/1"``, ``energy_convention``,
``unit_length``, ``unit_energy``, ``unit_time``, ``model = "sharp"``,
``geometry = "axisymmetric"``, ``case``, ``scene_toml``; group ``meridian`` with the
datasets s r z psi H lam L phase (each with ``units`` and ``long_name``, Fletcher32
checksums) of the final (or only) solution and its figures as
attrs; for a continuation, a group ``continuation`` with the dataset ``parameter``, one
dataset per scalar figure (energy, tension, ...) and subgroups ``point_000`` ... holding
each point's meridian.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..errors import ResultError
from ..io.atomic import _jsonable, atomic_path
from ..io.attributes import py_value, set_attributes
from ..io.layout import ENERGY_CONVENTION, LIBVER, MERIDIAN, SHARP_FORMAT, UNITS
from .solution import SharpSolution

FIELDS = ("s", "r", "z", "psi", "H", "lam", "L", "phase")


def write_result(
    path: Path,
    scene_toml: str,
    case: str,
    sols: list[SharpSolution],
    parameter: tuple[str, list[float]] | None,
) -> None:
    """result.h5, atomically: nothing is left behind unless the whole file is written.
    ``parameter`` is (name, values) of a continuation, None for a single solve."""
    with atomic_path(path) as tmp, h5py.File(tmp, "w", libver=LIBVER) as fh:
        set_attributes(fh, {"format": SHARP_FORMAT, "energy_convention": ENERGY_CONVENTION,
                            **{f"unit_{name}": unit for name, unit in UNITS.items()},
                            "model": "sharp", "geometry": "axisymmetric", "case": case,
                            "scene_toml": scene_toml})
        _write_meridian(fh.create_group("meridian"), sols[-1])
        if parameter is not None:
            name, values = parameter
            g = fh.create_group("continuation")
            set_attributes(g, {"parameter_name": name})
            d = g.create_dataset("parameter", data=np.asarray(values[: len(sols)], float))
            set_attributes(d, {"long_name": f"continuation parameter {name}"})
            for key in _scalar_keys(sols):
                g.create_dataset(
                    key, data=np.array([_num(s.figures().get(key)) for s in sols])
                )
            for i, s in enumerate(sols):
                _write_meridian(g.create_group(f"point_{i:03d}"), s)


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _scalar_keys(sols: list[SharpSolution]) -> list[str]:
    keys = []
    for k, v in sols[0].figures().items():
        if isinstance(v, bool) or k == "nodes":
            continue
        if isinstance(v, int | float) or v is None:
            keys.append(k)
    return keys


def _write_meridian(g: h5py.Group, sol: SharpSolution) -> None:
    for name in FIELDS:
        d = g.create_dataset(name, data=getattr(sol, name), fletcher32=True, chunks=True)
        set_attributes(d, dict(zip(("units", "long_name"), MERIDIAN[name], strict=True)))
    set_attributes(g, {"figures": json.dumps(_jsonable(sol.figures()))})


def load_result(out_dir: str | Path) -> dict[str, Any]:
    """The stored meridians and figures of a sharp result directory."""
    path = Path(out_dir) / "result.h5"
    try:
        fh = h5py.File(path, "r")
    except OSError as err:
        raise ResultError(f"{path}: cannot read the result ({err})") from None
    with fh:
        if py_value(fh.attrs.get("model")) != "sharp":
            raise ResultError(f"{path}: not a sharp result")

        def merid(g):
            d = {k: g[k][()] for k in FIELDS}
            d["figures"] = json.loads(g.attrs["figures"])
            return d

        out = {"case": py_value(fh.attrs["case"]), "final": merid(fh["meridian"]), "points": []}
        if "continuation" in fh:
            g = fh["continuation"]
            out["parameter_name"] = py_value(g.attrs["parameter_name"])
            out["parameter"] = g["parameter"][()]
            out["series"] = {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}
            out["points"] = [
                merid(g[k]) for k in sorted(k for k in g if k.startswith("point_"))
            ]
    return out
