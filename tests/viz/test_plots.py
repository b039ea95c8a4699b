"""Plots of stored results, both geometries (headless)."""

import matplotlib.image as mpimg
import pytest

from phasefield_vesicle.run import run
from phasefield_vesicle.viz.plots import plot_result


@pytest.mark.parametrize(
    "geometry, cells, eps, box",
    [("axisymmetric", (40, 80), 0.1, [1.6, 3.2]), ("3d", (40, 40, 40), 0.16, [3.0] * 3)],
)
def test_plot_writes_a_png(scene_factory, tmp_path, geometry, cells, eps, box):
    scene = scene_factory(geometry, cells, eps=eps, grid={"box": box},
                          dynamics={"max_steps": 3})
    run(scene, tmp_path)
    out = plot_result(tmp_path)
    image = mpimg.imread(out)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert image.std() > 0.05  # not blank


def test_two_phase_meridian_is_coloured_by_composition(scene_factory, tmp_path):
    """plot of a two-phase result: the phi = 0 meridian carries u (both phases), with a
    colourbar naming them."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from phasefield_vesicle.io.results import load_result
    from phasefield_vesicle.viz.plots import meridian_axes

    scene = scene_factory("axisymmetric", (40, 80), eps=0.1, grid={"box": [1.6, 3.2]},
                          dynamics={"max_steps": 2},
                          phases={"fraction": 0.3, "interface_width": 0.15, "initial": "cap"})
    run(scene, tmp_path)
    res = load_result(tmp_path)
    fig, ax = plt.subplots()
    meridian_axes(ax, res, res.final_state)
    lines = [c for c in ax.collections if isinstance(c, LineCollection)]
    values = [v for c in lines for v in c.get_array()]
    assert lines and min(values) < -0.9 and max(values) > 0.9
    assert any("phase A" in a.get_ylabel() for a in fig.axes if a is not ax)
    plt.close(fig)


@pytest.mark.parametrize("energy", ["lots", 10**400])
def test_plot_of_a_summary_with_a_damaged_figure(scene_factory, tmp_path, energy):
    """A summary whose energy is text or an integer beyond the floats (found by
    benchmarks/fuzz.py, seed 23, trial 4327: a ValueError in the title; seed 24, trial
    9697: an OverflowError) still plots, the figure shown as '?'."""
    import json

    scene = scene_factory("axisymmetric", (40, 80), eps=0.1, grid={"box": [1.6, 3.2]},
                          dynamics={"max_steps": 2})
    run(scene, tmp_path)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), "energy": energy}))
    assert mpimg.imread(plot_result(tmp_path)).std() > 0.05


def test_plot_of_a_result_without_its_energy_series(scene_factory, tmp_path):
    """A result whose series/energy was deleted (benchmarks/fuzz.py, seed 23, trial
    2102: a TypeError in the relaxation panel) still plots its shape."""
    import h5py

    scene = scene_factory("axisymmetric", (40, 80), eps=0.1, grid={"box": [1.6, 3.2]},
                          dynamics={"max_steps": 2})
    run(scene, tmp_path)
    with h5py.File(tmp_path / "result.h5", "a") as f:
        del f["series"]["energy"]
    assert mpimg.imread(plot_result(tmp_path)).std() > 0.05
