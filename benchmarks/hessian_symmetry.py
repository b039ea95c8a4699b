"""The symmetry of W J that PARDISO's LDL^T relies on (docs/numerics.md, "The linear
solve"), and the two factorizations on a stored state.

Without arguments: for every shipped axisymmetric phase-field config, the Hessian J of
its initial state (multipliers 0.3) and the relative asymmetry max |S - S^T| / max |S| of
S = W J (W the cell volumes). With RUN_DIR [TAU]: the final state of that result, I +
tau J factorized by PARDISO's LU and by its LDL^T of W + tau S, with times, the factors'
nonzeros, negative pivots and the residual |(I + tau J) x - b| / |b| of each.

    PYTHONPATH=. python benchmarks/hessian_symmetry.py
    PYTHONPATH=. python benchmarks/hessian_symmetry.py runs/gauss/refine/w0.3536_p1.5 1e4
"""

import sys
import time
from pathlib import Path

import numpy as np
from scipy import sparse

from phasefield_vesicle.config import load_scene
from phasefield_vesicle.dynamics.linear import (
    asymmetry,
    factorize,
    unknown_weights,
    upper_triangle,
)
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.scene import build


def shipped() -> None:
    for path in sorted(Path("configs").glob("*.toml")):
        scene = load_scene(path, ["output.progress=false"])
        if scene.scene.model != "phase-field" or scene.scene.geometry != "axisymmetric":
            continue
        setup = build(scene)
        mu = np.full(len(setup.model.constraints), 0.3)
        jac = setup.model.hessian(setup.state, mu)
        print(f"{path.stem:22s} unknowns {setup.state.size:7d}  asymmetry "
              f"{asymmetry(jac, unknown_weights(setup.model)):.2e}", flush=True)


def stored(directory: str, tau: float) -> None:
    res = load_result(directory)
    model = build(res.scene()).model
    state, mu = res.final_state, np.asarray(res.checkpoint["multipliers"], float)
    jac = model.hessian(state, mu).tocsr()
    w = unknown_weights(model)
    a = sparse.identity(jac.shape[0], format="csr") + tau * jac
    b = np.random.default_rng(0).standard_normal(jac.shape[0])
    print(f"{directory}: {jac.shape[0]} unknowns, asymmetry {asymmetry(jac, w):.2e}")
    for name in ("LU", "LDL^T"):
        t0 = time.perf_counter()
        if name == "LU":
            lu = factorize(a, "pardiso")
        else:
            lu = factorize(upper_triangle(jac, w, tau), "pardiso", symmetric=True)
        t_fac = time.perf_counter() - t0
        x = lu.solve(b if name == "LU" else w * b)
        res_ = np.linalg.norm(a @ x - b) / np.linalg.norm(b)
        print(f"  {name:6s} factor {t_fac:.2f} s, {lu.nnz / 1e6:.1f} M nonzeros, "
              f"residual {res_:.2e}", flush=True)
        del lu


if __name__ == "__main__":
    if len(sys.argv) > 1:
        stored(sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 1e4)
    else:
        shipped()
