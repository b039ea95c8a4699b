"""The stored result opened by the field's tools themselves (no mocks): xarray through
h5netcdf, py-pde's FieldCollection and FileStorage, VTK's XDMF reader (ParaView's
"XDMF Reader"), and the mesh formats of ``export``, read back by meshio and VTK."""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from phasefield_vesicle import cli, open_result
from phasefield_vesicle.io.layout import FORMAT
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import run

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")
vtk = pytest.importorskip("vtk")
meshio = pytest.importorskip("meshio")

LEGACY = Path(__file__).parent / "data" / "legacy-v1"


@pytest.fixture(scope="module")
def two_phase(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("two") / "run"
    scene = scene_factory(cells=(25, 64), eps=0.12, initial="prolate", v=0.9,
                          grid={"box": [1.5, 3.84]},
                          dynamics={"dt_max": 0.05, "max_steps": 6},
                          output={"every": 2, "progress": False},
                          phases={"fraction": 0.2, "line_tension": 2.0,
                                  "interface_width": 0.15})
    run(scene, out)
    return out


def test_xarray_opens_the_index_with_named_coordinates_and_units(two_phase):
    res = load_result(two_phase)
    direct = xr.open_dataset(two_phase / "result.h5", engine="h5netcdf")
    ds = open_result(two_phase)
    for d in (direct, ds):
        assert d.phi.dims == ("t", "r", "z") and d.u.dims == ("t", "r", "z")
        assert d.r.attrs["units"] == "R0" and d.t.attrs["units"] == "tau"
        assert all("long_name" in d[v].attrs and "units" in d[v].attrs for v in d.variables)
        np.testing.assert_array_equal(d.t.values, res.snapshot_t)
        np.testing.assert_array_equal(d.r.values, res.grid["axis_0"])
        np.testing.assert_array_equal(d.phi.values[-1], res.snapshots[-1][0])
        np.testing.assert_array_equal(d.u.values[1], res.snapshots[1][1])
    assert direct.attrs["format"] == FORMAT and "4 pi k" in direct.attrs["energy_convention"]
    assert json.loads(ds.attrs["summary"])["steps"] == 6
    series = xr.open_dataset(two_phase / "result.h5", engine="h5netcdf", group="series")
    assert series.energy.dims == ("step",) and series.energy.attrs["units"] == "k"
    np.testing.assert_array_equal(series.energy.values, res.series["energy"])
    segment = xr.open_dataset(two_phase / "snapshots" / "000000002.h5", engine="h5netcdf")
    assert segment.phi.dims == ("r", "z") and segment.attrs["step"] == 2


def test_format_1_results_still_load_and_open(tmp_path):
    res = load_result(LEGACY)
    assert res.attrs["format"] == "phasefield-vesicle/1" and len(res.snapshots) == 4
    ds = open_result(LEGACY)
    assert ds.phi.dims == ("t", "r", "z") and ds.phi.shape == (4, 14, 42)
    np.testing.assert_array_equal(ds.phi.values, np.asarray(res.snapshots)[:, 0])
    assert open_result(LEGACY, "series").energy.attrs["units"] == "k"


def test_an_unknown_format_is_one_line(tmp_path):
    import shutil

    d = tmp_path / "r"
    shutil.copytree(LEGACY, d)
    with h5py.File(d / "result.h5", "a") as f:
        f.attrs["format"] = "phasefield-vesicle/9"
    with pytest.raises(Exception, match=r"format 'phasefield-vesicle/9' is not one"):
        load_result(d)


def test_pde_field_collection_and_file_storage_round_trip(two_phase, tmp_path):
    from pde import FieldCollection, FileStorage

    from phasefield_vesicle.io.openers import export_pde_storage, field_collection

    res = load_result(two_phase)
    fc = field_collection(res)
    assert isinstance(fc, FieldCollection) and [f.label for f in fc] == ["phi", "u"]
    np.testing.assert_array_equal(fc.data, res.final_state)
    assert fc.grid.axes == ["r", "z"]
    path = export_pde_storage(res, tmp_path / "storage.h5")
    back = FileStorage(path)
    np.testing.assert_array_equal(back.times, res.snapshot_t)
    assert len(back) == len(res.snapshots)
    for i, state in enumerate(back):
        np.testing.assert_array_equal(state.data, np.asarray(res.snapshots[i], float))
    assert back[0].grid == fc.grid


def _xdmf_contour_area(output, t_index: int) -> tuple[float, list[str]]:
    """Area of the surface of revolution of the phi = 0 contour of VTK's reading."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    grid = output
    names = [grid.GetPointData().GetArrayName(i)
             for i in range(grid.GetPointData().GetNumberOfArrays())]
    grid.GetPointData().SetActiveScalars("phi")
    contour = vtk.vtkContourFilter()
    contour.SetInputData(grid)
    contour.SetValue(0, 0.0)
    contour.Update()
    lines = contour.GetOutput()
    pts = vtk_to_numpy(lines.GetPoints().GetData()).astype(float)
    conn = vtk_to_numpy(lines.GetLines().GetConnectivityArray())
    a, b = pts[conn[0::2]], pts[conn[1::2]]
    length = np.linalg.norm(b - a, axis=1)
    return float(np.sum(2 * math.pi * 0.5 * (a[:, 0] + b[:, 0]) * length)), names


def test_vtk_xdmf_reader_reads_every_step_and_the_area(two_phase):
    res = load_result(two_phase)
    reader = vtk.vtkXdmfReader()
    reader.SetFileName(str(two_phase / "result.xmf"))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    times = info.Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_allclose(times, res.snapshot_t, rtol=1e-15)
    reader.UpdateTimeStep(times[-1])
    out = reader.GetOutputDataObject(0)
    from vtkmodules.util.numpy_support import vtk_to_numpy

    pts = vtk_to_numpy(out.GetPoints().GetData())
    assert np.allclose(pts[:, 0].reshape(25, 64)[:, 0], res.grid["axis_0"], atol=1e-6)
    assert np.allclose(pts[:, 1].reshape(25, 64)[0], res.grid["axis_1"], atol=1e-6)
    phi = vtk_to_numpy(out.GetPointData().GetArray("phi")).reshape(25, 64)
    np.testing.assert_array_equal(phi, res.snapshots[-1][0])
    area, names = _xdmf_contour_area(out, -1)
    assert set(names) == {"phi", "u"}
    assert area == pytest.approx(res.summary["area"], rel=0.01)


@pytest.mark.parametrize("fmt", ["vtp", "vtu", "ply", "stl", "obj"])
def test_export_writes_a_mesh_that_reopens_with_the_area(two_phase, fmt, capsys):
    out = two_phase / f"check.{fmt}"
    assert cli.main(["export", str(two_phase), "--format", fmt, "--out", str(out)]) == 0
    res = load_result(two_phase)
    if fmt == "vtp":
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(out))
        reader.Update()
        poly = reader.GetOutput()
        mass = vtk.vtkMassProperties()
        mass.SetInputData(poly)
        mass.Update()
        area = mass.GetSurfaceArea()
        data = {poly.GetPointData().GetArrayName(i) for i in
                range(poly.GetPointData().GetNumberOfArrays())}
        n = poly.GetNumberOfPoints()
    else:
        mesh = meshio.read(out)
        pts, tri = mesh.points, mesh.cells_dict["triangle"]
        area = 0.5 * np.linalg.norm(np.cross(pts[tri[:, 1]] - pts[tri[:, 0]],
                                             pts[tri[:, 2]] - pts[tri[:, 0]]), axis=1).sum()
        data, n = set(mesh.point_data), len(pts)
    assert area == pytest.approx(res.summary["area"], rel=0.01)
    if fmt in ("vtp", "vtu", "ply"):
        assert {"mean_curvature", "composition"} <= data and n > 1000
    out.unlink()


def test_export_of_a_snapshot_and_bad_format(two_phase, tmp_path, capsys):
    assert cli.main(["export", str(two_phase), "--snapshot", "0", "--format", "ply",
                     "--out", str(tmp_path / "s.ply")]) == 0
    mesh = meshio.read(tmp_path / "s.ply")
    assert mesh.point_data["mean_curvature"].mean() > 0  # a convex prolate: H > 0
    assert cli.main(["export", str(two_phase), "--snapshot", "99", "--out",
                     str(tmp_path / "s.vtp")]) == 2
    assert "no snapshot 99" in capsys.readouterr().err


def test_a_3d_result_opens_with_its_axes_in_order(scene_factory, tmp_path):
    """3D: xarray names (t, x, y, z); VTK's XDMF points put the prolate's long axis on
    z, and its phi = 0 isosurface and the exported mesh have the summary's area."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    out = tmp_path / "3d"
    cells = (32, 32, 44)
    summary = run(scene_factory("3d", cells, eps=0.26, initial="prolate", v=0.9,
                                grid={"box": [3.6, 3.6, 5.0]}, dynamics={"max_steps": 2},
                                output={"every": 1, "progress": False}), out)
    res = load_result(out)
    ds = open_result(out)
    assert ds.phi.dims == ("t", "x", "y", "z") and ds.phi.shape == (3, *cells)
    reader = vtk.vtkXdmfReader()
    reader.SetFileName(str(out / "result.xmf"))
    reader.UpdateInformation()
    reader.UpdateTimeStep(res.snapshot_t[-1])
    grid = reader.GetOutputDataObject(0)
    pts = vtk_to_numpy(grid.GetPoints().GetData()).reshape(*cells, 3)
    np.testing.assert_allclose(pts[:, 0, 0, 0], res.grid["axis_0"], atol=1e-6)
    np.testing.assert_allclose(pts[0, 0, :, 2], res.grid["axis_2"], atol=1e-6)
    grid.GetPointData().SetActiveScalars("phi")
    contour = vtk.vtkContourFilter()
    contour.SetInputData(grid)
    contour.SetValue(0, 0.0)
    mass = vtk.vtkMassProperties()
    mass.SetInputConnection(contour.GetOutputPort())
    mass.Update()
    assert mass.GetSurfaceArea() == pytest.approx(summary["area"], rel=0.01)  # 0.46 %
    assert cli.main(["export", str(out), "--out", str(tmp_path / "s.vtu"),
                     "--format", "vtu"]) == 0
    mesh = meshio.read(tmp_path / "s.vtu")
    z = mesh.points[:, 2]
    assert np.ptp(z) > 1.8 * np.ptp(mesh.points[:, 0])  # prolate along z
    assert "mean_curvature" in mesh.point_data


def test_a_format_1_result_resumes_into_the_new_layout(tmp_path, capsys):
    import shutil

    d = tmp_path / "old"
    shutil.copytree(LEGACY, d)
    old = load_result(d)
    assert cli.main(["run", "--resume", str(d), "--set", "dynamics.max_steps=5",
                     "--quiet"]) == 0
    new = load_result(d)
    assert new.attrs["format"] == FORMAT and new.summary["steps"] == 5
    np.testing.assert_array_equal(new.series["energy"][:4], old.series["energy"])
    np.testing.assert_array_equal(np.asarray(new.snapshots)[:4], np.asarray(old.snapshots))
    assert list(new.snapshot_step) == [0, 1, 2, 3, 4, 5]
