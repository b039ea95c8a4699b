"""Sweeps: sweep files, local and Dask runs that agree, resumption after a kill, failed
points that keep their reason, phase-field points that `check` and `plot` read."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from phasefield_vesicle.cli import main
from phasefield_vesicle.errors import ConfigError, UsageError
from phasefield_vesicle.sweep import LocalEngine, load_sweep, read_table, run_sweep

ROOT = Path(__file__).resolve().parents[2]

CLOSED = """
[sweep]
base = "sharp_closed"
line = "membrane.reduced_volume"

[[sweep.axis]]
key = "sharp.branch"
values = ["prolate", "oblate"]

[[sweep.axis]]
key = "membrane.reduced_volume"
start = 0.95
stop = 0.9
step = 0.05

[sharp]
continuation = "none"
"""


def _write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_axes_points_and_lines(tmp_path):
    sweep = load_sweep(_write(tmp_path, CLOSED))
    assert sweep.shape == (2, 2) and sweep.model == "sharp"
    assert sweep.axes[1].values == (0.95, 0.9)
    lines = sweep.tasks()
    assert [t.id for t in lines] == ["line000", "line001"]
    assert [p.scene.membrane.reduced_volume for p in lines[1].points] == [0.95, 0.9]
    assert {p.scene.sharp.branch for p in lines[1].points} == {"oblate"}
    zipped = load_sweep(_write(tmp_path, CLOSED.replace('line = "membrane.reduced_volume"',
                                                        'combine = "zip"').replace(
        '["prolate", "oblate"]', '["oblate", "prolate"]')))
    assert zipped.shape == (2,) and len(zipped.tasks()) == 2
    assert [p.scene.sharp.branch for p in zipped.points] == ["oblate", "prolate"]


@pytest.mark.parametrize("changes", [
    (('key = "sharp.branch"', 'key = "sharp.colour"'), "sweep.axis[0].key"),
    (('key = "sharp.branch"', 'key = "nosuch.branch"'), "sweep.axis[0].key"),
    (('stop = 0.9', 'stop = 1.2'), "membrane.reduced_volume"),
    (('line = "membrane.reduced_volume"', 'line = "sharp.branch"'), "sweep.line"),
    (('continuation = "none"', 'continuation = "reduced_volume"'), "sharp.continuation"),
    (('step = 0.05', ''), "sweep.axis[1]"),
    (('line = "membrane.reduced_volume"', 'combine = "zip"'), ('step = 0.05', 'step = 0.01'),
     "sweep.combine"),
])
def test_bad_sweep_files_name_the_key(tmp_path, changes):
    *changes, where = changes
    text = CLOSED
    for change in changes:
        text = text.replace(*change)
    with pytest.raises(ConfigError) as err:
        load_sweep(_write(tmp_path, text))
    assert where in str(err.value) and "\n" not in str(err.value)


def test_cli_reports_a_bad_sweep_in_one_line(tmp_path, capsys):
    path = _write(tmp_path, CLOSED.replace('key = "sharp.branch"', 'key = "sharp.colour"'))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sweep.axis[0].key" in err


def test_core_runs_without_dask_and_xarray(tmp_path):
    """The sweep works without the optional extras: CSV only, and --scheduler says what
    to install."""
    path = _write(tmp_path, CLOSED.replace("stop = 0.9\nstep = 0.05", "stop = 0.95\nnum = 1"))
    code = f"""
import sys
sys.modules.update(dict.fromkeys(["dask", "distributed", "xarray", "h5netcdf"]))
from phasefield_vesicle.cli import main
assert main(["sweep", "{path}", "--scheduler", "tcp://127.0.0.1:1"]) == 2
assert main(["sweep", "{path}", "--out", "{tmp_path / 'out'}", "--workers", "1",
             "--quiet"]) == 0
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "pip install 'phasefield-vesicle[dask]'" in done.stderr
    assert (tmp_path / "out" / "table.csv").exists()
    assert not (tmp_path / "out" / "table.nc").exists()


def test_local_run_table_and_rerun(tmp_path):
    sweep = load_sweep(_write(tmp_path, CLOSED))
    first = run_sweep(sweep, tmp_path / "out", LocalEngine(1), progress=False)
    assert first["computed"] == 4 and first["ok"] == 4
    again = run_sweep(sweep, tmp_path / "out", LocalEngine(1), progress=False)
    assert again["computed"] == 0
    import xarray as xr

    with xr.open_dataset(tmp_path / "out" / "table.nc") as ds:
        e = ds.energy.sel(branch="prolate", reduced_volume=0.9).item()
        assert ds.energy.dims == ("branch", "reduced_volume")
        assert ds.reduced_volume.attrs["scene_key"] == "membrane.reduced_volume"
        assert bool(ds.converged.all())
    from phasefield_vesicle.sharp import solve_closed

    assert e == pytest.approx(solve_closed(0.9, "prolate").energy, rel=1e-6)
    rows = (tmp_path / "out" / "table.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("point,sharp.branch,membrane.reduced_volume")
    other = load_sweep(_write(tmp_path, CLOSED.replace("0.9", "0.85"), "other.toml"))
    with pytest.raises(UsageError, match="another sweep"):
        run_sweep(other, tmp_path / "out", LocalEngine(1), progress=False)


def test_dask_local_cluster_matches_the_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    from phasefield_vesicle.sweep import DaskEngine

    sweep = load_sweep(_write(tmp_path, CLOSED))
    run_sweep(sweep, tmp_path / "local", LocalEngine(1), progress=False)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        engine = DaskEngine(client)
        assert "2 workers" in engine.label
        out = run_sweep(sweep, tmp_path / "dask", engine, progress=False)
        threads = client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS"))
    assert out["ok"] == 4 and set(threads.values()) == {"1"}
    a = read_table(tmp_path / "local").rows()
    b = read_table(tmp_path / "dask").rows()
    for ra, rb in zip(a, b, strict=True):
        assert ra["energy"] == rb["energy"] and ra["neck_radius"] == rb["neck_radius"]
        assert ra["status"] == rb["status"] == "ok"


def test_killed_sweep_resumes_without_recomputing(tmp_path):
    """Kill the sweep (SIGKILL) after some points are recorded; the rerun computes only
    the missing points: the records written before the kill stay as they were."""
    text = CLOSED.replace('line = "membrane.reduced_volume"', 'combine = "zip"').replace(
        '["prolate", "oblate"]', '["prolate", "oblate", "prolate", "oblate", "prolate", '
        '"oblate"]').replace("stop = 0.9\nstep = 0.05", "stop = 0.7\nnum = 6")
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    log = out / "points.jsonl"
    cmd = [sys.executable, "-m", "phasefield_vesicle", "sweep", str(path), "--out", str(out),
           "--workers", "1", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = log.read_text().splitlines()
    assert 2 <= len(before) < 6
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = log.read_text().splitlines()
    assert after[: len(before)] == before
    points = [json.loads(line)["point"] for line in after]
    assert sorted(points) == list(range(6))
    assert f"computed                 {6 - len(before)}" in done.stdout


def _phase_field_sweep(tmp_path: Path, key: str, values: list) -> Path:
    return _write(tmp_path, f"""
[sweep]
base = "budding"

[[sweep.axis]]
key = "{key}"
values = {values}

[grid]
cells = [24, 72]
box = [1.6, 4.8]
interface_width = 0.15

[phases]
interface_width = 0.15

[dynamics]
max_steps = 3

[output]
every = 1
""", "pf.toml")


def test_impossible_point_keeps_its_reason_and_the_rest_complete(tmp_path):
    path = _phase_field_sweep(tmp_path, "grid.box", [[1.6, 4.8], [0.6, 4.8], [1.7, 5.0]])
    result = run_sweep(load_sweep(path), tmp_path / "out", LocalEngine(1), progress=False)
    assert result["ok"] == 2 and result["failed"] == 1
    rows = read_table(tmp_path / "out").rows()
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "grid.box: [0.6, 4.8] does not hold the initial shape" in rows[1]["reason"]
    assert "\n" not in rows[1]["reason"]
    assert np.isfinite(rows[0]["energy"]) and np.isfinite(rows[2]["energy"])
    import xarray as xr

    with xr.open_dataset(tmp_path / "out" / "table.nc") as ds:
        assert list(ds.box.values) == ["[1.6, 4.8]", "[0.6, 4.8]", "[1.7, 5.0]"]


def test_phase_field_points_are_result_directories(tmp_path, capsys):
    path = _phase_field_sweep(tmp_path, "phases.line_tension", [3.0, 6.0])
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                 "--quiet"]) == 0
    rows = read_table(tmp_path / "out").rows()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    point = tmp_path / "out" / rows[1]["directory"]
    assert json.loads((point / "summary.json").read_text())["steps"] == 3
    capsys.readouterr()
    assert main(["check", str(point), "--json"]) in (0, 1)
    assert json.loads(capsys.readouterr().out)
    assert main(["plot", str(point), "--out", str(tmp_path / "shape.png")]) == 0
    assert main(["sweep", "plot", str(tmp_path / "out"), "--out",
                 str(tmp_path / "d.png")]) == 0
    assert (tmp_path / "d.png").stat().st_size > 10000


@pytest.mark.parametrize("name, shape, tasks", [("budding_diagram", (20, 20), 20),
                                                ("seifert_branches", (3, 44), 3),
                                                ("budding_phase_field", (4,), 4)])
def test_shipped_sweeps_load(name, shape, tasks):
    sweep = load_sweep(ROOT / "configs" / "sweeps" / f"{name}.toml")
    assert sweep.shape == shape and len(sweep.tasks()) == tasks


def test_energy_crossings_on_the_lower_envelope():
    from phasefield_vesicle.analysis.diagram import energy_crossings

    x = np.linspace(0.5, 0.9, 21)
    a, b = 1 + (x - 0.5) ** 2, 1.02 + 0.0 * x  # cross at x = 0.5 + sqrt(0.02)
    (c,) = energy_crossings(x, {"a": a, "b": b})
    assert c.x == pytest.approx(0.5 + np.sqrt(0.02), abs=1e-9) and c.energy == pytest.approx(1.02)
    low = np.where(x < 0.7, 0.9, np.nan)  # a third branch below both there: no transition
    assert energy_crossings(x, {"a": a, "b": b, "c": low}) == []


def test_line_states_mark_the_limit_shape():
    from phasefield_vesicle.analysis.diagram import line_states

    status = np.array(["ok", "ok", "ok", "failed", "skipped"], dtype=object)
    assert list(line_states(status, np.array([np.nan, 0.3, 0.05, np.nan, np.nan]))) == [
        "open-neck shape", "open-neck shape", "open-neck shape", "beyond the limit shape",
        "beyond the limit shape"]
    assert line_states(status, np.array([np.nan, 0.3, 0.3, np.nan, np.nan]))[3] == \
        "no solution"


def test_a_line_halves_a_failed_step_then_ends(tmp_path, monkeypatch):
    """A step that fails is retried at half the spacing (sweep.halvings = 1); when that
    fails too the point records the solver's reason and the line's rest is skipped."""
    from types import SimpleNamespace

    from phasefield_vesicle.errors import RunFailed
    from phasefield_vesicle.sweep import tasks

    tried = []

    def solve(scene, guess=None):
        v = scene.membrane.reduced_volume
        tried.append((round(v, 6), guess is not None))
        if v < 0.9:
            raise RunFailed(f"sharp solver did not converge: residual 1e+00 at v = {v:g}")
        return SimpleNamespace(energy=10 * v, reduced_volume=v, boundary_radius=None,
                               neck_radius=None, pressure=-1.0)

    monkeypatch.setattr(tasks, "solve_sharp", solve)
    sweep = load_sweep(_write(tmp_path, CLOSED.replace("stop = 0.9\n", "stop = 0.8\n")))
    records = tasks.run_line(sweep.tasks()[0])
    assert [r["status"] for r in records] == ["ok", "ok", "failed", "skipped"]
    assert tried == [(0.95, False), (0.9, True), (0.85, True), (0.875, True)]
    assert "residual 1e+00 at v = 0.875" in records[2]["reason"]
    assert "step halved 1x" in records[2]["reason"]
    assert records[3]["reason"] == "not tried: the line ended at membrane.reduced_volume = 0.85"


def test_a_torn_last_record_is_ignored_and_recomputed(tmp_path):
    sweep = load_sweep(_write(tmp_path, CLOSED.replace("stop = 0.9\nstep = 0.05",
                                                       "stop = 0.95\nnum = 1")))
    from phasefield_vesicle.sweep import SweepStore

    store = SweepStore(tmp_path / "out", sweep)
    store.append([{"point": 0, "status": "ok", "energy": 1.0}])
    with open(store.log, "a") as fh:
        fh.write('{"point": 1, "sta')  # killed while writing
    assert set(store.records()) == {0}
    store.append([{"point": 1, "status": "ok", "energy": 2.0}])
    assert {k: r["energy"] for k, r in store.records().items()} == {0: 1.0, 1: 2.0}


@pytest.mark.slow
def test_seifert_sweep_crossings_match_root_finding(tmp_path):
    """The shipped three-branch sweep (132 sharp points): the crossings read off its
    table match brentq on solves at the crossing (sharp.closed.energy_crossing)."""
    from phasefield_vesicle.analysis.diagram import energy_crossings
    from phasefield_vesicle.sharp.closed import energy_crossing

    sweep = load_sweep(ROOT / "configs" / "sweeps" / "seifert_branches.toml")
    run_sweep(sweep, tmp_path / "out", LocalEngine(2), progress=False)
    table = read_table(tmp_path / "out")
    x = np.array(table.meta["axes"][1]["values"])
    found = energy_crossings(x, dict(zip(["prolate", "oblate", "stomatocyte"],
                                         table.column("energy"), strict=True)))
    assert [(c.a, c.b) for c in found] == [("oblate", "stomatocyte"), ("prolate", "oblate")]
    for c, bracket in zip(found, [(0.58, 0.60), (0.64, 0.66)], strict=True):
        exact = energy_crossing(c.a, c.b, bracket, xtol=1e-8)
        assert c.x == pytest.approx(exact.v, abs=1e-5)
