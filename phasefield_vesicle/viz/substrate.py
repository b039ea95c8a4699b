"""The substrate plane of a stored adhesion scene, drawn in meridian and 3D panels."""

from __future__ import annotations

import numpy as np

from ..io.results import Result


def substrate_plane(result: Result) -> tuple[int, float] | None:
    """(axis, height) of the scene's substrate (axis 0, 1, 2 = x, y, z; the axisymmetric
    grid's is z), or None without one; the default height is re-derived from the
    initial shape as scene.py does (the scene is the result's, ``Result.scene``)."""
    from ..scene import substrate_axis, substrate_height
    from ..shapes import initial_meridian

    text = result.attrs.get("scene_toml")
    if not text or "[substrate]" not in str(text):
        return None
    scene = result.scene()
    if scene.substrate is None:
        return None
    m = scene.membrane
    meridian, _ = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)
    axis = 2 if scene.scene.geometry == "axisymmetric" else substrate_axis(scene)
    return axis, substrate_height(scene, meridian)[0]


def draw_plane_2d(ax, height: float, bottom: float) -> None:
    """The substrate of a meridian panel: its line and the solid below it."""
    ax.axhspan(bottom, height, color="0.55", alpha=0.45, lw=0, zorder=0.5)
    ax.axhline(height, color="0.25", lw=1.2, zorder=0.6)


def draw_plane_3d(ax, axis: int, height: float, half_width: float) -> None:
    """The substrate of a 3D panel: a translucent square normal to ``axis``."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    s = half_width
    square = np.array([[-s, -s], [s, -s], [s, s], [-s, s]])
    corners = np.insert(square, axis, height, axis=1)
    ax.add_collection3d(Poly3DCollection([corners], facecolors=(0.5, 0.5, 0.5, 0.35),
                                         edgecolors="0.3"))
