"""The result directory of a phase-field run (format ``phasefield-vesicle/2``,
docs/results.md)::

    result.h5           the index: scene, grid coordinates, time series, checkpoint, and
                        phi(t, ...), u(t, ...) as virtual datasets over the snapshot files
    result.xmf          XDMF sidecar for ParaView ("XDMF Reader")
    grid.h5             the coordinates and the point list the sidecar needs (written once)
    snapshots/NNNNNNNNN.h5   one file per snapshot (the accepted step in the name)
    summary.json        the final figures

Each snapshot file is written once, under a temporary name and renamed (io/atomic.py);
the index, which holds the checkpoint, is rewritten the same way. Writing a snapshot
costs the same at any count, nothing accumulates in memory, and a kill at any moment
leaves the previous complete index, its checkpoint and every snapshot it lists.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..errors import ResultError
from . import xdmf
from .atomic import atomic_path, write_json
from .attributes import py_value, set_attributes
from .files import is_regular_file
from .layout import (
    AXES,
    COORDINATES,
    ENERGY_CONVENTION,
    FIELDS,
    FORMAT,
    LEGACY_FORMATS,
    LIBVER,
    SHARP_FORMAT,
    UNITS,
    segment_name,
    series_info,
)
from .legacy import read_legacy
from .lock import DirectoryLock

#: Every stored array is checksummed (a flipped bit is reported when read).
CHECKSUM = {"fletcher32": True}
#: Snapshots are compressed with deflate, which every HDF5 build (ParaView's too) reads.
SNAPSHOT_FILTERS = {"compression": "gzip", "compression_opts": 1, "shuffle": True, **CHECKSUM}
#: Files of a result directory that ``--overwrite`` replaces.
RESULT_FILES = ("result.h5", "result.xmf", "grid.h5", "summary.json")


def holds_result(directory: str | Path) -> bool:
    """Whether ``directory`` holds (part of) a stored result."""
    d = Path(directory)
    return any((d / n).exists() for n in RESULT_FILES) or any(d.glob("snapshots/*.h5"))


@dataclass
class ResultWriter:
    """Writes a run's snapshots as they come and its index with the checkpoint.

    ``overwrite`` allows starting in a directory that holds a result (its files are
    replaced); otherwise that is refused unless the writer continues it (``restore``).
    """

    out_dir: Path
    attrs: dict
    grid: dict
    series: dict[str, list] = field(default_factory=dict)
    snapshots: list[tuple[int, float]] = field(default_factory=list)  # (step, t) stored
    checkpoint: dict | None = None
    min_interval: float = 5.0  # seconds between index rewrites unless forced
    overwrite: bool = False
    resume: bool = False
    _last_flush: float = 0.0

    def __post_init__(self):
        self.out_dir = Path(self.out_dir)
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            probe = self.out_dir / ".write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as err:
            raise ResultError(f"{self.out_dir}: cannot write there ({err.strerror})") from None
        if not self.resume and holds_result(self.out_dir) and not self.overwrite:
            raise ResultError(f"{self.out_dir}: holds a result already (resume it with "
                              "--resume, or pass --overwrite to replace it)")
        self._lock = DirectoryLock(self.out_dir)
        _remove_stale_temporaries(self.out_dir)
        _remove_stale_temporaries(self.out_dir / "snapshots")
        if self.overwrite and not self.resume:
            self._remove_old_result()
        self.fields = list(self.attrs.get("fields", ["phi"]))
        self.geometry = self.grid.get("geometry", self.attrs.get("geometry"))
        if self.grid.get("cells"):
            self._guard(self._write_grid)

    @property
    def path(self) -> Path:
        return self.out_dir / "result.h5"

    @property
    def coordinates(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(self.grid[f"axis_{i}"])
                for i, name in enumerate(AXES.get(self.geometry, ()))}

    def close(self) -> None:
        """Release the directory lock (the end of the run)."""
        self._lock.release()

    def restore(self, result: Result) -> None:
        """Take over a stored result up to its checkpoint (to resume it)."""
        step = int(result.checkpoint["step"])
        keep = np.asarray(result.series.get("step", []), dtype=float) <= step
        self.series = {k: list(np.asarray(v)[keep]) for k, v in result.series.items()}
        self.snapshots = []
        for i, (s, t) in enumerate(zip(result.snapshot_step, result.snapshot_t, strict=True)):
            if s <= step:
                if not (self.out_dir / segment_name(int(s))).exists():  # a format-1 result
                    self._guard(self._write_segment, int(s), float(t), result.snapshots[i])
                self.snapshots.append((int(s), float(t)))
        for path in (self.out_dir / "snapshots").glob("*.h5"):
            with contextlib.suppress(ValueError, OSError):
                if int(path.stem) > step:  # written after the checkpoint, before the kill
                    path.unlink()
        self.checkpoint = dict(result.checkpoint)

    def add_row(self, row: dict) -> None:
        """Append a row; a column new to a resumed older result starts with NaN rows."""
        rows = len(self.series.get("step", []))
        for k, v in row.items():
            self.series.setdefault(k, [math.nan] * rows).append(v)

    def add_snapshot(self, step: int, t: float, state: np.ndarray) -> None:
        """Write the snapshot file now (atomically); the index lists it at the next flush."""
        self._guard(self._write_segment, step, t, state)
        if self.snapshots and self.snapshots[-1][0] == step:
            self.snapshots.pop()
        self.snapshots.append((int(step), float(t)))

    def set_checkpoint(self, state: np.ndarray, **attrs) -> None:
        self.checkpoint = {"state": np.array(state, dtype=np.float64), **attrs}

    def flush(self, force: bool = False) -> None:
        """Rewrite the index and the XDMF sidecar (at most every ``min_interval`` s
        unless forced)."""
        now = time.monotonic()
        if not force and now - self._last_flush < self.min_interval:
            return
        self._guard(self._write_index)
        self._last_flush = now

    def write_summary(self, summary: dict) -> None:
        path = self.out_dir / "summary.json"
        try:
            write_json(path, summary)
        except OSError as err:
            raise ResultError(f"{path}: cannot write ({err})") from None

    def _guard(self, write, *args) -> None:
        try:
            write(*args)
        except (OSError, RuntimeError) as err:  # h5py: RuntimeError when a flush fails
            raise ResultError(f"{self.out_dir}: cannot write ({err})") from None

    def _remove_old_result(self) -> None:
        for name in RESULT_FILES:
            with contextlib.suppress(FileNotFoundError):
                (self.out_dir / name).unlink()
        for path in self.out_dir.glob("snapshots/*.h5"):
            path.unlink()

    def _write_grid(self) -> None:
        with atomic_path(self.out_dir / "grid.h5") as tmp, h5py.File(tmp, "w", libver=LIBVER) as f:
            set_attributes(f, {"format": FORMAT})
            write_coordinates(f, self.coordinates)
            f.create_dataset("points", data=xdmf.points(self.coordinates), **CHECKSUM)

    def _write_segment(self, step: int, t: float, state: np.ndarray) -> None:
        path = self.out_dir / segment_name(step)
        path.parent.mkdir(exist_ok=True)
        with atomic_path(path) as tmp, h5py.File(tmp, "w", libver=LIBVER) as f:
            set_attributes(f, {"format": FORMAT, "step": int(step), "t": float(t)})
            scales = write_coordinates(f, self.coordinates)
            for name, values in zip(self.fields, state, strict=True):
                d = f.create_dataset(name, data=np.asarray(values, dtype=np.float32),
                                     chunks=values.shape, **SNAPSHOT_FILTERS)
                describe(d, *FIELDS[name], scales)

    def _write_index(self) -> None:
        with atomic_path(self.path) as tmp, h5py.File(tmp, "w", libver=LIBVER) as f:
            set_attributes(f, {"format": FORMAT, "energy_convention": ENERGY_CONVENTION,
                               **{f"unit_{k}": v for k, v in UNITS.items()}, **self.attrs})
            g = f.create_group("grid")
            set_attributes(g, {k: v for k, v in self.grid.items()
                               if not k.startswith("axis_")})
            scales = write_coordinates(f, self.coordinates)
            self._write_snapshot_index(f, scales)
            self._write_series(f.create_group("series"))
            if self.checkpoint is not None:
                c = f.create_group("checkpoint")
                state = c.create_dataset("state", data=self.checkpoint["state"], **CHECKSUM)
                describe(state, "1", f"the state ({', '.join(self.fields)}) to resume from, "
                         "float64")
                set_attributes(c, {k: v for k, v in self.checkpoint.items() if k != "state"})
        if not self.grid.get("cells"):
            return
        with atomic_path(self.out_dir / "result.xmf") as tmp:
            tmp.write_text(xdmf.sidecar(self.geometry, self.fields, self.snapshots,
                                        tuple(self.grid["cells"])))

    def _write_snapshot_index(self, f: h5py.File, scales: list) -> None:
        steps = np.array([s for s, _ in self.snapshots], dtype=np.int64)
        t = f.create_dataset("t", data=np.array([t for _, t in self.snapshots], dtype=float))
        t.make_scale("t")
        describe(t, *COORDINATES["t"])
        describe(f.create_dataset("step", data=steps), *COORDINATES["step"], [t])
        if not len(steps):
            return
        for name in self.fields:
            d = _virtual_stack(f, name, [segment_name(int(s)) for s in steps],
                               tuple(self.grid["cells"]))
            describe(d, *FIELDS[name], [t, *scales])

    def _write_series(self, g: h5py.Group) -> None:
        if "step" not in self.series:
            return
        step = g.create_dataset("step", data=np.asarray(self.series["step"], dtype=float))
        step.make_scale("step")
        describe(step, *series_info("step"))
        for k, v in self.series.items():
            if k != "step":
                d = g.create_dataset(k, data=np.asarray(v, dtype=float))
                describe(d, *series_info(k), [step])


def _virtual_stack(f: h5py.File, name: str, files: list[str], cells: tuple) -> h5py.Dataset:
    """``name`` (len(files), *cells) float32, item i mapped to ``files[i]:/name``
    (through h5py's low-level calls: its VirtualLayout costs 0.15 ms a source)."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_fill_value(np.array(np.nan, dtype=np.float32))
    space = h5py.h5s.create_simple((len(files), *cells))
    source = h5py.h5s.create_simple(cells)
    origin, block = (0,) * len(cells), (1, *cells)
    for i, file in enumerate(files):
        space.select_hyperslab((i, *origin), block)
        dcpl.set_virtual(space, file.encode(), name.encode(), source)
    space.select_all()
    return h5py.Dataset(h5py.h5d.create(f.id, name.encode(), h5py.h5t.NATIVE_FLOAT, space,
                                        dcpl=dcpl))


def write_coordinates(f: h5py.Group, coordinates: dict[str, np.ndarray]) -> list:
    """The grid's axes as HDF5 dimension scales with their names and units."""
    scales = []
    for name, values in coordinates.items():
        d = f.create_dataset(name, data=np.asarray(values, dtype=float))
        d.make_scale(name)
        describe(d, *COORDINATES[name])
        scales.append(d)
    return scales


def describe(d: h5py.Dataset, units: str, long_name: str, scales: Sequence = ()) -> None:
    """Attach ``units``, ``long_name`` and the dimension scales of ``d``'s axes."""
    set_attributes(d, {"units": units, "long_name": long_name})
    for axis, scale in enumerate(scales):
        d.dims[axis].attach_scale(scale)


def _remove_stale_temporaries(directory: Path) -> None:
    """Delete the half-written temporaries (``.NAME.tmp-PID``, io/atomic.py) that a
    killed writer left behind; those of live processes are kept."""
    for tmp in directory.glob(".*.tmp-*"):
        try:
            pid = int(tmp.name.rsplit("-", 1)[1])
            if pid != os.getpid():
                os.kill(pid, 0)
            continue  # ours, or a live process's
        except ProcessLookupError:
            pass
        except (ValueError, PermissionError, OSError):
            continue
        with contextlib.suppress(OSError):
            tmp.unlink()


class Snapshots(Sequence):
    """The stored states, read from their files one at a time when indexed: item ``i``
    is an array (n_fields, *cells) of float32; ``np.asarray`` reads them all."""

    def __init__(self, directory: Path, steps: np.ndarray, fields: list[str]):
        self.directory, self.steps, self.fields = directory, steps, fields

    def __len__(self) -> int:
        return len(self.steps)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return np.stack([self[j] for j in range(len(self))[i]])
        path = self.directory / segment_name(int(self.steps[i]))
        try:
            with h5py.File(path, "r") as f:
                return np.stack([f[name][()] for name in self.fields])
        except (OSError, KeyError, ValueError) as err:
            raise ResultError(f"{path}: unreadable or corrupt ({err})") from None

    def __array__(self, dtype=None, copy=None):
        return self[:].astype(dtype) if dtype is not None else self[:]


@dataclass
class Result:
    """A stored run, read back (snapshots read lazily). It is what every reader of a
    run starts from: :meth:`scene` (the stored scene), :meth:`grid_backend` (the grid
    the states live on), :attr:`coordinates` (its axes), :meth:`state` (a snapshot or
    the final state); plots, movies, check, --resume and the regression harness take
    them from here instead of rebuilding them from the stored attributes."""

    path: Path
    attrs: dict
    grid: dict
    series: dict[str, np.ndarray]
    snapshot_t: np.ndarray
    snapshot_step: np.ndarray
    snapshots: Snapshots | np.ndarray | None
    checkpoint: dict | None
    summary: dict

    @property
    def final_state(self) -> np.ndarray:
        if self.checkpoint is not None:
            return self.checkpoint["state"]
        if self.snapshots is not None and len(self.snapshots):
            return np.asarray(self.snapshots[-1], dtype=float)
        raise ResultError(f"{self.path}: holds no state")

    def state(self, snapshot: int | None = None) -> np.ndarray:
        """Snapshot ``snapshot`` (negative from the end), or the final state if None."""
        if snapshot is None:
            return self.final_state
        n = 0 if self.snapshots is None else len(self.snapshots)
        if not -n <= snapshot < n:
            raise ResultError(f"{self.path}: no snapshot {snapshot} (it holds {n})")
        return np.asarray(self.snapshots[snapshot])

    @property
    def coordinates(self) -> dict[str, np.ndarray]:
        """The stored grid's axes by name (r, z or x, y, z), as the states' cells lie."""
        names = AXES.get(self.attrs.get("geometry", self.grid.get("geometry")), ())
        return {name: np.asarray(self.grid[f"axis_{i}"]) for i, name in enumerate(names)}

    def grid_backend(self):
        """The grid the states live on (grids/: cylindrical or Cartesian backend)."""
        from ..grids import make_grid

        g = self.grid
        try:
            return make_grid(self.attrs.get("geometry", g.get("geometry")),
                             tuple(int(n) for n in g["cells"]),
                             tuple(float(b) for b in g["box"]))
        except (KeyError, TypeError, ValueError) as err:
            raise ResultError(f"{self.path}: the grid description is corrupt ({err})") from None

    def scene(self):
        """The stored scene (config.Scene), parsed from its TOML text."""
        from ..config import scene_from_text

        text = self.attrs.get("scene_toml")
        if not isinstance(text, str):
            raise ResultError(f"{self.path}: corrupt (the scene text is missing)")
        scene = scene_from_text(text, str(self.path))
        given = scene.grid.cells  # None: derived from eps (scene.grid_layout), not stored
        if self.grid and given is not None and list(given) != list(self.grid.get("cells", [])):
            raise ResultError(f"{self.path}: corrupt (the scene text is for grid.cells "
                              f"{list(scene.grid.cells)}, the stored grid has "
                              f"{self.grid.get('cells')})")
        return scene


def load_result(directory: str | Path) -> Result:
    """Read a result directory, validated against its layout (raises
    :class:`ResultError` naming the file and the part that is missing or corrupt)."""
    directory = Path(directory)
    path = directory / "result.h5"
    if not directory.is_dir():
        raise ResultError(f"{directory}: no such result directory")
    if not path.exists():
        raise ResultError(f"{path}: missing (did the run start?)")
    for p in (path, directory / "summary.json"):
        if p.exists() and not is_regular_file(p):
            raise ResultError(f"{p}: not a regular file (a FIFO, device or directory)")
    try:
        with h5py.File(path, "r") as f:
            fmt = py_value(f.attrs.get("format"))
            if fmt == FORMAT:
                parts = _read_index(f, path)
            elif fmt in (*LEGACY_FORMATS, SHARP_FORMAT) or fmt is None:  # 1, or sharp
                parts = read_legacy(f)
            else:
                raise ResultError(f"{path}: format {fmt!r} is not one this version reads "
                                  f"({FORMAT}, {', '.join(LEGACY_FORMATS)}); update "
                                  "phasefield-vesicle to read it")
    except (OSError, KeyError, IndexError, ValueError, RuntimeError, TypeError,
            AttributeError) as err:
        raise ResultError(f"{path}: unreadable or corrupt ({err})") from None
    result = Result(path, summary=_read_summary(directory), **parts)
    check_layout(result)
    return result


def _read_index(f: h5py.File, path: Path) -> dict:
    def corrupt(part: str):
        raise ResultError(f"{path}: corrupt ({part})")

    attrs = _attributes(f)
    for key in ("model", "geometry", "fields"):
        if key not in attrs:
            corrupt(f"root attribute {key!r} missing")
    fields = attrs["fields"]
    if not isinstance(fields, list) or not set(fields) <= set(FIELDS):
        corrupt(f"root attribute 'fields' = {fields!r}")
    if "grid" not in f or attrs["geometry"] not in AXES:
        corrupt("group 'grid' missing" if "grid" not in f else f"geometry {attrs['geometry']!r}")
    grid = {k: py_value(v) for k, v in f["grid"].attrs.items()}
    cells = grid.get("cells")
    names = AXES[attrs["geometry"]]
    if not (isinstance(cells, list) and len(cells) == len(names)
            and all(isinstance(n, int) and n > 0 for n in cells)):
        corrupt(f"grid attribute 'cells' = {cells!r}, expected {len(names)} positive integers")
    for i, name in enumerate(names):
        if name not in f or f[name].shape != (cells[i],):
            corrupt(f"coordinate {name!r} missing or not of grid.cells {cells}")
        grid[name] = grid[f"axis_{i}"] = f[name][()]
    if "series" not in f or ("step" in f["series"] and "t" not in f["series"]):
        corrupt("group 'series' missing or without t")
    series = {k: f["series"][k][()] for k in f["series"]}
    if len({len(v) for v in series.values()}) > 1:
        corrupt("series columns of different lengths")
    for key in ("t", "step"):
        if key not in f:
            corrupt(f"snapshot {key!r} missing")
    t, steps = f["t"][()], f["step"][()]
    if t.shape != steps.shape:
        corrupt(f"snapshot t {t.shape} and step {steps.shape} disagree")
    missing = [int(s) for s in steps if not (path.parent / segment_name(int(s))).exists()]
    if missing:
        corrupt(f"the snapshot file {segment_name(missing[0])} is missing")
    checkpoint = None
    if "checkpoint" in f:
        c = f["checkpoint"]
        if "state" not in c or not np.issubdtype(c["state"].dtype, np.floating):
            corrupt("checkpoint/state missing or not floating point")
        for key in ("t", "step"):
            if key not in c.attrs or not np.isscalar(py_value(c.attrs[key])):
                corrupt(f"checkpoint attribute {key!r} missing")
        checkpoint = {"state": c["state"][()], **{k: py_value(v) for k, v in c.attrs.items()}}
    return {"attrs": attrs, "grid": grid, "series": series, "snapshot_t": t,
            "snapshot_step": steps, "snapshots": Snapshots(path.parent, steps, fields),
            "checkpoint": checkpoint}


def _read_summary(directory: Path) -> dict:
    spath = directory / "summary.json"
    if not spath.exists():
        return {}
    try:
        summary = json.loads(spath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ResultError(f"{spath}: unreadable or corrupt ({err})") from None
    if not isinstance(summary, dict):
        raise ResultError(f"{spath}: corrupt (expected a JSON object, got "
                          f"{type(summary).__name__})")
    if "stop_reason" in summary and not isinstance(summary["stop_reason"], str):
        raise ResultError(f"{spath}: corrupt (stop_reason = "
                          f"{json.dumps(summary['stop_reason'])}, expected a text)")
    return summary


#: More attributes than any writer sets: a count beyond it is a damaged file (whose
#: iteration HDF5 may take minutes over).
MAX_ATTRIBUTES = 256


def _attributes(obj) -> dict:
    """The attributes of an HDF5 object as Python values, at most MAX_ATTRIBUTES."""
    names = []
    for name in obj.attrs:
        names.append(name)
        size = math.prod(obj.attrs.get_id(name).shape or ())
        if len(names) > MAX_ATTRIBUTES or size > 10**6:
            raise ValueError(f"more than {MAX_ATTRIBUTES} attributes, or one of {size} "
                             f"values, on {obj.name}")
    return {k: py_value(obj.attrs[k]) for k in names}


def check_layout(result: Result) -> None:
    """Raise :class:`ResultError` unless a phase-field result has what every reader
    takes for granted: its grid's cells and axes, snapshot times and steps of one
    length, and a summary whose stop reason is text."""
    where = f"{result.path}: corrupt"
    reason = result.summary.get("stop_reason", "")
    if not isinstance(reason, str):
        raise ResultError(f"{result.path.parent / 'summary.json'}: corrupt (stop_reason "
                          f"{_short(reason)} is not text)")
    if "fields" not in result.attrs:  # not a phase-field result (e.g. the sharp model)
        return
    cells = result.grid.get("cells")
    if not (isinstance(cells, list) and len(cells) in (2, 3)
            and all(isinstance(c, int) and c > 0 for c in cells)):
        raise ResultError(f"{where} (grid cells {_short(cells)})")
    for i, n in enumerate(cells):
        axis = np.asarray(result.grid.get(f"axis_{i}", ()))
        if axis.shape != (n,) or not _finite_numbers(axis):
            raise ResultError(f"{where} (grid axis_{i} missing or not {n} finite numbers)")
    for k in ("spacing", "box"):
        if k in result.grid and not (_finite_numbers(result.grid[k])
                                     and np.shape(result.grid[k]) == (len(cells),)):
            raise ResultError(f"{where} (grid {k} {_short(result.grid[k])})")
    if result.attrs.get("geometry") not in ("axisymmetric", "3d") or not (
            isinstance(result.attrs["fields"], list)
            and all(isinstance(f, str) for f in result.attrs["fields"])):
        raise ResultError(f"{where} (geometry {_short(result.attrs.get('geometry'))}, "
                          f"fields {_short(result.attrs['fields'])})")
    lengths = {np.shape(v) for v in result.series.values()}
    if len(lengths) > 1 or any(len(n) != 1 for n in lengths) or not all(
            np.issubdtype(np.asarray(v).dtype, np.number) for v in result.series.values()):
        raise ResultError(f"{where} (series of different lengths, not 1-D or not numbers)")
    lazy = isinstance(result.snapshots, Snapshots)  # format 2: each file read when used
    if result.snapshots is not None and not lazy and not np.issubdtype(
            result.snapshots.dtype, np.floating):
        raise ResultError(f"{where} (snapshot states are not numbers)")
    if not isinstance(result.attrs.get("scene_toml"), str):
        raise ResultError(f"{where} (the scene text is missing)")
    shape = (len(result.snapshot_t), len(result.attrs["fields"]), *cells)
    states = () if result.snapshots is None else (
        (len(result.snapshots), *shape[1:]) if lazy else result.snapshots.shape)
    if len(result.snapshot_step) != shape[0] or ((states or shape[0]) and states != shape) \
            or not (_finite_numbers(result.snapshot_t) and _finite_numbers(result.snapshot_step)):
        raise ResultError(f"{where} (snapshot times, steps and states differ in number or "
                          f"shape; states {states}, expected {shape})")
    if result.checkpoint is not None:
        _check_state(f"{result.path}: checkpoint is corrupt", result.checkpoint.get("state"),
                     shape[1:])


#: The series columns a resumed run continues (and reads its last row of).
SERIES_KEYS = ("step", "t", "dt", "energy", "area", "volume", "tension", "pressure",
               "rate", "residual", "neck", "rejected")
#: What ``run --resume`` reads from the checkpoint besides its state.
RESUME_KEYS = ("t", "step", "dt", "dt_next", "multipliers", "rejected", "stage_multipliers")


def check_resumable(result: Result) -> None:
    """Raise :class:`ResultError` unless ``result`` holds a complete, consistent
    checkpoint to resume from (the scene text, every loop quantity, a finite state of
    the grid's shape), so that a damaged file stops ``--resume`` before it runs."""
    where = f"{result.path}: checkpoint"
    if not isinstance(result.attrs.get("scene_toml"), str):
        raise ResultError(f"{result.path}: corrupt (the scene text is missing)")
    c = result.checkpoint
    if c is None:
        raise ResultError(f"{result.path}: holds no checkpoint to resume from")
    missing = [k for k in RESUME_KEYS if k not in c]
    if missing:
        raise ResultError(f"{where} is incomplete (missing {', '.join(missing)})")
    _check_loop_numbers(where, c)
    _check_against_series(where, c, result.series, _holds_volume(result))
    cells = tuple(result.grid.get("cells", ()))
    fields = result.attrs.get("fields")
    state = np.asarray(c["state"])
    _check_state(f"{where} is corrupt", state,
                 ((len(fields),) if isinstance(fields, list) else state.shape[:1]) + cells)


def _check_state(where: str, state, shape: tuple) -> None:
    """A stored state: floats of ``shape``, finite, with a membrane (phi changes sign)."""
    state = np.asarray(state)
    if state.shape != shape or not np.issubdtype(state.dtype, np.floating):
        raise ResultError(f"{where} (state of shape {state.shape}, expected {shape})")
    if not np.all(np.isfinite(state)):
        raise ResultError(f"{where} (the state is not finite)")
    if not state[0].min() < 0 < state[0].max():
        raise ResultError(f"{where} (phi does not change sign: no membrane)")


#: Checkpoint numbers: (key, integer?, lowest allowed, lowest excluded?); the optional
#: ones (older checkpoints may lack them) are checked only when present.
_LOOP_NUMBERS = (("step", True, 0, False), ("rejected", True, 0, False),
                 ("t", False, 0.0, False), ("dt", False, 0.0, False),
                 ("dt_next", False, 0.0, True))
_OPTIONAL_NUMBERS = (("steady", True, 0, False), ("drift", False, 0.0, False),
                     ("elapsed", False, 0.0, False))


def _check_loop_numbers(where: str, c: dict) -> None:
    """Types and ranges of the checkpoint's loop quantities, its multipliers (finite
    numbers) and events (a JSON list of objects with an "event" name)."""
    for k, integer, low, low_open in _LOOP_NUMBERS + _OPTIONAL_NUMBERS:
        if k not in c:
            continue
        v = c[k]
        kind = int if integer else int | float
        if isinstance(v, bool) or not isinstance(v, kind) or not np.isfinite(v):
            raise ResultError(f"{where} is corrupt ({k} = {v!r}; expected a finite "
                              f"{'integer' if integer else 'number'})")
        if v < low or (low_open and v == low):
            bound = f"> {low}" if low_open else f">= {low}"
            raise ResultError(f"{where} is corrupt ({k} = {v!r}; allowed {bound})")
    for k in ("multipliers", "stage_multipliers", "multiplier_rates"):
        if k in c and not _finite_numbers(c[k]):
            raise ResultError(f"{where} is corrupt ({k} = {_short(c[k])}; expected finite "
                              "numbers)")
    try:
        events = json.loads(c.get("events", "[]"))
    except (TypeError, ValueError, RecursionError):
        events = None
    if not isinstance(events, list) or not all(
            isinstance(e, dict) and isinstance(e.get("event"), str) for e in events):
        raise ResultError(f"{where} is corrupt (events = {_short(c.get('events'))}; "
                          'expected a JSON list of {"event": NAME, ...} objects)')


def _holds_volume(result: Result) -> bool:
    """Whether the stored scene holds the volume by a constraint (not at a fixed
    pressure, load.pressure)."""
    load = result.scene().load
    return load is None or load.pressure is None


def _check_against_series(where: str, c: dict, series: dict, volume: bool = True) -> None:
    """The checkpoint is a row of the stored series: its step is there, with its t, and
    it has one multiplier per constraint, by name: area (the tension), volume (-pressure;
    not at a fixed pressure) and one per multiplier_ column."""
    missing = [k for k in SERIES_KEYS if k not in series]
    if missing:
        raise ResultError(f"{where}: the series lacks {', '.join(missing)}")
    steps, times = series.get("step"), series.get("t")
    if len(steps) != len(times) or not (_finite_numbers(steps) and _finite_numbers(times)):
        raise ResultError(f"{where}: the series of steps and times is torn or not finite")
    rows = np.flatnonzero(np.asarray(steps) == c["step"])
    if not len(rows):
        last = int(np.max(steps)) if len(steps) else "none"
        raise ResultError(f"{where} is corrupt (step = {c['step']}, but the series ends "
                          f"at step {last})")
    t = float(np.asarray(times)[rows[-1]])
    if not np.isclose(t, c["t"], rtol=1e-12, atol=0.0):
        raise ResultError(f"{where} is corrupt (t = {c['t']!r}, but the series has t = "
                          f"{t!r} at step {c['step']})")
    names = ["area", *(["volume"] if volume else []),
             *(k[len("multiplier_"):] for k in series if k.startswith("multiplier_"))]
    if np.size(c["multipliers"]) != len(names):
        raise ResultError(f"{where} is corrupt ({np.size(c['multipliers'])} multipliers, "
                          f"expected {len(names)}, one per constraint: {', '.join(names)})")


def _finite_numbers(value) -> bool:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return bool(np.all(np.isfinite(a)))


def _short(value, n: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= n else text[: n - 4] + "...'"

