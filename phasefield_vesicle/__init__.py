"""phasefield-vesicle: phase-field and sharp-interface simulations of lipid vesicles.

The Python API (docs/python-api.md)::

    import phasefield_vesicle as pv
    scene = pv.load_scene("budding", overrides=["phases.line_tension=2.0"])
    summary = pv.run(scene)                      # or pv.run(scene, out="runs/b")
    ds = pv.open_result("runs/b")                # xarray.Dataset

BLAS runs single-threaded unless the user says otherwise: the vectors here are long and
the products small, and on 2 cores OpenBLAS's spinning threads made a 1-D dot product
of 1e5 numbers 200 times slower (8 ms instead of 0.04 ms) whenever another process held
the second core. Set OPENBLAS_NUM_THREADS before the first import of numpy to change it.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import types
from importlib import metadata as _metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from .config import Scene
    from .io.results import Result

try:
    __version__ = _metadata.version("phasefield-vesicle")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0.1.0"


def load_scene(source: str | Path | dict, overrides: list[str] | tuple[str, ...] = ()
               ) -> Scene:
    """A validated scene from a TOML file, a shipped scene's name (``"budding"``) or a
    dictionary of sections; ``overrides`` are ``"section.key=value"`` strings as for
    ``--set``. Bad input raises :class:`~phasefield_vesicle.errors.ConfigError`."""
    from . import config

    if isinstance(source, dict):
        data = config.apply_overrides(source, overrides, "<dict>")
        return config.scene_from_dict(data, "<dict>", config.dumps(data))
    return config.load_scene(config.scene_path(source), overrides)


def run(scene: Scene, out: str | Path | None = None, *, overwrite: bool = False,
        return_state: bool = False, progress: bool = False
        ) -> dict[str, Any] | tuple[dict[str, Any], np.ndarray | dict]:
    """Run a scene (either model) to its stop rule and return its summary; with ``out``
    the result directory is written (an existing result is refused unless
    ``overwrite``). ``return_state`` also returns the final state (phase field: the
    array (n_fields, *cells); sharp: the meridian's arrays)."""
    from .run import run as _run

    return _run(scene, out, progress=progress, return_state=return_state,
                overwrite=overwrite)


def open_result(directory: str | Path, group: str | None = None):
    """A stored result as an ``xarray.Dataset`` (named dimensions, coordinates, units);
    ``group="series"`` for the time series."""
    from .io.openers import open_result as _open

    return _open(directory, group)


def load_result(directory: str | Path) -> Result:
    """A stored result as a :class:`~phasefield_vesicle.io.results.Result` (validated;
    snapshots read when indexed)."""
    from .io.results import load_result as _load

    return _load(directory)


class _Package(types.ModuleType):
    """Keeps ``phasefield_vesicle.run`` the function: importing the submodule of the
    same name would rebind the attribute (``from phasefield_vesicle.run import ...``
    still reaches the module)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "run" and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

__all__ = ["__version__", "load_result", "load_scene", "open_result", "run"]
