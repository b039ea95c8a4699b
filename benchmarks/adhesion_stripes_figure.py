"""The vesicle on adhesive stripes (configs/adhesion_stripes_3d.toml): figure and measures
of its non-axisymmetric shape from a stored run.

Draws the contact footprint (the membrane's height above the plane where it is lower
than ell, over the stripe pattern w(x)) and the phi = 0 contours of the two vertical
mid-planes y = y_c (cut across the stripes) and x = x_c (along them), and prints the
footprint's extent along x and y, the vesicle's widths in the two mid-planes and the run's
energy and rate.

    PYTHONPATH=. python benchmarks/adhesion_stripes_figure.py /work/runs/adhesion/stripes \
        --out docs/figures/adhesion_stripes_3d.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from skimage import measure

from phasefield_vesicle.io.results import load_result


def bottom_height(x, y, z, phi, plane):
    """Height above the plane of the lowest phi = 0 crossing of every (x, y) column."""
    inside = phi > 0
    any_in = inside.any(axis=2)
    k = np.argmax(inside, axis=2)  # first interior cell from below
    k0 = np.clip(k - 1, 0, len(z) - 1)
    i, j = np.indices(k.shape)
    a, b = phi[i, j, k0], phi[i, j, k]
    frac = np.where(b != a, -a / (b - a + 1e-300), 0.0)
    zc = z[k0] + frac * (z[k] - z[k0])
    return np.where(any_in, zc - plane, np.nan)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    res = load_result(args.run)
    scene = res.scene()
    grid = res.grid_backend()
    x, y, z = (np.asarray(c, dtype=float) for c in grid.pde_grid.axes_coords)
    phi = np.asarray(res.final_state)[0]
    ell = scene.substrate.range or scene.grid.interface_width
    s = res.summary
    from phasefield_vesicle.scene import build

    plane = next(t for t in build(scene).model.terms if t.name == "adhesion").height
    hb = bottom_height(x, y, z, phi, plane)
    foot = hb < ell
    xs, ys = np.meshgrid(x, y, indexing="ij")
    ext = {"x": (float(xs[foot].min()), float(xs[foot].max())),
           "y": (float(ys[foot].min()), float(ys[foot].max()))}
    inside = phi > 0
    zi = inside.any(axis=(0, 1))
    xi, yi = inside.any(axis=(1, 2)), inside.any(axis=(0, 2))
    out = {
        "energy": s["energy"], "energy_parts": s["energy_parts"], "rate": s["rate"],
        "steps": s["steps"], "converged": s["converged"], "stop_reason": s["stop_reason"],
        "footprint_x": ext["x"], "footprint_y": ext["y"],
        "footprint_width_x": ext["x"][1] - ext["x"][0],
        "footprint_width_y": ext["y"][1] - ext["y"][0],
        "width_x": float(x[xi].max() - x[xi].min()), "width_y": float(y[yi].max() - y[yi].min()),
        "height": float(z[zi].max() - plane),
        "centre_x": float((xs[foot]).mean()), "plane": plane,
    }
    print(json.dumps(out, indent=2))
    if args.out is None:
        return
    w = np.vectorize(lambda v: 4 * (1 + np.tanh(5 * np.sin(3 * v))) / 2)(x)
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.2))
    ax[0].imshow(np.tile(w, (len(y), 1)), origin="lower", cmap="Greys", alpha=0.35,
                 extent=[x[0], x[-1], y[0], y[-1]], aspect="equal")
    im = ax[0].contourf(x, y, np.where(foot, hb, np.nan).T, levels=12, cmap="viridis")
    ax[0].contour(x, y, foot.T.astype(float), levels=[0.5], colors="r", linewidths=1)
    fig.colorbar(im, ax=ax[0], label="membrane height above the plane (< ell)")
    ax[0].set(title="footprint (red) over w(x), grey adhesive", xlabel="x", ylabel="y")
    jc, ic = int(np.argmin(np.abs(y - 0.0))), int(np.argmin(np.abs(x - out["centre_x"])))
    for a, cut, coord, name, axis in (
            (ax[1], phi[:, jc, :], x, "y = 0 (across the stripes)", "x"),
            (ax[2], phi[ic, :, :], y, f"x = {x[ic]:.2f} (along them)", "y")):
        for c in measure.find_contours(cut, 0.0):
            a.plot(np.interp(c[:, 0], np.arange(len(coord)), coord),
                   np.interp(c[:, 1], np.arange(len(z)), z) - plane, "b")
        a.axhline(0.0, color="k", lw=1)
        a.set(title=f"phi = 0 in the plane {name}", xlabel=axis,
              ylabel="height above the plane", aspect="equal")
    fig.suptitle(f"adhesion_stripes_3d: E(phi = 0) = {s['energy']:.4f} k (E_diffuse "
                 f"{s['energy_diffuse']:.4f}), rate {s['rate']:.1e} after "
                 f"{s['steps']} steps ({s['stop_reason']})")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
