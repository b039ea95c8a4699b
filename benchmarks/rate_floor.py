"""What holds a stored state's relative dissipation rate up: slow dynamics or round-off.

Per run (its final state, axisymmetric): the rate ||G_proj||^2 / E and where G_proj,
the projected gradient it squares, lies (share in each field; neighbour correlation
along r and z; its part off a 3 x 3 mean, the cell-scale part, relative); how far
a random relative perturbation of the state by 1e-16 ... 1e-13 moves ||G|| (the
gradient's amplification of round-off); the relative residual of the stepper's LU
solve of (I + tau J) x = tau G_proj, before and after one round of iterative
refinement; and the Newton decrement G_proj . (I / tau + J)^-1 G_proj / E
at tau = 1e2 ... 1e6, twice the relative energy a Newton step would still gain
(docs/theory.md, "What the stalled rate is"). PARDISO from 50 000 unknowns, as
``check --refine`` factorizes; a state of 700 000 unknowns takes about a minute.

    PYTHONPATH=. python benchmarks/rate_floor.py RUN_DIR [RUN_DIR ...]
"""

import sys

import numpy as np
from scipy import sparse
from scipy.ndimage import uniform_filter

from phasefield_vesicle.certify import PARDISO_FROM
from phasefield_vesicle.dynamics.imex import equilibrium_multipliers
from phasefield_vesicle.dynamics.linear import factorize, pardiso_available
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.scene import build


def projected_gradient(model, ev, mu) -> np.ndarray:
    g = ev.gradient.copy()
    for m, cg in zip(mu, ev.constraint_gradients, strict=True):
        g += m * cg
    return g


def report(directory: str) -> None:
    res = load_result(directory)
    model = build(res.scene()).model
    state = np.asarray(res.state(), float)
    ev = model.evaluate(state)
    mu, dissipation, _ = equilibrium_multipliers(model, ev)
    energy = abs(ev.energy)
    g = projected_gradient(model, ev, mu)
    sw = np.sqrt(model.grid.cell_volumes)
    gw = g * sw  # the W-norm's components
    total = float(np.sum(gw**2))
    print(f"{directory}: cells {list(model.grid.shape)}, rate ||G_proj||^2 / E = "
          f"{dissipation / energy:.3e}, ||G_proj|| = {np.sqrt(total):.3e}")
    print("  share of ||G_proj||^2 per field: "
          + ", ".join(f"{float(np.sum(f**2)) / total:.5f}" for f in gw))
    main = gw[int(np.argmax([np.sum(f**2) for f in gw]))]
    corr = [float(np.sum(a * b) / np.sum(main**2)) for a, b in
            ((main[1:], main[:-1]), (main[:, 1:], main[:, :-1]))]
    rough = float(np.linalg.norm(main - uniform_filter(main, 3, mode="nearest"))
                  / np.linalg.norm(main))
    print(f"  largest field: neighbour correlation {corr[0]:+.3f} (r), {corr[1]:+.3f} (z); "
          f"its part off a 3 x 3 mean is {rough:.0%} of its norm")
    rng = np.random.default_rng(0)
    for amp in (1e-16, 1e-14, 1e-13):
        moved = model.evaluate(state * (1 + amp * rng.standard_normal(state.shape)))
        print(f"  state x (1 + {amp:.0e} noise): ||dG|| = "
              f"{np.linalg.norm((moved.gradient - ev.gradient) * sw):.3e}")
    jac = model.hessian(state, mu)
    eye = sparse.identity(jac.shape[0], format="csr")
    lu_kind = "pardiso" if pardiso_available() and jac.shape[0] >= PARDISO_FROM else "superlu"
    w = np.broadcast_to(model.grid.cell_volumes, g.shape).ravel()
    b = g.ravel()
    for tau in (1e2, 1e3, 3e4, 1e6):
        matrix = (eye + tau * jac).tocsr()
        lu = factorize(matrix, lu_kind)
        x = lu.solve(tau * b)
        r = matrix @ x - tau * b
        refined = x - lu.solve(r)
        r2 = matrix @ refined - tau * b
        decrement = float(np.sum(w * b * x)) / energy  # G.(I/tau + J)^-1 G / E
        scale = np.linalg.norm(tau * b)
        print(f"  tau {tau:.0e} ({lu_kind}): solve residual {np.linalg.norm(r) / scale:.2e} "
              f"of ||b|| ({np.linalg.norm(r2) / scale:.2e} refined once), step norm "
              f"{np.linalg.norm(x):.3e}, Newton decrement / E {decrement:.2e}")


if __name__ == "__main__":
    for d in sys.argv[1:]:
        report(d)
