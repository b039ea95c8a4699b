"""io/results.py under faults: stale temporaries, unwritable summaries, resumability."""

from __future__ import annotations

import errno
import subprocess
import sys

import pytest

from phasefield_vesicle.errors import ResultError
from phasefield_vesicle.io import results
from phasefield_vesicle.io.results import ResultWriter


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_temporaries_of_killed_writers_are_removed(tmp_path):
    dead = tmp_path / f".result.h5.tmp-{_dead_pid()}"
    dead.write_bytes(b"half a file")
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        alive = tmp_path / f".result.h5.tmp-{live.pid}"
        alive.write_bytes(b"being written")
        other = tmp_path / ".notes.tmp-abc"
        other.write_text("not ours")
        ResultWriter(tmp_path, {}, {})
        assert not dead.exists()
        assert alive.exists() and other.exists()
    finally:
        live.kill()
        live.wait()


def test_unwritable_summary_is_a_result_error(tmp_path, monkeypatch):
    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "write_json", full)
    with pytest.raises(ResultError, match=r"summary\.json: cannot write .*No space left"):
        ResultWriter(tmp_path, {}, {}).write_summary({"a": 1})


def test_unwritable_result_is_a_result_error_and_keeps_the_old_file(tmp_path, monkeypatch):
    import h5py

    w = ResultWriter(tmp_path, {"model": "phase-field"}, {})
    w.add_row({"step": 0, "t": 0.0})
    w.flush(force=True)
    old = (tmp_path / "result.h5").read_bytes()

    def broken(*args, **kw):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(h5py, "File", broken)
    w.add_row({"step": 1, "t": 0.1})
    with pytest.raises(ResultError, match="cannot write"):
        w.flush(force=True)
    assert (tmp_path / "result.h5").read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "result.h5"]


def test_a_column_new_to_a_resumed_result_starts_with_nan_rows(tmp_path):
    """A result written before a column existed (``decrement``) resumes: the new column
    gets NaN for the stored rows, so every column keeps the series' length."""
    import math

    w = ResultWriter(tmp_path, {"model": "phase-field"}, {})
    w.add_row({"step": 0, "t": 0.0, "rate": 1.0})
    w.add_row({"step": 1, "t": 0.1, "rate": 0.5})
    w.add_row({"step": 2, "t": 0.2, "rate": 0.2, "decrement": 1e-3})
    series = w.series
    assert len(series["decrement"]) == len(series["step"]) == 3
    assert all(math.isnan(v) for v in series["decrement"][:2]) and series["decrement"][2] == 1e-3
