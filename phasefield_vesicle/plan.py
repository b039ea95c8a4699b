"""``phasefield-vesicle plan``: what a scene builds and what a step costs, before running."""

from __future__ import annotations

import time

import numpy as np

from .config import Scene
from .run import linear_part
from .scene import (
    Setup,
    build,
    explicit_dt_estimate,
    grid_layout,
    memory_estimate,
    memory_refusal,
)


def step_cost(setup: Setup) -> tuple[float, float, int]:
    """(seconds per step, seconds per energy evaluation, bytes of memory) of a built
    scene, measured on this machine: four evaluations per IMEX step, plus the sparse LU
    of the Jacobian linear part (explicit: one evaluation)."""
    scene, grid, model = setup.scene, setup.grid, setup.model
    x = setup.state
    model.evaluate(x)
    t0 = time.perf_counter()
    for _ in range(3):
        model.evaluate(x)
    t_eval = (time.perf_counter() - t0) / 3
    mem = 24 * int(np.prod(grid.shape)) * 8
    if scene.dynamics.stepper == "explicit":
        return t_eval, t_eval, mem
    if linear_part(scene) != "jacobian":
        return 4 * t_eval, t_eval, mem
    from .dynamics.linear import JacobianLinear

    lin = JacobianLinear(model, scene.dynamics.factorization)
    t0 = time.perf_counter()
    lin.prepare(x, np.zeros(len(model.constraints)))
    lu = lin.solver(1.0)
    t_lu = time.perf_counter() - t0
    lu(x)
    mem += lin._lu[1.0].nnz * 12
    return 4 * t_eval + t_lu, t_eval, mem


def describe(scene: Scene) -> str:
    """A readable plan: fields, energy terms, constraints, grid, stepper, memory, cost."""
    head = [f"scene '{scene.name}': model {scene.scene.model}, geometry {scene.scene.geometry}"]
    if scene.scene.model == "sharp":
        return "\n".join([*head, "  axisymmetric shape equations solved by a compiled "
                          "collocation Newton (no grid, no fields); 18 ms a continuation "
                          "point, 22-38 ms a closed shape from scratch on an idle 2-core "
                          "machine (docs/sharp.md, Timings)"])
    from .shapes import initial_meridian

    m = scene.membrane
    cells, _ = grid_layout(scene, initial_meridian(m.initial, m.reduced_volume,
                                                   m.aspect_ratio)[0], memory=False)
    refusal = memory_refusal(scene, cells)
    if refusal is not None:
        return "\n".join([*head, f"  grid: cells {list(cells)}",
                          f"  memory: about {memory_estimate(scene, cells) / 2**30:.3g} GiB "
                          "at least: too large to run here",
                          f"  run would refuse it: grid.cells: {refusal}"])
    setup = build(scene)
    grid, model, d = setup.grid, setup.model, scene.dynamics
    n = int(np.prod(grid.shape))
    eps = scene.grid.interface_width
    lines = [*head, f"  fields: {', '.join(model.fields)} ({len(model.fields)} x {n} unknowns)"]
    if scene.phases is None:
        moduli = (f"k = {scene.membrane.bending_modulus:g}, "
                  f"C = {scene.membrane.spontaneous_curvature:g}")
    else:
        p = scene.phases
        moduli = (f"k = {list(p.bending_modulus)}, C = {list(p.spontaneous_curvature)}, "
                  f"sigma = {p.line_tension:g}, xi = {p.interface_width:g}, "
                  f"fraction of A = {p.fraction:g}")
    lines.append("  energy terms: " + ", ".join(t.name for t in model.terms) + f" ({moduli})")
    targets = ", ".join(f"{c.name} = {t:.6f}"
                        for c, t in zip(model.constraints, model.targets, strict=True))
    lines.append("  constraints (Lagrange multipliers): "
                 + ", ".join(c.name for c in model.constraints)
                 + f"; targets {targets} "
                 f"(v of the initial phi = 0 surface: {setup.reduced_volume:.4f})")
    lines.extend(_substrate_lines(scene, model))
    kind = "cylindrical (r, z), Neumann" if grid.geometry == "axisymmetric" else "periodic 3D"
    box = [float(b[1] - b[0]) for b in grid.pde_grid.axes_bounds]
    lines.append(f"  grid: {kind}, cells {list(grid.shape)}, box {[round(b, 4) for b in box]}, "
                 f"h = {[round(float(h), 5) for h in grid.spacing]}, eps = {eps:g} "
                 f"(eps / h = {eps / grid.spacing.max():.2f})")
    if d.stepper == "explicit":
        dt = d.dt or 0.9 * explicit_dt_estimate(grid, scene.membrane.bending_modulus, eps)
        lines.append(f"  stepper: py-pde explicit Euler, dt = {dt:.3g} (bound by h^4), "
                     f"{min(d.t_end / dt, d.max_steps):.3g} steps at most to t_end")
    else:
        lines.append(f"  stepper: IMEX {d.scheme}, linear part '{linear_part(scene)}', "
                     f"adaptive dt from {d.dt or 1e-4:g} up to {d.dt_max:g}")
    cost, t_eval, mem = step_cost(setup)
    lines.append("  per term: " + ", ".join(f"{name} {1e3 * t:.2f} ms"
                                          for name, t in _term_costs(model, setup.state).items()))
    lines.append(f"  memory: about {mem / 2**20:.0f} MiB")
    lines.append(f"  cost: one energy evaluation {1e3 * t_eval:.2f} ms; one step about "
                 f"{1e3 * cost:.1f} ms (measured on this machine)")
    lines.append(f"  stops at: relative dissipation rate < {d.tolerance:g}, t >= {d.t_end:g}, "
                 f"or {d.max_steps} steps; snapshot every {scene.output.every} steps")
    return "\n".join(lines)


def _substrate_lines(scene: Scene, model) -> list[str]:
    """The substrate and loads a scene adds, in words."""
    out = []
    for term in model.terms:
        if term.name == "adhesion":
            w = term.w if term.phases else f"{float(term.w.min()):g}..{float(term.w.max()):g}"
            axis = "xyz"[term.axis] if scene.scene.geometry == "3d" else "z"
            out.append(f"  substrate: plane {axis} = {term.height:g}, w = {w}, range "
                       f"{term.ell:g}, repulsion {term.beta:g}")
        if term.name == "pressure":
            out.append(f"  pressure: fixed p = {term.p:g} (no volume constraint)")
    load = scene.load
    if load is not None and load.pressure == 0.0:
        out.append("  pressure: fixed p = 0 (no volume constraint)")
    return out


def _term_costs(model, x: np.ndarray) -> dict[str, float]:
    """Seconds of one evaluation of each energy term (gradient included)."""
    from .model import Workspace

    costs = {}
    for term in model.terms:
        grad = np.zeros_like(x)
        t0 = time.perf_counter()
        term.contribute(Workspace(model.grid, x), grad)
        costs[term.name] = time.perf_counter() - t0
    return costs
