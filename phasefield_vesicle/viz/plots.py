"""Figures of stored results: the final shape and the energy over time (Agg, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..io.results import Result, load_result
from .substrate import draw_plane_2d, draw_plane_3d, substrate_plane


def plain(text: object) -> str:
    """``text`` shown as it is: a ``$`` starts no mathtext (a scene name is a label)."""
    return str(text).replace("$", r"\$")


def meridian_axes(ax, result: Result, state: np.ndarray, title: str = "") -> None:
    """phi on the (r, z) half-plane mirrored to -r, with the phi = 0 meridian: black for
    one phase, coloured by the composition u (with a colourbar) for two."""
    axes = result.coordinates
    r, z = axes["r"], axes["z"]
    phi = state[0]
    rr = np.concatenate([-r[::-1], r])
    full = np.concatenate([phi[::-1], phi], axis=0)
    ax.imshow(full.T, origin="lower", extent=(rr[0], rr[-1], z[0], z[-1]), cmap="Greys",
              vmin=-1.5, vmax=1.5, alpha=0.35, interpolation="bilinear")
    if len(state) > 1:
        composition_meridian(ax, result.grid_backend(), state)
    else:
        ax.contour(rr, z, full.T, levels=[0.0], colors="k", linewidths=1.6)
    plane = substrate_plane(result)
    if plane is not None:
        draw_plane_2d(ax, plane[1], float(z[0]))
        ax.set_ylim(z[0], z[-1])
    ax.set_aspect("equal")
    ax.set_xlabel("r / R0")
    ax.set_ylabel("z / R0")
    ax.set_title(title)


def _figure(value) -> str:
    """A summary number for a title, '?' where the summary holds none (or something else)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return "?"
    try:
        return f"{float(value):.4f}"
    except OverflowError:  # an integer beyond the floats
        return "?"


def composition_meridian(ax, grid, state: np.ndarray) -> None:
    """The phi = 0 meridian (mirrored) coloured by u, with a colourbar naming the phases."""
    from matplotlib.collections import LineCollection

    from .movie import COMPOSITION_CMAP, _axisymmetric_frame

    norm = matplotlib.colors.Normalize(-1, 1)
    curves, values = _axisymmetric_frame(grid, state, True)
    for curve, vals in zip(curves, values, strict=True):
        seg = np.stack([curve[:-1], curve[1:]], axis=1)
        lc = LineCollection(seg, cmap=COMPOSITION_CMAP, norm=norm, linewidths=3.0,
                            capstyle="round")
        lc.set_array(0.5 * (vals[:-1] + vals[1:]))
        ax.add_collection(lc)
    composition_colorbar(ax, norm)


def composition_colorbar(ax, norm) -> None:
    from .movie import COMPOSITION_CMAP

    sm = plt.cm.ScalarMappable(norm=norm, cmap=COMPOSITION_CMAP)
    cb = ax.figure.colorbar(sm, ax=ax, shrink=0.7, pad=0.02)
    cb.set_label("u (+1 phase A, -1 phase B)")


def draw_mesh(ax, verts: np.ndarray, faces: np.ndarray, values: np.ndarray | None = None,
              cmap=None, norm=None) -> None:
    """A triangle mesh on 3D axes, shaded by a fixed light; coloured by vertex ``values``
    (e.g. the composition u) through ``cmap`` and ``norm``, or plain orange."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-300
    light = np.array([0.4, -0.5, 0.75]) / np.linalg.norm([0.4, -0.5, 0.75])
    shade = 0.35 + 0.65 * np.abs(normal @ light)
    if values is None:
        colors = plt.cm.Oranges(0.3 + 0.5 * shade)
    else:
        colors = cmap(norm(values[faces].mean(axis=1)))
    colors[:, :3] *= shade[:, None]
    ax.add_collection3d(Poly3DCollection(tri, facecolors=colors, edgecolor="none"))


def surface_axes(ax, result: Result, state: np.ndarray, title: str = "") -> None:
    """The phi = 0 isosurface of a 3D result, coloured by composition if it has one."""
    from ..analysis.interpolate import sample_on_surface
    from ..analysis.surface import isosurface

    grid = result.grid_backend()
    verts, faces = isosurface(grid, state[0])
    if len(state) > 1:
        norm = matplotlib.colors.Normalize(-1, 1)
        u = np.clip(sample_on_surface(grid, state[1], verts, order=1), -1, 1)
        draw_mesh(ax, verts, faces, u, plt.cm.coolwarm, norm)
        composition_colorbar(ax, norm)
    else:
        draw_mesh(ax, verts, faces)
    for axis, name in zip("xyz", ("x / R0", "y / R0", "z / R0"), strict=True):
        getattr(ax, f"set_{axis}label")(name)
    lim = np.abs(verts).max()
    plane = substrate_plane(result)
    if plane is not None:
        draw_plane_3d(ax, *plane, lim)
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-lim, lim)
    ax.set_box_aspect((1, 1, 1))
    ax.set_title(title)


def energy_axes(ax, result: Result) -> None:
    s = result.series
    t, e = s.get("t"), s.get("energy")
    if t is None or e is None or len(t) < 2:
        ax.text(0.5, 0.5, "no energy series", ha="center", transform=ax.transAxes)
        return
    keep = t > 0
    ax.semilogx(t[keep], e[keep], "C0.-", ms=3, label="E (diffuse)")
    ax.set_xlabel("t / tau")
    ax.set_ylabel("E_diffuse")
    rate = s.get("rate")
    if rate is not None:
        twin = ax.twinx()
        twin.loglog(t[keep], rate[keep], "C3--", lw=1, label="dissipation rate")
        twin.set_ylabel("|dE/dt| / |E|", color="C3")
    ax.set_title("relaxation")


def plot_snapshots(directory: str | Path, count: int, out: str | Path | None = None) -> Path:
    """PNG of ``count`` stored snapshots, evenly spread in time, side by side."""
    directory = Path(directory)
    result = load_result(directory)
    if result.snapshots is None or not len(result.snapshots):
        from ..errors import ResultError

        raise ResultError(f"{result.path}: holds no snapshots")
    picks = np.unique(np.linspace(0, len(result.snapshots) - 1, count).round().astype(int))
    three_d = result.attrs.get("geometry") == "3d"
    fig = plt.figure(figsize=(3.2 * len(picks), 3.6))
    for n, i in enumerate(picks):
        state = np.asarray(result.state(int(i)), dtype=float)
        title = f"t = {result.snapshot_t[i]:.3g}"
        if three_d:
            ax = fig.add_subplot(1, len(picks), n + 1, projection="3d")
            surface_axes(ax, result, state, title)
            ax.set_axis_off()
        else:
            meridian_axes(fig.add_subplot(1, len(picks), n + 1), result, state, title)
    fig.suptitle(plain(result.summary.get("scene", directory.name)))
    fig.tight_layout()
    out = Path(out) if out else directory / "snapshots.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_result(directory: str | Path, out: str | Path | None = None) -> Path:
    """PNG of the final shape (meridian or surface) beside the energy over time."""
    directory = Path(directory)
    result = load_result(directory)
    if result.attrs.get("model") == "sharp":
        from ..sharp import plot_result as plot_sharp

        out = Path(out) if out else directory / "shape.png"
        plot_sharp(directory, out)
        return out
    out = Path(out) if out else directory / "shape.png"
    state = result.state()
    summ = result.summary
    title = (f"{plain(str(summ.get('scene', '')))}  E(phi = 0) = "
             f"{_figure(summ.get('energy'))}, v = {_figure(summ.get('reduced_volume'))}")
    fig = plt.figure(figsize=(10, 5))
    if result.attrs.get("geometry") == "3d":
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        surface_axes(ax, result, state, title)
    else:
        ax = fig.add_subplot(1, 2, 1)
        meridian_axes(ax, result, state, title)
    energy_axes(fig.add_subplot(1, 2, 2), result)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
