"""A full disk for real (issue 17, item 8): a run on a small tmpfs stops with one line
when a write fails, and the result it leaves is the last complete one, resumable.
Needs root and a mountable tmpfs (CI runs as root); skipped with the reason otherwise."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess

import pytest
from small_scenes import tiny_toml

from phasefield_vesicle import cli
from phasefield_vesicle.io.results import check_resumable, load_result


@pytest.fixture
def small_disk(tmp_path):
    mount = tmp_path / "disk"
    mount.mkdir()
    if os.name != "posix" or os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if proc.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_a_full_disk_stops_the_run_and_keeps_the_last_complete_result(small_disk, tmp_path):
    config = tmp_path / "scene.toml"
    config.write_text(tiny_toml("disk-full", 200, checkpoint_seconds=0.0))
    out = small_disk / "run"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", str(config), "--out", str(out), "--quiet"])
    errors = [ln for ln in err.getvalue().splitlines() if "error" in ln]
    assert code == 2 and len(errors) == 1, err.getvalue()
    assert "cannot write" in errors[0] and "No space left" in errors[0], errors[0]
    res = load_result(out)  # the last complete file, never a torn one
    check_resumable(res)
    assert 0 < res.checkpoint["step"] < 200
    assert not list(out.glob(".*.tmp-*")), "the failed temporary file was left"
