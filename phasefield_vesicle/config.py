"""Scene files: TOML -> frozen, typed, validated dataclasses.

Every key is declared once, as a dataclass field whose metadata holds its
:class:`Spec` (documentation, unit, allowed range or choices). Validation, the
``--set`` overrides and ``docs/configs.md`` are all derived from these declarations.
Config files are data: values are parsed by :mod:`tomllib`, never evaluated.

Units are dimensionless (see :mod:`phasefield_vesicle.units`): lengths in R0, the
radius of the sphere of equal area; energies in k, the bending modulus of W = k (H - C)^2.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .io.files import is_regular_file

REQUIRED = object()


@dataclass(frozen=True)
class Spec:
    """What a key means and which values it accepts."""

    doc: str
    unit: str = ""
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    length: tuple[int, ...] | None = None

    def describe(self) -> str:
        """Allowed values in words, e.g. ``(0, 1]`` or ``one of 'a', 'b'``."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.low is None and self.high is None:
            return "any"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if self.low_open or self.low is None else "["
        right = ")" if self.high_open or self.high is None else "]"
        return f"{left}{lo}, {hi}{right}"

    def admits(self, value: float) -> bool:
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (
            self.high is not None and (value > self.high or (self.high_open and value == self.high))
        )


def key(default: Any = REQUIRED, /, doc: str = "", **spec: Any) -> Any:
    """Declare a scene key: its default and its :class:`Spec`."""
    kwargs: dict[str, Any] = {"metadata": {"spec": Spec(doc=doc, **spec)}}
    if default is not REQUIRED:
        kwargs["default"] = default
    return field(**kwargs)


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class SceneSection:
    """``[scene]``: what is simulated and by which model."""

    name: str = key(doc="name of the scene, used in results and plots")
    model: str = key(
        "phase-field",
        doc="'phase-field': diffuse-interface gradient flow; 'sharp': axisymmetric "
        "shape equations solved as a boundary-value problem",
        choices=("phase-field", "sharp"),
    )
    geometry: str = key(
        "axisymmetric",
        doc="'axisymmetric': cylindrical (r, z) grid; '3d': periodic Cartesian box",
        choices=("axisymmetric", "3d"),
    )


@dataclass(frozen=True)
class MembraneSection:
    """``[membrane]``: elasticity, constraints and the initial shape (one phase)."""

    reduced_volume: float | None = key(
        None,
        doc="v = V / (4/3 pi R0^3) of the phi = 0 surface; derived from `aspect_ratio` "
        "when omitted",
        low=0.0,
        high=1.0,
        low_open=True,
    )
    bending_modulus: float = key(
        1.0, doc="k of W = k (H - C)^2 (eq. 12); Helfrich's kappa = k / 2", unit="k", low=0.0,
        low_open=True,
    )
    spontaneous_curvature: float = key(
        0.0, doc="C of W = k (H - C)^2; Helfrich's c0 = 2 C", unit="1/R0", low=-20.0, high=20.0
    )
    spontaneous_curvature_profile: str | None = key(
        None,
        doc="C as an expression of s (arclength from the top pole along the initial "
        "shape, carried along the normals), r and z, e.g. "
        "'1.5 * (1 - tanh(5.5 * (s - 0.8)))' (eq. 27); whitelisted functions tanh exp "
        "sin cos sqrt abs log min max, never eval'd; replaces spontaneous_curvature "
        "(one-phase phase-field scenes)",
        unit="1/R0",
    )
    initial: str = key(
        "sphere",
        doc="initial shape: a sphere, or a prolate or oblate spheroid of area 4 pi R0^2",
        choices=("sphere", "prolate", "oblate"),
    )
    aspect_ratio: float | None = key(
        None,
        doc="polar over equatorial semi-axis of the initial spheroid (> 1 prolate, < 1 "
        "oblate); derived from `reduced_volume` when omitted",
        low=0.05,
        high=20.0,
    )


@dataclass(frozen=True)
class PhasesSection:
    """``[phases]``: two coexisting lipid phases, A (u = +1) and B (u = -1); a scene with
    this section carries a composition field, one without it does not."""

    fraction: float = key(0.2, doc="area fraction of phase A", low=0.0, high=1.0,
                          low_open=True, high_open=True)
    line_tension: float = key(1.0, doc="sigma, energy per length of the A/B boundary",
                              unit="k/R0", low=0.0, high=100.0)
    bending_modulus: tuple[float, ...] = key(
        (1.0, 1.0), doc="[k_A, k_B] of W = k (H - C)^2", unit="k", low=0.0, low_open=True,
        high=100.0, length=(2,),
    )
    spontaneous_curvature: tuple[float, ...] = key(
        (0.0, 0.0), doc="[C_A, C_B]", unit="1/R0", low=-20.0, high=20.0, length=(2,)
    )
    gaussian_modulus: tuple[float, ...] = key(
        (0.0, 0.0), doc="[kG_A, kG_B] of kG K; at fixed topology only the difference "
        "matters, through the domain boundaries (phase field: axisymmetric grid only, "
        "the size of kG_A - kG_B below k of the phase with the lower kG; 3D needs "
        "kG_A = kG_B)",
        unit="k", low=-100.0, high=100.0,
        length=(2,),
    )
    initial: str = key("cap", doc="'cap': one domain of phase A around the top pole; "
                       "'random': small random composition around the mean",
                       choices=("cap", "random"))
    interface_width: float = key(
        0.1, doc="xi of the composition profile u = tanh(s / (sqrt2 xi)) along the membrane; "
        "at least two grid spacings", unit="R0", low=0.0, high=1.0, low_open=True,
    )
    noise: float = key(0.2, doc="amplitude of the 'random' initial composition",
                       low=0.0, high=1.0)
    seed: int = key(0, doc="random seed of the 'random' initial composition", low=0)
    extension: float = key(
        1e-3, doc="eta of the off-membrane extension (eta/2) int (1 - (1-phi^2)^2) "
        "|grad u|^2", unit="k", low=0.0, high=1.0,
    )
    on_pinch: str = key(
        "stop", doc="when the neck radius falls below the resolvable width (1.5 eps): "
        "record the event and 'stop', or 'continue'", choices=("stop", "continue"),
    )


@dataclass(frozen=True)
class GridSection:
    """``[grid]``: discretization of the phase field."""

    cells: tuple[int, ...] | None = key(
        None,
        doc="cells per axis: [n_r, n_z] (axisymmetric) or [n_x, n_y, n_z] (3d); default: "
        "derived from the box and the narrower interface width at width_in_cells",
        low=4,
        high=4096,
        length=(2, 3),
    )
    width_in_cells: float = key(
        2.5,
        doc="min(epsilon, xi) / h of the derived grid when cells is omitted (2.5: the "
        "sphere's diffuse energy within 1 %, docs/numerics.md)",
        low=2.0,
        high=20.0,
    )
    interface_width: float = key(
        0.06,
        doc="epsilon of the profile tanh(d / (sqrt(2) epsilon)); at least 2 grid spacings",
        unit="R0",
        low=0.0,
        high=0.5,
        low_open=True,
    )
    box: tuple[float, ...] | None = key(
        None,
        doc="domain size: [r_max, z_length] (axisymmetric, z centred on 0) or "
        "[L_x, L_y, L_z] (3d, centred on 0); default: the initial shape plus a margin "
        "of 0.3 R0 + 8 epsilon",
        unit="R0",
        low=0.0,
        low_open=True,
        length=(2, 3),
    )


@dataclass(frozen=True)
class DynamicsSection:
    """``[dynamics]``: the gradient flow and when it stops."""

    stepper: str = key(
        "imex",
        doc="'imex': stabilized linearly implicit scheme with adaptive dt; 'explicit': "
        "py-pde's explicit Euler (the baseline, bound by dt ~ h^4)",
        choices=("imex", "explicit"),
    )
    linear: str = key(
        "auto",
        doc="implicit part of the imex step: 'jacobian' (frozen Hessian, sparse LU; "
        "Newton-fast to equilibrium), 'stabilized' (constant coefficients, transform "
        "solve; cheap steps, slow interface motion); 'auto': jacobian on axisymmetric "
        "grids, stabilized in 3d",
        choices=("auto", "jacobian", "stabilized"),
    )
    surface_constraints: bool = key(
        False,
        doc="imex: hold area, volume and phase fraction on the phi = 0 surface: at each steady "
        "state the diffuse targets are moved by the surface's offsets (1e-4 ... 6e-4 at "
        "eps / h = 2.7) and the flow relaxes again, until they are below 1e-6 "
        "(docs/numerics.md)",
    )
    factorization: str = key(
        "superlu",
        doc="sparse LU of the 'jacobian' linear part: 'superlu' (SciPy; serial, "
        "bit-reproducible on resume) or 'pardiso' (Intel MKL through pypardiso, the "
        "optional extra phasefield-vesicle[pardiso]; several times faster on fine grids)",
        choices=("superlu", "pardiso"),
    )
    scheme: str = key(
        "RK111",
        doc="IMEX Runge-Kutta tableau (imex stepper only)",
        choices=("RK111", "RK222", "RK443"),
    )
    dt: float | None = key(
        None,
        doc="initial time step (imex) or fixed time step (explicit); default: 0.9 times "
        "the explicit stability estimate for 'explicit', 1e-4 for 'imex'",
        unit="tau",
        low=0.0,
        low_open=True,
    )
    dt_max: float = key(
        1e6,
        doc="largest time step the imex stepper may adapt to (lower it to resolve "
        "dynamics, e.g. for movies)",
        unit="tau",
        low=0.0,
        low_open=True,
    )
    t_end: float = key(
        1e9,
        doc="simulated time at which the run stops (once dt grows past the shape "
        "relaxation time, t is a pseudo-time; lower dt_max to follow real dynamics)",
        unit="tau",
        low=0.0,
        low_open=True,
    )
    tolerance: float = key(
        1e-6,
        doc="steady state: stop when the relative dissipation rate |dE/dt| / (k_max "
        "max(|E|, 4 pi k_max)) of the constrained flow, or the relative Newton decrement "
        "of an imex step of dt k_max >= 1, stays below this for three steps (k_max: the "
        "largest bending modulus; docs/numerics.md)",
        unit="1/tau",
        low=0.0,
        low_open=True,
    )
    max_steps: int = key(1_000_000, doc="stop after this many accepted steps", low=1)
    wall_limit: float | None = key(
        None,
        doc="stop (reason 'wall_limit') after this much wall-clock time, counted over "
        "all resumes of the run; default: no limit",
        unit="s",
        low=0.0,
        low_open=True,
    )
    on_topology: str = key(
        "stop", doc="when the number of pieces, the Euler characteristic or the axis "
        "crossings of the phi = 0 surface change (a pinch-off, fusion, a hole): record "
        "the event and 'stop', or 'continue' (a steady state after a change is then "
        "reported as 'steady state after a topology change', not converged)",
        choices=("stop", "continue"),
    )
    constraint_tolerance: float = key(
        1e-9,
        doc="largest relative error of area and volume an accepted step may leave",
        low=0.0,
        high=1e-3,
        low_open=True,
    )


@dataclass(frozen=True)
class OutputSection:
    """``[output]``: what is stored."""

    every: int = key(50, doc="store a snapshot every this many accepted steps", low=1)
    checkpoint_seconds: float = key(
        60.0, doc="also write a snapshot and checkpoint after this much wall-clock time",
        unit="s", low=0.0,
    )
    progress: bool = key(True, doc="show a progress line with ETA on stderr")


@dataclass(frozen=True)
class SharpSection:
    """``[sharp]``: the sharp-interface axisymmetric solver (``model = "sharp"``).

    Lengths in R0 (in 1/H0 for ``endocytosis``), energies in k. ``[membrane]`` gives
    the reduced volume, bending modulus and spontaneous curvature of one-phase cases;
    ``two-phase`` reads fraction, line tension and the per-phase moduli from the same
    ``[phases]`` section as the phase-field model, and is the default case of any
    scene that has one.
    """

    case: str = key(
        "closed",
        doc="'closed': one-phase vesicle (eq. 16-21 with pressure); 'two-phase': "
        "coexisting phases with line tension, from [phases] (the default when the scene "
        "has [phases]); 'endocytosis': coated patch (sec. 4, "
        "eq. 24-29); "
        "'adhesion': vesicle on a flat substrate with a pole load (sec. 6, eq. 45-51); "
        "'edge': patch meeting a wall with conical anchoring (sec. 5, eq. 38-39)",
        choices=("closed", "two-phase", "endocytosis", "adhesion", "edge"),
    )
    branch: str | None = key(
        None,
        doc="shape branch of closed and two-phase cases; default: membrane.initial "
        "('sphere' -> 'prolate')",
        choices=("prolate", "oblate", "stomatocyte"),
    )
    pressure: float | None = key(
        None,
        doc="fix the pressure instead of the volume (closed, two-phase); then "
        "membrane.reduced_volume is ignored",
        unit="k/R0^3",
        low=-1e4,
        high=1e4,
    )
    continuation: str = key(
        "none",
        doc="parameter followed from `start` to `stop` in `points` steps: "
        "'reduced_volume' (closed, edge), 'line_tension' or 'boundary_radius' (two-phase; "
        "the latter passes folds, sigma becomes an unknown), 'sbar0' (endocytosis), "
        "'contact_area' (adhesion), 'wetting' (edge)",
        choices=("none", "reduced_volume", "line_tension", "boundary_radius", "sbar0",
                 "contact_area", "wetting"),
    )
    start: float | None = key(
        None,
        doc="first value of the continuation parameter; default: the case's own value",
        low=-1e4, high=1e4,
    )
    stop: float | None = key(
        None, doc="last value of the continuation parameter (required with continuation)",
        low=-1e4, high=1e4,
    )
    points: int = key(20, doc="number of continuation points (start and stop included)",
                      low=2, high=2000)
    stop_neck: float = key(
        0.0,
        doc="end a continuation early, as converged, once the neck radius falls below this "
        "(0: never)",
        unit="R0",
        low=0.0,
        high=1.0,
    )
    alpha: float = key(5.5, doc="steepness of the coat profile C = beta/2 {1 - tanh[alpha "
                       "(s - s0)]} (eq. 27)", low=0.0, high=1e3, low_open=True)
    beta: float = key(1.5707963267948966, doc="coat curvature scale beta of eq. 27",
                      unit="H0", low=-20.0, high=20.0)
    sbar0: float = key(0.3, doc="coat size sbar0 of eq. 27", unit="1/H0", low=0.0,
                       high=50.0)
    total_arclength: float = key(3.0, doc="patch length Sbar (eq. 29)", unit="1/H0",
                                 low=0.0, high=100.0, low_open=True)
    sigmabar: float = key(4.0, doc="adhesion energy sigmabar = R^2 sigma / k (eq. 51)",
                          unit="k/R^2", low=0.0, high=1e3, low_open=True)
    contact_area: float = key(0.2, doc="contact area alpha_c = a_c / (2 pi R^2), free area "
                              "2 - alpha_c (eq. 45)", low=0.0, high=2.0, low_open=True,
                              high_open=True)
    anchoring_angle: float = key(60.0, doc="conical anchoring angle gamma, n . N = cos "
                                 "gamma (eq. 38)", unit="deg", low=0.0, high=180.0,
                                 low_open=True, high_open=True)
    wetting: float = key(0.0, doc="wetting energy sigma per wetted wall area (eq. 36)",
                         unit="k/R0^2", low=-1e3, high=1e3)
    edge_volume: float | None = key(
        None,
        doc="reduced volume V / (4/3 pi R0^3) of the liquid under the patch; default: "
        "the spherical cap of the anchoring angle", low=0.0, high=5.0, low_open=True,
    )
    tolerance: float = key(1e-7, doc="solve_bvp tolerance (relative collocation residual)",
                           low=1e-12, high=1e-2)


# ------------------------------------------------- substrate and loads (issue 15)


@dataclass(frozen=True)
class SubstrateSection:
    """``[substrate]``: a flat, impenetrable substrate the membrane adheres to (sec. 6;
    phase-field scenes; derivation in docs/theory.md, eq. A1-A6)."""

    normal: str = key(
        "z", doc="grid axis normal to the substrate; the vesicle lies on its + side "
        "(axisymmetric: 'z' only)", choices=("x", "y", "z"),
    )
    height: float | None = key(
        None, doc="position of the substrate plane along `normal`; default: the lowest "
        "point of the initial shape (touching it); must not cut the initial shape",
        unit="R0", low=-1e3, high=1e3,
    )
    adhesion: float = key(
        0.0, doc="w, adhesion energy per contact area (sharp limit -w x contact area; "
        "the sharp solver's sigmabar)", unit="k/R0^2", low=0.0, high=1e3,
    )
    adhesion_phases: tuple[float, ...] | None = key(
        None, doc="[w_A, w_B], phase-dependent w of a two-phase scene (replaces "
        "`adhesion`)", unit="k/R0^2", low=0.0, high=1e3, length=(2,),
    )
    adhesion_profile: str | None = key(
        None, doc="w as an expression of the in-plane coordinates (3d: the two axes other "
        "than `normal`, e.g. 'x', 'y'; axisymmetric: 'r'), e.g. "
        "'4 * (1 + tanh(5 * sin(3 * x))) / 2'; whitelisted functions tanh exp sin cos "
        "sqrt abs log min max, never eval'd; replaces `adhesion`; must be >= 0",
        unit="k/R0^2",
    )
    range: float | None = key(
        None, doc="ell, range of the contact potential of the membrane's centre height: "
        "full attraction at the plane, none beyond ell; default: grid.interface_width",
        unit="R0", low=0.0, high=1.0, low_open=True,
    )
    repulsion: float | None = key(
        None, doc="beta, energy per area of a membrane centre below the plane (more than "
        "ell below it): the substrate's impenetrability; default 25 x the largest w (the "
        "ratio the contact potential's barrier is tuned at), 100 if w = 0",
        unit="k/R0^2", low=0.0, high=1e5, low_open=True,
    )


@dataclass(frozen=True)
class LoadSection:
    """``[load]``: external loads of phase-field scenes: a fixed osmotic pressure instead
    of the volume constraint, and a point force at the top pole (eq. 43-44)."""

    pressure: float | None = key(
        None, doc="fix the pressure difference p (inside minus outside) instead of the "
        "volume: the energy gets -p V and the volume is free (the summary reports it); "
        "0 is the sharp adhesion model's condition (eq. 48)", unit="k/R0^3",
        low=-1e4, high=1e4,
    )
    pole_height: float | None = key(
        None, doc="hold the top pole (on the axis) at this height above the substrate "
        "plane (the outer solution's plane, 0.129 x substrate.range below the attached "
        "membrane: the sharp shape's height, docs/theory.md A12), or above z = 0 without "
        "a substrate; the multiplier is the pole force F "
        "(summary: pole_force = F / (2 pi k / R0), the sharp solver's Fbar, eq. 51; > 0 "
        "pulls away from the substrate); axisymmetric only", unit="R0", low=0.0,
        high=1e3, low_open=True,
    )


def _check_substrate(scene: Scene) -> None:
    """Cross-key checks of [substrate] and [load] (the geometry checks need the grid:
    scene.py)."""
    src, s, ld = scene.source, scene.substrate, scene.load
    phase_field = scene.scene.model == "phase-field"
    axisymmetric = scene.scene.geometry == "axisymmetric"
    if s is not None:
        if not phase_field:
            raise ConfigError(src, "[substrate]", "applies to phase-field scenes (sharp: "
                              "[sharp] case = 'adhesion')")
        if axisymmetric and s.normal != "z":
            raise ConfigError(src, "substrate.normal", f"got {s.normal!r}; allowed on the "
                              "axisymmetric grid: 'z' (the axis)")
        if s.adhesion_phases is not None and scene.phases is None:
            raise ConfigError(src, "substrate.adhesion_phases", "needs a [phases] section "
                              "(one phase: substrate.adhesion)")
        if s.adhesion_profile is not None:
            if s.adhesion_phases is not None:
                raise ConfigError(src, "substrate.adhesion_profile", "give either "
                                  "adhesion_profile or adhesion_phases, not both")
            from .expressions import compile_expression

            compile_expression(s.adhesion_profile, substrate_plane_axes(scene), src,
                               "substrate.adhesion_profile")
    if ld is not None:
        if not phase_field:
            raise ConfigError(src, "[load]", "applies to phase-field scenes (sharp: "
                              "[sharp] pressure, case = 'adhesion')")
        if ld.pole_height is not None and not axisymmetric:
            raise ConfigError(src, "load.pole_height", "the pole load needs the "
                              "axisymmetric grid")


def substrate_plane_axes(scene: Scene) -> tuple[str, ...]:
    """Variables of substrate.adhesion_profile: the in-plane coordinates."""
    if scene.scene.geometry == "axisymmetric":
        return ("r",)
    return tuple(a for a in "xyz" if a != scene.substrate.normal)


@dataclass(frozen=True)
class Scene:
    """A validated scene: one frozen object per TOML section, plus where it came from."""

    scene: SceneSection
    membrane: MembraneSection = field(default_factory=MembraneSection)
    grid: GridSection = field(default_factory=GridSection)
    dynamics: DynamicsSection = field(default_factory=DynamicsSection)
    output: OutputSection = field(default_factory=OutputSection)
    phases: PhasesSection | None = None
    sharp: SharpSection = field(default_factory=SharpSection)
    substrate: SubstrateSection | None = None
    load: LoadSection | None = None
    source: str = "<scene>"
    text: str = ""

    @property
    def name(self) -> str:
        return self.scene.name


SECTIONS: dict[str, type] = {
    "scene": SceneSection,
    "membrane": MembraneSection,
    "grid": GridSection,
    "dynamics": DynamicsSection,
    "output": OutputSection,
    "phases": PhasesSection,
    "sharp": SharpSection,
    "substrate": SubstrateSection,
    "load": LoadSection,
}
#: Sections that exist only when the file has them (a one-phase scene has no [phases]).
OPTIONAL = {"phases", "substrate", "load"}


# --------------------------------------------------------------------------- parsing


def _check_value(source: str, name: str, hint: Any, spec: Spec, value: Any) -> Any:
    """Coerce a TOML value to the declared type, or raise a one-line ConfigError."""
    optional = False
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional, hint = True, args[0]
    if value is None and optional:
        return None
    allowed = spec.describe()

    def fail(what: str) -> typing.NoReturn:
        raise ConfigError(source, name, f"{what}; allowed: {allowed}")

    if typing.get_origin(hint) is tuple:
        item = typing.get_args(hint)[0]
        if not isinstance(value, list | tuple):
            fail(f"expected a list of {item.__name__}, got {_brief(value)}")
        if spec.length is not None and len(value) not in spec.length:
            lengths = " or ".join(str(n) for n in spec.length)
            fail(f"expected {lengths} entries, got {len(value)}")
        scalar = dataclasses.replace(spec, choices=None, length=None)
        return tuple(_check_value(source, name, item, scalar, v) for v in value)
    if hint is bool:
        if not isinstance(value, bool):
            fail(f"expected true or false, got {_brief(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(f"expected an integer, got {_brief(value)}")
    elif hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            fail(f"expected a number, got {_brief(value)}")
        value = _as_float(value)
        if not math.isfinite(value):
            fail(f"expected a finite number, got {_brief(value)}")
    elif hint is str:
        if not isinstance(value, str):
            fail(f"expected a string, got {_brief(value)}")
    if spec.choices is not None and value not in spec.choices:
        fail(f"got {_brief(value)}")
    if isinstance(value, int | float) and not spec.admits(value):
        fail(f"got {_brief(value)}")
    return value


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved annotations of a section class (resolving them costs milliseconds)."""
    return typing.get_type_hints(cls)


def _as_float(value: int | float) -> float:
    """``float(value)``, inf for an integer beyond the float range."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _build_section(source: str, section: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(source, f"[{section}]", "expected a table of keys")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            source,
            f"{section}.{unknown[0]}",
            f"unknown key; allowed: {', '.join(sorted(fields))}",
        )
    values = {}
    for name, f in fields.items():
        spec = f.metadata["spec"]
        if name in data:
            values[name] = _check_value(source, f"{section}.{name}", hints[name], spec, data[name])
        elif f.default is dataclasses.MISSING:
            raise ConfigError(source, f"{section}.{name}", f"required key is missing ({spec.doc})")
    return cls(**values)


#: Deepest nesting of tables and arrays accepted in a scene (sections are depth 1, keys
#: 2, a list of numbers 3); deeper input is refused before it reaches any recursion.
MAX_DEPTH = 8
#: Largest scene file read (a scene is a few hundred bytes).
MAX_FILE_SIZE = 1 << 20


def _brief(value: Any, n: int = 60) -> str:
    """``repr`` of a config value, cut to ``n`` characters (and safe for any nesting)."""
    if isinstance(value, list | dict) and _depth(value) > MAX_DEPTH:
        return f"<{type(value).__name__} nested deeper than {MAX_DEPTH}>"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"<integer of {len(str(abs(value)))} digits>"
    text = repr(value)
    return text if len(text) <= n else text[: n - 4] + "...'"


def _depth(value: Any) -> int:
    """Nesting depth of lists and dicts, without recursion (1 for a flat one)."""
    depth, level = 0, [value]
    while level:
        level = [v for x in level if isinstance(x, list | dict)
                 for v in (x.values() if isinstance(x, dict) else x)]
        depth += 1
        if depth > MAX_DEPTH + 1:
            break
    return depth - 1


def _toml_loads(text: str, source: str) -> dict:
    """``tomllib.loads`` with every failure a one-line ConfigError."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(source, None, f"malformed TOML: {err}") from None
    except RecursionError:
        raise ConfigError(source, None, f"malformed TOML: nested deeper than {MAX_DEPTH} "
                          "levels") from None
    except ValueError as err:  # integer literals beyond Python's conversion limit
        raise ConfigError(source, None, f"malformed TOML: {str(err)[:80]}") from None
    _check_depth(data, source)
    return data


def _check_depth(data: dict, source: str) -> None:
    if _depth(data) > MAX_DEPTH:
        raise ConfigError(source, None, f"tables or arrays nested deeper than {MAX_DEPTH} "
                          "levels; a scene has sections of keys with lists of numbers")


def parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (``0.8``, ``[32, 64]``, ``"imex"``), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        return text


def apply_overrides(data: dict, overrides: typing.Iterable[str], source: str) -> dict:
    """Apply ``section.key=value`` overrides to raw TOML data (returns a new dict)."""
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for item in overrides:
        path, sep, value = item.partition("=")
        section, dot, name = path.strip().partition(".")
        if not sep or not dot or not name:
            raise ConfigError(source, f"--set {item}", "expected section.key=value")
        if section not in SECTIONS:
            raise ConfigError(
                source, f"--set {item}", f"unknown section; allowed: {', '.join(SECTIONS)}"
            )
        data.setdefault(section, {})[name.strip()] = parse_value(value.strip())
    return data


def scene_from_dict(data: dict, source: str = "<scene>", text: str = "") -> Scene:
    """Validate raw TOML data into a :class:`Scene` (raises :class:`ConfigError`)."""
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            source, f"[{unknown[0]}]", f"unknown section; allowed: {', '.join(SECTIONS)}"
        )
    if "scene" not in data:
        raise ConfigError(source, "[scene]", "required section is missing")
    sections = {
        name: _build_section(source, name, cls, data.get(name, {}))
        for name, cls in SECTIONS.items()
        if name not in OPTIONAL or name in data
    }
    scene = Scene(**sections, source=source, text=text)
    _check_consistency(scene)
    _check_substrate(scene)
    return scene


def scene_from_text(text: str, source: str) -> Scene:
    """Validate a scene from its TOML text (e.g. the copy stored in a result file)."""
    return scene_from_dict(_toml_loads(text, source), source, text)


def load_scene(path: str | Path, overrides: typing.Iterable[str] = ()) -> Scene:
    """Read, override and validate a scene file."""
    text = read_scene_text(path)
    source = str(path)
    data = _toml_loads(text, source)
    overrides = list(overrides)
    if overrides:
        data = apply_overrides(data, overrides, source)
        _check_depth(data, source)
        text = dumps(data)
    return scene_from_dict(data, source, text)


def read_scene_text(path: str | Path) -> str:
    """The text of a scene file; a path that is empty, not a regular file (a FIFO or a
    device such as /dev/zero would block or never end), larger than 1 MiB or not UTF-8
    text is refused before reading, with a one-line ConfigError."""
    source = str(path)
    if not source or "\0" in source:
        raise ConfigError(repr(source), None, "not a file name (empty, or a NUL character)")
    try:
        if not is_regular_file(path):
            raise ConfigError(source, None, "cannot read the file: not a regular file (a "
                              "directory, FIFO or device); give a scene TOML file")
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_SIZE + 1)
        if len(data) > MAX_FILE_SIZE:
            raise ConfigError(source, None, f"a scene file is at most {MAX_FILE_SIZE} bytes")
        return data.decode()
    except OSError as err:
        raise ConfigError(source, None, f"cannot read the file ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(source, None, "not a text file") from None


def builtin_config(name: str = "default") -> Path:
    """Path of a scene shipped with the package (``configs/NAME.toml``)."""
    path = Path(str(resources.files("phasefield_vesicle") / "configs" / f"{name}.toml"))
    if not path.exists():
        raise ConfigError(f"{name}.toml", None, "no such shipped config; shipped: "
                          + ", ".join(shipped_scenes()))
    return path


def shipped_scenes() -> list[str]:
    """Names of the scenes shipped with the package (usable wherever a file is)."""
    folder = Path(str(resources.files("phasefield_vesicle") / "configs"))
    return sorted(p.stem for p in folder.glob("*.toml"))


def scene_path(source: str | Path) -> Path:
    """A scene file, or the shipped scene of that name (``budding``) if no such file
    exists and the name has no folder and no suffix."""
    path = Path(source)
    if not path.exists() and path.suffix == "" and path.parent == Path("."):
        return builtin_config(str(source))
    return path


# --------------------------------------------------------------------------- consistency


def _check_name(source: str, name: str) -> None:
    """A scene name is a label: printable, not blank, at most 200 characters."""
    if not name.strip() or len(name) > 200 or not name.isprintable():
        raise ConfigError(source, "scene.name", f"got {name[:40]!r}; allowed: 1 to 200 "
                          "printable characters, not all blank")


def _check_consistency(scene: Scene) -> None:
    """Cross-key checks that a single key's range cannot express."""
    src, m, g = scene.source, scene.membrane, scene.grid
    _check_name(src, scene.scene.name)
    ndim = 2 if scene.scene.geometry == "axisymmetric" else 3
    if g.cells is not None and len(g.cells) != ndim:
        raise ConfigError(
            src, "grid.cells", f"{scene.scene.geometry} geometry needs {ndim} entries"
        )
    if g.box is not None and len(g.box) != ndim:
        raise ConfigError(src, "grid.box", f"{scene.scene.geometry} geometry needs {ndim} entries")
    if m.spontaneous_curvature_profile is not None:
        from .expressions import compile_expression

        if scene.phases is not None or scene.scene.model == "sharp":
            raise ConfigError(src, "membrane.spontaneous_curvature_profile",
                              "a profile applies to one-phase phase-field scenes (two "
                              "phases: [phases] spontaneous_curvature; sharp: [sharp] "
                              "case = 'endocytosis')")
        compile_expression(m.spontaneous_curvature_profile, ("s", "r", "z"), src,
                           "membrane.spontaneous_curvature_profile")
    p = scene.phases
    if p is not None:
        kg, k = p.gaussian_modulus, p.bending_modulus
        if kg[0] != kg[1] and scene.scene.model != "sharp":
            if scene.scene.geometry != "axisymmetric":
                raise ConfigError(
                    src, "phases.gaussian_modulus", "kG_A != kG_B needs the axisymmetric "
                    "grid (the diffuse Gaussian term is axisymmetric only); allowed in 3D: "
                    "equal values"
                )
            low = int(kg[0] > kg[1])  # the phase with the lower kG
            if abs(kg[0] - kg[1]) >= k[low]:
                raise ConfigError(
                    src, "phases.gaussian_modulus", f"|kG_A - kG_B| = {abs(kg[0] - kg[1]):g} "
                    f"must be below the bending modulus {k[low]:g} of the phase with the lower "
                    "kG: the phase field does not hold the topology, and a bending energy "
                    "k H^2 + kG K is bounded below only for -k <= kG <= 0"
                )
    if m.initial == "sphere":
        if m.reduced_volume not in (None, 1.0):
            raise ConfigError(
                src, "membrane.reduced_volume", "a sphere has reduced volume 1; choose "
                "initial = 'prolate' or 'oblate' for v < 1"
            )
        if m.aspect_ratio not in (None, 1.0):
            raise ConfigError(src, "membrane.aspect_ratio", "a sphere has aspect ratio 1")
    else:
        if m.reduced_volume is None and m.aspect_ratio is None:
            raise ConfigError(
                src, "membrane.reduced_volume", "give reduced_volume or aspect_ratio"
            )
        if m.aspect_ratio is not None and (m.aspect_ratio > 1) != (m.initial == "prolate"):
            raise ConfigError(
                src, "membrane.aspect_ratio",
                f"a {m.initial} spheroid needs aspect_ratio "
                f"{'> 1' if m.initial == 'prolate' else '< 1'}",
            )
        if m.reduced_volume is not None and m.aspect_ratio is None:
            from .shapes import spheroid_reduced_volume

            spec = MembraneSection.__dataclass_fields__["aspect_ratio"].metadata["spec"]
            limit = spec.high if m.initial == "prolate" else spec.low
            v_min = spheroid_reduced_volume(limit)
            if m.reduced_volume < v_min:
                raise ConfigError(
                    src, "membrane.reduced_volume",
                    f"{m.reduced_volume:g} needs a {m.initial} spheroid beyond aspect ratio "
                    f"{limit:g}; allowed [{v_min:.4f}, 1) for a {m.initial} start",
                )
        if m.reduced_volume is not None and m.aspect_ratio is not None:
            from .shapes import spheroid_reduced_volume

            v = spheroid_reduced_volume(m.aspect_ratio)
            if abs(v - m.reduced_volume) > 1e-3:
                raise ConfigError(
                    src, "membrane.aspect_ratio",
                    f"a spheroid of aspect ratio {m.aspect_ratio:g} has v = {v:.4f}, not "
                    f"{m.reduced_volume:g}; give only one of the two",
                )


# --------------------------------------------------------------------------- writing


def dumps(data: dict) -> str:
    """A (two-level) scene dictionary as TOML text (tomli-w; keys whose value is None,
    i.e. derived, are left out). ``tomllib.loads(dumps(d))`` gives ``d`` back."""
    import tomli_w

    def plain(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items() if v is not None}
        if isinstance(value, list | tuple):
            return [plain(v) for v in value]
        return value

    return tomli_w.dumps(plain(data))


def scene_text(scene: Scene) -> str:
    """The scene's TOML: the text it was read from, else its dictionary written out
    (a scene built in Python), so that a result always stores a readable scene."""
    return scene.text or dumps(scene_to_dict(scene))


def _toml_value(value: Any) -> str:
    """One value as a TOML literal on one line (tomli-w; the docs table, the tests)."""
    import tomli_w

    if value is None:
        return "(derived)"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return tomli_w.dumps({"v": value})[4:].strip()


def scene_to_dict(scene: Scene) -> dict:
    """The scene's values, all keys resolved (defaults included)."""
    return {
        name: {f.name: getattr(getattr(scene, name), f.name) for f in dataclasses.fields(cls)}
        for name, cls in SECTIONS.items()
        if getattr(scene, name) is not None
    }


def reference_markdown() -> str:
    """The key reference of ``docs/configs.md``, generated from the declarations."""
    out = []
    for section, cls in SECTIONS.items():
        out.append(f"### `[{section}]`\n\n{cls.__doc__.split(':', 1)[1].strip()}\n")
        out.append("| key | default | unit | allowed | meaning |\n|---|---|---|---|---|")
        for f in dataclasses.fields(cls):
            spec: Spec = f.metadata["spec"]
            default = "required" if f.default is dataclasses.MISSING else _toml_value(f.default)
            if f.default is None:
                default = "(derived)"
            allowed = spec.describe()
            if spec.length:
                allowed = f"{' or '.join(map(str, spec.length))} entries, each {allowed}"
            out.append(f"| `{f.name}` | `{default}` | {spec.unit} | {allowed} | {spec.doc} |")
        out.append("")
    return "\n".join(out)


MARKER = "<!-- generated by `python -m phasefield_vesicle.config docs/configs.md` -->"


def update_reference(path: str | Path) -> None:
    """Rewrite the generated key reference below the marker of a markdown file."""
    path = Path(path)
    text = path.read_text()
    head = text[: text.index(MARKER) + len(MARKER)] if MARKER in text else text + MARKER
    path.write_text(head + "\n\n" + reference_markdown() + "\n")


if __name__ == "__main__":  # python -m phasefield_vesicle.config [FILE.md]
    import sys

    if len(sys.argv) > 1:
        update_reference(sys.argv[1])
    else:
        print(reference_markdown())
