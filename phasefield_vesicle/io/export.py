"""``phasefield-vesicle export``: the phi = 0 surface of a stored state as a mesh file.

``.vtu``, ``.ply``, ``.stl``, ``.obj`` through meshio (the ``mesh`` extra), ``.vtp``
through VTK's vtkXMLPolyDataWriter (meshio does not write it). VTK formats and PLY carry
the per-vertex ``mean_curvature`` (and ``composition``); STL and OBJ hold the geometry
only. The file is written under a temporary name and renamed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.mesh import SurfaceMesh, surface_mesh
from ..errors import ResultError, UsageError
from .atomic import atomic_path
from .layout import MESH_FORMATS
from .results import Result


def export_surface(result: Result, path: str | Path, snapshot: int | None = None) -> Path:
    """Write the phi = 0 surface of snapshot ``snapshot`` (default: the final state)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in MESH_FORMATS:
        raise UsageError(f"{path}: unknown mesh format (choose one of "
                         f"{', '.join(MESH_FORMATS)})")
    if result.attrs.get("model") == "sharp":
        raise ResultError(f"{result.path}: a sharp result holds meridians, not fields")
    state = result.state(snapshot)
    try:
        mesh = surface_mesh(result.grid_backend(), np.asarray(state, dtype=float))
    except ValueError as err:
        raise ResultError(f"{result.path}: {err}") from None
    with atomic_path(path) as tmp:
        (_write_vtp if fmt == "vtp" else _write_meshio)(mesh, tmp, fmt)
    return path


def _write_meshio(mesh: SurfaceMesh, path: Path, fmt: str) -> None:
    try:
        import meshio
    except ImportError:
        raise UsageError("mesh export needs meshio: pip install 'phasefield-vesicle[mesh]'") \
            from None
    data = {} if fmt in ("stl", "obj") else mesh.point_data
    options = {"binary": True} if fmt == "stl" else {}
    meshio.write(path, meshio.Mesh(mesh.points, [("triangle", mesh.triangles)],
                                   point_data=data), file_format=fmt, **options)


def _write_vtp(mesh: SurfaceMesh, path: Path, fmt: str) -> None:
    try:
        from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
        from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter
    except ImportError:
        raise UsageError("vtp export needs vtk: pip install 'phasefield-vesicle[mesh]'") \
            from None
    poly = vtkPolyData()
    points = vtkPoints()
    points.SetData(numpy_to_vtk(np.ascontiguousarray(mesh.points), deep=True))
    poly.SetPoints(points)
    cells = vtkCellArray()
    offsets = np.arange(0, 3 * len(mesh.triangles) + 1, 3, dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
                  numpy_to_vtkIdTypeArray(mesh.triangles.ravel().astype(np.int64), deep=True))
    poly.SetPolys(cells)
    for name, values in mesh.point_data.items():
        array = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
        array.SetName(name)
        poly.GetPointData().AddArray(array)
    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(poly)
    if not writer.Write():
        raise OSError(f"{path}: VTK could not write the file")
