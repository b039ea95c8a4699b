"""The phi = 0 surface of a state as a triangle mesh with per-vertex data.

3D: the marching-cubes isosurface projected onto phi = 0 (analysis/surface.py).
Axisymmetric: the meridians of phi = 0 revolved about the z axis in ``segments``
steps; a meridian end on the axis becomes one pole vertex. Per vertex: the mean
curvature H = (k1 + k2)/2 of the level set (positive on a sphere, the convention of
eq. 12) and, with two phases, the composition u.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from .interpolate import PeriodicInterpolant, sample_on_surface
from .surface import _meridians, isosurface


@dataclass
class SurfaceMesh:
    """Vertices (n, 3), triangles (m, 3) and named per-vertex arrays."""

    points: np.ndarray
    triangles: np.ndarray
    point_data: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def area(self) -> float:
        a, b, c = (self.points[self.triangles[:, i]] for i in range(3))
        return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def surface_mesh(grid, state: np.ndarray, segments: int = 96) -> SurfaceMesh:
    """The phi = 0 surface of ``state`` (phi[, u]) on ``grid`` as a :class:`SurfaceMesh`."""
    phi = np.asarray(state[0], dtype=float)
    if grid.geometry == "axisymmetric":
        meridians, interp = _meridians(grid, phi)
        pieces = [_revolve(m.nodes, m.kind == "loop", segments) for m in meridians]
        if not pieces:
            raise ValueError("the state has no phi = 0 surface")
        points, triangles, start = [], [], 0
        for p, t in pieces:
            points.append(p)
            triangles.append(t + start)
            start += len(p)
        points, triangles = np.concatenate(points), np.concatenate(triangles)
        rz = np.column_stack([np.hypot(points[:, 0], points[:, 1]), points[:, 2]])
        k_mer, k_par = interp.curvatures(rz[:, 0], rz[:, 1])
        mean = 0.5 * (k_mer + k_par)
    else:
        points, triangles = isosurface(grid, phi)
        rz = points
        mean, _ = PeriodicInterpolant(grid, phi).curvatures(points)
    data = {"mean_curvature": np.asarray(mean, dtype=float)}
    if len(state) > 1:
        u = sample_on_surface(grid, np.asarray(state[1], dtype=float), rz, order=1)
        data["composition"] = np.clip(u, -1.0, 1.0)
    return SurfaceMesh(np.asarray(points, float), np.asarray(triangles, np.int64), data)


def _revolve(nodes: np.ndarray, closed: bool, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Rings of ``segments`` vertices about z for each meridian node (one vertex where
    the node is on the axis); triangles between consecutive rings, outward-facing."""
    angle = 2 * np.pi * np.arange(segments) / segments
    on_axis = nodes[:, 0] <= 1e-12
    rings, points, start = [], [], 0
    for (r, z), pole in zip(nodes, on_axis, strict=True):
        count = 1 if pole else segments
        ring = np.arange(start, start + count)
        rings.append(ring)
        if pole:
            points.append([[0.0, 0.0, z]])
        else:
            points.append(np.column_stack([r * np.cos(angle), r * np.sin(angle),
                                           np.full(segments, z)]))
        start += count
    pairs = list(itertools.pairwise(rings))
    if closed:
        pairs.append((rings[-1], rings[0]))
    tris = []
    nxt = np.roll(np.arange(segments), -1)
    for a, b in pairs:
        if len(a) > 1 and len(b) > 1:
            tris += [np.column_stack([a, a[nxt], b]), np.column_stack([b, a[nxt], b[nxt]])]
        elif len(a) > 1:  # b is a pole
            tris.append(np.column_stack([a, a[nxt], np.full(segments, b[0])]))
        elif len(b) > 1:  # a is a pole
            tris.append(np.column_stack([np.full(segments, a[0]), b[nxt], b]))
    return np.concatenate(points), np.concatenate(tris).astype(np.int64)
