"""Scene -> (grid, model, initial state): only the terms and fields a scene needs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Scene
from .errors import ConfigError
from .grids import GridBackend, make_grid
from .model import AreaConstraint, BendingTerm, Model, VolumeConstraint
from .model.constraints import CentreConstraint, PhaseAreaConstraint
from .model.gaussian import GaussianTerm
from .model.line import LineTerm
from .shapes import MeridianDistance, cap_arclength, initial_meridian
from .units import BENDING_CONSTANT, SQRT2


@dataclass
class Setup:
    """Everything a phase-field run starts from."""

    scene: Scene
    grid: GridBackend
    model: Model
    state: np.ndarray
    meridian: np.ndarray  # the sharp initial shape (r, z), area 4 pi
    reduced_volume: float  # of the sharp initial shape


def default_box(scene: Scene, meridian: np.ndarray) -> tuple[float, ...]:
    """The initial shape's extent plus 0.3 R0 + 8 eps on every side, stretched so the
    cells are cubes (h equal on every axis)."""
    margin = 0.3 + 8.0 * scene.grid.interface_width
    r_max = float(meridian[:, 0].max()) + margin
    z_len = float(np.ptp(meridian[:, 1])) + 2 * margin
    cells = scene.grid.cells
    if scene.scene.geometry == "axisymmetric":
        h = max(r_max / cells[0], z_len / cells[1])
        return (cells[0] * h, cells[1] * h)
    h = max(2 * r_max / cells[0], 2 * r_max / cells[1], z_len / cells[2])
    return tuple(n * h for n in cells)


def phase_field(dist: np.ndarray, eps: float) -> np.ndarray:
    """The equilibrium profile phi = tanh(d / (sqrt2 eps)) of a signed distance d."""
    return np.tanh(dist / (SQRT2 * eps))


def build(scene: Scene) -> Setup:
    """Build grid, model and initial state of a phase-field scene."""
    m, g = scene.membrane, scene.grid
    meridian, v0 = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)
    box = g.box or default_box(scene, meridian)
    grid = make_grid(scene.scene.geometry, g.cells, box)
    eps = g.interface_width
    h = float(grid.spacing.max())
    if eps < 2.0 * h - 1e-12:
        raise ConfigError(
            scene.source, "grid.interface_width",
            f"{eps:g} is below two grid spacings (2 h = {2 * h:.4g}); refine grid.cells or "
            "widen the interface",
        )
    half = np.asarray(box) / 2
    extent = (meridian[:, 0].max(), np.abs(meridian[:, 1]).max())
    fits = (
        extent[0] + 3 * eps <= box[0] and extent[1] + 3 * eps <= half[1]
        if scene.scene.geometry == "axisymmetric"
        else extent[0] + 3 * eps <= min(half[:2]) and extent[1] + 3 * eps <= half[2]
    )
    if not fits:
        raise ConfigError(
            scene.source, "grid.box",
            f"{list(box)} does not hold the initial shape (radius {extent[0]:.3f}, half "
            f"height {extent[1]:.3f}) with 3 interface widths to spare",
        )
    rho, z = grid.meridian_coordinates()
    distance = MeridianDistance(meridian)
    dist, arc = distance(rho, z, arclength=True)
    phi = phase_field(dist, eps)
    size = phi.size
    if scene.phases is None:
        state = phi[None].copy()
        bending = BendingTerm(eps, m.bending_modulus, spontaneous_curvature(scene, arc, rho, z),
                              size)
        model = Model(
            grid=grid,
            fields=("phi",),
            terms=[bending],
            constraints=[AreaConstraint(eps), VolumeConstraint(), *centre_constraints(grid)],
            stabilization=[bending.stabilization()],
        )
    else:
        state, model = _two_phase(scene, grid, phi, arc, meridian, rho, z)
    model.targets = model.constraint_values(state)
    return Setup(scene, grid, model, state, meridian, v0)


def spontaneous_curvature(scene: Scene, arc: np.ndarray, rho: np.ndarray, z: np.ndarray):
    """C of a one-phase scene: the constant, or the profile expression evaluated at every
    cell (s: arclength of the nearest point of the initial meridian, so C is carried
    along the normals; r, z: the cell's coordinates). The profile is fixed in space."""
    m = scene.membrane
    if m.spontaneous_curvature_profile is None:
        return m.spontaneous_curvature
    from .expressions import compile_expression

    profile = compile_expression(m.spontaneous_curvature_profile, ("s", "r", "z"),
                                 scene.source, "membrane.spontaneous_curvature_profile")
    values = np.broadcast_to(profile(s=arc, r=rho, z=z), arc.shape).ravel()
    if not np.all(np.isfinite(values)):
        raise ConfigError(scene.source, "membrane.spontaneous_curvature_profile",
                          "evaluates to NaN or inf somewhere on the grid")
    spec = type(m).__dataclass_fields__["spontaneous_curvature"].metadata["spec"]
    if not (spec.admits(values.min()) and spec.admits(values.max())):
        raise ConfigError(scene.source, "membrane.spontaneous_curvature_profile",
                          f"takes values in [{values.min():.4g}, {values.max():.4g}] on the "
                          f"grid; allowed: {spec.describe()}, as for spontaneous_curvature")
    return values


def centre_constraints(grid: GridBackend) -> list[CentreConstraint]:
    """Hold the centre of volume on every axis along which the grid is translation
    invariant: z on the axisymmetric grid, x, y, z in the periodic box."""
    axes = grid.pde_grid.axes_coords
    if grid.geometry == "axisymmetric":
        return [CentreConstraint(axes[1], 1, "z")]
    return [CentreConstraint(axes[d], d, a) for d, a in enumerate("xyz")]


def initial_composition(scene: Scene, grid: GridBackend, arc: np.ndarray,
                        meridian: np.ndarray, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
    """u of a 'cap' (tanh of the arclength to the boundary, constant along normals) or
    'random' (mean 2 f - 1 plus smooth noise depending only on the direction from the
    centre, so also constant along normals) initial composition."""
    p = scene.phases
    if p.initial == "cap":
        s_b = cap_arclength(meridian, p.fraction)
        return np.tanh((s_b - arc) / (SQRT2 * p.interface_width))
    rng = np.random.default_rng(p.seed)
    if grid.geometry == "axisymmetric":
        theta = np.arctan2(rho, z)
        noise = sum(rng.standard_normal() * np.cos(l * theta) for l in range(1, 13))
    else:
        x = grid.pde_grid.cell_coords
        n = x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
        noise = 0.0
        for _ in range(48):
            q = rng.standard_normal(3)
            q *= 6.0 / np.linalg.norm(q)
            noise = noise + np.cos(n @ q + rng.uniform(0, 2 * np.pi))
    noise = noise / np.sqrt(np.mean(noise**2))
    return np.clip(2 * p.fraction - 1 + p.noise * noise, -1, 1)


def _two_phase(scene, grid, phi, arc, meridian, rho, z):
    """State (phi, u) and the model with composition, line tension, phase area."""
    p, eps = scene.phases, scene.grid.interface_width
    h = float(grid.spacing.max())
    if p.interface_width < 2.0 * h - 1e-12:
        raise ConfigError(
            scene.source, "phases.interface_width",
            f"{p.interface_width:g} is below two grid spacings (2 h = {2 * h:.4g})",
        )
    u = initial_composition(scene, grid, arc, meridian, rho, z)
    moduli = (tuple(p.bending_modulus), tuple(p.spontaneous_curvature))
    bending = BendingTerm(eps, moduli[0][1], moduli[1][1], phi.size, phases=moduli)
    line = LineTerm(eps, p.line_tension, p.interface_width, p.extension)
    stab_u = line.stabilization()
    d_c = abs(moduli[1][0] - moduli[1][1])
    stab_u.a0 += 2.25 * BENDING_CONSTANT / eps * max(moduli[0]) * d_c**2
    terms = [bending, line]
    if p.gaussian_modulus[0] != p.gaussian_modulus[1]:  # equal moduli: a constant, left out
        terms.append(GaussianTerm(grid, eps, tuple(p.gaussian_modulus)))
    model = Model(
        grid=grid,
        fields=("phi", "u"),
        terms=terms,
        constraints=[AreaConstraint(eps), VolumeConstraint(), PhaseAreaConstraint(eps),
                     *centre_constraints(grid)],
        stabilization=[bending.stabilization(), stab_u],
    )
    return np.stack([phi, u]), model


def explicit_dt_estimate(grid: GridBackend, k: float, eps: float) -> float:
    """Explicit-Euler stability estimate 2 / rho(A): rho from the stabilized operator.

    rho(A) = 2 k c_b (eps Lmax^2 + 4 Lmax / eps + 4 / eps^3), Lmax = sum_d 4 / h_d^2
    (the largest |eigenvalue| of the discrete Laplacian).
    """
    lmax = float(np.sum(4.0 / grid.spacing**2))
    rho = 2 * k * BENDING_CONSTANT * (eps * lmax**2 + 4 * lmax / eps + 4 / eps**3)
    return 2.0 / rho


def stiffness(scene: Scene) -> float:
    """k_max, the largest bending modulus of the scene (of the membrane or its phases)."""
    if scene.phases is not None:
        return max(scene.phases.bending_modulus)
    return scene.membrane.bending_modulus
