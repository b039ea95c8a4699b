"""Regenerate the source's figures from the sharp solver.

    python -m phasefield_vesicle.sharp.figures fig5|fig6|fig7|fig9|all [--out DIR]

fig5-7: endocytosis (sec. 4) at sbar0 = 0.3, 0.8, 1.3 with alpha = 5.5, beta = pi/2,
Sbar = 3, in the source's axes x in [-1.5, 1.5], y in [-2, 0.5]; coated part solid,
uncoated dashed. fig9: adhesion at sigmabar = 4 (sec. 6): (a) shapes, zero pole force
dashed; (b) pole force against contact area with its maximum (the detachment force).
Images go to docs/figures/sharp_<name>.png; the numbers are printed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ENDO = {"fig5": 0.3, "fig6": 0.8, "fig7": 1.3}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def endocytosis_figure(name: str, out: Path) -> dict:
    from ..viz.sharp import draw_meridian
    from .endocytosis import endocytosis_path

    s0 = ENDO[name]
    values = list(np.round(np.arange(0.3, s0 + 1e-9, 0.1), 6)) or [s0]
    sol = endocytosis_path(values)[-1]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    draw_meridian(
        ax,
        {"r": sol.r, "z": sol.z, "phase": sol.phase},
        case="endocytosis",
        color="k",
        label=None,
    )
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-2.0, 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    neck = "none" if sol.neck_radius is None else f"{sol.neck_radius:.3f}"
    ax.set_title(
        f"alpha = 5.5, beta = pi/2, Sbar = 3, sbar0 = {s0}  (neck {neck})", fontsize=8
    )
    fig.tight_layout()
    path = out / f"sharp_{name}.png"
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return {
        "figure": str(path),
        "sbar0": s0,
        "energy": sol.energy,
        "neck_radius": sol.neck_radius,
        "bud_height": sol.params["bud_height"],
    }


def fig9(out: Path, sigmabar: float = 4.0) -> dict:
    from ..viz.sharp import draw_meridian
    from .adhesion import adhesion_path, detachment_force

    values = list(np.round(np.linspace(0.45, 0.02, 44), 6))
    path = adhesion_path(values, sigmabar)
    fmax, amax = detachment_force(path, sigmabar)
    forces = np.array([s.params["pole_force"] for s in path])
    areas = np.array([s.params["contact_area"] for s in path])
    i0 = int(np.argmin(np.abs(forces)))  # nearest to zero load
    # zero-load contact area by linear interpolation of the sign change
    j = np.nonzero(np.sign(forces[:-1]) != np.sign(forces[1:]))[0]
    a0 = (
        float(np.interp(0.0, forces[j[0] : j[0] + 2][::-1], areas[j[0] : j[0] + 2][::-1]))
        if len(j)
        else None
    )
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.2))
    picks = sorted(
        {0, i0, int(np.argmax(forces)), len(path) // 4, len(path) // 2, len(path) - 1}
    )
    for k in picks:
        s = path[k]
        d = {"r": s.r, "z": s.z, "phase": s.phase}
        color = "k" if k == i0 else ("C0" if s.params["pole_force"] > 0 else "C3")
        ls = "--" if k == i0 else "-"
        for sign in (1, -1):
            ax.plot(
                sign * d["r"],
                d["z"] - 1.5,
                ls,
                color=color,
                lw=1.3,
                label=(
                    f"alpha_c = {areas[k]:.3f}, F = {forces[k]:.3f}" if sign == 1 else None
                ),
            )
    _ = draw_meridian  # same drawing convention as plot_result
    ax.axhline(-1.5, color="0.5", lw=3)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.2)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=6, loc="upper right")
    ax.set_title(
        f"(a) adhesion, sigmabar = {sigmabar:g}; dashed: zero pole force", fontsize=8
    )
    bx.plot(areas, forces, "-", color="k")
    bx.plot(
        [amax],
        [fmax],
        "o",
        color="C3",
        label=f"max Fbar = {fmax:.5f} at alpha_c = {amax:.4f}",
    )
    bx.axhline(0, color="0.6", lw=0.8)
    bx.set_xlabel("alpha_c (contact area / 2 pi R^2)")
    bx.set_ylabel("Fbar = F R / (2 pi k)")
    bx.set_xlim(0, 0.5)
    bx.legend(fontsize=8)
    bx.set_title("(b) pole force against contact area", fontsize=8)
    fig.tight_layout()
    p = out / "sharp_fig9.png"
    fig.savefig(p, dpi=150)
    plt.close(fig)
    return {
        "figure": str(p),
        "sigmabar": sigmabar,
        "detachment_force": fmax,
        "detachment_contact_area": amax,
        "zero_force_contact_area": a0,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m phasefield_vesicle.sharp.figures")
    ap.add_argument("which", choices=["fig5", "fig6", "fig7", "fig9", "all"])
    ap.add_argument("--out", default="docs/figures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = ["fig5", "fig6", "fig7", "fig9"] if args.which == "all" else [args.which]
    for n in names:
        info = fig9(out) if n == "fig9" else endocytosis_figure(n, out)
        print(n, " ".join(f"{k}={v}" for k, v in info.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
