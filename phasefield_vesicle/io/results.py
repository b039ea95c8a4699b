"""The result directory of a phase-field run: ``result.h5`` and ``summary.json``.

``result.h5`` layout (format ``phasefield-vesicle/1``)::

    attrs     format, model, geometry, fields, scene_toml
    grid/     attrs geometry, cells, box, spacing; datasets axis_0, axis_1[, axis_2]
    series/   one dataset per column (step, t, dt, energy, area, volume, tension,
              pressure, rate, ...), one row per accepted step
    snapshots/ t (n,), step (n,), state (n, n_fields, *cells)
    checkpoint/ state (n_fields, *cells) float64; attrs t, step, dt, multipliers, rejected

The file is rewritten whole under a temporary name and renamed (io/atomic.py), so a
kill at any moment leaves the previous complete file.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..errors import ResultError
from .atomic import atomic_path, write_json
from .files import is_regular_file

FORMAT = "phasefield-vesicle/1"


@dataclass
class ResultWriter:
    """Collects a run's series and snapshots and writes them atomically."""

    out_dir: Path
    attrs: dict
    grid: dict
    series: dict[str, list] = field(default_factory=dict)
    snapshots: list[tuple[int, float, np.ndarray]] = field(default_factory=list)
    checkpoint: dict | None = None
    min_interval: float = 5.0  # seconds between whole-file rewrites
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
        _remove_stale_temporaries(self.out_dir)

    @property
    def path(self) -> Path:
        return self.out_dir / "result.h5"

    def restore(self, result: Result) -> None:
        """Take over a stored result up to its checkpoint (to resume it)."""
        step = int(result.checkpoint["step"])
        keep = np.asarray(result.series.get("step", []), dtype=float) <= step
        self.series = {k: list(np.asarray(v)[keep]) for k, v in result.series.items()}
        if result.snapshots is not None:
            self.snapshots = [
                (int(s), float(t), np.asarray(x))
                for s, t, x in zip(result.snapshot_step, result.snapshot_t, result.snapshots,
                                   strict=True)
                if s <= step
            ]
        self.checkpoint = dict(result.checkpoint)

    def add_row(self, row: dict) -> None:
        for k, v in row.items():
            self.series.setdefault(k, []).append(v)

    def add_snapshot(self, step: int, t: float, state: np.ndarray) -> None:
        self.snapshots.append((step, t, np.array(state, dtype=np.float32)))

    def set_checkpoint(self, state: np.ndarray, **attrs) -> None:
        self.checkpoint = {"state": np.array(state, dtype=np.float64), **attrs}

    def flush(self, force: bool = False) -> None:
        """Rewrite result.h5 (at most every ``min_interval`` s unless forced)."""
        now = time.monotonic()
        if not force and now - self._last_flush < self.min_interval:
            return
        try:
            with atomic_path(self.path) as tmp, h5py.File(tmp, "w") as f:
                self._write(f)
        except (OSError, RuntimeError) as err:  # h5py: RuntimeError when a flush fails
            raise ResultError(f"{self.path}: cannot write ({err})") from None
        self._last_flush = now

    def _write(self, f: h5py.File) -> None:
        f.attrs["format"] = FORMAT
        for k, v in self.attrs.items():
            f.attrs[k] = v
        g = f.create_group("grid")
        for k, v in self.grid.items():
            if k.startswith("axis_"):
                g.create_dataset(k, data=v)
            else:
                g.attrs[k] = v
        s = f.create_group("series")
        for k, v in self.series.items():
            s.create_dataset(k, data=np.asarray(v, dtype=float))
        if self.snapshots:
            sn = f.create_group("snapshots")
            sn.create_dataset("step", data=[x[0] for x in self.snapshots])
            sn.create_dataset("t", data=[x[1] for x in self.snapshots])
            sn.create_dataset(
                "state", data=np.stack([x[2] for x in self.snapshots]), compression="gzip",
                compression_opts=4, shuffle=True,
            )
        if self.checkpoint is not None:
            c = f.create_group("checkpoint")
            c.create_dataset("state", data=self.checkpoint["state"])
            for k, v in self.checkpoint.items():
                if k != "state":
                    c.attrs[k] = v

    def write_summary(self, summary: dict) -> None:
        path = self.out_dir / "summary.json"
        try:
            write_json(path, summary)
        except OSError as err:
            raise ResultError(f"{path}: cannot write ({err})") from None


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


@dataclass
class Result:
    """A stored run, read back."""

    path: Path
    attrs: dict
    grid: dict
    series: dict[str, np.ndarray]
    snapshot_t: np.ndarray
    snapshot_step: np.ndarray
    snapshots: h5py.Dataset | np.ndarray | None
    checkpoint: dict | None
    summary: dict

    @property
    def final_state(self) -> np.ndarray:
        if self.checkpoint is not None:
            return self.checkpoint["state"]
        if self.snapshots is not None and len(self.snapshots):
            return np.asarray(self.snapshots[-1], dtype=float)
        raise ResultError(f"{self.path}: holds no state")


def load_result(directory: str | Path) -> Result:
    """Read a result directory (raises :class:`ResultError` if missing or corrupt)."""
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
            attrs = _attributes(f)
            grid = {}
            if "grid" in f:
                grid = _attributes(f["grid"])
                grid.update({k: f["grid"][k][()] for k in f["grid"]})
            series = {k: f["series"][k][()] for k in f["series"]} if "series" in f else {}
            snaps = f.get("snapshots")
            snapshot_t = snaps["t"][()] if snaps is not None else np.zeros(0)
            snapshot_step = snaps["step"][()] if snaps is not None else np.zeros(0, int)
            states = snaps["state"][()] if snaps is not None else None
            checkpoint = None
            if "checkpoint" in f:
                c = f["checkpoint"]
                checkpoint = {"state": c["state"][()], **_attributes(c)}
            extra = {k: f[k] for k in f if k not in {"grid", "series", "snapshots", "checkpoint"}}
            for k, v in extra.items():  # other models' groups (e.g. the sharp meridian)
                if isinstance(v, h5py.Group):
                    attrs[f"group:{k}"] = {n: v[n][()] for n in v if isinstance(v[n], h5py.Dataset)}
    except (OSError, KeyError, ValueError, RuntimeError, TypeError, AttributeError) as err:
        raise ResultError(f"{path}: unreadable or corrupt ({err})") from None
    summary = {}
    spath = directory / "summary.json"
    if spath.exists():
        try:
            summary = json.loads(spath.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ResultError(f"{spath}: unreadable or corrupt ({err})") from None
        if not isinstance(summary, dict):
            raise ResultError(f"{spath}: corrupt (expected a JSON object, got "
                              f"{type(summary).__name__})")
    result = Result(path, attrs, grid, series, snapshot_t, snapshot_step, states, checkpoint,
                    summary)
    check_layout(result)
    return result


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
    return {k: _py(obj.attrs[k]) for k in names}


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
    if result.snapshots is not None and not np.issubdtype(result.snapshots.dtype, np.floating):
        raise ResultError(f"{where} (snapshot states are not numbers)")
    if not isinstance(result.attrs.get("scene_toml"), str):
        raise ResultError(f"{where} (the scene text is missing)")
    shape = (len(result.snapshot_t), len(result.attrs["fields"]), *cells)
    states = () if result.snapshots is None else result.snapshots.shape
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
    _check_against_series(where, c, result.series)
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


def _check_against_series(where: str, c: dict, series: dict) -> None:
    """The checkpoint is a row of the stored series: its step is there, with its t, and
    it has one multiplier per constraint (tension, pressure, one per multiplier_ column)."""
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
    count = 2 + sum(k.startswith("multiplier_") for k in series)
    if np.size(c["multipliers"]) != count:
        raise ResultError(f"{where} is corrupt ({np.size(c['multipliers'])} multipliers, "
                          f"expected {count}, one per constraint)")


def _finite_numbers(value) -> bool:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return bool(np.all(np.isfinite(a)))


def _short(value, n: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= n else text[: n - 4] + "...'"


def _py(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
