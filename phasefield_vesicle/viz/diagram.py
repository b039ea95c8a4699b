"""``sweep plot DIR``: a sweep's table drawn as a phase diagram.

* two numeric axes: a map of the domain boundary radius (two phases; else the energy)
  with energy contours, the region beyond the limit shape (analysis/diagram.py) grey
  and the line of last shapes before the neck closes;
* one numeric axis and one of names (e.g. ``sharp.branch``): the energy of each branch,
  and relative to the lowest, with the ground-state crossings marked;
* one numeric axis: energy, boundary and neck radius against it.
Failed points are crosses; the figure says how many points are missing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.diagram import STATES, energy_crossings, line_states
from ..errors import UsageError
from ..sweep.store import SweepTable, read_table

LABELS = {
    "membrane.reduced_volume": "reduced volume v",
    "phases.line_tension": "line tension sigma (k / R0)",
    "phases.fraction": "area fraction x_A",
    "membrane.spontaneous_curvature": "spontaneous curvature C (1 / R0)",
    "sharp.branch": "branch",
}
FOUR_PI = 4 * math.pi


def _label(key: str) -> str:
    return LABELS.get(key, key)


def plot_sweep(directory: str | Path, png: str | Path | None = None) -> Path:
    """Draw the sweep in ``directory``; returns the PNG path (default DIR/diagram.png)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = read_table(directory)
    numeric = [all(isinstance(v, int | float) and not isinstance(v, bool) for v in a["values"])
               for a in table.meta["axes"]]
    product = table.meta["combine"] == "product"
    if product and len(numeric) == 2 and all(numeric):
        fig = _state_map(plt, table)
    elif product and len(numeric) == 2 and any(numeric):
        fig = _branches(plt, table, numeric.index(True))
    elif len(numeric) == 1 and numeric[0]:
        fig = _curves(plt, table)
    else:
        raise UsageError(f"{directory}: sweep plot draws one numeric axis, one numeric and "
                         "one of names, or two numeric axes (product); this sweep has "
                         + ", ".join(table.keys))
    missing = int((table.column("status") != "ok").sum())
    fig.text(0.01, 0.01, f"{table.meta['name']}: {math.prod(table.shape)} points, "
             f"{missing} without a solution or pending (x)", fontsize=7, color="0.4")
    png = Path(png) if png else Path(directory) / "diagram.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return png


def _state_map(plt, table: SweepTable):
    """y: the first axis, x: the second (the line, for a sharp sweep). Colour: the
    boundary radius (two phases) or the energy; grey beyond the limit shape."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    (ky, kx) = table.keys
    y = np.array(table.meta["axes"][0]["values"], float)
    x = np.array(table.meta["axes"][1]["values"], float)
    status = table.column("status")
    energy = table.column("energy") / FOUR_PI
    states = np.array([line_states(s, n) for s, n in zip(status, table.column("neck_radius"),
                                                          strict=True)])
    rb = table.column("boundary_radius")
    colour, label = (rb, "domain boundary radius r_b (R0)") if np.isfinite(rb).any() else (
        energy, "E / 4 pi k")
    fig, ax = plt.subplots(figsize=(7.4, 5.6))
    mesh = ax.pcolormesh(_edges(x), _edges(y), np.ma.masked_invalid(colour), cmap="viridis",
                         shading="flat")
    fig.colorbar(mesh, ax=ax, label=label)
    grey = np.where(states == STATES[1], 1.0, np.nan)
    ax.pcolormesh(_edges(x), _edges(y), np.ma.masked_invalid(grey),
                  cmap=ListedColormap(["0.72"]), shading="flat")
    if np.isfinite(energy).sum() >= 4:
        cs = ax.contour(x, y, np.ma.masked_invalid(energy), levels=10, colors="white",
                        linewidths=0.7)
        ax.clabel(cs, fontsize=7, fmt="%.2f")
    ends = [(x[np.flatnonzero(status[i] == "ok").max()], y[i]) for i in range(len(y))
            if (states[i] == STATES[1]).any()]
    if ends:
        ax.plot(*zip(*ends, strict=True), "k.-", lw=1.2, label="last shape before the neck "
                "closes")
    gy, gx = np.meshgrid(y, x, indexing="ij")
    bad = status == "failed"
    ax.plot(gx[bad], gy[bad], "x", color="C3", ms=4, label="no solution found")
    handles = [Patch(facecolor="0.72", label=STATES[1])] if (states == STATES[1]).any() else []
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], fontsize=7,
              loc="lower left", framealpha=0.9)
    title = ("domain-induced budding" if np.isfinite(rb).any() else "energy") + \
        " (contours: E / 4 pi k)"
    ax.set(xlabel=_label(kx), ylabel=_label(ky), title=title)
    fig.tight_layout()
    return fig


def _edges(c: np.ndarray) -> np.ndarray:
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _branches(plt, table: SweepTable, which: int):
    """Energy of each branch over the numeric axis, and relative to the lowest branch."""
    axes = table.meta["axes"]
    x = np.array(axes[which]["values"], float)
    names = [str(v) for v in axes[1 - which]["values"]]
    energy = table.column("energy") / FOUR_PI
    if which == 0:
        energy = energy.T
    curves = dict(zip(names, energy, strict=True))
    crossings = energy_crossings(x, curves)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.6))
    lowest = np.fmin.reduce(energy, axis=0)  # NaN only where no branch has a solution
    for i, (name, e) in enumerate(curves.items()):
        ok = np.isfinite(e)
        a0.plot(x[ok], e[ok], "o-", ms=2.5, lw=1.3, color=f"C{i}", label=name)
        a1.plot(x[ok], e[ok] - lowest[ok], "o-", ms=2.5, lw=1.3, color=f"C{i}", label=name)
    for i, c in enumerate(crossings):
        for a in (a0, a1):
            a.axvline(c.x, color="0.5", ls=":", lw=1)
        a0.plot([c.x], [c.energy], "kx")
        a1.annotate(f"{c.a}/{c.b}\nv = {c.x:.4f}", (c.x, 0), textcoords="offset points",
                    xytext=(4, 20 + 34 * i), fontsize=8,
                    bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
    a0.set(xlabel=_label(axes[which]["key"]), ylabel="E / 4 pi k",
           title="energy of each branch")
    a1.set(xlabel=_label(axes[which]["key"]), ylabel="(E - E_lowest) / 4 pi k",
           title="relative to the lowest branch; crossings dotted")
    a0.legend(fontsize=8)
    a1.set_ylim(-0.005, max(0.05, min(0.3, float(np.nanmax(energy - lowest)))))
    fig.tight_layout()
    return fig


def _curves(plt, table: SweepTable):
    key = table.keys[0]
    x = np.array(table.meta["axes"][0]["values"], float)
    status = table.column("status")
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(10, 4.2))
    e = table.column("energy")
    ok = status == "ok"
    a0.plot(x[ok], e[ok] / FOUR_PI, "o-", ms=3)
    a0.plot(x[~ok], np.full((~ok).sum(), np.nanmin(e) / FOUR_PI if ok.any() else 0), "x",
            color="C3")
    a0.set(xlabel=_label(key), ylabel="E / 4 pi k", title="energy")
    for name, style in (("boundary_radius", "o-"), ("neck_radius", "s--")):
        col = table.column(name)
        if np.isfinite(col).any():
            a1.plot(x, col, style, ms=3, label=name.replace("_", " "))
    a1.set(xlabel=_label(key), ylabel="radius (R0)", title="domain boundary and neck")
    if a1.get_legend_handles_labels()[0]:
        a1.legend(fontsize=8)
    fig.tight_layout()
    return fig
