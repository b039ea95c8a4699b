"""Sweep files: axes over scene keys, their points and the tasks that compute them.

A sweep file is a scene file with a ``[sweep]`` section (docs/sweeps.md)::

    [sweep]
    base = "../sharp_two-phase.toml"   # the scene the points start from (optional)
    combine = "product"                # or "zip"
    line = "phases.line_tension"       # sharp model: the axis a task follows

    [[sweep.axis]]
    key = "membrane.reduced_volume"
    start = 0.6
    stop = 0.98
    num = 20

    [sharp]                            # any scene section: overrides the base
    continuation = "none"

Every point's scene is validated before anything runs, so a bad value stops the sweep
with one line naming the file, the axis and the point. Config files are data: nothing in
them is evaluated.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import (
    REQUIRED,
    SECTIONS,
    Scene,
    _build_section,
    builtin_config,
    dumps,
    scene_from_dict,
)
from ..config import key as setting
from ..errors import ConfigError


@dataclass(frozen=True)
class SweepSection:
    """``[sweep]``: which scene keys vary, how they combine, how tasks are cut."""

    axis: Sequence[Any] = setting(REQUIRED, doc="the axes, one `[[sweep.axis]]` table each "
                                  "(in order: the first axis varies slowest)")
    name: str | None = setting(None, doc="name of the sweep (default: the file name); the "
                           "default output directory is runs/<name>")
    base: str | None = setting(None, doc="scene file the points start from, relative to the sweep "
                           "file, or the name of a shipped scene; the sweep file's own "
                           "sections override it")
    combine: str = setting("product", doc="'product': every combination of the axes' values; "
                       "'zip': the i-th values of all axes together (equal lengths)",
                       choices=("product", "zip"))
    line: str | None = setting(None, doc="sharp model, product: the axis a task follows by "
                           "continuation, each point from the previous solution (default: "
                           "the last axis); phase field: every point is its own task")
    on_failure: str = setting("end-line", doc="sharp lines: 'end-line': a failure after a "
                          "converged point ends the line (its remaining points are recorded "
                          "as skipped); 'continue': every point is tried",
                          choices=("end-line", "continue"))
    halvings: int = setting(1, doc="sharp lines: a failed step is retried in halved steps "
                            "this many times before the point counts as failed", low=0,
                            high=8)


@dataclass(frozen=True)
class AxisSection:
    """``[[sweep.axis]]``: one scene key and its values (a list, or a range)."""

    key: str = setting(REQUIRED, doc="the scene key, 'section.name' (e.g. 'phases.line_tension')")
    values: Sequence[Any] | None = setting(None, doc="the values, in the order a line follows them")
    start: float | None = setting(None, doc="range: first value", low=-1e12, high=1e12)
    stop: float | None = setting(None, doc="range: last value (included when the step lands on it)",
                             low=-1e12, high=1e12)
    num: int | None = setting(None, doc="range: number of evenly spaced values, start and stop "
                          "included", low=1, high=100000)
    step: float | None = setting(None, doc="range: spacing instead of num (towards stop)",
                             low=0.0, high=1e12, low_open=True)


@dataclass(frozen=True)
class Axis:
    """A scene key and the values it takes."""

    key: str
    values: tuple[Any, ...]

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)


@dataclass(frozen=True)
class Point:
    """One point of the sweep: its index (product order), axis values and scene."""

    index: int
    values: tuple[Any, ...]
    scene: Scene

    @property
    def id(self) -> str:
        return f"p{self.index:04d}"


@dataclass(frozen=True)
class Task:
    """A unit of work: one phase-field point, or a sharp line (points in the order followed)."""

    id: str
    points: tuple[Point, ...]
    line_key: str | None
    on_failure: str
    halvings: int


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its axes, points and how they are cut into tasks."""

    name: str
    source: str
    model: str
    combine: str
    axes: tuple[Axis, ...]
    points: tuple[Point, ...]
    line: str | None
    on_failure: str
    halvings: int
    text: str

    @property
    def shape(self) -> tuple[int, ...]:
        """Lengths of the axes (product), or (number of points,) (zip)."""
        if self.combine == "zip":
            return (len(self.points),)
        return tuple(len(a.values) for a in self.axes)

    def tasks(self) -> list[Task]:
        """Sharp product sweeps: one task per line along ``line``; otherwise one per point."""
        if self.line is None:
            return [Task(p.id, (p,), None, self.on_failure, 0) for p in self.points]
        k = [a.key for a in self.axes].index(self.line)
        lines: dict[tuple, list[Point]] = {}
        for p in self.points:  # the line of a point: its grid index without axis k
            where = np.unravel_index(p.index, self.shape)
            lines.setdefault(where[:k] + where[k + 1:], []).append(p)
        return [Task(f"line{i:03d}", tuple(pts), self.line, self.on_failure, self.halvings)
                for i, pts in enumerate(lines.values())]


def _clean(x: float) -> float:
    """A range value without the last-digit noise of floating-point steps."""
    return float(f"{x:.12g}")


def axis_values(source: str, where: str, ax: AxisSection) -> tuple[Any, ...]:
    """The values of an axis table: its list, or its range (start, stop and num or step)."""
    ranged = [ax.start, ax.stop, ax.num, ax.step]
    if ax.values is not None:
        if any(x is not None for x in ranged):
            raise ConfigError(source, where, "give values or a range (start, stop, num or "
                              "step), not both")
        if not isinstance(ax.values, list) or not ax.values:
            raise ConfigError(source, f"{where}.values", "expected a list of one or more "
                              f"values, got {ax.values!r}")
        return tuple(ax.values)
    if ax.start is None or ax.stop is None or (ax.num is None) == (ax.step is None):
        raise ConfigError(source, where, "a range needs start, stop and one of num, step "
                          "(or give values = [...])")
    if ax.num is not None:
        vals = np.linspace(ax.start, ax.stop, ax.num)
    else:
        n = math.floor(abs(ax.stop - ax.start) / ax.step * (1 + 1e-12)) + 1
        vals = ax.start + math.copysign(ax.step, ax.stop - ax.start) * np.arange(n)
    out = tuple(_clean(v) for v in vals)
    if all(float(v).is_integer() for v in out) and all(
        isinstance(x, int) for x in (ax.start, ax.stop, ax.step) if x is not None
    ):
        out = tuple(int(v) for v in out)
    return out


def _check_key(source: str, where: str, name: str) -> None:
    section, _, field = name.partition(".")
    if section not in SECTIONS or section == "sweep":
        raise ConfigError(source, where, f"'{name}' is not a scene key; sections: "
                          f"{', '.join(SECTIONS)}")
    fields = [f.name for f in dataclasses.fields(SECTIONS[section])]
    if field not in fields:
        raise ConfigError(source, where, f"unknown key '{name}'; allowed in [{section}]: "
                          f"{', '.join(fields)}")


def _read_toml(path: Path, source: str) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except OSError as err:
        raise ConfigError(source, None, f"cannot read the file ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(source, None, "not a text file") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(source, None, f"malformed TOML: {err}") from None


def _base(path: Path, name: str | None) -> dict:
    if name is None:
        return {}
    candidate = (path.parent / name).resolve()
    if not candidate.exists() and "/" not in name:
        try:
            candidate = builtin_config(name.removesuffix(".toml"))
        except ConfigError:
            pass
    if not candidate.exists():
        raise ConfigError(str(path), "sweep.base", f"no scene file '{name}' beside the sweep "
                          "file and no shipped scene of that name")
    return _read_toml(candidate, str(candidate))


def _overlay(base: dict, over: dict) -> dict:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for section, table in over.items():
        if isinstance(table, dict) and isinstance(out.get(section), dict):
            out[section].update(table)
        else:
            out[section] = table
    return out


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; every point's scene is built (raises ConfigError)."""
    path = Path(path)
    source = str(path)
    text = path.read_text() if path.exists() else ""
    data = _read_toml(path, source)
    if "sweep" not in data:
        raise ConfigError(source, "[sweep]", "a sweep file needs a [sweep] section with "
                          "[[sweep.axis]] tables (docs/sweeps.md)")
    sw = _build_section(source, "sweep", SweepSection, data.pop("sweep"))
    if not isinstance(sw.axis, list) or not sw.axis:
        raise ConfigError(source, "sweep.axis", "expected one or more [[sweep.axis]] tables")
    axes = []
    for i, table in enumerate(sw.axis):
        where = f"sweep.axis[{i}]"
        ax = _build_section(source, where, AxisSection, table)
        _check_key(source, f"{where}.key", ax.key)
        if ax.key in [a.key for a in axes]:
            raise ConfigError(source, f"{where}.key", f"'{ax.key}' is already an axis")
        axes.append(Axis(ax.key, axis_values(source, where, ax)))
    raw = _overlay(_base(path, sw.base), data)
    if "scene" not in raw:
        raise ConfigError(source, "[scene]", "no scene: give sweep.base or the scene's "
                          "sections in the sweep file")
    name = sw.name or path.stem
    combos = _combinations(source, sw.combine, axes)
    points = tuple(_point(source, raw, axes, i, values, name) for i, values in
                   enumerate(combos))
    models = {p.scene.scene.model for p in points}
    if len(models) > 1:
        raise ConfigError(source, "scene.model", "one sweep runs one model; its points mix "
                          + " and ".join(sorted(models)))
    model = models.pop()
    line = _line(source, sw, axes, model)
    return Sweep(name, source, model, sw.combine, tuple(axes), points, line, sw.on_failure,
                 sw.halvings, text)


def combinations(combine: str, values: Sequence[Sequence[Any]]) -> list[tuple]:
    """The points' axis values, in order: every combination (the first axis slowest), or
    the i-th values together ('zip')."""
    if combine == "product":
        return list(itertools.product(*values))
    return list(zip(*values, strict=True))


def _combinations(source: str, combine: str, axes: list[Axis]) -> list[tuple]:
    if combine == "zip" and len({len(a.values) for a in axes}) > 1:
        raise ConfigError(source, "sweep.combine", "'zip' needs axes of equal length; got "
                          + ", ".join(f"{a.key}: {len(a.values)}" for a in axes))
    return combinations(combine, [a.values for a in axes])


def _point(source: str, raw: dict, axes: list[Axis], index: int, values: tuple,
           name: str) -> Point:
    data = _overlay(raw, {})
    for ax, value in zip(axes, values, strict=True):
        section, _, field = ax.key.partition(".")
        data.setdefault(section, {})[field] = value
    data["scene"] = {**data["scene"], "name": f"{name}-p{index:04d}"}
    where = f"{source} (point {index}: " + ", ".join(
        f"{a.key} = {v!r}" for a, v in zip(axes, values, strict=True)) + ")"
    scene = scene_from_dict(data, where, dumps(data))
    if scene.scene.model == "sharp" and scene.sharp.continuation != "none":
        raise ConfigError(source, "sharp.continuation", "must be 'none' in a sweep: the "
                          "sweep's line is the continuation (set [sharp] continuation = "
                          "\"none\" in the sweep file)")
    return Point(index, tuple(values), scene)


def _line(source: str, sw: SweepSection, axes: list[Axis], model: str) -> str | None:
    if model != "sharp" or sw.combine == "zip":
        if sw.line is not None:
            raise ConfigError(source, "sweep.line", "applies to sharp sweeps with combine = "
                              "'product'; here every point is its own task")
        return None
    line = sw.line or axes[-1].key
    match = [a for a in axes if a.key == line]
    if not match:
        raise ConfigError(source, "sweep.line", f"'{line}' is not an axis; axes: "
                          + ", ".join(a.key for a in axes))
    if not match[0].numeric:
        raise ConfigError(source, "sweep.line", f"'{line}' has non-numeric values; a line "
                          "follows a numeric parameter")
    return line
