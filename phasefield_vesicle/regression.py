"""Regression snapshots: ``phasefield-vesicle snapshot CONFIG``.

A snapshot is a compact reference of a *brief* run of a scene: the scene file with
overrides that make it cheap and deterministic (a coarse grid, a fixed number of steps,
pinned explicitly so later changes of defaults do not move it), the summary figures
of that run (energy and its parts, area, volume, reduced volume, sharp energy,
tension, pressure, steps, stop reason, ...) and, for phase-field scenes, its final
fields phi (and u) downsampled to at most 4096 cells each. It is stored as
``NAME.json`` (readable: metadata and figures) plus ``NAME.npz`` (the fields), a few
tens of kB together, in ``tests/regression/snapshots/``.

``tests/regression/test_snapshots.py`` re-runs every stored snapshot and compares with
:func:`compare`, which returns readable differences (key, stored and new values,
relative difference, tolerance); the tolerances are :data:`TOLERANCES` and are
documented in ``tests/regression/README.md``.

Sharp-model scenes (``model = "sharp"``) have no grid and no fields: their snapshot
holds the summary figures of ``run(scene)`` (which dispatches to the sharp solver).
"""

from __future__ import annotations

import contextlib
import datetime
import json
import math
import os
import shlex
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import Scene, load_scene
from .errors import ConfigError, ResultError, UsageError
from .io.atomic import atomic_path, write_json
from .io.results import Result

FORMAT = "phasefield-vesicle-snapshot/1"
DEFAULT_DIR = Path("tests") / "regression" / "snapshots"

#: Brief-run settings: longest axis of the coarse grid, interface width in grid
#: spacings at least, accepted steps.
AXISYMMETRIC_CELLS = 96
CARTESIAN_CELLS = 32
WIDTH_IN_SPACINGS = 2.2
STEPS = 10
#: Fields are stored with at most this many cells each.
FIELD_VALUES = 4096

#: Figures never compared (they measure the machine, not the physics).
IGNORED = frozenset({"wall_seconds"})


@dataclass(frozen=True)
class Tolerance:
    """``|new - old| <= atol + rtol * |old|``; ``exact`` compares for equality."""

    rtol: float = 0.0
    atol: float = 0.0
    exact: bool = False

    def admits(self, old, new) -> bool:
        if self.exact or not _is_number(old) or not _is_number(new):
            return old == new
        if old is None or new is None:
            return old is new
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        return abs(new - old) <= self.atol + self.rtol * abs(old)

    def describe(self) -> str:
        if self.exact:
            return "exact"
        parts = [f"rtol {self.rtol:g}"] if self.rtol else []
        parts += [f"atol {self.atol:g}"] if self.atol else []
        return " + ".join(parts) or "exact"


#: Tolerances by figure name (first matching prefix wins; see tests/regression/README.md).
TOLERANCES: dict[str, Tolerance] = {
    # counts and labels: the same run takes the same steps and stops for the same reason
    "steps": Tolerance(exact=True),
    "stop_reason": Tolerance(exact=True),
    "converged": Tolerance(exact=True),
    "components": Tolerance(exact=True),
    "rejected_steps": Tolerance(exact=True),
    # quantities that are round-off by construction (their size, not their digits, matters)
    "rate": Tolerance(rtol=1e-3, atol=1e-12),
    "decrement": Tolerance(rtol=1e-3, atol=1e-12),
    "residual": Tolerance(atol=1e-6),
    "constraint_drift": Tolerance(atol=1e-9),
    "multipliers.centre": Tolerance(atol=1e-7),
    # everything else: physics figures
    "": Tolerance(rtol=1e-7, atol=1e-10),
}
#: The stored fields: max |new - old| over the cells.
FIELD_TOLERANCE = Tolerance(atol=1e-6)
#: Sharp-model figures (solve_bvp to its tolerance; deterministic on one machine).
SHARP_TOLERANCE = Tolerance(rtol=1e-6, atol=1e-9)


def tolerance_for(name: str, model: str = "phase-field") -> Tolerance:
    for prefix, tol in TOLERANCES.items():
        if prefix and (name == prefix or name.startswith(prefix)):
            return tol
    if model == "sharp":
        return SHARP_TOLERANCE
    return TOLERANCES[""]


def _is_number(v) -> bool:
    return v is None or (isinstance(v, int | float) and not isinstance(v, bool))


# --------------------------------------------------------------------------- brief runs


def brief_overrides(scene: Scene, steps: int = STEPS) -> list[str]:
    """``--set`` overrides that make ``scene`` a short, cheap, deterministic run.

    Phase field: the grid coarsened to at most 96 (axisymmetric) or 32 (3D) cells along
    its longest axis (less where the shape would not fit the box), the interface widths
    raised to 2.2 spacings where needed, the box pinned explicitly, ``steps`` accepted
    steps at most, no progress line. Sharp: none.
    """
    if scene.scene.model == "sharp":
        return []
    from .scene import grid_layout
    from .shapes import initial_meridian

    g, m = scene.grid, scene.membrane
    target = AXISYMMETRIC_CELLS if scene.scene.geometry == "axisymmetric" else CARTESIAN_CELLS
    meridian, _ = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)
    full_cells, own_box = grid_layout(scene, meridian)
    tail = [f"dynamics.max_steps={min(int(steps), scene.dynamics.max_steps)}",
            "output.progress=false"]
    last = None
    for factor in (1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0, math.inf):
        scale = min(1.0, factor * target / max(full_cells))
        cells = tuple(max(8, round(n * scale)) for n in full_cells)
        if cells == last:
            continue
        last = cells
        # the scene's own box first (the shape fits it as it does at full resolution),
        # then, without an explicit box, the default box of the wider interface
        boxes = [own_box] if g.box is not None else [own_box, None]
        for box in boxes:
            box, eps = _coarse_box(scene, meridian, cells, box)
            if box is None:
                continue
            h = max(b / n for b, n in zip(box, cells, strict=True))
            out = [f"grid.cells={_toml(list(cells))}",
                   f"grid.box={_toml([_round(b) for b in box])}",
                   f"grid.interface_width={_toml(_round(eps))}", *tail]
            if scene.phases is not None and scene.phases.interface_width < WIDTH_IN_SPACINGS * h:
                out.append(f"phases.interface_width="
                           f"{_toml(_round(WIDTH_IN_SPACINGS * h * 1.0001))}")
            if _builds(scene, out):
                return out
        if scale == 1.0:
            break
    raise ConfigError(scene.source, "grid.cells", "no coarse grid for a regression snapshot "
                      "holds the initial shape; give one with --set grid.cells=... "
                      "grid.box=...")


def _coarse_box(scene: Scene, meridian, cells, box):
    """(box, eps) with eps >= 2.2 h on ``cells``: ``box`` as given, or (``None``) the
    default box, which grows with eps (a fixed point); (None, None) if there is none."""
    from .scene import default_box

    eps = scene.grid.interface_width
    if box is not None:
        h = max(x / n for x, n in zip(box, cells, strict=True))
        return tuple(box), max(eps, WIDTH_IN_SPACINGS * h * 1.0001)
    for _ in range(60):
        b = default_box(_replace_grid(scene, cells, eps), meridian)
        h = max(x / n for x, n in zip(b, cells, strict=True))
        if eps >= WIDTH_IN_SPACINGS * h * (1 - 1e-9):
            return tuple(b), eps
        eps = WIDTH_IN_SPACINGS * h * 1.0001
        if eps > 0.5:  # beyond grid.interface_width's range
            break
    return None, None


def _builds(scene: Scene, overrides: list[str]) -> bool:
    """Whether the scene with ``overrides`` validates and builds (shape fits the box)."""
    from .config import apply_overrides, scene_from_dict, scene_to_dict
    from .scene import build

    try:
        data = apply_overrides(scene_to_dict(scene), overrides, scene.source)
        build(scene_from_dict(data, scene.source))
    except ConfigError:
        return False
    return True


def _round(x: float) -> float:
    """Six significant digits, rounded up (so the rounded width still spans 2.2 h)."""
    e = math.floor(math.log10(abs(x))) - 5
    return float(f"{math.ceil(x / 10.0**e) * 10.0**e:.6g}") if x else 0.0


def _toml(value) -> str:
    from .config import _toml_value

    return _toml_value(value)


def _replace_grid(scene: Scene, cells, eps) -> Scene:
    import dataclasses

    return dataclasses.replace(
        scene, grid=dataclasses.replace(scene.grid, cells=tuple(cells), interface_width=eps))


def brief_run(config: str | Path, overrides: Iterable[str]) -> tuple[dict, np.ndarray | None,
                                                                    Scene]:
    """Run ``config`` with ``overrides``; return its summary, final state (None for the
    sharp model) and scene. Writes only to a temporary directory."""
    from .io.results import load_result
    from .run import run

    scene = load_scene(config, list(overrides))
    with tempfile.TemporaryDirectory(prefix="pfv-snapshot-") as tmp:
        summary = run(scene, Path(tmp) / "run", progress=False)
        state = None
        if scene.scene.model != "sharp":
            state = np.asarray(load_result(Path(tmp) / "run").state())
    return summary, state, scene


def compare_result(snapshot: str | Path | Snapshot, result: Result) -> list[str]:
    """Readable differences between a stored snapshot and a stored run (a
    :class:`~phasefield_vesicle.io.results.Result`, e.g. of the snapshot's brief run):
    its summary's figures and its final state (``Result.state``), downsampled as the
    snapshot's. Figures that are not finite read back from summary.json as None."""
    snap = snapshot if isinstance(snapshot, Snapshot) else load_snapshot(snapshot)
    model = snap.meta.get("model", "phase-field")
    fields = None if model == "sharp" else downsample(result.state())
    return compare(snap.meta["figures"], figures(result.summary), snap.fields, fields, model)


def figures(summary: dict) -> dict:
    """The comparable figures of a summary: scalars, nested dicts flattened with dots."""
    out = {}
    for key, value in summary.items():
        if key in IGNORED:
            continue
        if isinstance(value, dict):
            for k, v in value.items():
                if _is_number(v) or isinstance(v, bool | str):
                    out[f"{key}.{k}"] = _plain(v)
        elif _is_number(value) or isinstance(value, bool | str):
            out[key] = _plain(value)
    return out


def _plain(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def downsample(state: np.ndarray, values: int = FIELD_VALUES) -> np.ndarray:
    """Every k-th cell along every axis, k the smallest stride that leaves at most
    ``values`` cells per field."""
    state = np.asarray(state)
    k = 1
    while math.prod(math.ceil(n / k) for n in state.shape[1:]) > values:
        k += 1
    idx = (slice(None), *(slice(0, None, k) for _ in state.shape[1:]))
    return np.ascontiguousarray(state[idx], dtype=np.float32)


# --------------------------------------------------------------------------- store, compare


def snapshot_name(config: str | Path) -> str:
    return Path(config).stem


def _relative(config: Path, base: Path) -> str:
    config = Path(os.path.abspath(config))
    try:
        return config.relative_to(os.path.abspath(base)).as_posix()
    except ValueError:
        return str(config)


def make_snapshot(config: str | Path, overrides: Iterable[str] = (),
                  directory: str | Path = DEFAULT_DIR, steps: int = STEPS,
                  name: str | None = None, update: bool = False) -> list[Path]:
    """Run ``config`` briefly and store its snapshot in ``directory``; returns the paths.

    ``overrides`` are the user's (kept in the snapshot and re-applied); the brief-run
    overrides are derived and stored after them. Paths in the snapshot are relative to
    the directory two levels above ``directory`` (the repository root for the default).
    An existing snapshot is replaced only with ``update``; otherwise the error says
    which figures would change.
    """
    config = Path(config)
    directory = Path(directory)
    user = list(overrides)
    scene = load_scene(config, user)
    brief = brief_overrides(scene, steps)
    summary, state, scene = brief_run(config, user + brief)
    name = name or snapshot_name(config)
    root = _root_of(directory)
    meta = {
        "format": FORMAT,
        "name": name,
        "config": _relative(config, root),
        "scene": scene.name,
        "model": scene.scene.model,
        "geometry": scene.scene.geometry,
        "overrides": user,
        "brief_overrides": brief,
        "created": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "figures": figures(summary),
        "fields": None,
    }
    existing = directory / f"{name}.json"
    if existing.exists() and not update:
        _refuse_replacing(existing, meta, state)
    paths = []
    try:
        directory.mkdir(parents=True, exist_ok=True)
        if state is not None:
            small = downsample(state)
            meta["fields"] = {"file": f"{name}.npz", "shape": list(small.shape),
                              "full_shape": list(state.shape)}
            npz = directory / f"{name}.npz"
            with atomic_path(npz) as tmp, open(tmp, "wb") as fh:
                np.savez_compressed(fh, state=small)
            paths.append(npz)
        write_json(directory / f"{name}.json", meta)
    except OSError as err:
        raise ResultError(f"{directory}: cannot write the snapshot ({err})") from None
    paths.insert(0, directory / f"{name}.json")
    return paths


def _refuse_replacing(path: Path, meta: dict, state: np.ndarray | None) -> None:
    old = load_snapshot(path)
    lines = compare(old.meta["figures"], meta["figures"], old.fields,
                    None if state is None else downsample(state), meta["model"])
    change = (f"it would change {len(lines)} figure{'s' if len(lines) != 1 else ''}: "
              + "; ".join(lines)) if lines else "no figure would change"
    raise UsageError(f"{path}: exists ({change}); pass --update to replace it")


def _root_of(directory: Path) -> Path:
    directory = Path(os.path.abspath(directory))
    if directory.name == "snapshots" and directory.parent.name == "regression":
        return directory.parent.parent.parent
    return Path.cwd()


@dataclass
class Snapshot:
    path: Path
    meta: dict
    fields: np.ndarray | None

    @property
    def config(self) -> Path:
        p = Path(self.meta["config"])
        return p if p.is_absolute() else _root_of(self.path.parent) / p


def load_snapshot(path: str | Path) -> Snapshot:
    path = Path(path)
    try:
        meta = json.loads(path.read_text())
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} file")
        fields = None
        if meta.get("fields"):
            with np.load(path.parent / meta["fields"]["file"]) as data:
                fields = data["state"]
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError) as err:
        raise ResultError(f"{path}: unreadable snapshot ({err})") from None
    return Snapshot(path, meta, fields)


def compare(old: dict, new: dict, old_fields: np.ndarray | None = None,
            new_fields: np.ndarray | None = None, model: str = "phase-field") -> list[str]:
    """Readable differences between stored and new figures (and fields); [] if none.

    Every line names the figure, both values, their relative difference and the
    tolerance it exceeds.
    """
    lines = []
    for key in sorted(set(old) | set(new)):
        if key not in new:
            lines.append(f"{key}: stored {_fmt(old[key])}, now missing")
            continue
        if key not in old:
            lines.append(f"{key}: new figure {_fmt(new[key])} (not in the snapshot)")
            continue
        a, b = old[key], new[key]
        tol = tolerance_for(key, model)
        if tol.admits(a, b):
            continue
        rel = ""
        if _is_number(a) and _is_number(b) and a is not None and b is not None:
            rel = f", diff {b - a:+.3e} (rel {abs(b - a) / max(abs(a), 1e-300):.2e})"
        lines.append(f"{key}: stored {_fmt(a)}, now {_fmt(b)}{rel}; tolerance "
                     f"{tol.describe()}")
    if old_fields is not None or new_fields is not None:
        if old_fields is None or new_fields is None:
            lines.append("fields: stored and new runs disagree on having fields")
        elif old_fields.shape != new_fields.shape:
            lines.append(f"fields: stored shape {old_fields.shape}, now {new_fields.shape}")
        else:
            diff = np.abs(new_fields.astype(float) - old_fields.astype(float))
            worst = float(diff.max()) if diff.size else 0.0
            if not FIELD_TOLERANCE.admits(0.0, worst):
                where = np.unravel_index(int(np.argmax(diff)), diff.shape)
                field = ("phi", "u")[where[0]] if where[0] < 2 else f"field {where[0]}"
                off = int((diff > FIELD_TOLERANCE.atol).sum())
                lines.append(
                    f"fields: max |new - stored| = {worst:.3e} in {field} at cell "
                    f"{list(map(int, where[1:]))} of the downsampled grid, {off} of "
                    f"{diff.size} values off; tolerance {FIELD_TOLERANCE.describe()}")
    return lines


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.10g}"
    return repr(v)


def check_snapshot(path: str | Path, extra_overrides: Iterable[str] = ()) -> list[str]:
    """Re-run a stored snapshot; return the differences ([] when it still matches)."""
    snap = load_snapshot(path)
    meta = snap.meta
    overrides = list(meta.get("overrides", [])) + list(meta.get("brief_overrides", []))
    summary, state, _ = brief_run(snap.config, overrides + list(extra_overrides))
    new_fields = downsample(state) if state is not None else None
    return compare(meta["figures"], figures(summary), snap.fields, new_fields,
                   meta.get("model", "phase-field"))


def format_report(path: str | Path, lines: list[str]) -> str:
    """The failure message of a snapshot that no longer matches."""
    snap = Path(path)
    head = (f"regression snapshot {snap.name} no longer matches ({len(lines)} "
            f"difference{'s' if len(lines) != 1 else ''}):")
    command = "phasefield-vesicle snapshot CONFIG --update"
    with contextlib.suppress(ResultError, KeyError):
        meta = load_snapshot(snap).meta
        sets = "".join(f" --set {shlex.quote(o)}" for o in meta.get("overrides", []))
        command = f"phasefield-vesicle snapshot {meta['config']}{sets} --update"
    tail = (f"If the change of physics is intended, regenerate it (from the repository "
            f"root): {command}   (tolerances: tests/regression/README.md)")
    return "\n".join([head, *("  " + line for line in lines), tail])


__all__ = [
    "FIELD_TOLERANCE",
    "TOLERANCES",
    "Tolerance",
    "brief_overrides",
    "check_snapshot",
    "compare",
    "compare_result",
    "format_report",
    "load_snapshot",
    "make_snapshot",
]
