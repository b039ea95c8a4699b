"""Regression snapshots: every shipped config has one, every snapshot still matches a
fresh brief run, and a change of physics fails with a readable difference.

Tolerances and how to regenerate a snapshot: tests/regression/README.md.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from phasefield_vesicle import regression as snap
from phasefield_vesicle.regression import (
    Tolerance,
    check_snapshot,
    compare,
    format_report,
    load_snapshot,
    make_snapshot,
)

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent / "snapshots"
CONFIGS = sorted((ROOT / "configs").glob("*.toml"))
SNAPSHOTS = sorted(HERE.glob("*.json"))


def test_every_shipped_config_has_a_snapshot():
    have = {p.stem for p in SNAPSHOTS}
    missing = [c.name for c in CONFIGS if c.stem not in have]
    assert not missing, (
        "configs without a regression snapshot: " + ", ".join(missing) + "; store them "
        "from the repository root with: " + "; ".join(
            f"phasefield-vesicle snapshot configs/{m}" for m in missing))
    stale = sorted(have - {c.stem for c in CONFIGS})
    assert not stale, f"snapshots of configs that no longer exist: {stale}"


@pytest.mark.parametrize("path", SNAPSHOTS, ids=[p.stem for p in SNAPSHOTS])
def test_snapshot_still_matches(path):
    lines = check_snapshot(path)
    assert not lines, format_report(path, lines)


@pytest.mark.parametrize("path", SNAPSHOTS, ids=[p.stem for p in SNAPSHOTS])
def test_snapshot_is_compact(path):
    meta = load_snapshot(path).meta
    size = path.stat().st_size
    if meta["fields"]:
        size += (path.parent / meta["fields"]["file"]).stat().st_size
    assert size < 100_000
    if meta["model"] != "sharp":
        assert meta["figures"]["steps"] > 0


# --------------------------------------------------------------------------- changed physics


@pytest.fixture
def default_snapshot():
    path = HERE / "default.json"
    if not path.exists():
        pytest.skip("no snapshot of the default config")
    return path


def test_a_changed_model_constant_fails_readably(default_snapshot, monkeypatch):
    """The bending constant c_b (units.BENDING_CONSTANT; E_b = (k c_b / eps) int g^2)
    made 0.1 % larger, as a slip in the model would: the regression test must fail and
    say which figures moved, by how much, against which tolerance."""
    from phasefield_vesicle.model.bending import BendingTerm

    init = BendingTerm.__init__

    def changed(self, eps, k, c, size, phases=None):
        # c_b enters the energy, gradient, Hessian and stabilization only through k c_b
        # (the numba kernels bake the constant in, so it is scaled through k here)
        scale = 1.001
        if phases is not None:
            phases = (tuple(scale * x for x in phases[0]), phases[1])
        init(self, eps, scale * k, c, size, phases)

    monkeypatch.setattr(BendingTerm, "__init__", changed)
    lines = check_snapshot(default_snapshot)
    report = format_report(default_snapshot, lines)
    assert lines, "a 0.1 % change of the bending constant went unnoticed"
    energy = next(line for line in lines if line.startswith("energy_diffuse:"))
    assert re.search(r"energy_diffuse: stored 14\.8\d+, now 14\.8\d+, diff \+1\.\d+e-02 "
                     r"\(rel (9\.\d\de-04|1\.0\de-03)\); tolerance rtol 1e-07", energy), energy
    assert any(line.startswith("tension:") for line in lines)
    assert report.splitlines()[0].startswith("regression snapshot default.json no longer "
                                             "matches")
    assert "phasefield-vesicle snapshot configs/default.toml" in report.splitlines()[-1]
    print(report)


def test_a_changed_parameter_fails_readably(default_snapshot):
    lines = check_snapshot(default_snapshot, ["membrane.reduced_volume=0.89"])
    assert any(line.startswith("reduced_volume_target:") for line in lines)
    assert any(line.startswith("fields: max |new - stored|") for line in lines)


# --------------------------------------------------------------------------- the comparison


def test_compare_reports_each_kind_of_difference():
    old = {"energy": 10.0, "steps": 10, "stop_reason": "max_steps", "rate": 1e-3,
           "neck_radius": None, "gone": 1.0}
    new = {"energy": 10.0 + 1e-5, "steps": 11, "stop_reason": "steady state",
           "rate": 1.0000001e-3, "neck_radius": 0.3, "extra": 2.0}
    lines = compare(old, new)
    text = "\n".join(lines)
    assert "energy: stored 10, now 10.00001, diff +1.000e-05 (rel 1.00e-06); tolerance " \
           "rtol 1e-07 + atol 1e-10" in text
    assert "steps: stored 10, now 11, diff +1.000e+00 (rel 1.00e-01); tolerance exact" in text
    assert "stop_reason: stored 'max_steps', now 'steady state'; tolerance exact" in text
    assert "neck_radius: stored None, now 0.3" in text
    assert "gone: stored 1, now missing" in text and "extra: new figure 2 " in text
    assert not any(line.startswith("rate") for line in lines)  # within rtol 1e-3
    assert compare(old, dict(old)) == []


def test_compare_fields():
    a = np.zeros((2, 4, 6), np.float32)
    b = a.copy()
    b[1, 2, 3] = 0.5
    (line,) = compare({}, {}, a, b)
    assert line.startswith("fields: max |new - stored| = 5.000e-01 in u at cell [2, 3]")
    assert compare({}, {}, a, a + 1e-7) == []
    assert "shape" in compare({}, {}, a, a[:, :2])[0]


def test_tolerances():
    assert Tolerance(rtol=1e-7).admits(1.0, 1.0 + 1e-8)
    assert not Tolerance(rtol=1e-7).admits(1.0, 1.0 + 1e-6)
    assert Tolerance(atol=1e-6).admits(0.0, 5e-7)
    assert Tolerance(exact=True).admits(3, 3) and not Tolerance(exact=True).admits(3, 4)
    assert Tolerance(rtol=1).admits(None, None) and not Tolerance(rtol=1).admits(None, 1.0)
    assert Tolerance(rtol=1).admits(float("nan"), float("nan"))
    assert snap.tolerance_for("multipliers.centre_z").atol == 1e-7
    assert snap.tolerance_for("energy", "sharp") is snap.SHARP_TOLERANCE
    assert snap.tolerance_for("steps", "sharp").exact


# --------------------------------------------------------------------------- making them


def test_make_snapshot_of_a_phase_field_scene(tmp_path, monkeypatch):
    monkeypatch.setattr(snap, "AXISYMMETRIC_CELLS", 72)  # keep the test cheap
    config = tmp_path / "two.toml"
    config.write_text("""
[scene]
name = "two"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[phases]
fraction = 0.2
interface_width = 0.05
[grid]
cells = [120, 300]
interface_width = 0.04
""")
    json_path, npz_path = make_snapshot(config, ["phases.line_tension=2.0"], tmp_path / "s",
                                        steps=2)
    meta = json.loads(json_path.read_text())
    assert meta["overrides"] == ["phases.line_tension=2.0"]
    brief = dict(o.split("=", 1) for o in meta["brief_overrides"])
    cells = json.loads(brief["grid.cells"])
    assert max(cells) == 72 and brief["dynamics.max_steps"] == "2"
    assert "phases.interface_width" in brief
    loaded = load_snapshot(json_path)
    assert loaded.fields.shape[0] == 2 and np.prod(loaded.fields.shape[1:]) <= snap.FIELD_VALUES
    assert loaded.meta["figures"]["steps"] == 2
    assert npz_path.stat().st_size + json_path.stat().st_size < 100_000
    assert check_snapshot(json_path) == []


def test_make_snapshot_of_a_sharp_scene(tmp_path, monkeypatch):
    """Sharp scenes go through run(), which dispatches to the sharp solver (stubbed
    here): the snapshot holds the summary figures only."""
    import phasefield_vesicle.sharp as sharp

    calls = []

    def run_scene(scene, out_dir):
        calls.append(out_dir)
        return {"scene": scene.name, "model": "sharp", "energy": 25.1234567,
                "reduced_volume": 0.85, "wall_seconds": 0.01, "neck_radius": 0.2}

    monkeypatch.setattr(sharp, "run_scene", run_scene, raising=False)
    config = tmp_path / "sharp.toml"
    config.write_text('[scene]\nname = "s"\nmodel = "sharp"\n')
    (json_path,) = make_snapshot(config, [], tmp_path / "s")
    meta = json.loads(json_path.read_text())
    assert meta["fields"] is None and meta["brief_overrides"] == []
    assert meta["figures"] == {"scene": "s", "model": "sharp", "energy": 25.1234567,
                               "reduced_volume": 0.85, "neck_radius": 0.2}
    assert check_snapshot(json_path) == []
    monkeypatch.setattr(sharp, "run_scene", lambda scene, out: {
        **run_scene(scene, out), "energy": 25.1235}, raising=False)
    (line,) = check_snapshot(json_path)
    assert line.startswith("energy: stored 25.1234567, now 25.1235") and "rtol 1e-06" in line


def test_cli_snapshot(tmp_path, capsys):
    from phasefield_vesicle import cli

    assert cli.main(["snapshot", str(ROOT / "configs" / "default.toml"), "--dir",
                     str(tmp_path), "--steps", "2"]) == 0
    printed = capsys.readouterr().out.split()
    assert [Path(p).name for p in printed] == ["default.json", "default.npz"]
    assert cli.main(["snapshot", str(tmp_path / "missing.toml"), "--dir", str(tmp_path)]) == 2
    capsys.readouterr()
    stored = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    # an existing snapshot is not replaced unless asked; the refusal names what would move
    base = ["snapshot", str(ROOT / "configs" / "default.toml"), "--dir", str(tmp_path)]
    assert cli.main([*base, "--steps", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "(no figure would change); pass --update" in err[0]
    assert cli.main([*base, "--steps", "3"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "it would change" in line and "steps: stored 2, now 3" in line
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == stored
    assert cli.main([*base, "--steps", "3", "--update"]) == 0
    assert json.loads((tmp_path / "default.json").read_text())["figures"]["steps"] == 3


def test_cli_snapshot_of_a_shipped_scene_by_name(tmp_path, capsys, monkeypatch):
    from phasefield_vesicle import cli

    monkeypatch.chdir(tmp_path)  # no file called 'default' here: the shipped scene
    assert cli.main(["snapshot", "default", "--dir", str(tmp_path / "s"), "--steps", "2"]) == 0
    assert [Path(p).name for p in capsys.readouterr().out.split()] == ["default.json",
                                                                       "default.npz"]
