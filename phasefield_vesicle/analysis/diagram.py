"""Reading a phase diagram off a table of equilibria: where branches exchange the lowest
energy, and where a budding line ends at its limit shape.

These work on arrays (a sweep's columns), never on result directories.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

#: A line whose last shape has a neck this narrow (R0) ends at the limit shape.
CLOSING_NECK = 0.1

STATES = ("open-neck shape", "beyond the limit shape", "no solution")


@dataclass(frozen=True)
class Crossing:
    """Where branches ``a`` and ``b`` have equal energy, at ``x`` (energy ``energy``)."""

    a: str
    b: str
    x: float
    energy: float


def _curve(x: np.ndarray, e: np.ndarray) -> CubicSpline | None:
    ok = np.isfinite(e)
    if ok.sum() < 4:
        return None
    order = np.argsort(x[ok])
    return CubicSpline(x[ok][order], e[ok][order])


def energy_crossings(x: np.ndarray, energies: dict[str, np.ndarray]) -> list[Crossing]:
    """Crossings on the lower envelope of the branches' energy curves E_b(x).

    Each branch is a cubic spline through its converged points (NaN elsewhere); a
    crossing of two branches is a root of E_a - E_b (brentq) between neighbouring points
    of their common range where the sign changes, kept only where a and b are the two
    lowest branches there: the transitions of the ground state (for closed vesicles at
    C = 0 the prolate/oblate and oblate/stomatocyte transitions of Seifert, Berndl and
    Lipowsky, Phys. Rev. A 44, 1182 (1991)).
    """
    x = np.asarray(x, float)
    curves = {b: (_curve(x, np.asarray(e, float)), np.isfinite(e)) for b, e in energies.items()}
    out = []
    for (a, (ca, oka)), (b, (cb, okb)) in itertools.combinations(curves.items(), 2):
        if ca is None or cb is None:
            continue
        def diff(v, ca=ca, cb=cb):
            return float(ca(v) - cb(v))

        for lo, hi in itertools.pairwise(np.sort(x[oka & okb])):
            if diff(lo) * diff(hi) > 0:
                continue
            xc = lo if diff(lo) == 0 else hi if diff(hi) == 0 else brentq(diff, lo, hi,
                                                                           xtol=1e-10)
            ec = float(ca(xc))
            lower = [float(c(xc)) for n, (c, ok) in curves.items() if n not in (a, b)
                     and c is not None and _inside(x[ok], xc)]
            if all(ec <= e + 1e-12 for e in lower):
                out.append(Crossing(a, b, float(xc), ec))
    return sorted(out, key=lambda c: c.x)


def _inside(xs: np.ndarray, x: float) -> bool:
    return xs.size > 0 and xs.min() <= x <= xs.max()


def line_states(status: np.ndarray, neck_radius: np.ndarray) -> np.ndarray:
    """The state of each point along a line in the line tension (array of STATES).

    A point without a solution after one whose neck had narrowed to CLOSING_NECK or less
    lies 'beyond the limit shape': the bud's neck closes there and no axisymmetric shape
    with an open neck continues the line (the limit shape of Juelicher and Lipowsky,
    Phys. Rev. E 53, 2670 (1996)); any other point without one has 'no solution'.
    """
    out, closing = [], False
    for s, neck in zip(status, neck_radius, strict=True):
        if s == "ok":
            closing = bool(np.isfinite(neck) and neck <= CLOSING_NECK)
            out.append(STATES[0])
        else:
            out.append(STATES[1] if closing else STATES[2])
    return np.array(out, dtype=object)
