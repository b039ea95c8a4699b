"""The figures of every accepted step: the constrained flow's multipliers (by
constraint name), its relative dissipation rate and residual, the constraints' drift,
and the series row they make (docs/results.md lists its columns)."""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import equilibrium_multipliers
from ..model import Evaluation
from ..model.constraints import phase_tensions
from ..scene import Setup, stiffness
from .base import Step, Tracker


def relative_rate(setup: Setup, ev: Evaluation) -> tuple[np.ndarray, float, float]:
    """Multipliers, relative dissipation rate and residual of a state.

    rate = ||G_proj||^2 / (k_max max(|E|, 4 pi k_max)): the dissipation dE/dt =
    -||G_proj||^2 of the constrained flow relative to the energy, but never to less than
    the bending energy 4 pi k of a sphere (W = k (H - C)^2, eq. 12), per unit of the
    scene's own relaxation time R0^3 / (M k_max). Both scales are the scene's stiffness,
    so the rate cannot vanish with it: it is the same for every k (k = 1: the rate of
    dE/dt / max(|E|, 4 pi) in tau).
    """
    k = stiffness(setup.scene)
    mu, dissipation, residual = equilibrium_multipliers(setup.model, ev, unit=k)
    return mu, dissipation / max(abs(ev.energy) / k, 4.0 * math.pi), residual


def relative_decrement(setup: Setup, energy: float, decrement: float) -> float:
    """The step's Newton decrement d (dynamics/imex.py: ``newton_decrement``) relative to
    the rate's energy scale: d / max(|E|, 4 pi k_max), dimensionless (the rate's
    1 / time times the step's time in the scene's relaxation time, trackers/stop.py)."""
    return decrement / max(abs(energy), 4.0 * math.pi * stiffness(setup.scene))


def free_volume(setup: Setup, state: np.ndarray, values: dict) -> dict:
    """The diffuse volume where no constraint holds it (a fixed pressure), else {}."""
    if "volume" in values:
        return {}
    from ..model import VolumeConstraint, Workspace

    return {"volume": VolumeConstraint().value(Workspace(setup.grid, state))}


class Measures(Tracker):
    """Watches every accepted step's multipliers, relative dissipation rate, residual
    and constraint values; keeps the largest relative drift of the constraints from
    their targets (the checkpoint's ``drift``) and fills in the step's figures
    (``Step.multipliers``, ``rate``, ``row``)."""

    def __init__(self, setup: Setup):
        self.setup = setup
        self.drift = 0.0

    def restore(self, checkpoint: dict) -> None:
        self.drift = float(checkpoint.get("drift", 0.0))

    def saved(self) -> dict:
        return {"drift": self.drift}

    def handle(self, step: Step) -> None:
        model, ev = self.setup.model, step.evaluation
        mu, rate, residual = relative_rate(self.setup, ev)
        rel = np.abs(ev.constraints - model.targets) / model.scales
        self.drift = max(self.drift, float(rel.max()))
        values = model.by_constraint(ev.constraints)
        mus = model.by_constraint(mu)
        step.multipliers, step.rate = mu, rate
        step.row = {
            "step": step.step, "t": step.t, "dt": step.dt, "energy": ev.energy,
            **{f"energy_{k}": v for k, v in ev.parts.items()},
            **values, **free_volume(self.setup, step.state, values),
            "tension": self._tension(mus), "pressure": self._pressure(mus),
            **{f"multiplier_{k}": v for k, v in mus.items()},
            "rate": rate, "residual": residual, "rejected": step.rejected,
            "decrement": relative_decrement(self.setup, ev.energy, step.decrement),
        }

    def _tension(self, mus: dict) -> float:
        """The area multiplier lambda (popped from ``mus``); with two phases the sharp
        tension lambda_B of phase B (``model.constraints.phase_tensions``)."""
        lam = mus.pop("area")
        if "phase_area" not in mus:
            return lam
        return phase_tensions(lam, mus["phase_area"], self.setup.scene.phases.fraction)[1]

    def _pressure(self, mus: dict) -> float:
        """-mu of the volume constraint (popped from ``mus``), or the fixed pressure."""
        if "volume" in mus:
            return -mus.pop("volume")
        load = self.setup.scene.load
        return load.pressure if load is not None and load.pressure is not None else 0.0


__all__ = ["Measures", "free_volume", "relative_decrement", "relative_rate"]
