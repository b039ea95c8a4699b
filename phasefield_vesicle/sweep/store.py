"""A sweep's output directory: what is done, and the table over all points.

Layout (docs/sweeps.md)::

    OUT/sweep.toml    the sweep file as given (the sweep's identity: axes and scenes)
    OUT/points.jsonl  one JSON record per finished point, appended and synced as each
                      task finishes: the record of what is done
    OUT/table.csv     every point (pending ones too): axes, status, reason, figures
    OUT/table.nc      the same as an xarray Dataset (netCDF4/HDF5) with the axes as
                      coordinates (needs the 'sweep' extra: xarray, h5netcdf)
    OUT/points/pNNNN/ each phase-field point's own result directory

A rerun reads points.jsonl and computes only the points not in it; a torn last line
(the sweep was killed while writing it) is ignored, so its task is computed again.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ResultError, UsageError
from ..io.atomic import _jsonable, atomic_path
from .spec import Sweep, combinations
from .tasks import FIGURES

COLUMNS = ("status", "reason", *FIGURES, "branch", "converged", "stop_reason",
           "wall_seconds", "cpu_seconds", "task", "directory")
UNITS = {"energy": "k", "boundary_radius": "R0", "neck_radius": "R0", "pressure": "k/R0^3",
         "wall_seconds": "s", "cpu_seconds": "s"}


def fingerprint(sweep: Sweep) -> str:
    """A digest of every point's scene: two sweeps with equal digests compute the same."""
    h = hashlib.sha256()
    for p in sweep.points:
        h.update(p.scene.text.encode())
    return h.hexdigest()[:16]


def describe(sweep: Sweep) -> dict[str, Any]:
    """What a table needs to know of its sweep (stored as OUT/sweep.json)."""
    return {"name": sweep.name, "source": sweep.source, "model": sweep.model,
            "combine": sweep.combine, "line": sweep.line,
            "axes": [{"key": a.key, "values": list(a.values)} for a in sweep.axes],
            "fingerprint": fingerprint(sweep)}


class SweepStore:
    """The output directory of one sweep (created, or reopened to resume)."""

    def __init__(self, out: str | Path, sweep: Sweep):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        meta = self.out / "sweep.json"
        self.meta = describe(sweep)
        if meta.exists():
            if json.loads(meta.read_text()).get("fingerprint") != self.meta["fingerprint"]:
                raise UsageError(f"{self.out}: holds another sweep (its points' scenes "
                                 "differ); give another --out")
        else:
            _write_text(self.out / "sweep.toml", sweep.text)
            _write_text(meta, json.dumps(_jsonable(self.meta), indent=2) + "\n")
        self.log = self.out / "points.jsonl"

    @property
    def points_dir(self) -> Path:
        return self.out / "points"

    def records(self) -> dict[int, dict]:
        """The finished points' records by point index (a torn last line is skipped)."""
        return read_records(self.log)

    def append(self, records: list[dict]) -> None:
        """Add the records of a finished task; on disk when this returns."""
        with open(self.log, "a+") as fh:
            if fh.tell() and _last_char(self.log) != "\n":
                fh.write("\n")  # after a torn line (a kill mid-write): start a new one
            for r in records:
                fh.write(json.dumps(_jsonable(r)) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def write_table(self) -> list[Path]:
        """table.csv, and table.nc where xarray is installed; returns what it wrote."""
        table = SweepTable(self.meta, self.records())
        written = [table.write_csv(self.out / "table.csv")]
        try:
            written.append(table.write_netcdf(self.out / "table.nc"))
        except ImportError:
            pass
        return written


def _last_char(path: Path) -> str:
    with open(path, "rb") as fh:
        fh.seek(-1, os.SEEK_END)
        return fh.read(1).decode(errors="replace")


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def read_records(path: Path) -> dict[int, dict]:
    out: dict[int, dict] = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        out[int(r["point"])] = r
    return out


def read_table(out: str | Path) -> SweepTable:
    """The table of a sweep directory (from sweep.json and points.jsonl)."""
    out = Path(out)
    try:
        meta = json.loads((out / "sweep.json").read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        raise ResultError(f"{out}: not a sweep directory (no readable sweep.json)") from None
    return SweepTable(meta, read_records(out / "points.jsonl"))


@dataclass
class SweepTable:
    """All points of a sweep, pending ones included, in product (or zip) order."""

    meta: dict[str, Any]
    records: dict[int, dict]

    @property
    def keys(self) -> list[str]:
        return [a["key"] for a in self.meta["axes"]]

    @property
    def shape(self) -> tuple[int, ...]:
        if self.meta["combine"] == "zip":
            return (len(self.meta["axes"][0]["values"]),)
        return tuple(len(a["values"]) for a in self.meta["axes"])

    def rows(self) -> list[dict[str, Any]]:
        """One row per point: its index, axis values, then its record's columns."""
        rows = []
        points = combinations(self.meta["combine"], [a["values"] for a in self.meta["axes"]])
        for index, values in enumerate(points):
            r = self.records.get(index, {"status": "pending"})
            row = {"point": index, **dict(zip(self.keys, values, strict=True))}
            row.update({c: r.get(c) for c in COLUMNS})
            if row["directory"]:
                row["directory"] = f"points/{row['directory']}"
            rows.append(row)
        return rows

    def column(self, name: str) -> np.ndarray:
        """A column on the grid of the axes (figures as float with NaN)."""
        values = [row[name] for row in self.rows()]
        if name in (*FIGURES, "wall_seconds", "cpu_seconds"):
            arr = np.array([np.nan if v is None else v for v in values], float)
        elif name == "point":
            arr = np.array(values, int)
        elif name == "converged":
            arr = np.array([bool(v) for v in values])
        else:
            arr = np.array(["" if v is None else str(v) for v in values], dtype=object)
        return arr.reshape(self.shape)

    def dimension_names(self) -> list[str]:
        """Each axis by its key's last part ('line_tension'), or 'section_key' where two
        axes share a last part."""
        short = [k.partition(".")[2] for k in self.keys]
        return [s if short.count(s) == 1 else k.replace(".", "_")
                for s, k in zip(short, self.keys, strict=True)]

    def write_csv(self, path: Path) -> Path:
        rows = self.rows()
        with atomic_path(path) as tmp:
            with open(tmp, "w", newline="") as fh:
                w = csv.DictWriter(fh, list(rows[0]))
                w.writeheader()
                w.writerows({k: ("" if v is None else v) for k, v in row.items()}
                            for row in rows)
        return path

    def dataset(self):
        """The table as an :class:`xarray.Dataset`: product sweeps on the grid of their
        axes, zip sweeps along one dimension 'point' with the axes as coordinates."""
        import xarray as xr

        names = self.dimension_names()
        product = self.meta["combine"] == "product"
        dims = tuple(names) if product else ("point",)
        coords = {n: (n if product else "point", _scalars(a["values"]),
                      {"scene_key": a["key"]})
                  for n, a in zip(names, self.meta["axes"], strict=True)}
        data = {}
        for col in ("point", *COLUMNS):  # a column named like an axis: '<name>_result'
            name = f"{col}_result" if col in names else col
            data[name] = (dims, self.column(col), {"units": UNITS[col]} if col in UNITS else {})
        m = self.meta
        return xr.Dataset(data, coords=coords, attrs={
            "title": f"phasefield-vesicle sweep {m['name']}", "model": m["model"],
            "combine": m["combine"], "line": m["line"] or "", "source": m["source"],
            "scene_keys": json.dumps(self.keys)})

    def write_netcdf(self, path: Path) -> Path:
        ds = self.dataset()
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
        return path


def _scalars(values: list) -> list:
    """Coordinate values: list-valued ones (e.g. grid.box) as their TOML text."""
    from ..config import _toml_value

    return [_toml_value(v) if isinstance(v, list) else v for v in values]
