r"""The constraints held on the phi = 0 surface (``[dynamics] surface_constraints``).

The flow holds diffuse functionals: the area (its Ginzburg-Landau functional), the
volume int psi(phi) dx and phase A's share of the membrane (model/constraints.py). Their
targets are the values of the initial tanh profile. The relaxed profile is not that
tanh (its width and shape across the membrane move with the multipliers, the curvature
and the grid), so at equilibrium the phi = 0 surface's area A_s, volume V_s and phase A
fraction f_s are off the scene's 4 pi, v 4 pi / 3 and f, by 1e-4 ... 6e-4 on the shipped
two-phase scenes at eps / h = 2.7, and by about as much on every level of a refinement
at fixed eps / h (docs/numerics.md, "The constraints on the phi = 0 surface"). On a
budded or nearly spherical vesicle that matters: there the sharp solution moves by
dE/df ~ 100 and dp/df ~ 170.

Each correction, at a steady state, moves the targets by the measured offsets,

.. math::
    C_A \leftarrow C_A + (4\pi - A_s),\qquad
    C_V \leftarrow C_V + (\tfrac{4\pi}{3} v - V_s),\qquad
    f_\mathrm{held} \leftarrow f_\mathrm{held} + (f - f_s),

(each diffuse functional follows its surface value one for one to first order), puts
the state onto the moved constraints (the L2-nearest point, as a refined level's warm
start) and lets the flow relax again, until every offset is below TOLERANCE (each
correction shrinks them 20-100x: two or three corrections).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .scene import Setup

#: the corrections stop once every offset (area and volume relative, fraction absolute)
#: is below this
TOLERANCE = 1e-6
#: at most this many corrections (each one relaxes the flow to a steady state again)
MAX_CORRECTIONS = 4


class SurfaceTargets:
    """The corrections of one run: ``correct`` at each steady state, ``saved`` for the
    checkpoint, ``restore`` on resume, ``offsets`` (before each correction and the last
    measured) for the summary."""

    def __init__(self, setup: Setup):
        self.setup = setup
        model = setup.model
        names = model.constraint_names
        self.area = names.index("area") if "area" in names else None
        self.volume = names.index("volume") if "volume" in names else None
        self.phase = (model.constraints[names.index("phase_area")]
                      if "phase_area" in names else None)  # fmt: skip
        self.volume_goal = 4.0 * math.pi / 3.0 * setup.reduced_volume
        self.offsets: list[dict[str, float]] = []

    def measure(self, state: np.ndarray) -> dict[str, float]:
        """Offsets of the phi = 0 surface from the scene's numbers: (4 pi - A_s) / 4 pi,
        (V - V_s) / V and f - f_s."""
        from .run import sharp_summary

        s = sharp_summary(self.setup, state)
        out = {}
        if self.area is not None:
            out["area"] = (4.0 * math.pi - s["area"]) / (4.0 * math.pi)
        if self.volume is not None:
            out["volume"] = (self.volume_goal - s["volume"]) / self.volume_goal
        if self.phase is not None:
            out["fraction"] = self.setup.scene.phases.fraction - s["fraction"]
        return out

    def correct(self, state: np.ndarray) -> bool:
        """At a steady state: measure, and move the targets unless the offsets are below
        TOLERANCE or MAX_CORRECTIONS were made; True if they moved."""
        offsets = self.measure(state)
        self.offsets.append(offsets)
        done = len(self.offsets) > MAX_CORRECTIONS
        if done or max(map(abs, offsets.values()), default=0.0) < TOLERANCE:
            return False
        targets = self.setup.model.targets
        if self.area is not None:
            targets[self.area] += 4.0 * math.pi * offsets["area"]
        if self.volume is not None:
            targets[self.volume] += self.volume_goal * offsets["volume"]
        if self.phase is not None:
            self.phase.fraction += offsets["fraction"]
        return True

    def saved(self) -> np.ndarray:
        """The moved targets and the held fraction, for the checkpoint."""
        held = [] if self.phase is None else [self.phase.fraction]
        return np.array([*self.setup.model.targets, *held, len(self.offsets)], dtype=float)

    def restore(self, saved: np.ndarray) -> None:
        """Continue with the targets of an interrupted run (``saved`` from :meth:`saved`;
        empty for a checkpoint written without surface constraints)."""
        saved = np.asarray(saved, dtype=float)
        if saved.size == 0:
            return
        model = self.setup.model
        n = len(model.targets)
        model.targets[:] = saved[:n]
        if self.phase is not None:
            self.phase.fraction = float(saved[n])
        self.offsets = [{}] * int(saved[-1])

    def summary(self) -> dict:
        """``surface_corrections`` of summary.json: the offsets before each correction
        and, last, those of the final state (after a resume: those measured since)."""
        return {"surface_corrections": [dict(o) for o in self.offsets if o]}
