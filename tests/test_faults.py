"""Faults: a run killed with SIGKILL at random moments resumes to the uninterrupted end
state; unwritable and full output directories, corrupt and truncated result files give
one line and a non-zero exit code, and leave what was written as it was."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from small_scenes import tiny_toml

from phasefield_vesicle import cli
from phasefield_vesicle.config import load_scene
from phasefield_vesicle.io.results import check_resumable, load_result
from phasefield_vesicle.run import Recorder, run

ROOT = Path(__file__).resolve().parents[1]

#: Tiny one-phase scene, dynamics resolved by a small dt_max so that it takes many cheap
#: steps; a fixed number of steps, a checkpoint written at every step.


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "Agg"
    env.pop("PHASEFIELD_VESICLE_TRACEBACK", None)
    return env


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "phasefield_vesicle", *map(str, args)],
                          capture_output=True, text=True, env=_env(), timeout=timeout)


def _one_line_error(proc, code=2):
    """The process failed with ``code`` and said so in one line, without a traceback."""
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(errors) == 1, proc.stderr
    return errors[0]


def _digest(directory: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A small finished run (config, directory) to corrupt in copies."""
    base = tmp_path_factory.mktemp("finished")
    config = base / "tiny.toml"
    config.write_text(tiny_toml("faults", 6, checkpoint_seconds=0.0))
    run(load_scene(config), base / "run")
    return config, base / "run"


@pytest.fixture
def copy_of(finished, tmp_path):
    def make(name="copy", summary=True):
        dst = tmp_path / name
        shutil.copytree(finished[1], dst)
        if not summary:
            (dst / "summary.json").unlink()
        return dst
    return make


# --------------------------------------------------------------------------- SIGKILL


def _wait_for_new_write(path: Path, after: int, proc, timeout: float = 120.0) -> int:
    """Wait until ``path`` was (re)written after mtime ``after`` or ``proc`` ended."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            mtime = path.stat().st_mtime_ns
        except FileNotFoundError:
            mtime = -1
        if mtime > after or proc.poll() is not None:
            return mtime
        time.sleep(0.01)
    raise AssertionError(f"{path} was not written within {timeout} s")


def test_sigkill_at_random_moments_then_resume_ends_in_the_uninterrupted_state(tmp_path):
    steps = 80
    config = tmp_path / "tiny.toml"
    config.write_text(tiny_toml("faults", steps, checkpoint_seconds=0.0))
    full = run(load_scene(config), tmp_path / "full")
    assert full["steps"] == steps and full["stop_reason"] == "max_steps"

    seed = random.SystemRandom().randrange(2**32)
    rng = random.Random(seed)
    note = f"(random seed {seed})"
    out = tmp_path / "cut"
    result_h5 = out / "result.h5"
    base = [sys.executable, "-m", "phasefield_vesicle", "run"]
    proc = subprocess.Popen([*base, str(config), "--out", str(out), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_env())
    kills, at_steps, mtime = 0, [], -1
    try:
        for _ in range(5):
            mtime = _wait_for_new_write(result_h5, mtime, proc)
            time.sleep(rng.uniform(0.0, 0.5))
            if proc.poll() is not None:
                break  # it finished before the kill
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
            kills += 1
            # the file is readable and holds a valid checkpoint after every kill
            info = _cli("info", out)
            assert info.returncode == 0 and "Traceback" not in info.stderr, (info.stderr, note)
            cut = load_result(out)
            check_resumable(cut)
            at_steps.append(int(cut.checkpoint["step"]))
            if cut.summary and not cut.summary["stop_reason"].startswith("interrupted"):
                proc = None  # killed after it had finished writing: nothing to resume
                break
            mtime = result_h5.stat().st_mtime_ns
            proc = subprocess.Popen([*base, "--resume", str(out), "--quiet"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    env=_env())
        if proc is not None:
            _, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, (err.decode(), note)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()

    print(f"SIGKILL test: {kills} kills, checkpoints at steps {at_steps} {note}")
    assert kills >= 2, f"only {kills} kills landed mid-run {note}"
    assert at_steps == sorted(at_steps) and at_steps[0] < steps, (at_steps, note)
    a, b = load_result(tmp_path / "full"), load_result(out)
    assert b.summary["steps"] == full["steps"] and b.summary["stop_reason"] == "max_steps"
    assert np.abs(a.final_state - b.final_state).max() <= 1e-12, note
    np.testing.assert_array_equal(b.series["step"], np.arange(steps + 1))
    np.testing.assert_allclose(b.series["energy"], a.series["energy"], rtol=1e-12, atol=0)
    np.testing.assert_array_equal(b.snapshot_step, a.snapshot_step)
    assert b.summary["energy"] == pytest.approx(full["energy"], rel=1e-12)
    assert not list(out.glob(".*.tmp-*")), "half-written temporaries were left behind"


KILL_INSIDE = """
import os, signal, sys
from phasefield_vesicle import cli
from phasefield_vesicle.io import results

real = results.describe
hits = [0]

def describe(d, *args, **kw):
    real(d, *args, **kw)
    if d.name == {name!r} and {suffix!r} in d.file.filename:
        hits[0] += 1
        if hits[0] == {nth}:
            os.kill(os.getpid(), signal.SIGKILL)

results.describe = describe
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.parametrize("where", ["snapshot append", "index rewrite"])
def test_sigkill_inside_a_snapshot_append_then_resume(tmp_path, where):
    """Killed while the snapshot file of step 5 (or the index holding the checkpoint of
    step 5) is half written: the result reads as of step 4, resumes, and ends in the
    uninterrupted state."""
    steps = 8
    config = tmp_path / "tiny.toml"
    config.write_text(tiny_toml("faults", steps, checkpoint_seconds=0.0))
    full = run(load_scene(config), tmp_path / "full")
    out = tmp_path / "cut"
    # the index is rewritten at every step here (checkpoint_seconds = 0): the sixth is step 5
    name, suffix, nth = {"snapshot append": ("/phi", ".000000005.h5.tmp-", 1),
                         "index rewrite": ("/checkpoint/state", ".result.h5.tmp-", 6)}[where]
    script = KILL_INSIDE.format(name=name, suffix=suffix, nth=nth)
    proc = subprocess.run([sys.executable, "-c", script, "run", str(config), "--out", str(out),
                           "--quiet"], capture_output=True, text=True, env=_env(), timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert list(out.glob("**/.*.tmp-*")), "the kill did not land inside a write"
    cut = load_result(out)
    check_resumable(cut)
    assert cut.checkpoint["step"] == 4 and list(cut.snapshot_step) == [0, 1, 2, 3, 4]
    assert np.asarray(cut.snapshots[-1]).shape == (1, 25, 64)
    resumed = _cli("run", "--resume", out, "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    a, b = load_result(tmp_path / "full"), load_result(out)
    np.testing.assert_array_equal(b.final_state, a.final_state)
    np.testing.assert_array_equal(b.snapshot_step, a.snapshot_step)
    np.testing.assert_array_equal(np.asarray(b.snapshots), np.asarray(a.snapshots))
    np.testing.assert_array_equal(b.series["energy"], a.series["energy"])
    assert b.summary["energy"] == full["energy"]
    assert not list(out.glob("**/.*.tmp-*")), "half-written temporaries were left behind"


# --------------------------------------------------------------------------- output dir


def test_output_path_under_a_file_is_one_line_exit_2(finished, tmp_path):
    config, _ = finished
    blocker = tmp_path / "a-file"
    blocker.write_text("keep me")
    proc = _cli("run", config, "--out", blocker / "sub", "--quiet")
    line = _one_line_error(proc)
    assert "cannot write there" in line
    assert blocker.read_text() == "keep me"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root ignores directory permissions")
def test_read_only_output_directory_is_one_line_exit_2(finished, tmp_path):
    config, _ = finished
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        line = _one_line_error(_cli("run", config, "--out", ro, "--quiet"))
        assert "cannot write there" in line and not any(ro.iterdir())
    finally:
        ro.chmod(0o700)


def test_unwritable_output_directory_in_process(finished, tmp_path, monkeypatch, capsys):
    """The permission check itself, also where the tests run as root."""
    config, _ = finished
    real = Path.write_text

    def write_text(self, *args, **kw):
        if self.name == ".write-test":
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real(self, *args, **kw)

    monkeypatch.setattr(Path, "write_text", write_text)
    assert cli.main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "cannot write there (Permission denied)" in err[-1]


def _disk_full_after(monkeypatch, n_ok: int):
    """Let ``n_ok`` atomic writes of result.h5 succeed, then fail with ENOSPC as a full
    disk would: the data is written to the temporary file, then fsync reports it."""
    import phasefield_vesicle.io.atomic as atomic

    calls = {"n": 0}
    real = atomic.os.fsync

    def fsync(fd):
        calls["n"] += 1
        if calls["n"] > n_ok:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    return calls


def test_full_disk_mid_run_keeps_the_last_good_file(finished, tmp_path, monkeypatch, capsys):
    config, _ = finished
    out = tmp_path / "out"
    # a run writes result.h5 at step 0, then (checkpoint_seconds = 0) at every step
    snapshot = {}
    real_record = Recorder.record

    def record(self, step, *args, **kw):
        rate = real_record(self, step, *args, **kw)
        if step == 2:
            snapshot.update(_digest(out))
            _disk_full_after(monkeypatch, 0)
        return rate

    monkeypatch.setattr(Recorder, "record", record)
    code = cli.main(["run", str(config), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and "No space left on device" in err[-1] and len(err) == 2
    monkeypatch.undo()
    assert _digest(out) == snapshot, "the last complete result.h5 was damaged"
    res = load_result(out)
    assert res.checkpoint["step"] == 2
    check_resumable(res)
    assert not list(out.glob(".*tmp*"))
    # and it resumes to the end once there is space again
    assert cli.main(["run", "--resume", str(out), "--quiet"]) == 0
    assert load_result(out).summary["steps"] == 6


def test_full_disk_on_the_summary_is_one_line(finished, tmp_path, monkeypatch, capsys):
    """The last write of a run (summary.json) fails: one line, result.h5 stays valid."""
    import phasefield_vesicle.io.results as results

    config, _ = finished

    def write_json(path, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "write_json", write_json)
    code = cli.main(["run", str(config), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and "summary.json: cannot write" in err[-1]
    assert load_result(tmp_path / "o").checkpoint["step"] == 6


def test_unwritable_movie_target_keeps_the_old_movie(copy_of, tmp_path):
    pytest.importorskip("PIL")
    d = copy_of()
    movie = d / "movie.gif"
    movie.write_bytes(b"an older movie")
    # the directory of the target is a file
    line = _one_line_error(_cli("movie", d, "--out", d / "result.h5" / "m.gif"))
    assert "cannot write" in line
    assert movie.read_bytes() == b"an older movie"


# --------------------------------------------------------------------------- corrupt files


def _truncate(path: Path):
    os.truncate(path, path.stat().st_size // 2)


def _zero(path: Path):
    path.write_bytes(b"")


def _garbage(path: Path):
    path.write_bytes(np.random.default_rng(1).bytes(4096))


def _zero_snapshot_data(path: Path):
    """Zero the compressed data of the first snapshot file's phi (a bad disk block)."""
    path = min(path.parent.glob("snapshots/*.h5"))
    with h5py.File(path, "r") as f:
        info = f["phi"].id.get_chunk_info(0)
    data = bytearray(path.read_bytes())
    data[info.byte_offset: info.byte_offset + info.size] = bytes(info.size)
    path.write_bytes(bytes(data))


def _json_cut(path: Path):
    text = path.read_text()
    path.write_text(text[: len(text) // 2])


def _json_list(path: Path):
    path.write_text("[1, 2, 3]")


def _json_binary(path: Path):
    path.write_bytes(b"\xff\xfe\x00\x01")


def _drop_checkpoint_key(path: Path):
    with h5py.File(path, "a") as f:
        del f["checkpoint"].attrs["dt_next"]


def _bad_checkpoint_state(path: Path):
    with h5py.File(path, "a") as f:
        del f["checkpoint/state"]
        f["checkpoint"].create_dataset("state", data=np.zeros((1, 3, 3)))


def _nan_checkpoint(path: Path):
    with h5py.File(path, "a") as f:
        f["checkpoint/state"][0, 0, 0] = np.nan


def _drop_snapshot_times(path: Path):
    with h5py.File(path, "a") as f:
        del f["t"]


def _no_scene_text(path: Path):
    with h5py.File(path, "a") as f:
        del f.attrs["scene_toml"]


CORRUPTIONS = {
    "truncated h5": ("result.h5", _truncate),
    "empty h5": ("result.h5", _zero),
    "garbage h5": ("result.h5", _garbage),
    "h5 without snapshot times": ("result.h5", _drop_snapshot_times),
    "truncated summary": ("summary.json", _json_cut),
    "summary not an object": ("summary.json", _json_list),
    "binary summary": ("summary.json", _json_binary),
}
#: Damage that only --resume must notice (info and plot still work).
RESUME_CORRUPTIONS = {
    "checkpoint without dt_next": _drop_checkpoint_key,
    "checkpoint state of the wrong shape": _bad_checkpoint_state,
    "checkpoint state not finite": _nan_checkpoint,
    "no scene text": _no_scene_text,
}


@pytest.mark.parametrize("command", ["info", "plot", "movie", "resume"])
@pytest.mark.parametrize("case", list(CORRUPTIONS))
def test_corrupt_result_files_are_one_line_and_left_alone(copy_of, case, command):
    name, damage = CORRUPTIONS[case]
    d = copy_of()
    if command == "resume":  # a run that was interrupted (or it would be "finished")
        if name == "summary.json":
            (d / "summary.json").write_text(json.dumps({"stop_reason": "interrupted"}))
        else:
            (d / "summary.json").unlink()
    damage(d / name)
    before = _digest(d)
    args = {"info": ["info", d], "plot": ["plot", d], "movie": ["movie", d, "--out",
                                                                  d / "m.gif"],
            "resume": ["run", "--resume", d, "--quiet"]}[command]
    code, line = _main(*args)
    assert code == 2, line
    assert "corrupt" in line or "unreadable" in line, line
    assert _digest(d) == before, "the corrupt file was modified"


def _main(*args) -> tuple[int, str]:
    """``cli.main`` in-process: exit code and the error line (exactly one, no traceback:
    anything else raises out of main)."""
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    errors = [ln for ln in err.getvalue().splitlines() if "error" in ln]
    assert len(errors) == (0 if code == 0 else 1), err.getvalue()
    return code, errors[0] if errors else ""


@pytest.mark.parametrize("flip", [False, True], ids=["zeroed", "one bit"])
def test_damaged_snapshot_data_is_reported_by_what_reads_it(copy_of, flip):
    """Snapshots are read when used (lazily): movie and plot --snapshots report a bad
    block or a flipped bit (deflate or the Fletcher32 checksum), info still works."""
    d = copy_of()
    if flip:
        path = min(d.glob("snapshots/*.h5"))
        with h5py.File(path, "r") as f:
            info = f["phi"].id.get_chunk_info(0)
        data = bytearray(path.read_bytes())
        data[info.byte_offset + info.size // 2] ^= 0x10
        path.write_bytes(bytes(data))
    else:
        _zero_snapshot_data(d / "result.h5")
    before = _digest(d)
    assert _main("info", d)[0] == 0
    for args in (["movie", d, "--out", d / "m.gif"], ["plot", d, "--snapshots", "7"]):
        code, line = _main(*args)
        assert code == 2 and "snapshots/" in line and "corrupt" in line, line
    assert _digest(d) == before


def test_flipped_bit_in_the_checkpoint_is_reported(copy_of):
    d = copy_of(summary=False)
    path = d / "result.h5"
    with h5py.File(path, "r") as f:
        info = f["checkpoint/state"].id.get_chunk_info(0)
    data = bytearray(path.read_bytes())
    data[info.byte_offset + 8] ^= 0x01
    path.write_bytes(bytes(data))
    code, line = _main("run", "--resume", d, "--quiet")
    assert code == 2 and "corrupt" in line and "result.h5" in line, line


@pytest.mark.parametrize("args", [["info"], ["plot"], ["movie"], ["run", "--resume"]],
                         ids=lambda a: a[-1])
def test_corrupt_result_end_to_end(copy_of, args):
    """The same through a real process: one line on stderr, exit 2, no traceback."""
    d = copy_of(summary=False)
    _truncate(d / "result.h5")
    before = _digest(d)
    assert "corrupt" in _one_line_error(_cli(*args, d))
    assert _digest(d) == before


@pytest.mark.parametrize("case", list(RESUME_CORRUPTIONS))
def test_damaged_checkpoint_stops_resume(copy_of, case):
    d = copy_of(summary=False)
    RESUME_CORRUPTIONS[case](d / "result.h5")
    before = _digest(d)
    code, line = _main("run", "--resume", d, "--quiet")
    assert code == 2 and ("checkpoint" in line or "corrupt" in line), line
    assert _digest(d) == before


def test_missing_result_is_one_line(tmp_path):
    for args in (["info", tmp_path / "none"], ["plot", tmp_path / "none"],
                 ["movie", tmp_path / "none"], ["run", "--resume", tmp_path / "none"]):
        assert _main(*args)[0] == 2
    (tmp_path / "empty").mkdir()
    code, line = _main("info", tmp_path / "empty")
    assert code == 2 and "missing" in line


def test_unexpected_errors_are_one_line_exit_1(monkeypatch, capsys, finished):
    import phasefield_vesicle.plan as plan

    def boom(scene):
        raise ZeroDivisionError("float division by zero\nsecond line")

    monkeypatch.setattr(plan, "describe", boom)
    monkeypatch.delenv("PHASEFIELD_VESICLE_TRACEBACK", raising=False)
    assert cli.main(["plan", str(finished[0])]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: ZeroDivisionError" in err[0]
    monkeypatch.setenv("PHASEFIELD_VESICLE_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        cli.main(["plan", str(finished[0])])


def test_unreadable_config_is_one_line(tmp_path):
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00")
    assert "not a text file" in _main("plan", tmp_path / "binary.toml")[1]
    assert "cannot read" in _main("plan", tmp_path / "missing.toml")[1]
    assert "cannot read" in _main("plan", tmp_path)[1]
