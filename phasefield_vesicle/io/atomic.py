"""Atomic writes: a file is written under a temporary name, flushed, synced and renamed,
so a kill at any moment leaves either the old file or the new one, never a torn one."""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .. import signals


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success. A
    SIGINT or SIGTERM waits until the file is renamed (or removed), signals.deferred."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with signals.deferred():
        try:
            yield tmp
            if pause := os.environ.get("PHASEFIELD_VESICLE_TEST_WRITE_PAUSE"):
                time.sleep(float(pause))  # test hook: a signal can land inside the write
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, path)
            _sync_directory(path.parent)
        finally:
            if tmp.exists():
                tmp.unlink()


def _sync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable (a power loss could undo it otherwise)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # not every platform opens directories
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on a directory; the rename itself is done
    finally:
        os.close(fd)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write_json(path: str | Path, data: dict) -> None:
    """Write ``data`` as indented JSON, atomically (numpy scalars and arrays allowed)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(_jsonable(data), indent=2) + "\n")
