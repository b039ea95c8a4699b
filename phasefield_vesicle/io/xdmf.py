"""The XDMF (version 2) sidecar ``result.xmf``: a temporal collection of the snapshots,
every field on the grid's points, for ParaView's "XDMF Reader" and VTK's vtkXdmfReader.

The points are listed explicitly (``grid.h5:/points``, in the arrays' C order) because
XDMF's rectilinear meshes take the fastest array axis as X: the state arrays are
(r, z) and (x, y, z) with the last axis fastest, and would appear with X and Z swapped.
"""

from __future__ import annotations

import numpy as np

from .layout import segment_name


def points(coordinates: dict[str, np.ndarray]) -> np.ndarray:
    """Cell centres (n, 3) in the arrays' order; axisymmetric (r, z) -> (r, z, 0)."""
    mesh = np.meshgrid(*coordinates.values(), indexing="ij")
    xyz = [m.ravel() for m in mesh]
    if len(xyz) == 2:
        xyz.append(np.zeros_like(xyz[0]))
    return np.stack(xyz, axis=1).astype(np.float32)


def sidecar(geometry: str, fields: list[str], snapshots: list[tuple[int, float]],
            cells: tuple[int, ...]) -> str:
    """The XDMF text for the listed (step, t) snapshots."""
    dims = " ".join(map(str, cells if len(cells) == 3 else (1, *cells)))
    n = int(np.prod(cells))
    grids = []
    for step, t in snapshots:
        attributes = "".join(
            f'      <Attribute Name="{name}" AttributeType="Scalar" Center="Node">\n'
            f'        <DataItem Dimensions="{dims}" NumberType="Float" Precision="4" '
            f'Format="HDF">{segment_name(step)}:/{name}</DataItem>\n'
            "      </Attribute>\n" for name in fields)
        grids.append(
            f'    <Grid Name="step {step}" GridType="Uniform">\n'
            f'      <Time Value="{t!r}"/>\n'
            f'      <Topology TopologyType="3DSMesh" Dimensions="{dims}"/>\n'
            '      <Geometry GeometryType="XYZ">\n'
            f'        <DataItem Dimensions="{n} 3" NumberType="Float" Precision="4" '
            'Format="HDF">grid.h5:/points</DataItem>\n'
            "      </Geometry>\n"
            f"{attributes}"
            "    </Grid>\n")
    return ('<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
            '<Xdmf Version="2.0">\n  <Domain>\n'
            f'  <Grid Name="{geometry} phase field" GridType="Collection" '
            'CollectionType="Temporal">\n'
            + "".join(grids) + "  </Grid>\n  </Domain>\n</Xdmf>\n")
