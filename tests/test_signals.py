"""Signals (issue 17, item 2): SIGINT and SIGTERM at any moment, inside a write of
``result.h5`` too, end a run cleanly: exit 130 / 143, one line naming ``--resume``, the
summary with the reason, the last complete checkpoint kept; the resumed run reaches the
uninterrupted end state bit for bit.

The test hook ``PHASEFIELD_VESICLE_TEST_WRITE_PAUSE`` (seconds) pauses every atomic
write after the temporary file is written and before it is synced and renamed
(io/atomic.py), so a signal sent while the temporary file exists lands inside the write.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from small_scenes import tiny_toml

from phasefield_vesicle.io.results import check_resumable, load_result

ROOT = Path(__file__).resolve().parents[1]
STEPS = 16


def _env(pause: float | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    for k in ("PHASEFIELD_VESICLE_TRACEBACK", "PHASEFIELD_VESICLE_TEST_WRITE_PAUSE"):
        env.pop(k, None)
    if pause:
        env["PHASEFIELD_VESICLE_TEST_WRITE_PAUSE"] = str(pause)
    return env


def _start(*args, pause=None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "phasefield_vesicle", *map(str, args),
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=_env(pause))


def _in_write(out: Path, proc: subprocess.Popen, timeout: float = 120) -> bool:
    """Wait until a temporary file of an atomic write exists in ``out`` (or its
    ``snapshots/``) after the run's first record, i.e. once ``result.h5`` exists (the
    writer's set-up writes come before any record)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if (out / "result.h5").exists() and (any(out.glob(".*.tmp-*"))
                                             or any(out.glob("snapshots/.*.tmp-*"))):
            return True
        time.sleep(0.005)
    return False


@dataclass
class Outcome:
    code: int
    stderr: str
    kind: str  # 'step', 'starting', 'before the first record', 'finished', 'done'


def signal_run(args: list, out: Path, signum: int, *, in_write: bool, delay: float,
               pause: float = 0.3) -> Outcome:
    """Start ``run ARGS``, send ``signum`` inside a write or after ``delay`` seconds,
    and check the clean end: its code, its one line, its summary and checkpoint."""
    proc = _start("run", *args, pause=pause if in_write else None)
    try:
        if in_write:
            landed = _in_write(out, proc)
        else:
            time.sleep(delay)
            landed = proc.poll() is None
        if landed:
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if proc.returncode == 0:
        return Outcome(0, err, "done")  # it finished before the signal
    if proc.returncode == -signum and not err:
        # the first milliseconds, before the interpreter ran any of the package's code:
        # the signal's default action, with nothing written (finish() checks the rest)
        return Outcome(proc.returncode, err, "starting")
    assert proc.returncode == 128 + signum, (proc.returncode, err)
    lines = [ln for ln in err.splitlines() if ln.strip() and "running scene" not in ln
             and "resuming" not in ln]
    assert len(lines) == 1, err
    line = lines[0]
    if "while starting" in line:
        return Outcome(proc.returncode, err, "starting")
    if "is complete" in line:  # the signal came as the run finished
        assert load_result(out).summary["stop_reason"] == "max_steps"
        return Outcome(proc.returncode, err, "finished")
    name = signal.Signals(signum).name
    if "nothing was recorded; run it again" in line:
        assert not (out / "result.h5").exists()
        return Outcome(proc.returncode, err, "before the first record")
    assert f"interrupted by {name}" in line and f"run --resume {out}" in line, line
    res = load_result(out)
    if "at step" not in line:  # before the resumed run began: as it was
        assert res.summary["stop_reason"].startswith("interrupted"), res.summary
    else:
        assert res.summary["stop_reason"] == f"interrupted ({name})", res.summary
    assert not res.summary["converged"]
    check_resumable(res)
    assert res.checkpoint["step"] == res.summary["steps"]
    assert not list(out.glob(".*.tmp-*")), "a temporary file was left behind"
    return Outcome(proc.returncode, err, "step")


def finish(config: Path, out: Path, outcome: Outcome) -> None:
    """Take an interrupted run to its end: resume it, or start it again where nothing
    was recorded yet."""
    if outcome.kind in ("done", "finished"):
        return
    args = ["--resume", out] if outcome.kind == "step" else [config, "--out", out]
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", "run", *map(str, args),
                           "--quiet"], capture_output=True, text=True, env=_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr


def assert_same_end(a: Path, b: Path) -> None:
    """Bit for bit: final state, every series, the snapshots' steps and states."""
    ra, rb = load_result(a), load_result(b)
    assert rb.summary["stop_reason"] == ra.summary["stop_reason"] == "max_steps"
    np.testing.assert_array_equal(rb.final_state, ra.final_state)
    assert set(ra.series) == set(rb.series)
    for k in ra.series:
        if k != "rejected":
            np.testing.assert_array_equal(rb.series[k], ra.series[k], err_msg=k)
    np.testing.assert_array_equal(rb.snapshot_step, ra.snapshot_step)
    np.testing.assert_array_equal(np.asarray(rb.snapshots), np.asarray(ra.snapshots))
    assert rb.summary["energy"] == ra.summary["energy"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return uninterrupted(tmp_path_factory.mktemp("signals"), STEPS)


def uninterrupted(base: Path, steps: int) -> tuple[Path, Path, float]:
    """The scene, its uninterrupted run and the lifetime of that run's process."""
    config = base / "scene.toml"
    config.write_text(tiny_toml("signals", steps, every=4, checkpoint_seconds=0.0))
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", "run", str(config),
                           "--out", str(base / "full"), "--quiet"], capture_output=True,
                          text=True, env=_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    return config, base / "full", time.monotonic() - start  # one run process's lifetime


def test_signals_inside_writes_and_at_a_random_moment_resume_bit_for_bit(reference, tmp_path):
    """SIGINT inside the first write, SIGTERM inside a write of the resumed run, SIGTERM
    at a random moment of the next resume; then the run is taken to its end."""
    config, full, seconds = reference
    out = tmp_path / "cut"
    outcome = signal_run([config, "--out", out], out, signal.SIGINT, in_write=True, delay=0)
    assert outcome.kind == "step" and outcome.code == 130, outcome
    outcome = signal_run(["--resume", out], out, signal.SIGTERM, in_write=True, delay=0)
    assert outcome.kind == "step" and outcome.code == 143, outcome
    seed = random.SystemRandom().randrange(2**32)
    delay = random.Random(seed).uniform(0.0, seconds)
    outcome = signal_run(["--resume", out], out, signal.SIGTERM, in_write=False, delay=delay)
    print(f"SIGTERM after {delay:.2f} s (seed {seed}): {outcome.kind}")
    if outcome.kind == "starting":
        outcome.kind = "step"  # a resume that had not begun: resume again
    finish(config, out, outcome)
    assert_same_end(full, out)


@pytest.mark.slow
def test_signal_campaign(tmp_path):
    """50 SIGINTs and 50 SIGTERMs (PHASEFIELD_VESICLE_SIGNALS per signal), a third of
    them inside a write, the rest at random moments of the process's life (startup
    included); each run resumed to its end and compared bit for bit with the
    uninterrupted run."""
    config, full, seconds = uninterrupted(tmp_path, 60)  # most of its life in the loop
    n = int(os.environ.get("PHASEFIELD_VESICLE_SIGNALS", "50"))
    seed = random.SystemRandom().randrange(2**32)
    rng = random.Random(seed)
    counts: dict[str, int] = {}
    trials = [(s, i % 3 == 0) for s in (signal.SIGINT, signal.SIGTERM) for i in range(n)]
    rng.shuffle(trials)
    for i, (signum, in_write) in enumerate(trials):
        out = tmp_path / f"cut{i}"
        outcome = signal_run([config, "--out", out], out, signum, in_write=in_write,
                             delay=rng.uniform(0.0, 1.1 * seconds))
        finish(config, out, outcome)
        assert_same_end(full, out)
        key = f"{signal.Signals(signum).name} {'in a write' if in_write else 'random'}: " \
              f"{outcome.kind}"
        counts[key] = counts.get(key, 0) + 1
    print(f"signal campaign (seed {seed}):")
    for k, v in sorted(counts.items()):
        print(f"  {k}: {v}")


def test_a_signal_inside_an_atomic_write_waits_for_the_rename(tmp_path):
    """Outside a run's loop (a resume's set-up writes, the summary of its legs) a SIGTERM
    raises Interrupted, but only once the write is complete: the file is renamed, no
    temporary file is left (before, it could be raised inside h5py's cleanup, printed as
    "Exception ignored" and swallowed)."""
    import h5py

    from phasefield_vesicle import signals
    from phasefield_vesicle.errors import Interrupted
    from phasefield_vesicle.io.atomic import atomic_path

    path = tmp_path / "a.h5"
    with signals.signals_raise(), pytest.raises(Interrupted):
        with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
            signal.raise_signal(signal.SIGTERM)
            f["x"] = np.arange(3)
    with h5py.File(path, "r") as f:
        assert f["x"][()].tolist() == [0, 1, 2]
    assert list(tmp_path.iterdir()) == [path]
    with signals.stop_requests():  # inside a run: noted for the loop, as before
        with atomic_path(path) as tmp:
            tmp.write_text("x")
            signal.raise_signal(signal.SIGINT)
        with pytest.raises(Interrupted, match="SIGINT"):
            signals.check()


CAUGHT_IN_EXEC = '''
import runpy
import sys

import phasefield_vesicle.cli as cli


def main(argv=None):  # a command whose SIGINT lands in an exec of a string, and is caught
    try:
        with cli.signals_raise():
            exec("import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\n"
                 "for _ in range(10**6): pass")
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


cli.main = main
'''
#: how each entry point ends: python -m phasefield_vesicle (__main__.py), and the
#: console script pip writes (``sys.exit(main())`` in a file)
ENTRY_POINTS = {
    "python -m": ('sys.argv = ["phasefield_vesicle"]\n'
                  'runpy.run_module("phasefield_vesicle", run_name="__main__")\n'),
    "console script": "sys.exit(cli.main())\n",
}


@pytest.mark.parametrize("entry", list(ENTRY_POINTS))
def test_a_sigint_caught_inside_an_exec_of_a_string_still_exits_130(tmp_path, entry):
    """CPython ends a ``-m`` process by SIGINT (returncode -2) once a KeyboardInterrupt
    has passed through exec() of a string, even a caught one (dataclasses do that during
    imports: 1 in ~100 signals of the campaign); python -m phasefield_vesicle exits 130
    all the same, and so does the console script, run as a file."""
    (tmp_path / "caught_in_exec.py").write_text(CAUGHT_IN_EXEC + ENTRY_POINTS[entry])
    command = ["-m", "caught_in_exec"] if entry == "python -m" else ["caught_in_exec.py"]
    proc = subprocess.run([sys.executable, *command], cwd=tmp_path,
                          capture_output=True, text=True, env=_env(), timeout=120)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr.strip() == "interrupted"
