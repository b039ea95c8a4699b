"""The names, units and descriptions of what a result directory stores (docs/results.md).

Every dataset carries ``units`` and a one-line ``long_name``; quantities are looked up
here by name, so the writer, the validator and the openers agree on one table.
"""

from __future__ import annotations

#: Files are written with HDF5 1.10's file format as the oldest: its superblock, object
#: headers and indexes carry checksums, so damaged metadata is refused when read instead
#: of sending libhdf5 into a loop (the 1.8 format's object headers have none).
LIBVER = ("v110", "latest")

FORMAT = "phasefield-vesicle/2"
LEGACY_FORMATS = ("phasefield-vesicle/1",)
#: the sharp model's result (sharp/results.py): meridians and continuations, no grid
SHARP_FORMAT = "phasefield-vesicle-sharp/1"

ENERGY_CONVENTION = (
    "W = k (H - C)^2 + kG K, H = (k1 + k2)/2 (sphere: 4 pi k); Helfrich's "
    "kappa/2 (2H - c0)^2 has kappa = k/2, c0 = 2 C"
)
UNITS = {
    "length": "R0 = sqrt(A / 4 pi)",
    "energy": "k0, the unit of the scene's moduli (k with bending_modulus = 1, k_B with "
              "phase B at 1; docs/summary.md)",
    "time": "tau = R0^3 / (M k), M = 1",
}

#: Dimension names of the state arrays, slowest axis first (the arrays' C order).
AXES = {"axisymmetric": ("r", "z"), "3d": ("x", "y", "z")}

FIELDS = {
    "phi": ("1", "phase field: +1 inside the vesicle, -1 outside, membrane at phi = 0"),
    "u": ("1", "composition: +1 in phase A, -1 in phase B"),
}

COORDINATES = {
    "r": ("R0", "distance from the symmetry axis (cell centres)"),
    "z": ("R0", "position along the symmetry axis (cell centres)"),
    "x": ("R0", "cell centre x"),
    "y": ("R0", "cell centre y"),
    "t": ("tau", "time of the snapshot"),
    "step": ("1", "accepted time step"),
}

#: Time series columns: (units, long_name); columns not listed get ``_series_info``.
SERIES = {
    "step": ("1", "accepted time step"),
    "t": ("tau", "time"),
    "dt": ("tau", "time step that led to this state"),
    "energy": ("k", "diffuse energy functional"),
    "area": ("R0^2", "diffuse area functional"),
    "volume": ("R0^3", "diffuse volume functional"),
    "tension": ("k/R0^2", "area multiplier (membrane tension)"),
    "pressure": ("k/R0^3", "volume multiplier (pressure difference inside - outside)"),
    "rate": ("1/tau", "relative dissipation rate |dE/dt| / (k_max max(|E|, 4 pi k_max))"),
    "residual": ("1", "relative residual of the equilibrium multipliers"),
    "decrement": ("1", "relative Newton decrement of the step that led to this state "
                  "(NaN without one)"),
    "neck": ("R0", "estimated neck radius (NaN without a neck)"),
    "rejected": ("1", "rejected steps so far"),
}


def series_info(name: str) -> tuple[str, str]:
    """Units and long_name of a time series column (energy parts, multipliers too)."""
    if name in SERIES:
        return SERIES[name]
    if name.startswith("energy_"):
        return "k", f"energy term {name[7:]}"
    if name.startswith("multiplier_"):
        return "1", f"multiplier of the constraint {name[11:]}"
    return "1", f"constrained quantity {name}"


#: The sharp model's meridian datasets (sharp/results.py): (units, long_name).
MERIDIAN = {
    "s": ("R0", "arclength from the top pole"),
    "r": ("R0", "distance from the symmetry axis"),
    "z": ("R0", "height along the symmetry axis"),
    "psi": ("rad", "tangent angle: r' = cos psi, z' = sin psi (docs/sharp.md)"),
    "H": ("1/R0", "mean curvature (k1 + k2)/2, positive on a sphere"),
    "lam": ("k/R0^2", "tension lambda of the phase at this point"),
    "L": ("k/R0", "shear resultant L = k r (H - C)' (eq. 20)"),
    "phase": ("1", "phase of the point: 0 = A, 1 = B"),
}

#: What ``export`` writes the phi = 0 surface as (io/export.py).
MESH_FORMATS = ("vtp", "vtu", "ply", "stl", "obj")


def segment_name(step: int) -> str:
    """The file of the snapshot at ``step``, relative to the result directory."""
    return f"snapshots/{step:09d}.h5"


__all__ = [
    "AXES",
    "COORDINATES",
    "ENERGY_CONVENTION",
    "FIELDS",
    "FORMAT",
    "LEGACY_FORMATS",
    "MERIDIAN",
    "MESH_FORMATS",
    "SERIES",
    "SHARP_FORMAT",
    "UNITS",
    "segment_name",
    "series_info",
]
