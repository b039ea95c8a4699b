"""Scene -> (grid, model, initial state): only the terms and fields a scene needs."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .config import GridSection, Scene
from .errors import ConfigError
from .grids import GridBackend, make_grid
from .model import AreaConstraint, BendingTerm, Model, VolumeConstraint
from .model.constraints import CentreConstraint, PhaseAreaConstraint
from .model.gaussian import GaussianTerm
from .model.line import LineTerm
from .model.load import PoleHeightConstraint, PressureTerm
from .model.substrate import OUTER_PLANE, SubstrateTerm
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


#: the least interface width in grid spacings a scene may ask for
MIN_WIDTH_IN_CELLS = 2.0


def shape_extent(scene: Scene, meridian: np.ndarray) -> tuple[float, ...]:
    """Per axis, the length the box needs: the initial shape's extent plus a margin of
    0.3 R0 + 8 eps on every side against the walls of the cylindrical grid, 0.3 R0 +
    3 eps in the periodic box, where the margins keep the periodic images 6 eps apart
    ([r_max, z_length] or [L_x, L_y, L_z])."""
    widths = 8.0 if scene.scene.geometry == "axisymmetric" else 3.0
    margin = 0.3 + widths * scene.grid.interface_width
    r_max = float(meridian[:, 0].max()) + margin
    z_len = float(np.ptp(meridian[:, 1])) + 2 * margin
    if scene.scene.geometry == "axisymmetric":
        return (r_max, z_len)
    return (2 * r_max, 2 * r_max, z_len)


def narrowest_width(scene: Scene) -> float:
    """min(eps, xi): the width the grid spacing must resolve."""
    eps = scene.grid.interface_width
    return min(eps, scene.phases.interface_width) if scene.phases is not None else eps


def default_box(scene: Scene, meridian: np.ndarray,
                cells: tuple[int, ...] | None = None) -> tuple[float, ...]:
    """The shape's extent (:func:`shape_extent`) stretched so that the cells of
    ``cells`` (default: the scene's) are cubes (h equal on every axis)."""
    cells = cells or scene.grid.cells
    ext = shape_extent(scene, meridian)
    h = max(e / n for e, n in zip(ext, cells, strict=True))
    return tuple(n * h for n in cells)


def derived_cells(scene: Scene, box: tuple[float, ...] | None, meridian: np.ndarray,
                  width_in_cells: float) -> tuple[int, ...]:
    """The fewest cells (FFT-friendly counts) with min(eps, xi) / h >= ``width_in_cells``
    in ``box`` (None: the shape's extent, then stretched to cubes)."""
    from scipy.fft import next_fast_len

    h = narrowest_width(scene) / width_in_cells
    lengths = box if box is not None else shape_extent(scene, meridian)
    counts = (max(4, math.ceil(b / h - 1e-9)) for b in lengths)
    # beyond 2^31 a count is too many anyway (the memory refusal says so); scipy's
    # next_fast_len takes a C long
    return tuple(next_fast_len(n, real=True) if n < 2**31 else n for n in counts)


#: bytes a run holds per cell and field, at least: about 24 float64 arrays (state,
#: stages, gradients, workspace); the Jacobian's factorization comes on top (plan)
BYTES_PER_UNKNOWN = 24 * 8


def memory_estimate(scene: Scene, cells: tuple[int, ...]) -> int:
    """Bytes a run of ``cells`` holds at least (BYTES_PER_UNKNOWN per cell and field)."""
    fields = 1 if scene.phases is None else 2
    return BYTES_PER_UNKNOWN * fields * math.prod(cells)


def machine_memory() -> int:
    """Bytes of physical memory of this machine."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def memory_refusal(scene: Scene, cells: tuple[int, ...]) -> str | None:
    """Why ``cells`` cannot run on this machine (None if they fit)."""
    need, have = memory_estimate(scene, cells), machine_memory()
    if need <= have:
        return None
    fit = have / (need / math.prod(cells))
    return (f"{list(cells)} ({math.prod(cells):.3g} cells) needs at least "
            f"{need / 2**30:.3g} GiB, more than this machine's {have / 2**30:.1f} GiB; "
            f"about {fit:.3g} cells fit (fewer cells, or a wider interface width)")


def grid_layout(scene: Scene, meridian: np.ndarray, memory: bool = True
                ) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """(cells, box) of a scene: as given, or derived (:func:`derived_cells`, docs/configs.md).

    Raises ConfigError naming the smallest cells that pass when the given ones leave an
    interface width below MIN_WIDTH_IN_CELLS spacings, and (``memory``) naming the size
    when the grid would not fit this machine's memory."""
    g = scene.grid
    cells = g.cells or derived_cells(scene, g.box, meridian, g.width_in_cells)
    box = tuple(g.box) if g.box is not None else default_box(scene, meridian, cells)
    h = max(b / n for b, n in zip(box, cells, strict=True))
    width = narrowest_width(scene)
    if width < MIN_WIDTH_IN_CELLS * h - 1e-12:
        which = "grid.interface_width" if width == g.interface_width else "phases.interface_width"
        least = derived_cells(scene, g.box, meridian, MIN_WIDTH_IN_CELLS)
        good = derived_cells(scene, g.box, meridian, GridSection().width_in_cells)
        raise ConfigError(
            scene.source, which,
            f"{width:g} is below two grid spacings (2 h = {2 * h:.4g}); grid.cells = "
            f"{list(least)} or more pass ({list(good)} for 1 % accuracy), or omit "
            "grid.cells to derive it",
        )
    refusal = memory_refusal(scene, tuple(cells)) if memory else None
    if refusal is not None:
        raise ConfigError(scene.source, "grid.cells", refusal)
    return tuple(cells), box


def phase_field(dist: np.ndarray, eps: float) -> np.ndarray:
    """The equilibrium profile phi = tanh(d / (sqrt2 eps)) of a signed distance d."""
    return np.tanh(dist / (SQRT2 * eps))


def build(scene: Scene) -> Setup:
    """Build grid, model and initial state of a phase-field scene."""
    m, g = scene.membrane, scene.grid
    meridian, v0 = initial_meridian(m.initial, m.reduced_volume, m.aspect_ratio)
    cells, box = grid_layout(scene, meridian)
    grid = make_grid(scene.scene.geometry, cells, box)
    eps = g.interface_width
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
    pole = apply_substrate_and_loads(scene, grid, model, meridian)
    model.targets = model.constraint_values(state)
    if pole is not None:
        model.targets[model.constraint_index("pole_height")] = pole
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
        constraints=[AreaConstraint(eps), VolumeConstraint(),
                     PhaseAreaConstraint(eps, p.fraction),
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


AXES = "xyz"
#: default range of the contact potential, ell = RANGE_FACTOR eps, and the repulsion's
#: default ratio to w, at which the barrier B_STAR cancels the boundary layer's
#: O(ell^(1/2)) energy (model/substrate.py; docs/theory.md, eq. A8)
RANGE_FACTOR = 1.0
REPULSION_RATIO = 25.0


def substrate_axis(scene: Scene) -> int:
    """Grid axis normal to the substrate (the axisymmetric grid's z is axis 1)."""
    if scene.scene.geometry == "axisymmetric":
        return 1
    return AXES.index(scene.substrate.normal)


def substrate_height(scene: Scene, meridian: np.ndarray) -> tuple[float, float]:
    """(substrate plane, lowest point of the initial shape) along the substrate normal."""
    normal_is_z = scene.scene.geometry == "axisymmetric" or scene.substrate.normal == "z"
    lowest = float(meridian[:, 1].min() if normal_is_z else -meridian[:, 0].max())
    height = scene.substrate.height
    return (lowest if height is None else height), lowest


def adhesion_strength(scene: Scene, grid: GridBackend):
    """w: the number, the pair [w_A, w_B], or the profile evaluated on every cell."""
    s = scene.substrate
    if s.adhesion_phases is not None:
        return tuple(s.adhesion_phases)
    if s.adhesion_profile is None:
        return s.adhesion
    from .config import substrate_plane_axes
    from .expressions import compile_expression

    names = substrate_plane_axes(scene)
    key = "substrate.adhesion_profile"
    profile = compile_expression(s.adhesion_profile, names, scene.source, key)
    if grid.geometry == "axisymmetric":
        coords = {"r": grid.meridian_coordinates()[0]}
    else:
        cells = grid.pde_grid.cell_coords
        coords = {a: cells[..., AXES.index(a)] for a in names}
    values = np.broadcast_to(profile(**coords), grid.shape)
    if not np.all(np.isfinite(values)) or values.min() < 0:
        raise ConfigError(scene.source, key, "must be finite and >= 0 on every cell "
                          f"(min {np.nanmin(values):.4g})")
    return values


def apply_substrate_and_loads(scene: Scene, grid: GridBackend, model: Model,
                              meridian: np.ndarray) -> float | None:
    """Add what [substrate] and [load] ask for to a built model: the adhesion term (and
    the release of the centre along the substrate normal, where the vesicle now rests),
    the pressure term in place of the volume constraint, the pole-height constraint.
    Returns the pole's target height (None without a pole load)."""
    s, ld, eps = scene.substrate, scene.load, scene.grid.interface_width
    base = 0.0
    if s is not None:
        axis = substrate_axis(scene)
        height, lowest = substrate_height(scene, meridian)
        if height > lowest + 1e-9:
            raise ConfigError(scene.source, "substrate.height",
                              f"{height:g} cuts the initial shape (its lowest point along "
                              f"{s.normal} is {lowest:.4g}); allowed: <= {lowest:.4g}")
        bottom = float(grid.pde_grid.axes_bounds[axis][0])
        if height - bottom < 4 * eps:
            raise ConfigError(scene.source, "substrate.height",
                              f"{height:g} lies within 4 interface widths of the box's end "
                              f"at {bottom:.4g}; allowed: >= {bottom + 4 * eps:.4g} (or "
                              "enlarge grid.box)")
        w = adhesion_strength(scene, grid)
        beta = s.repulsion or (REPULSION_RATIO * float(np.max(w)) or 100.0)
        term = SubstrateTerm(grid, eps, axis, height, w, s.range or RANGE_FACTOR * eps, beta)
        model.terms.append(term)
        model.stabilization[0] = term.stabilize(model.stabilization[0])
        centre = f"centre_{'z' if grid.geometry == 'axisymmetric' else s.normal}"
        model.constraints = [c for c in model.constraints if c.name != centre]
        base = height
    if ld is None:
        return None
    if ld.pressure is not None:
        model.constraints = [c for c in model.constraints if c.name != "volume"]
        if ld.pressure != 0.0:
            model.terms.append(PressureTerm(ld.pressure))
    if ld.pole_height is None:
        return None
    target = base + ld.pole_height
    if s is not None:  # the height above the outer solution's plane (docs/theory.md, A12)
        target += OUTER_PLANE * (s.range or RANGE_FACTOR * eps)
    top = float(meridian[:, 1].max())
    if abs(top - target) > eps:
        raise ConfigError(scene.source, "load.pole_height",
                          f"{ld.pole_height:g} is not within one interface width of the "
                          f"initial shape's pole ({top - base:.4g} above the plane): the "
                          f"first step would have to move it; start from a shape of that "
                          f"height ({spheroid_of_height(target - float(meridian[:, 1].min()))})")
    model.constraints.append(PoleHeightConstraint(grid, 0.5 * (base + top)))
    return target


def spheroid_of_height(height: float) -> str:
    """The membrane keys (in words) of the area-4 pi spheroid of a given height (polar
    diameter), for a scene whose pole load holds that height."""
    from scipy.optimize import brentq

    from .shapes import spheroid_meridian

    def mismatch(q):
        return float(np.ptp(spheroid_meridian(q, 401)[:, 1])) - height

    if not mismatch(0.05) < 0 < mismatch(20.0):
        return "no spheroid of area 4 pi has it"
    q = brentq(mismatch, 0.05, 20.0, xtol=1e-6)
    kind = "oblate" if q < 1 else "prolate"
    return f"membrane.initial = '{kind}', aspect_ratio = {q:.5f}"


def stiffness(scene: Scene) -> float:
    """k_max, the largest bending modulus of the scene (of the membrane or its phases)."""
    if scene.phases is not None:
        return max(scene.phases.bending_modulus)
    return scene.membrane.bending_modulus
