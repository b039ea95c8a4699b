"""Topology is watched (issue 17, item 1): the pieces, Euler characteristic and axis
crossings of phi = 0 on fields of known topology, and runs whose shape splits end with
a topology event and are not reported converged."""

from __future__ import annotations

import numpy as np
import pytest

from phasefield_vesicle.analysis.topology import Topology, topology
from phasefield_vesicle.config import scene_from_dict
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build

EPS = 0.1


def _profile(d):
    return np.tanh(d / (np.sqrt(2) * EPS))


def _ball(x, y, z, c, radius):
    return radius - np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2)


def _torus(x, y, z, major, minor):
    return minor - np.sqrt((np.sqrt(x**2 + y**2) - major) ** 2 + z**2)


@pytest.fixture(scope="module")
def meridian_grid():
    scene = scene_from_dict({"scene": {"name": "t"}, "grid": {"cells": [60, 120],
                             "box": [3.0, 6.0], "interface_width": EPS}})
    return build(scene).grid


@pytest.fixture(scope="module")
def box_grid():
    scene = scene_from_dict({"scene": {"name": "t", "geometry": "3d"},
                             "grid": {"cells": [48, 48, 48], "box": [4.8, 4.8, 4.8],
                                      "interface_width": 0.2}})
    return build(scene).grid


MERIDIAN = {
    # name: (signed distance of (r, z), expected topology)
    "sphere": (lambda r, z: _ball(r, 0, z, (0, 0, 0), 1.0), Topology(1, 2, 2)),
    "two spheres on the axis": (lambda r, z: np.maximum(_ball(r, 0, z, (0, 0, 1.4), 0.8),
                                                        _ball(r, 0, z, (0, 0, -1.4), 0.8)),
                                Topology(2, 4, 4)),
    "torus": (lambda r, z: _torus(r, 0, z, 1.8, 0.5), Topology(1, 0, 0)),
    "sphere and torus": (lambda r, z: np.maximum(_ball(r, 0, z, (0, 0, 0), 0.8),
                                                 _torus(r, 0, z, 2.0, 0.4)),
                         Topology(2, 2, 2)),
    "sphere inside a sphere": (lambda r, z: np.minimum(_ball(r, 0, z, (0, 0, 0), 2.0),
                                                       -_ball(r, 0, z, (0, 0, 0), 1.0)),
                               Topology(2, 4, 4)),
}


@pytest.mark.parametrize("case", list(MERIDIAN))
def test_meridian_topology(meridian_grid, case):
    distance, expected = MERIDIAN[case]
    r, z = np.meshgrid(meridian_grid.r, meridian_grid.z, indexing="ij")
    assert topology(meridian_grid, _profile(distance(r, z))) == expected


SURFACE = {
    "ball": (lambda x, y, z: _ball(x, y, z, (0.1, 0, -0.05), 1.2), Topology(1, 2)),
    "torus": (lambda x, y, z: _torus(x, y, z, 1.3, 0.5), Topology(1, 0)),
    "two balls": (lambda x, y, z: np.maximum(_ball(x, y, z, (1.1, 0, 0), 0.8),
                                             _ball(x, y, z, (-1.1, 0, 0), 0.8)),
                  Topology(2, 4)),
    "ball and torus": (lambda x, y, z: np.maximum(_ball(x, y, z, (0, 0, 0), 0.6),
                                                  _torus(x, y, z, 1.6, 0.35)),
                       Topology(2, 2)),
    "shell with a cavity": (lambda x, y, z: np.minimum(_ball(x, y, z, (0, 0, 0), 1.8),
                                                       -_ball(x, y, z, (0, 0, 0), 1.0)),
                            Topology(2, 4)),
}


@pytest.mark.parametrize("case", list(SURFACE))
def test_surface_topology(box_grid, case):
    distance, expected = SURFACE[case]
    x, y, z = box_grid.pde_grid.cell_coords.transpose(3, 0, 1, 2)
    assert topology(box_grid, _profile(distance(x, y, z))) == expected


OBLATE = {"scene": {"name": "oblate-0.3"},
          "membrane": {"initial": "oblate", "reduced_volume": 0.3},
          "grid": {"cells": [64, 48], "interface_width": 0.12},
          "output": {"progress": False}}


def test_the_oblate_at_v_0_3_splits_and_stops_with_a_topology_event(tmp_path):
    """The issue's case: the meridian splits into a sphere and a torus (one arc, one
    loop): an event, stop reason 'topology change', not converged."""
    s = run(scene_from_dict(OBLATE), tmp_path)
    assert s["stop_reason"] == "topology change" and not s["converged"], s["stop_reason"]
    (event,) = [e for e in s["events"] if e["event"] == "topology"]
    assert event["before"] == {"components": 1, "euler": 2, "axis_crossings": 2}
    assert event["after"] == {"components": 2, "euler": 2, "axis_crossings": 2}
    assert event["step"] == s["steps"] and s["components"] == 2


def test_with_continue_the_steady_state_says_the_topology_changed(tmp_path):
    data = {**OBLATE, "dynamics": {"on_topology": "continue", "max_steps": 200}}
    s = run(scene_from_dict(data), tmp_path)
    assert s["stop_reason"] == "steady state after a topology change", s["stop_reason"]
    assert not s["converged"] and s["components"] == 2
    assert [e["event"] for e in s["events"]].count("topology") == 1


def test_a_3d_oblate_that_splits_stops_with_a_topology_event(tmp_path):
    data = {"scene": {"name": "oblate-3d", "geometry": "3d"},
            "membrane": {"initial": "oblate", "reduced_volume": 0.3},
            "grid": {"cells": [52, 52, 20], "box": [4.0, 4.0, 1.6], "interface_width": 0.16},
            "dynamics": {"max_steps": 400},
            "output": {"progress": False, "every": 10}}
    s = run(scene_from_dict(data), tmp_path)
    assert s["stop_reason"] == "topology change" and not s["converged"], s["stop_reason"]
    (event,) = [e for e in s["events"] if e["event"] == "topology"]
    assert event["before"] == {"components": 1, "euler": 2}
    assert event["after"] == {"components": 2, "euler": 2}  # a sphere and a torus
    assert s["components"] == 2


def test_on_topology_is_validated():
    from phasefield_vesicle.errors import ConfigError

    with pytest.raises(ConfigError, match=r"dynamics.on_topology.*one of 'stop', 'continue'"):
        scene_from_dict({**OBLATE, "dynamics": {"on_topology": "ignore"}})


@pytest.mark.slow
def test_a_3d_domain_that_buds_off_stops_with_a_topology_event(tmp_path):
    """The issue's 3D case: a domain of phase A (15 % of the area) at the pole of a
    prolate vesicle, line tension 8, buds and its neck closes: the bud becomes a separate
    vesicle (two spheres, Euler characteristic 2 + 2) and the domain boundary is gone
    (980 steps, t = 1.01; 42 s on 2 cores, docs/faults.md).

    At v = 0.8: spheres of the two phases' areas hold at most V = 3.526 (4 pi / 3 times
    0.15^1.5 + 0.85^1.5), and v = 0.8 is V = 3.351. At the issue's v = 0.85 (V = 3.560)
    they cannot. There the sharp solver's equilibrium is a bud with an open neck
    (radius 0.170 at sigma = 8, 0.155 at 16), and the phase field, holding the fraction
    on phi = 0, goes towards it. Its pinch-off there at t = 1.3 came from the diffuse
    phase-area offset held before."""
    data = {"scene": {"name": "bud-off-3d", "geometry": "3d"},
            "membrane": {"initial": "prolate", "reduced_volume": 0.8},
            "phases": {"fraction": 0.15, "line_tension": 8.0, "interface_width": 0.14},
            "grid": {"interface_width": 0.14, "width_in_cells": 2.0},
            "dynamics": {"dt_max": 0.01, "t_end": 4.0},
            "output": {"progress": False, "every": 5}}
    s = run(scene_from_dict(data), tmp_path)
    assert s["stop_reason"] == "topology change" and not s["converged"], s["stop_reason"]
    (event,) = [e for e in s["events"] if e["event"] == "topology"]
    assert event["before"] == {"components": 1, "euler": 2}
    assert event["after"] == {"components": 2, "euler": 4}
    assert s["components"] == 2 and s["line_length"] < 0.1
