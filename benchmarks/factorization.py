"""The factorization of the 'jacobian' step, SuperLU's and PARDISO's LU against PARDISO's
LDL^T of the symmetric form, on the grids of ``check --refine`` (docs/numerics.md, "The
linear solve").

For each refinement level of a shipped scene (widths (eps, xi) x 2^(-i/2) at the same
eps / h, cells as certify.py derives them) the Hessian of the initial state is assembled
and I + tau J (tau = 10) is factorized by each backend (``pardiso-ldlt``: W + tau S,
S = W J, as dynamics/linear.py does for PARDISO), then solved for 5 right-hand sides
(one RK111 step: the flow and 4 constraint gradients). Reported: assembly, factorization
and solve times, the factors' nonzeros, and the largest relative residual of
(I + tau J) x = b, |A x - b|_inf / (|A|_inf |x|_inf + |b|_inf).

    PYTHONPATH=. python benchmarks/factorization.py [CONFIG] [LEVELS]

(default configs/gaussian_budding.toml, 5 levels); writes
benchmarks/results/factorization.csv.
"""

import sys
import time

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import norm as spnorm

from benchmarks.common import RESULTS, machine, write_csv
from phasefield_vesicle.certify import level_factors, refined_scene
from phasefield_vesicle.config import load_scene
from phasefield_vesicle.dynamics.linear import (
    factorize,
    pardiso_available,
    unknown_weights,
    upper_triangle,
)
from phasefield_vesicle.scene import build, grid_layout
from phasefield_vesicle.shapes import initial_meridian

TAU = 10.0
RHS = 5


def level_rows(scene, factor: float, backends) -> list[dict]:
    m = scene.membrane
    meridian, _ = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)
    cells, box = grid_layout(scene, meridian)
    sc = refined_scene(scene, factor, tuple(cells), tuple(box)) if factor != 1 else scene
    setup = build(sc)
    model, x = setup.model, setup.state
    t0 = time.perf_counter()
    jac = model.hessian(x, np.zeros(len(model.constraints)))
    t_hess = time.perf_counter() - t0
    a = (sparse.identity(jac.shape[0], format="csc") + TAU * jac).tocsc()
    b = np.random.default_rng(0).standard_normal((jac.shape[0], RHS))
    norm_a = spnorm(a, np.inf)
    w = unknown_weights(model)
    rows = []
    for name in backends:
        t0 = time.perf_counter()
        if name == "pardiso-ldlt":
            lu = factorize(upper_triangle(jac, w, TAU), "pardiso", symmetric=True)
        else:
            lu = factorize(a, name)
        t_fac = time.perf_counter() - t0
        scale = w if name == "pardiso-ldlt" else np.ones_like(w)
        t0 = time.perf_counter()
        xs = [lu.solve(scale * b[:, i]) for i in range(RHS)]
        t_sol = time.perf_counter() - t0
        res = max(np.max(np.abs(a @ v - b[:, i])) / (norm_a * np.max(np.abs(v))
                                                     + np.max(np.abs(b[:, i])))
                  for i, v in enumerate(xs))  # fmt: skip
        rows.append({"factor": round(factor, 4), "eps": sc.grid.interface_width,
                     "cells": "x".join(map(str, sc.grid.cells or cells)),
                     "unknowns": jac.shape[0], "backend": name, "hessian_s": t_hess,
                     "factor_s": t_fac, "solve_s": t_sol, "factor_nnz": lu.nnz,
                     "residual": res})  # fmt: skip
        print("  ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                        for k, v in rows[-1].items()), flush=True)  # fmt: skip
        del lu
    return rows


def main() -> None:
    config = sys.argv[1] if len(sys.argv) > 1 else "configs/gaussian_budding.toml"
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    backends = ["superlu"] + (["pardiso", "pardiso-ldlt"] if pardiso_available() else [])
    scene = load_scene(config)
    print(machine())
    rows = [r for f in level_factors(count) for r in level_rows(scene, f, backends)]
    write_csv(rows, RESULTS / "factorization.csv")


if __name__ == "__main__":
    main()
