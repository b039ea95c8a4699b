"""The watchers of the time loop (trackers/, issue 16 item 6): each watches one thing,
the controller's Recorder hands them every accepted step in order, the checkpoint
carries their counters, multipliers are looked up by constraint name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phasefield_vesicle.errors import RunFailed
from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import Recorder, run
from phasefield_vesicle.scene import build, stiffness
from phasefield_vesicle.trackers import (
    STEADY_STEPS,
    Clock,
    Events,
    FiniteGuard,
    Measures,
    PinchWatch,
    Progress,
    Step,
    StopRules,
    TopologyWatch,
    Tracker,
    Trackers,
    WallGuard,
)
from phasefield_vesicle.trackers.stop import convergence, is_steady


@pytest.fixture(scope="module")
def prolate(scene_factory):
    return scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                         dynamics={"tolerance": 1e-3})


def _recorder(scene) -> Recorder:
    setup = build(scene)
    return Recorder(setup, None, Progress(False, scene.dynamics.t_end,
                                          scene.dynamics.tolerance))


def test_the_recorder_hands_each_step_to_the_trackers_in_order(prolate):
    rec = _recorder(prolate)
    kinds = [type(t) for t in rec.trackers]
    assert kinds == [Clock, Events, FiniteGuard, WallGuard, Measures, PinchWatch,
                     TopologyWatch, StopRules, Progress]  # no Storage without out_dir
    seen = []

    class Watch(Tracker):
        interval = 2

        def handle(self, step: Step) -> None:
            seen.append((step.step, step.rate))

    rec.trackers.append(Watch())
    setup = rec.setup
    ev = setup.model.evaluate(setup.state)
    for n in range(4):
        rate = rec.record(n, 0.1 * n, 0.1, setup.state, ev)
    assert [s for s, _ in seen] == [0, 2] and seen[0][1] == rate
    assert rec.last.step == 3 and rec.last.row["step"] == 3


def test_the_row_takes_multipliers_by_constraint_name(prolate):
    rec = _recorder(prolate)
    model = rec.setup.model
    rec.record(0, 0.0, 0.0, rec.setup.state, model.evaluate(rec.setup.state))
    last = rec.last
    named = model.by_constraint(last.multipliers)
    assert list(named) == model.constraint_names == ["area", "volume", "centre_z"]
    assert last.row["tension"] == named["area"]
    assert last.row["pressure"] == -named["volume"]
    assert last.row["multiplier_centre_z"] == named["centre_z"]
    assert last.multipliers[model.constraint_index("volume")] == named["volume"]
    assert model.term("bending") is model.terms[0]
    with pytest.raises(KeyError):
        model.term("line")


def test_the_checkpoint_holds_every_trackers_counters(prolate, tmp_path):
    run(prolate, tmp_path)
    checkpoint = load_result(tmp_path).checkpoint
    saved = _recorder(prolate).trackers.saved()
    assert set(saved) == {"elapsed", "events", "drift", "steady"}
    assert set(saved) <= set(checkpoint)
    rec = _recorder(prolate)
    rec.restore(checkpoint)
    assert rec.trackers.saved()["steady"] == checkpoint["steady"] >= 3
    assert rec.measures.drift == checkpoint["drift"]
    assert rec.clock.elapsed() >= checkpoint["elapsed"]


def test_guards_fail_the_run_with_one_line(prolate):
    setup = build(prolate)
    ev = setup.model.evaluate(setup.state)
    bad = setup.state.copy()
    bad[0, 3, 4] = np.nan
    with pytest.raises(RunFailed, match=r"NaN or inf at t = 0\.5 \(step 7\)"):
        FiniteGuard().handle(Step(7, 0.5, 0.1, bad, ev))
    FiniteGuard().handle(Step(7, 0.5, 0.1, setup.state, ev))
    wall = setup.state.copy()
    wall[0, -1, 50] = 0.5
    with pytest.raises(RunFailed, match=r"reached the box wall .* enlarge grid.box"):
        WallGuard(setup.grid).handle(Step(7, 0.5, 0.1, wall, ev))


def test_stop_rules_count_steady_steps_and_name_a_topology_change(prolate):
    clock, events = Clock(), Events()
    rules = StopRules(prolate, clock, events)
    for rate in (1e-4, 1e-4, 1.0, 1e-4, 1e-4):
        rules.handle(Step(0, 0.0, 0.0, np.zeros(0), rate=rate))
        assert rules.stop_reason(0.0, 0) is None
    rules.handle(Step(0, 0.0, 0.0, np.zeros(0), rate=1e-4))
    assert rules.stop_reason(0.0, 0) == "steady state"
    events.add("topology", Step(5, 0.5, 0.1, np.zeros(0)), before={}, after={})
    assert rules.stop_reason(0.0, 0) == "steady state after a topology change"
    assert events.items[0] == {"event": "topology", "step": 5, "t": 0.5, "before": {},
                               "after": {}}
    fresh = StopRules(prolate, clock, Events())
    assert fresh.stop_reason(prolate.dynamics.t_end, 0) == "t_end"
    assert fresh.stop_reason(0.0, prolate.dynamics.max_steps) == "max_steps"


def test_the_newton_decrement_counts_only_after_a_step_of_one_relaxation_time(prolate):
    """trackers/stop.py: a rate above the tolerance is steady when the decrement of a step
    with dt k_max >= 1 is below it; a shorter step (d ~ dt |G|^2 says nothing of the slow
    modes) or a stepper without a decrement (NaN) leaves the rate to judge."""
    tol, k = prolate.dynamics.tolerance, stiffness(prolate)
    row = {"rate": 1e3 * tol, "decrement": 1e-2 * tol}
    assert convergence({**row, "dt": 2.0 / k}, k) == (1e-2 * tol, "decrement")
    assert convergence({**row, "dt": 0.5 / k}, k) == (1e3 * tol, "rate")
    assert convergence({**row, "decrement": math.nan, "dt": 2.0 / k}, k) == (1e3 * tol, "rate")
    assert convergence({"rate": 1e-3 * tol, "decrement": 1e-2 * tol, "dt": 2.0 / k}, k) \
        == (1e-3 * tol, "rate")
    assert not is_steady({**row, "decrement": -1e3 * tol, "dt": 2.0 / k}, k, tol)
    for dt, steady in ((2.0 / k, True), (0.5 / k, False)):
        rules = StopRules(prolate, Clock(), Events())
        for _ in range(STEADY_STEPS):
            rules.handle(Step(0, 0.0, dt, np.zeros(0), rate=row["rate"],
                              row={**row, "dt": dt}))
        assert (rules.stop_reason(0.0, 0) == "steady state") is steady


def test_the_progress_line_names_the_measure_the_tolerance_judges(prolate):
    import io

    tol, k = 1e-10, stiffness(prolate)
    for dt, shown in ((2.0 / k, "Newton decrement = 1.00e-12"), (0.5 / k, "rate = 1.00e-08")):
        log = io.StringIO()
        line = Progress(True, 1e9, tol, stream=log, log_interval=0.0, k_max=k)
        row = {"rate": 1e-8, "decrement": 1e-12, "dt": dt, "energy": 1.0}
        line.conclude(Step(3, 1.0, dt, np.zeros(0), rate=1e-8, row=row), "steady state")
        assert shown in log.getvalue()


def test_topology_is_watched_every_step_in_the_meridian_and_at_snapshots_in_3d(
        prolate, scene_factory):
    assert TopologyWatch(build(prolate), Events()).interval == 1
    cube = scene_factory("3d", (36, 36, 36), eps=0.2, grid={"box": [3.6] * 3},
                         output={"every": 7, "progress": False})
    assert TopologyWatch(build(cube), Events()).interval == 7


def test_a_collection_stops_at_the_first_rule_that_fires():
    class Rule(Tracker):
        def __init__(self, reason):
            self.reason = reason

        def stop_reason(self, t, step):
            return self.reason

    assert Trackers([Rule(None), Rule("a"), Rule("b")]).stop_reason(0.0, 0) == "a"
    assert Trackers([Rule(None)]).stop_reason(0.0, 0) is None
