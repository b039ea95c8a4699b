"""The IMEX stepper: energy decrease, exact constraints, stability far beyond h^4."""

import numpy as np
import pytest

from phasefield_vesicle.dynamics import TABLEAUX, IMEXStepper
from phasefield_vesicle.errors import RunFailed
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build, explicit_dt_estimate


@pytest.fixture(scope="module")
def prolate(scene_factory):
    return scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9)


def _march(setup, linear, dt, steps, scheme="RK111"):
    stepper = IMEXStepper(setup.model, TABLEAUX[scheme], linear)
    x, ev = setup.state, setup.model.evaluate(setup.state)
    energies, drift = [ev.energy], 0.0
    for _ in range(steps):
        res = stepper.step(x, ev, dt)
        assert res.ok, res.reason
        x, ev = res.state, res.evaluation
        energies.append(ev.energy)
        model = setup.model
        drift = max(drift, np.max(np.abs(ev.constraints - model.targets) / model.scales))
    return np.array(energies), drift


@pytest.mark.parametrize("linear", ["stabilized", "jacobian"])
@pytest.mark.parametrize("factor", [100, 1000])
def test_imex_is_stable_far_beyond_the_explicit_limit(prolate, linear, factor):
    setup = build(prolate)
    dt = factor * explicit_dt_estimate(setup.grid, 1.0, 0.12)
    energies, drift = _march(setup, linear, dt, 30)
    assert np.all(np.diff(energies) <= 1e-12 * energies[0])
    assert energies[-1] < energies[0]
    assert drift < 1e-10


@pytest.mark.parametrize("scheme", ["RK222", "RK443"])
def test_multistage_tableaux_decrease_energy_and_hold_constraints(prolate, scheme):
    setup = build(prolate)
    energies, drift = _march(setup, "stabilized", 1e-3, 10, scheme)
    assert np.all(np.diff(energies) < 0)
    assert drift < 1e-10


def test_explicit_fails_above_its_limit_and_runs_below(prolate, scene_factory):
    make_scene = scene_factory
    dt0 = explicit_dt_estimate(build(prolate).grid, 1.0, 0.12)
    kw = dict(cells=(40, 100), eps=0.12, initial="prolate", v=0.9)
    stable = make_scene(**kw, dynamics={"stepper": "explicit", "dt": 0.9 * dt0,
                                        "t_end": 300 * dt0, "tolerance": 1e-30},
                        output={"every": 20, "progress": False})
    summary = run(stable)
    assert summary["steps"] >= 300 and summary["constraint_drift"] < 1e-8
    unstable = make_scene(**kw, dynamics={"stepper": "explicit", "dt": 3 * dt0,
                                          "t_end": 600 * dt0, "tolerance": 1e-30},
                          output={"every": 20, "progress": False})
    with pytest.raises(RunFailed, match=r"unstable|NaN"):
        run(unstable)


def test_explicit_evolves_both_fields_of_a_two_phase_scene(scene_factory):
    """py-pde's explicit path on (phi, u): energy decreases, the vesicle area, volume and
    phase area are held by the projection, and the composition moves."""
    scene = scene_factory(cells=(40, 100), eps=0.12, initial="prolate", v=0.9,
                          phases={"fraction": 0.3, "line_tension": 2.0,
                                  "interface_width": 0.16, "initial": "cap"},
                          dynamics={"stepper": "explicit", "max_steps": 400,
                                    "tolerance": 1e-30},
                          output={"every": 100, "progress": False})
    setup = build(scene)
    e0 = setup.model.evaluate(setup.state).energy
    summary, state = run(scene, return_state=True)
    assert summary["steps"] == 400 and summary["energy_diffuse"] < e0
    assert summary["constraint_drift"] < 1e-8
    assert not np.allclose(state[1], setup.state[1])


def test_extrapolated_multipliers_save_iterations_and_restart_exactly(scene_factory):
    """The chord projection starts from mu + dt dmu/dt: fewer iterations than from mu
    while a random composition coarsens (3D, two phases), the same state to round-off,
    and a stepper given the saved multipliers and rates (what a checkpoint holds)
    continues exactly as the uninterrupted one."""
    setup = build(scene_factory(
        geometry="3d", cells=(26, 26, 26), eps=0.35, grid={"box": [4.5, 4.5, 4.5]},
        dynamics={"linear": "stabilized"},
        phases={"fraction": 0.25, "line_tension": 5.0, "interface_width": 0.42,
                "initial": "random", "noise": 0.3, "seed": 1}))
    dt = 1e-3

    def march(stepper, x, ev, steps, rates=True):
        its = 0
        for _ in range(steps):
            if not rates:
                stepper.multiplier_rates = None  # start every step from mu
            res = stepper.step(x, ev, dt)
            assert res.ok, res.reason
            x, ev, its = res.state, res.evaluation, its + res.newton_iterations
        return x, ev, its

    x0, ev0 = setup.state, setup.model.evaluate(setup.state)
    full = IMEXStepper(setup.model, TABLEAUX["RK111"], "stabilized")
    x_half, ev_half, _ = march(full, x0, ev0, 6)
    saved = full.stage_multipliers.copy(), full.multiplier_rates.copy()
    x_full, _, its_extrapolated = march(full, x_half, ev_half, 6)

    restarted = IMEXStepper(setup.model, TABLEAUX["RK111"], "stabilized")
    restarted.stage_multipliers, restarted.multiplier_rates = saved
    x_restart, _, _ = march(restarted, x_half, ev_half, 6)
    assert np.array_equal(x_restart, x_full)

    plain = IMEXStepper(setup.model, TABLEAUX["RK111"], "stabilized")
    plain.stage_multipliers = saved[0].copy()
    x_plain, _, its_plain = march(plain, x_half, ev_half, 6, rates=False)
    assert its_extrapolated < its_plain
    assert np.abs(x_plain - x_full).max() < 1e-10


def test_a_constraint_correction_near_equilibrium_is_not_an_energy_rise(prolate, tmp_path):
    """At equilibrium a step that corrects a constraint error within the tolerance moves
    E by -mu . dC (dE = -mu . dC on the manifold) while the flow's own decrease is at
    round-off: the step is accepted (E + mu . C does not rise), although E alone rises
    by far more than the 1e-12 |E| slack (the jump study's S4 stopped after 13 such
    rejections). A genuine rise stays rejected (test_failures.py)."""
    from phasefield_vesicle.dynamics.imex import lagrangian_rise
    from phasefield_vesicle.io.results import load_result

    run(prolate, tmp_path)
    setup = build(prolate)
    model = setup.model
    x0 = np.asarray(load_result(tmp_path).final_state, float)
    ev0 = model.evaluate(x0)
    stepper = IMEXStepper(model, TABLEAUX["RK111"], "jacobian")
    mu = stepper.step(x0, ev0, 1e-6).multipliers
    # move the area off its target by 5e-10 of its scale, to the side from which the
    # correction raises E (-mu_area dA > 0)
    g = ev0.constraint_gradients[0]
    w = model.grid.cell_volumes
    size = float(np.sum(w * np.sum(g * g, axis=0)))
    shift = np.sign(mu[0]) * 5e-10 * model.scales[0]
    x1 = x0 + (shift / size) * g
    ev1 = model.evaluate(x1)
    assert abs(ev1.constraints[0] - model.targets[0]) <= 1e-9 * model.scales[0]
    res = stepper.step(x1, ev1, 1e-6)
    assert res.ok, res.reason
    rise = res.evaluation.energy - ev1.energy
    assert rise > 1e-12 * abs(ev1.energy)  # E alone rose: the old test rejected it
    assert lagrangian_rise(ev1, res.evaluation, res.multipliers) <= 1e-12 * abs(ev1.energy)


def test_the_newton_decrement_predicts_the_energy_a_step_gains(prolate):
    """dynamics/imex.py: newton_decrement, against the energy the step really released.
    A short step is a gradient step, E0 - E1 = d (1 - O(dt J)); a long one is a Newton
    step of the (near-quadratic) energy, which gains half its decrement. The decrement
    keeps falling (superlinearly) far below where the energy's own round-off ends."""
    setup = build(prolate)
    stepper = IMEXStepper(setup.model, TABLEAUX["RK111"], "jacobian")
    x, ev, dt = setup.state, setup.model.evaluate(setup.state), 1e-4
    steps = []  # (dt, released energy / decrement, decrement)
    while dt < 1e3:
        res = stepper.step(x, ev, dt)
        assert res.ok, res.reason
        steps.append((dt, (ev.energy - res.evaluation.energy) / res.decrement, res.decrement))
        x, ev, dt = res.state, res.evaluation, 2 * dt
    assert 0.75 < steps[0][1] <= 1.0
    newton = [ratio for dt, ratio, d in steps if dt >= 1.0 and 1e-12 < d < 1e-3]
    assert len(newton) >= 3 and all(abs(ratio - 0.5) < 0.05 for ratio in newton)
    assert min(d for _, _, d in steps) < 1e-20 * abs(ev.energy)


@pytest.mark.parametrize(("scheme", "linear"), [("RK111", "stabilized"),
                                                ("RK222", "jacobian")])
def test_only_the_implicit_euler_step_on_the_hessian_has_a_decrement(prolate, scheme,
                                                                      linear):
    setup = build(prolate)
    stepper = IMEXStepper(setup.model, TABLEAUX[scheme], linear)
    res = stepper.step(setup.state, setup.model.evaluate(setup.state), 1e-4)
    assert res.ok and np.isnan(res.decrement)
