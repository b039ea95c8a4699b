"""Sharp-interface axisymmetric shapes: the source's ODE boundary-value problems.

The shape equations (eq. 16)-(21), with the pressure of (eq. 14), are solved on a chain
of meridian segments by a collocation Newton (:mod:`.collocation`: scipy's solve_bvp
algorithm, compiled; docs/sharp.md).

Public API:

* ``solve_closed(reduced_volume, branch="prolate", spontaneous_curvature=0.0, *,
  bending_modulus=1, gaussian_modulus=0, pressure=None, guess=None)``: closed one-phase
  vesicle of area 4 pi (R0 = 1), or at fixed pressure;
* ``solve_two_phase(reduced_volume, fraction, line_tension, bending_modulus=(1, 1),
  spontaneous_curvature=(0, 0), gaussian_modulus=(0, 0), branch="prolate", *,
  pressure=None, guess=None)``: two coexisting phases (A around the top pole);
* ``budding_path(v, fraction, radii, ...)``: domain-induced budding, continuation in the
  boundary radius (through folds in the line tension) down to a closing neck;
* ``solve_endocytosis(sbar0, alpha=5.5, beta=pi/2, Sbar=3)`` and
  ``endocytosis_path(values, ...)``: the coated patch of sec. 4 (eq. 24-29);
* ``adhesion_path(contact_areas, sigmabar=4)``, ``detachment_force(path, sigmabar)``:
  adhesion to a flat substrate with a pole load (sec. 6, eq. 45-51);
* ``solve_edge(reduced_volume, anchoring_angle, wetting, ...)``: a patch whose edge
  meets a wall with conical anchoring (sec. 5, eq. 38-39);
* ``run_scene(scene, out_dir) -> dict`` for ``model = "sharp"`` scenes (writes
  ``result.h5`` and ``summary.json``, returns the summary), ``load_result(out_dir)``,
  ``plot_result(out_dir, png_path)`` (from :mod:`phasefield_vesicle.viz.sharp`);
* ``continuation.follow(step, start, start_value, values, name)``: the continuation
  driver of every case (step halving on failure);
* :class:`SharpSolution`: s, r, z, psi, H, lam, L, phase along the meridian from the top
  pole and energy, parts, tension, pressure, area, volume, reduced_volume,
  boundary_radius, neck_radius, residual.

Figures of the source: ``python -m phasefield_vesicle.sharp.figures fig5|fig6|fig7|fig9``.
"""

from .adhesion import adhesion_path, detachment_force
from .closed import solve_closed
from .edge import solve_edge
from .endocytosis import endocytosis_path, solve_endocytosis
from .results import load_result
from .scene import run_scene
from .solution import SharpSolution
from .twophase import budding_path, solve_two_phase


def __getattr__(name: str):
    if name == "plot_result":  # matplotlib loads only when a plot is asked for
        from ..viz.sharp import plot_result

        return plot_result
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "SharpSolution",
    "adhesion_path",
    "budding_path",
    "detachment_force",
    "endocytosis_path",
    "load_result",
    "plot_result",
    "run_scene",
    "solve_closed",
    "solve_edge",
    "solve_endocytosis",
    "solve_two_phase",
]
