"""Movies of stored runs: ``phasefield-vesicle movie DIR [--out FILE.mp4|FILE.gif]``.

One frame per stored snapshot (evenly thinned to at most ``max_frames``), headless (Agg):

* axisymmetric runs: the meridian section (phi mirrored to -r, the phi = 0 curve drawn
  thick) beside the shaded surface of revolution of that curve;
* 3D runs: the shaded phi = 0 surface (marching cubes);
* both: the energy over time with the current frame marked; time and energy in the title.

Colour: two-phase runs by the composition u on the membrane (phase A, u = +1, red;
phase B, u = -1, blue); one-phase runs by the mean curvature H of the phi = 0 surface
(H = 1 on the unit sphere), on a colour scale fixed over the whole movie.

``.mp4`` is encoded by the ffmpeg of the ``imageio-ffmpeg`` package (the ``movie``
extra: ``pip install "phasefield-vesicle[movie]"``); ``.gif`` needs only matplotlib
(PillowWriter). The file is written under a temporary name and renamed when complete,
so an interrupted movie never replaces a good one.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.animation as animation
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import LightSource, Normalize

from ..errors import ResultError, UsageError
from ..io.results import Result, load_result
from .plots import plain
from .substrate import draw_plane_2d, draw_plane_3d, substrate_plane

FORMATS = (".mp4", ".gif")
COMPOSITION_CMAP = "coolwarm"  # u = -1 blue (phase B) .. u = +1 red (phase A)
CURVATURE_CMAP = "viridis"


def ffmpeg_available() -> bool:
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


def default_movie_path(directory: str | Path) -> Path:
    """``DIR/movie.mp4`` where ffmpeg is installed, else ``DIR/movie.gif``."""
    return Path(directory) / ("movie.mp4" if ffmpeg_available() else "movie.gif")


@dataclass
class Frame:
    """What one frame draws, computed before any drawing (so limits are global)."""

    index: int
    t: float
    step: int
    energy: float
    curves: list[np.ndarray]  # axisymmetric: closed (r, z) curves of the mirrored field
    colours: list[np.ndarray]  # value on each curve point (u or H)
    verts: np.ndarray | None = None  # 3D mesh
    faces: np.ndarray | None = None
    vertex_values: np.ndarray | None = None


# --------------------------------------------------------------------------- geometry




def _axisymmetric_frame(grid, state: np.ndarray, two_phase: bool):
    """Closed curves of phi = 0 in the mirrored (r, z) plane, and u or H on them."""
    from skimage import measure

    from ..analysis.interpolate import AxisymmetricInterpolant, mirror_axis, sample_on_surface

    phi = np.asarray(state[0], dtype=float)
    rm, pm = mirror_axis(grid, phi)
    dr, dz = grid.spacing
    curves = []
    for c in measure.find_contours(pm, 0.0):
        if len(c) >= 4:
            curves.append(np.column_stack([rm[0] + c[:, 0] * dr, grid.z[0] + c[:, 1] * dz]))
    if not curves:
        return [], []
    pts = np.concatenate(curves)
    if two_phase:
        values = sample_on_surface(grid, np.asarray(state[1], dtype=float), pts, order=1)
        values = np.clip(values, -1.0, 1.0)
    else:
        interp = AxisymmetricInterpolant(grid, phi)
        k_mer, k_par = interp.curvatures(pts[:, 0], pts[:, 1])
        values = 0.5 * (k_mer + k_par)
    split = np.cumsum([len(c) for c in curves])[:-1]
    return curves, np.split(values, split)


def _surface_frame(grid, state: np.ndarray, two_phase: bool):
    from ..analysis.interpolate import PeriodicInterpolant, sample_on_surface
    from ..analysis.surface import isosurface

    phi = np.asarray(state[0], dtype=float)
    verts, faces = isosurface(grid, phi)
    if two_phase:
        values = np.clip(sample_on_surface(grid, np.asarray(state[1], float), verts, order=1),
                         -1.0, 1.0)
    else:
        values, _ = PeriodicInterpolant(grid, phi).curvatures(verts)
    return verts, faces, values


def _frames(result: Result, max_frames: int) -> list[Frame]:
    """The frames of at most ``max_frames`` snapshots, evenly spread; only those states
    are read (``Result.state``), on the result's grid (``Result.grid_backend``)."""
    n = 0 if result.snapshots is None else len(result.snapshots)
    if n == 0:
        raise ResultError(f"{result.path}: holds no snapshots to make a movie of")
    t_all = np.asarray(result.snapshot_t, dtype=float)
    steps = np.asarray(result.snapshot_step)
    if len(t_all) != n or len(steps) != n:
        raise ResultError(f"{result.path}: snapshots/t, step and state disagree in length")
    grid = result.grid_backend()
    fields = result.attrs.get("fields") or []
    series = result.series
    s_step = np.asarray(series.get("step", []))
    s_energy = np.asarray(series.get("energy", []), dtype=float)
    picks = np.unique(np.round(np.linspace(0, n - 1, min(n, max(int(max_frames), 1)))))
    frames = []
    for i in picks.astype(int):
        state = result.state(int(i))
        if tuple(state.shape[1:]) != tuple(grid.shape):
            raise ResultError(f"{result.path}: snapshots of shape {state.shape[1:]} on a "
                              f"grid of {tuple(grid.shape)} cells")
        two_phase = "u" in fields and state.shape[0] > 1
        energy = float("nan")
        if len(s_step) == len(s_energy) and len(s_step):
            j = np.flatnonzero(s_step == steps[i])
            if j.size:
                energy = float(s_energy[j[-1]])
        frame = Frame(int(i), float(t_all[i]), int(steps[i]), energy, [], [])
        try:
            if grid.geometry == "axisymmetric":
                frame.curves, frame.colours = _axisymmetric_frame(grid, state, two_phase)
            else:
                frame.verts, frame.faces, frame.vertex_values = _surface_frame(
                    grid, state, two_phase)
        except ValueError:  # no phi = 0 surface in this frame (e.g. it left the box)
            pass
        frames.append(frame)
    return frames


# --------------------------------------------------------------------------- drawing


class MovieFigure:
    """The figure and the artists of one movie; ``draw(frame)`` redraws the panels."""

    def __init__(self, result: Result, frames: list[Frame], two_phase: bool,
                 size: tuple[float, float]):
        self.result, self.frames, self.two_phase = result, frames, two_phase
        self.geometry = result.attrs.get("geometry", "axisymmetric")
        self.title = plain(result.summary.get("scene") or _scene_name(result))
        if two_phase:
            self.cmap, self.norm = plt.get_cmap(COMPOSITION_CMAP), Normalize(-1.0, 1.0)
            self.label = "composition u (A = +1, B = -1)"
        else:
            vals = np.concatenate([np.concatenate(f.colours) if f.colours else
                                   (f.vertex_values if f.vertex_values is not None else [])
                                   for f in frames] or [np.zeros(1)])
            vals = vals[np.isfinite(vals)]
            lo, hi = (np.percentile(vals, [2, 98]) if vals.size else (0.0, 1.0))
            if hi - lo < 1e-6:
                lo, hi = lo - 0.5, hi + 0.5
            self.cmap, self.norm = plt.get_cmap(CURVATURE_CMAP), Normalize(lo, hi)
            self.label = "mean curvature H R0"
        self.fig = plt.figure(figsize=size)
        if self.geometry == "axisymmetric":
            grid = self.fig.add_gridspec(1, 3, width_ratios=(1.0, 1.25, 1.15), wspace=0.3)
            self.ax_mer = self.fig.add_subplot(grid[0])
            self.ax_3d = self.fig.add_subplot(grid[1], projection="3d")
            self.ax_e = self.fig.add_subplot(grid[2])
        else:
            grid = self.fig.add_gridspec(1, 2, width_ratios=(1.3, 1.0), wspace=0.25)
            self.ax_mer = None
            self.ax_3d = self.fig.add_subplot(grid[0], projection="3d")
            self.ax_e = self.fig.add_subplot(grid[1])
        self.fig.subplots_adjust(left=0.06, right=0.94, bottom=0.14, top=0.86)
        sm = plt.cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
        cb = self.fig.colorbar(sm, ax=self.ax_3d, shrink=0.55, pad=0.0, aspect=25,
                               location="bottom")
        if two_phase:
            cb.set_ticks([-1.0, 0.0, 1.0])
        else:
            cb.locator = matplotlib.ticker.MaxNLocator(4)
            cb.update_ticks()
        cb.set_label(self.label, fontsize=8)
        cb.ax.tick_params(labelsize=7)
        self.suptitle = self.fig.suptitle("", fontsize=10)
        self.plane = substrate_plane(result)
        self._limits()
        self._energy_panel()

    def _limits(self) -> None:
        pts = [c for f in self.frames for c in f.curves]
        pts += [f.verts for f in self.frames if f.verts is not None]
        if pts:
            allp = np.concatenate([p.reshape(-1, p.shape[-1]) for p in pts])
            ext = np.abs(allp).max(axis=0)
        else:
            ext = np.ones(3 if self.geometry == "3d" else 2)
        self.extent = ext * 1.08 + 0.05
        self.lim3d = float(np.max(self.extent))

    def _energy_panel(self) -> None:
        ax, s = self.ax_e, self.result.series
        t, e = np.asarray(s.get("t", []), float), np.asarray(s.get("energy", []), float)
        self.log_t = False
        if len(t) >= 2 and len(t) == len(e):
            pos = t > 0
            # log time unless most steps are at the largest dt (dynamics resolved by a
            # capped dt_max: then time runs linearly through the movie)
            dt = np.diff(t)
            resolved = dt.size and np.mean(dt >= 0.99 * dt.max()) > 0.5
            self.log_t = bool(not resolved and pos.any() and t[pos].max() / t[pos].min() > 300)
            if self.log_t:
                ax.semilogx(t[pos], e[pos], "C0-", lw=1.2)
            else:
                ax.plot(t, e, "C0-", lw=1.2)
        else:
            ax.text(0.5, 0.5, "no energy series", ha="center", transform=ax.transAxes)
        (self.marker,) = ax.plot([], [], "o", color="C3", ms=6)
        ax.set_xlabel("t / tau", fontsize=8)
        ax.set_ylabel("E_diffuse", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title("diffuse energy functional", fontsize=9)

    def draw(self, frame: Frame) -> None:
        self.suptitle.set_text(f"{self.title}    t = {frame.t:.4g} tau    "
                               f"E_diffuse = {frame.energy:.5g}    (step {frame.step})")
        if np.isfinite(frame.energy) and (frame.t > 0 or not self.log_t):
            self.marker.set_data([frame.t], [frame.energy])
        else:
            self.marker.set_data([], [])
        if self.ax_mer is not None:
            self._meridian(frame)
            self._revolution(frame)
        else:
            self._mesh(frame)

    def _meridian(self, frame: Frame) -> None:
        ax = self.ax_mer
        ax.cla()
        for curve, vals in zip(frame.curves, frame.colours, strict=True):
            seg = np.stack([curve[:-1], curve[1:]], axis=1)
            mid = 0.5 * (vals[:-1] + vals[1:])
            ax.fill(curve[:, 0], curve[:, 1], color="0.93", zorder=0)
            lc = LineCollection(seg, cmap=self.cmap, norm=self.norm, linewidths=3.0,
                                capstyle="round", joinstyle="round")
            lc.set_array(mid)
            ax.add_collection(lc)
        ax.axvline(0.0, color="0.6", lw=0.6, ls=":")
        if self.plane is not None:
            draw_plane_2d(ax, self.plane[1], -self.extent[1])
        ax.set_xlim(-self.extent[0], self.extent[0])
        ax.set_ylim(-self.extent[1], self.extent[1])
        ax.set_aspect("equal")
        ax.set_xlabel("r / R0", fontsize=8)
        ax.set_ylabel("z / R0", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title("meridian section", fontsize=9)

    def _revolution(self, frame: Frame) -> None:
        ax = self.ax_3d
        ax.cla()
        light = LightSource(azdeg=300, altdeg=35)
        theta = np.linspace(0.0, np.pi, 37)
        for curve, vals in zip(frame.curves, frame.colours, strict=True):
            curve, vals = _resample(curve, vals, 120)
            r, z = curve[:, 0], curve[:, 1]
            x = r[:, None] * np.cos(theta)[None, :]
            y = r[:, None] * np.sin(theta)[None, :]
            zz = np.repeat(z[:, None], len(theta), axis=1)
            colours = self.cmap(self.norm(np.repeat(vals[:, None], len(theta), axis=1)))
            ax.plot_surface(x, y, zz, facecolors=colours, shade=True, lightsource=light,
                            linewidth=0, antialiased=False, rstride=1, cstride=1)
        if self.plane is not None:
            draw_plane_3d(ax, *self.plane, self.extent[0])
        self._box3d(ax, self.extent[0], self.extent[1])
        ax.set_title("surface", fontsize=9)

    def _mesh(self, frame: Frame) -> None:
        from .plots import draw_mesh

        ax = self.ax_3d
        ax.cla()
        if frame.verts is not None and len(frame.faces):
            draw_mesh(ax, frame.verts, frame.faces, frame.vertex_values, self.cmap, self.norm)
        e = self.extent
        if self.plane is not None:
            draw_plane_3d(ax, *self.plane, float(max(e[0], e[1])))
        self._box3d(ax, float(max(e[0], e[1])), float(e[2]))
        ax.set_title("phi = 0 surface", fontsize=9)

    @staticmethod
    def _box3d(ax, radius: float, half_height: float) -> None:
        lim = max(radius, half_height)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(-lim, lim)
        ax.set_box_aspect((1, 1, 1), zoom=1.45)
        ax.view_init(elev=12, azim=-60)
        ax.set_axis_off()


def _resample(curve: np.ndarray, vals: np.ndarray, n: int):
    """At most ``n`` points along a curve, evenly in arclength (ends kept)."""
    if len(curve) <= n:
        return curve, vals
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(curve, axis=0).T))]
    q = np.linspace(0.0, s[-1], n)
    out = np.column_stack([np.interp(q, s, curve[:, 0]), np.interp(q, s, curve[:, 1])])
    return out, np.interp(q, s, vals)


def _scene_name(result: Result) -> str:
    """The stored scene's name (``Result.scene``), or the directory's if it has none."""
    from ..errors import ConfigError

    try:
        return str(result.scene().name)
    except (ResultError, ConfigError):
        return result.path.parent.name


# --------------------------------------------------------------------------- writing


def _writer(suffix: str, fps: int):
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    try:
        import imageio_ffmpeg
    except ImportError:
        raise UsageError("an .mp4 movie needs ffmpeg: pip install 'phasefield-vesicle[movie]' "
                         "(imageio-ffmpeg), or write a .gif") from None
    matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    return animation.FFMpegWriter(fps=fps, codec="libx264",
                                  extra_args=["-pix_fmt", "yuv420p", "-crf", "26",
                                              "-preset", "medium"])


def make_movie(directory: str | Path, out: str | Path | None = None, *, fps: int = 12,
               max_frames: int = 80, dpi: int = 90, width: float = 10.0,
               progress: bool = False) -> Path:
    """Write the movie of the run in ``directory``; returns its path. With ``progress``,
    a line on stderr every tenth of the frames, with the time left.

    Raises :class:`ResultError` for a missing, corrupt or snapshot-less result or an
    unwritable target, :class:`UsageError` for an unknown format (or .mp4 without
    ffmpeg). The result directory is only read.
    """
    directory = Path(directory)
    out = Path(out) if out else default_movie_path(directory)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise UsageError(f"{out}: unknown movie format '{out.suffix}'; allowed: .mp4, .gif")
    if fps < 1 or max_frames < 1 or dpi < 10:
        raise UsageError("--fps and --frames must be at least 1, --dpi at least 10")
    result = load_result(directory)
    if result.attrs.get("model") == "sharp":
        raise ResultError(f"{result.path}: a sharp-model result has no time series of "
                          "fields; movies are made from phase-field runs")
    writer = _writer(suffix, fps)
    report = _Report(progress)
    report.line(f"extracting the surfaces of up to {max_frames} frames")
    frames = _frames(result, max_frames)
    fields = result.attrs.get("fields") or []
    geometry = result.attrs.get("geometry", "axisymmetric")
    height = width * (0.42 if geometry == "axisymmetric" else 0.5)
    # even pixel sizes (yuv420p needs them)
    px = [2 * round(width * dpi / 2), 2 * round(height * dpi / 2)]
    movie = MovieFigure(result, frames, "u" in fields, (px[0] / dpi, px[1] / dpi))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        plt.close(movie.fig)
        raise ResultError(f"{out.parent}: cannot write there ({err.strerror})") from None
    tmp = out.with_name(f".{out.stem}.tmp-{os.getpid()}{out.suffix}")
    try:
        with writer.saving(movie.fig, str(tmp), dpi):
            for i, frame in enumerate(frames, 1):
                movie.draw(frame)
                writer.grab_frame()
                report.frame(i, len(frames))
        os.replace(tmp, out)
    except (OSError, RuntimeError, ValueError) as err:
        # RuntimeError/ValueError: ffmpeg's pipe breaking (e.g. a full disk)
        raise ResultError(f"{out}: cannot write the movie ({err})") from None
    finally:
        plt.close(movie.fig)
        with contextlib.suppress(OSError):
            tmp.unlink()
    return out


class _Report:
    """Progress lines of ``make_movie`` on stderr (one per tenth of the frames)."""

    def __init__(self, enabled: bool):
        import time

        self.enabled, self.clock, self.start = enabled, time.monotonic, time.monotonic()

    def line(self, text: str) -> None:
        if self.enabled:
            print(f"  movie: {text}", file=sys.stderr, flush=True)

    def frame(self, i: int, n: int) -> None:
        if i == n or i % max(1, n // 10) == 0:
            elapsed = self.clock() - self.start
            self.line(f"frame {i} / {n}, {elapsed:.0f} s, about "
                      f"{elapsed * (n - i) / i:.0f} s left")


__all__ = ["FORMATS", "default_movie_path", "ffmpeg_available", "make_movie"]
