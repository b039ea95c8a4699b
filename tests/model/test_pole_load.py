"""The pole load's height counts from the outer solution's plane (docs/theory.md, A11-A12)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from phasefield_vesicle.model.substrate import B_STAR, OUTER_PLANE
from phasefield_vesicle.scene import build


def test_outer_plane_is_the_far_field_of_the_inner_solution():
    """Beyond Z = 1 the contact line's inner solution (benchmarks/adhesion_inner.py) is
    the parabola of curvature sqrt2 (the contact condition, A5) whose vertex lies
    OUTER_PLANE below the attached membrane."""
    sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
    from adhesion_inner import excess

    n = 800
    x, z = np.linspace(0.0, 16.0, n + 1), excess(B_STAR, n=n)[1]
    far = z > 1.2
    c = np.polyfit(x[far], z[far], 2)
    assert 2 * c[0] == pytest.approx(np.sqrt(2.0), rel=1e-6)
    assert np.polyval(c, -c[1] / (2 * c[0])) == pytest.approx(OUTER_PLANE, abs=2e-4)
    assert z.min() > -0.1  # the dip stays within the repulsion's first tenth


@pytest.mark.parametrize("contact_range", [None, 0.03])
def test_the_pole_is_held_above_the_outer_plane(scene_factory, contact_range):
    eps = 0.1
    substrate = {"adhesion": 4.0, **({"range": contact_range} if contact_range else {})}
    scene = scene_factory(cells=(45, 90), eps=eps, initial="sphere",
                          substrate=substrate, load={"pressure": 0.0, "pole_height": 2.0})
    setup = build(scene)
    names = [c.name for c in setup.model.constraints]
    ell = contact_range or eps
    plane = next(t for t in setup.model.terms if t.name == "adhesion").height
    assert plane == pytest.approx(float(setup.meridian[:, 1].min()))  # the default: touching
    target = setup.model.targets[names.index("pole_height")]
    assert target == pytest.approx(plane + 2.0 + OUTER_PLANE * ell, abs=1e-12)
