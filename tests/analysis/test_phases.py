"""Domain measures on the phi = 0 surface: the area fraction of u > 0 from the exact
zero crossings, against a spherical cap (fraction (1 - cos theta_b) / 2)."""

from __future__ import annotations

import numpy as np

from phasefield_vesicle.analysis.phases import positive_area_fraction, positive_length_fraction


def test_meridian_fraction_counts_the_segment_up_to_the_crossing():
    """On 40 nodes (ds = 0.08) a cap boundary between nodes: the node count misses by
    about ds / 2 of the boundary's circumference, the crossing split by O(ds^2)."""
    theta_b = 1.0
    s = np.linspace(0.0, np.pi, 40)
    r, u = np.sin(s), np.cos(s) - np.cos(theta_b)
    exact = (1 - np.cos(theta_b)) / 2
    by_nodes = np.trapezoid(np.where(u > 0, r, 0.0), s) / np.trapezoid(r, s)
    split = positive_length_fraction(s, r, u)
    assert abs(split - exact) < 2e-3 * exact
    assert abs(by_nodes - exact) > 10 * abs(split - exact)
    fine = np.linspace(0.0, np.pi, 80)
    finer = positive_length_fraction(fine, np.sin(fine), np.cos(fine) - np.cos(theta_b))
    assert np.log2(abs(split - exact) / abs(finer - exact)) > 1.7


def _subdivide(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split each triangle into four, the new vertices pushed onto the unit sphere."""
    cache, vlist, out = {}, list(verts), []

    def mid(i, j):
        key = (min(i, j), max(i, j))
        if key not in cache:
            p = vlist[i] + vlist[j]
            vlist.append(p / np.linalg.norm(p))
            cache[key] = len(vlist) - 1
        return cache[key]

    for a, b, c in faces:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        out += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
    return np.array(vlist), np.array(out)


def test_mesh_fraction_splits_the_triangles_the_zero_line_crosses():
    """An octahedron refined five times on the unit sphere, u = z - z0: the cap's
    fraction (1 - z0) / 2 to the flat mesh's O(h^2)."""
    verts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                     float)
    faces = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                      [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    z0, errors = 0.37, []
    for _ in range(5):
        verts, faces = _subdivide(verts, faces)
        fraction = positive_area_fraction(verts, faces, verts[:, 2] - z0)
        errors.append(abs(fraction - (1 - z0) / 2))
    assert errors[-1] < 1e-3
    assert np.log2(errors[-2] / errors[-1]) > 1.5
