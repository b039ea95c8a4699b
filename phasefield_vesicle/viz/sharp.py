"""Figures of stored sharp results: meridians and the continuation curve (Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..sharp.results import load_result


def draw_meridian(
    ax,
    d: dict,
    *,
    case: str,
    color: str = "C0",
    label: str | None = None,
    lw: float = 1.6,
    shift: float = 0.0,
) -> None:
    """Draw a stored meridian and its mirror image (x = -r), in one colour: phase A /
    the coat solid and thicker, phase B / the bare membrane dashed."""
    r, z, ph = d["r"], d["z"] + shift, d["phase"]
    for sign in (1, -1):
        lab = label if sign == 1 else None
        if case in ("endocytosis", "two-phase"):
            a = ph == 0
            ax.plot(sign * r[a], z[a], "-", color=color, lw=1.5 * lw, label=lab)
            ax.plot(sign * r[~a], z[~a], "--", color=color, lw=lw)
        else:
            ax.plot(sign * r, z, "-", color=color, lw=lw, label=lab)


def plot_result(out_dir: str | Path, png_path: str | Path) -> Path:
    """Draw a stored sharp result: the meridian(s) and, for a continuation, the
    case's curve (energy, or the pole force for adhesion) against the parameter."""
    res = load_result(out_dir)
    case = res["case"]
    cont = bool(res["points"])
    fig, axes = plt.subplots(1, 2 if cont else 1, figsize=(10 if cont else 5.5, 5))
    ax = axes[0] if cont else axes
    pts = res["points"] if cont else [res["final"]]
    pick = (
        pts
        if len(pts) <= 6
        else [pts[i] for i in np.linspace(0, len(pts) - 1, 6).astype(int)]
    )
    cmap = plt.get_cmap("viridis")
    for i, d in enumerate(pick):
        draw_meridian(
            ax,
            d,
            case=case,
            color=cmap(i / max(1, len(pick) - 1)) if cont else "C0",
            label=_label(d, case),
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (R0)" if case != "endocytosis" else "x = r H0")
    ax.set_ylabel("z (R0)" if case != "endocytosis" else "y = z H0")
    ax.legend(fontsize=7, loc="best", title=_legend_title(case), title_fontsize=7)
    ax.set_title(f"sharp {case}: E = {res['final']['figures']['energy']:.6g} k")
    if cont:
        ax2 = axes[1]
        key = "pole_force" if case == "adhesion" else "energy"
        ax2.plot(
            res["parameter"][: len(res["series"][key])], res["series"][key], "o-", ms=3
        )
        ax2.set_xlabel(res["parameter_name"])
        ax2.set_ylabel(key)
        ax2.grid(alpha=0.3)
    fig.tight_layout()
    png_path = Path(png_path)
    fig.savefig(png_path, dpi=130)
    plt.close(fig)
    return png_path


def _legend_title(case: str) -> str | None:
    if case == "two-phase":
        return "solid: phase A, dashed: B"
    if case == "endocytosis":
        return "solid: coat, dashed: bare"
    return None


def _label(d: dict, case: str) -> str:
    f = d["figures"]
    if case == "endocytosis":
        return f"sbar0 = {f['sbar0']:.3g}"
    if case == "adhesion":
        return f"alpha_c = {f['contact_area']:.3g}, F = {f['pole_force']:.3g}"
    if case == "two-phase":
        return f"sigma = {f['line_tension']:.3g}, r_b = {f['boundary_radius']:.3g}"
    return f"v = {f['reduced_volume']:.3g}"
