"""Watchers of the time loop (py-pde's trackers in spirit): the controller in run.py
steps and hands every accepted state to them; each module holds one concern.

======================  ============================================================
``base``                Step, Tracker, Trackers (the collection), Clock, Events
``guards``              FiniteGuard (NaN / inf), WallGuard (membrane at the box wall)
``measures``            Measures: multipliers by name, rate, residual, drift, the row
``neck``                PinchWatch: the neck below 1.5 eps, a pinch-off event
``topology``            TopologyWatch: pieces / Euler characteristic change, an event
``stop``                StopRules: steady state, t_end, max_steps, wall_limit
``storage``             Storage: series, snapshots, checkpoints, the summary
``progress``            Progress: the status line
======================  ============================================================
"""

from .base import Clock, Events, Step, Tracker, Trackers
from .guards import FiniteGuard, WallGuard
from .measures import Measures, free_volume, relative_rate
from .neck import PinchWatch
from .progress import Progress
from .stop import STEADY_STEPS, StopRules
from .storage import Storage
from .topology import TopologyWatch

__all__ = [
    "STEADY_STEPS",
    "Clock",
    "Events",
    "FiniteGuard",
    "Measures",
    "PinchWatch",
    "Progress",
    "Step",
    "StopRules",
    "Storage",
    "TopologyWatch",
    "Tracker",
    "Trackers",
    "WallGuard",
    "free_volume",
    "relative_rate",
]
