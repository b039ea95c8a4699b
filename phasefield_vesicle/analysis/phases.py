"""Two-phase measures of a phase-field state on its sharp surface phi = 0: where the
domain boundaries u = 0 lie, their length, the area fraction of phase A, and the sharp
energy (bending with k(u), C(u) sampled on the surface, plus sigma x boundary length,
plus the Gaussian term where kG differs between the phases)."""

from __future__ import annotations

import numpy as np

from ..model.composition import interpolate, smoothstep
from .interpolate import sample_on_surface
from .surface import SurfaceMeasures, measure_3d, measure_axisymmetric


def _crossings(x: np.ndarray, y: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Values of y where f changes sign along a polyline (linear interpolation)."""
    i = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0]
    t = f[i] / (f[i] - f[i + 1])
    return y[i] + t * (y[i + 1] - y[i])


def isoline_length(vertices: np.ndarray, faces: np.ndarray, values: np.ndarray) -> float:
    """Length of the zero line of vertex ``values`` on a triangle mesh."""
    tri = vertices[faces]
    val = values[faces]
    total = 0.0
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        # the segment joining the crossings on edges (a, b) and (a, c), when both cross
        cross = (val[:, a] * val[:, b] < 0) & (val[:, a] * val[:, c] < 0)
        va, vb, vc = val[cross, a], val[cross, b], val[cross, c]
        pa, pb, pc = tri[cross, a], tri[cross, b], tri[cross, c]
        p1 = pa + (va / (va - vb))[:, None] * (pb - pa)
        p2 = pa + (va / (va - vc))[:, None] * (pc - pa)
        total += float(np.linalg.norm(p1 - p2, axis=1).sum())
    return total


def positive_length_fraction(s: np.ndarray, r: np.ndarray, f: np.ndarray) -> float:
    """Fraction of the area int 2 pi r ds of a meridian where f > 0, with f and r linear
    on each segment and the crossings where f changes sign (not at the nodes: counting
    whole segments misses by up to half a segment per boundary, 1e-3 of the area at
    the default sampling)."""
    ds = np.diff(s)
    whole = 0.5 * (r[1:] + r[:-1]) * ds
    a, b = f[:-1], f[1:]
    t = np.where(a != b, a / np.where(a != b, a - b, 1.0), 0.0)  # crossing at s_i + t ds
    rc = r[:-1] + t * (r[1:] - r[:-1])
    head = 0.5 * (r[:-1] + rc) * t * ds  # the part from node i to the crossing
    part = np.where((a > 0) & (b > 0), whole, 0.0)
    part = np.where((a > 0) & (b <= 0), head, part)
    part = np.where((a <= 0) & (b > 0), whole - head, part)
    return float(part.sum() / whole.sum())


def positive_area_fraction(vertices: np.ndarray, faces: np.ndarray, values: np.ndarray) -> float:
    """Fraction of a triangle mesh's area where the linear interpolant of vertex
    ``values`` is positive: a triangle with one vertex of the other sign splits at the
    zero line into a corner triangle of area fraction t_b t_c (t the crossings along the
    corner's two edges) and the rest."""
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    val = values[faces]
    pos = val > 0
    n = pos.sum(axis=1)
    inside = np.where(n == 3, area, 0.0)
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        lone = (pos[:, a] != pos[:, b]) & (pos[:, a] != pos[:, c])
        va, vb, vc = val[lone, a], val[lone, b], val[lone, c]
        corner = area[lone] * (va / (va - vb)) * (va / (va - vc))
        inside[lone] = np.where(pos[lone, a], corner, area[lone] - corner)
    return float(inside.sum() / area.sum())


def gaussian_energy(m: SurfaceMeasures, us: np.ndarray, moduli: tuple[float, float]) -> float:
    """int kG(u) K dA along a measured meridian with samples ``us`` of u, by the
    integration by parts of model/gaussian.py: 4 pi kG_B + (kG_A - kG_B) 2 pi [h(0) + h(L)
    + int n_z dh/ds ds], n_z = -cos psi (psi = pi at the top pole, where s starts)."""
    h = smoothstep(us)[0]
    boundary = float(np.trapezoid(-np.cos(m.psi) * np.gradient(h, m.s), m.s))
    return float(4 * np.pi * moduli[1]
                 + 2 * np.pi * (moduli[0] - moduli[1]) * (h[0] + h[-1] + boundary))


def measure_phases(grid, state: np.ndarray, phases, eps: float) -> tuple[SurfaceMeasures, dict]:
    """Surface measures with k(u), C(u), and the domain figures of a (phi, u) state."""
    u = state[1]
    k = interpolate(tuple(phases.bending_modulus), u)[0]
    c = interpolate(tuple(phases.spontaneous_curvature), u)[0]
    if grid.geometry == "axisymmetric":
        m = measure_axisymmetric(grid, state[0], bending_modulus=k, spontaneous_curvature=c)
        us = sample_on_surface(grid, u, np.stack([m.r, m.z], axis=1))
        radii = _crossings(m.s, m.r, us)
        fraction = positive_length_fraction(m.s, m.r, us)
        length = float(2 * np.pi * radii.sum())
        extra = {"boundary_radius": float(radii[0]) if len(radii) else None,
                 "boundary_radii": radii.tolist()}
        if phases.gaussian_modulus[0] != phases.gaussian_modulus[1]:
            extra["energy_gaussian"] = gaussian_energy(m, us, tuple(phases.gaussian_modulus))
    else:
        m = measure_3d(grid, state[0], bending_modulus=k, spontaneous_curvature=c)
        uv = sample_on_surface(grid, u, m.vertices)
        fraction = positive_area_fraction(m.vertices, m.faces, uv)
        length = isoline_length(m.vertices, m.faces, uv)
        extra = {}
    return m, {"fraction": fraction, "line_length": length,
               "energy_line": phases.line_tension * length, **extra}


def neck_radius_estimate(grid, phi: np.ndarray) -> float | None:
    """Cheap per-step neck detector on the cylindrical grid: the outer radius r(z) of
    phi > 0 on every row z (linear interpolation of the phi = 0 crossing), and its
    smallest interior local minimum between two larger maxima; None if r(z) has none.
    (The accurate neck of a stored state is ``measure_axisymmetric(...).neck_radius``.)"""
    if grid.geometry != "axisymmetric":
        return None
    r = grid.r
    inside = phi > 0
    rows = np.nonzero(inside.any(axis=0))[0]
    if len(rows) < 3:
        return None
    radius = np.empty(len(rows))
    for n, j in enumerate(rows):
        col = phi[:, j]
        i = int(np.nonzero(col > 0)[0].max())
        if i == len(r) - 1:
            radius[n] = r[-1]
        else:
            radius[n] = r[i] + col[i] / (col[i] - col[i + 1]) * (r[i + 1] - r[i])
    best = None
    for n in range(1, len(radius) - 1):
        if radius[n] <= radius[n - 1] and radius[n] <= radius[n + 1]:
            left, right = radius[:n].max(), radius[n + 1:].max()
            if left > radius[n] * 1.05 and right > radius[n] * 1.05:
                best = radius[n] if best is None else min(best, radius[n])
    return None if best is None else float(best)
