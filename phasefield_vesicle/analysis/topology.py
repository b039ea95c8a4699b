"""Topology of the phi = 0 surface, cheap enough to watch at every recorded step.

* Axisymmetric: the marching-squares meridian in the half plane r >= 0 splits into arcs
  from axis to axis (each a closed surface of revolution of genus 0, two axis crossings)
  and loops off the axis (each a torus). Euler characteristic chi = 2 per arc, 0 per loop.
* 3D: the region X = {phi > 0} (26-connected) and its complement (6-connected) in the
  box. Every piece of the surface separates one piece of X from one of the complement
  and their adjacency is a tree, so components = n(X) + n(complement) - 1, and the
  surface bounding a solid has chi = 2 chi(X) (a ball 1 -> 2, a solid torus 0 -> 0).

A change of these numbers between two steps is a change of topology (pinch-off, fusion,
a hole opening), which the run reports as an event (run.py).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import ndimage
from skimage.measure import euler_number

from .surface import _half_plane_pieces, _raw_contours


@dataclass(frozen=True)
class Topology:
    """Closed pieces of the phi = 0 surface, its Euler characteristic and (meridian
    only) its crossings of the axis."""

    components: int
    euler: int
    axis_crossings: int | None = None

    def as_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


def topology(grid, phi: np.ndarray) -> Topology:
    """The :class:`Topology` of phi = 0 on a cylindrical or periodic 3D grid."""
    if grid.geometry == "axisymmetric":
        return _meridian_topology(grid, phi)
    return _surface_topology(np.asarray(phi) > 0)


def _meridian_topology(grid, phi: np.ndarray) -> Topology:
    kinds = [kind for c in _raw_contours(grid, phi) for kind, raw in _half_plane_pieces(c)
             if len(raw) >= 3]
    arcs, loops = kinds.count("arc"), kinds.count("loop")
    return Topology(components=arcs + loops, euler=2 * arcs, axis_crossings=2 * arcs)


def _surface_topology(inside: np.ndarray) -> Topology:
    n_inside = ndimage.label(inside, structure=np.ones((3, 3, 3)))[1]
    n_outside = ndimage.label(~inside)[1]
    components = n_inside + n_outside - 1 if n_inside else 0
    return Topology(components=components, euler=2 * int(euler_number(inside, 3)))


__all__ = ["Topology", "topology"]
