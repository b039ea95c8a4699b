"""run_scene / plot_result on the shipped sharp configs, and clean failures."""

import json
import math

import h5py
import numpy as np
import pytest

from phasefield_vesicle.config import builtin_config, load_scene
from phasefield_vesicle.errors import ConfigError, RunFailed
from phasefield_vesicle.io.attributes import py_value
from phasefield_vesicle.sharp import plot_result, run_scene

REQUIRED = (
    "scene",
    "model",
    "geometry",
    "energy",
    "reduced_volume",
    "area",
    "volume",
    "converged",
    "wall_seconds",
)


@pytest.mark.parametrize(
    "name,overrides",
    [
        ("sharp_closed", ["sharp.points=3", "sharp.stop=0.85"]),
        ("sharp_two-phase", ["sharp.points=4", "sharp.stop=0.3"]),
        ("sharp_endocytosis", ["sharp.points=3", "sharp.stop=0.5"]),
        ("sharp_adhesion", ["sharp.points=6", "sharp.start=0.2", "sharp.stop=0.05"]),
        ("sharp_edge", ["sharp.points=3"]),
    ],
)
def test_shipped_configs_run_and_plot(tmp_path, name, overrides):
    scene = load_scene(builtin_config(name), overrides)
    summary = run_scene(scene, tmp_path)
    for key in REQUIRED:
        assert key in summary
    assert summary["model"] == "sharp" and summary["converged"] is True
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["energy"] == pytest.approx(summary["energy"])
    with h5py.File(tmp_path / "result.h5") as fh:
        assert py_value(fh.attrs["model"]) == "sharp"
        assert py_value(fh.attrs["geometry"]) == "axisymmetric"
        assert py_value(fh.attrs["scene_toml"]) == scene.text
        for d in ("s", "r", "z", "psi", "H", "lam", "L", "phase"):
            assert d in fh["meridian"]
        assert "continuation" in fh
    png = plot_result(tmp_path, tmp_path / "plot.png")
    assert png.stat().st_size > 1000


def test_adhesion_summary_reports_detachment_force(tmp_path):
    scene = load_scene(
        builtin_config("sharp_adhesion"),
        ["sharp.points=8", "sharp.start=0.2", "sharp.stop=0.06"],
    )
    summary = run_scene(scene, tmp_path)
    assert summary["detachment_force"] is not None
    assert 0.06 < summary["detachment_contact_area"] < 0.2


def test_single_closed_point(tmp_path):
    scene = load_scene(
        builtin_config("sharp_closed"),
        ['sharp.continuation="none"', "membrane.reduced_volume=0.9"],
    )
    summary = run_scene(scene, tmp_path)
    assert summary["reduced_volume"] == pytest.approx(0.9, abs=1e-9)
    assert summary["area"] == pytest.approx(4 * math.pi, abs=1e-9)
    assert "tension" in summary and "pressure" in summary


def test_failed_run_writes_nothing(tmp_path):
    scene = load_scene(
        builtin_config("sharp_closed"),
        ["sharp.start=0.99", "sharp.stop=1.05", "sharp.points=2"],
    )
    # no closed shape has v > 1: the continuation must stop and say so
    with pytest.raises(RunFailed):
        run_scene(scene, tmp_path / "out")
    assert not (tmp_path / "out" / "result.h5").exists()
    assert not (tmp_path / "out" / "summary.json").exists()


def test_bad_keys_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"sharp\.case"):
        load_scene(builtin_config("sharp_closed"), ['sharp.case="torus"'])
    scene = load_scene(builtin_config("sharp_closed"), ['sharp.continuation="sbar0"'])
    with pytest.raises(ConfigError, match=r"sharp\.continuation"):
        run_scene(scene, tmp_path)


def test_edge_summary_gives_the_anchoring_angle_in_degrees(tmp_path):
    scene = load_scene(builtin_config("sharp_edge"), ['sharp.continuation="none"'])
    summary = run_scene(scene, tmp_path)
    assert summary["anchoring_angle"] == pytest.approx(scene.sharp.anchoring_angle)


def test_two_phase_legend_has_each_point_in_its_colour():
    """Each continuation point's legend entry carries that point's colour (phase A
    solid, phase B dashed, both in it)."""
    import matplotlib.pyplot as plt

    from phasefield_vesicle.viz.sharp import draw_meridian

    u = np.linspace(0.0, np.pi, 50)
    d = {"r": np.sin(u), "z": np.cos(u), "phase": (u > 0.5).astype(np.int8)}
    fig, ax = plt.subplots()
    colours = ["tab:blue", "tab:green", "tab:purple"]
    for i, c in enumerate(colours):
        draw_meridian(ax, d, case="two-phase", color=c, label=f"point {i}")
    legend = ax.legend()
    got = [h.get_color() for h in legend.legend_handles]
    plt.close(fig)
    assert got == colours
    assert {ln.get_color() for ln in ax.lines} == set(colours)


def test_sharp_results_follow_the_result_conventions(tmp_path):
    """A sharp result names its format, energy convention and units at the root, and
    every meridian dataset its units and long_name (docs/results.md), as the phase
    field's do; xarray opens the meridian group."""
    import h5py
    import xarray as xr

    from phasefield_vesicle.config import builtin_config, load_scene
    from phasefield_vesicle.io.layout import ENERGY_CONVENTION, MERIDIAN, SHARP_FORMAT
    from phasefield_vesicle.io.results import load_result
    from phasefield_vesicle.sharp import run_scene

    run_scene(load_scene(builtin_config("sharp_closed")), tmp_path)
    with h5py.File(tmp_path / "result.h5", "r") as f:
        assert py_value(f.attrs["format"]) == SHARP_FORMAT
        assert py_value(f.attrs["energy_convention"]) == ENERGY_CONVENTION
        assert "R0" in py_value(f.attrs["unit_length"])
        for name, (units, long_name) in MERIDIAN.items():
            assert py_value(f["meridian"][name].attrs["units"]) == units
            assert py_value(f["meridian"][name].attrs["long_name"]) == long_name
    assert load_result(tmp_path).attrs["model"] == "sharp"
    with xr.open_dataset(tmp_path / "result.h5", engine="h5netcdf", group="meridian",
                         phony_dims="access") as ds:
        assert ds["H"].attrs["units"] == "1/R0" and ds["r"].size > 10
