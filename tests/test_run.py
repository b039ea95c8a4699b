"""End-to-end relaxations against exact answers (sphere) and conservation laws."""

import numpy as np
import pytest

from phasefield_vesicle.run import run


@pytest.mark.parametrize(
    "geometry, cells, eps, box",
    [("axisymmetric", (64, 128), 0.08, [1.6, 3.2]), ("3d", (64, 64, 64), 0.12, [2.8] * 3)],
)
def test_sphere_relaxes_to_4pi_k(scene_factory, geometry, cells, eps, box):
    scene = scene_factory(geometry, cells, eps=eps, grid={"box": box},
                          dynamics={"tolerance": 1e-8, "t_end": 1e3, "dt_max": 1e3})
    s = run(scene)
    assert s["energy"] / (4 * np.pi) == pytest.approx(1.0, abs=0.01)
    assert s["constraint_drift"] < 1e-6


def _prolate(scene_factory, eps, ratio=2.5):
    h = eps / ratio
    box = [1.3 + 8 * eps, 2 * (1.8 + 8 * eps)]
    return scene_factory(cells=(round(box[0] / h), round(box[1] / h)), eps=eps,
                         initial="prolate", v=0.9, grid={"box": box},
                         dynamics={"tolerance": 1e-12}, output={"every": 1, "progress": False})


def test_prolate_relaxes_with_energy_monotone(scene_factory, tmp_path):
    from phasefield_vesicle.io.results import load_result

    s = run(_prolate(scene_factory, 0.08), tmp_path)
    assert s["converged"] and s["residual"] < 1e-5
    energy = load_result(tmp_path).series["energy"]
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert s["constraint_drift"] < 1e-10


def test_virial_identity_holds_in_the_sharp_limit(scene_factory):
    """The C = 0 Helfrich energy is scale invariant, so 2 lambda A = 3 p V at a sharp
    equilibrium; the diffuse energy breaks scaling at O(eps^2), so the defect must
    shrink as eps^2 at fixed eps / h."""
    defects = []
    for eps in (0.12, 0.08):
        s = run(_prolate(scene_factory, eps))
        ratio = 2 * s["tension"] * s["area_diffuse"] / (3 * s["pressure"] * s["volume_diffuse"])
        defects.append(abs(ratio - 1))
    order = np.log(defects[0] / defects[1]) / np.log(0.12 / 0.08)
    assert defects[1] < 0.01
    assert 1.5 < order < 2.6


def test_prolate_matches_the_sharp_solver(scene_factory):
    """v = 0.9 prolate at eps = 0.06: diffuse and phi = 0 energies within 2 % of the BVP."""
    from phasefield_vesicle.sharp import solve_closed

    reference = solve_closed(0.9, "prolate").energy
    s = run(_prolate(scene_factory, 0.06))
    assert s["converged"]
    assert s["energy_diffuse"] == pytest.approx(reference, rel=0.02)
    assert s["energy"] == pytest.approx(reference, rel=0.02)
    assert s["reduced_volume"] == pytest.approx(0.9, abs=2e-3)


@pytest.mark.slow
def test_3d_prolate_agrees_with_the_cylindrical_run(scene_factory):
    """Same scene, same eps and h, on both grids: energies within 2 %."""
    eps, h = 0.12, 0.048
    cyl_box = [1.25, 3.9]
    cyl = run(scene_factory(cells=(round(cyl_box[0] / h), round(cyl_box[1] / h)), eps=eps,
                            initial="prolate", v=0.9, grid={"box": cyl_box},
                            dynamics={"tolerance": 1e-6}))
    box = [2.5, 2.5, 3.9]
    cells = [round(b / h) for b in box]
    s3 = run(scene_factory("3d", cells, eps=eps, initial="prolate", v=0.9, grid={"box": box},
                           dynamics={"tolerance": 1e-6, "dt_max": 1.0, "max_steps": 6000}))
    assert s3["converged"] and cyl["converged"]
    assert s3["energy_diffuse"] == pytest.approx(cyl["energy_diffuse"], rel=0.02)
    assert s3["energy"] == pytest.approx(cyl["energy"], rel=0.02)
    assert s3["constraint_drift"] < 1e-6


def test_spontaneous_curvature_profile(scene_factory):
    """A uniform profile expression reproduces the constant C exactly; a varying one
    gives the bending term a C(x) field (eq. 27 form) and is rejected when unsafe."""
    from phasefield_vesicle.errors import ConfigError
    from phasefield_vesicle.scene import build

    kw = dict(cells=(40, 100), eps=0.12, initial="prolate", v=0.9)
    plain = build(scene_factory(**kw, membrane={"spontaneous_curvature": 0.7}))
    profiled = build(scene_factory(**kw, membrane={"spontaneous_curvature_profile": "0.7"}))
    e1 = plain.model.evaluate(plain.state).energy
    assert profiled.model.evaluate(profiled.state).energy == pytest.approx(e1, rel=1e-14)
    coat = build(scene_factory(**kw, membrane={
        "spontaneous_curvature_profile": "0.75 * (1 - tanh(5.5 * (s - 0.8)))"}))
    c = coat.model.terms[0].c
    assert c.max() == pytest.approx(1.5, rel=1e-3) and c.min() < 1e-3
    with pytest.raises(ConfigError, match=r"membrane\.spontaneous_curvature_profile"):
        build(scene_factory(**kw, membrane={"spontaneous_curvature_profile": "__import__('os')"}))


def test_progress_into_a_log_file_is_one_line_per_update_without_carriage_returns():
    import io

    from phasefield_vesicle.run import Progress

    log = io.StringIO()  # not a terminal
    p = Progress(True, t_end=1.0, tolerance=1e-6, stream=log, log_interval=0.0)
    for step in range(3):
        p.update(step, 0.1 * step, 1.0, 1e-3)
    p.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and len(lines) == 3
    assert all(line.startswith("  ") and "step" in line for line in lines)

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    p = Progress(True, t_end=1.0, tolerance=1e-6, stream=tty)
    p.update(0, 0.0, 1.0, 1e-3, force=True)
    p.close()
    assert tty.getvalue().startswith("\r") and tty.getvalue().endswith("\n")


def test_progress_eta_extrapolates_the_recent_fall_of_the_rate():
    """The ETA follows what the recent records predict: a rate falling by a decade per
    second, at 1e-5 after 3 s, leaves 3 s to a tolerance 1e-8; a rising rate predicts
    nothing."""
    import io
    import math

    from phasefield_vesicle.run import Progress

    clock = [0.0]
    p = Progress(True, math.inf, 1e-8, stream=io.StringIO())
    p.elapsed = lambda: clock[0]
    for i in range(4):
        clock[0] = float(i)
        p.sample(float(i), 10.0 ** (-2 - i))
    assert p.eta(3.0) == pytest.approx(3.0, rel=1e-9)  # 1e-5 -> 1e-8: three decades
    for i in range(4, 10):
        clock[0] = float(i)
        p.sample(float(i), 10.0 ** (i - 10))  # rising again
    assert p.eta(9.0) is None


def test_progress_eta_follows_the_pace_of_t_only_where_t_leads():
    """A relaxation with t_end = 1e9 whose dt doubles every step while its rate stalls:
    the pace of t predicts nothing (it gave 7e10 s on a run that ended a minute later);
    a run whose t / t_end leads the percentage gets the time to t_end."""
    import io

    from phasefield_vesicle.run import Progress

    clock = [0.0]
    for t_end, times, expected in ((1e9, [2.0**i for i in range(6)], None),
                                   (60.0, [10.0 * i for i in range(6)], 1.0)):
        p = Progress(True, t_end, 1e-8, stream=io.StringIO())
        p.elapsed = lambda: clock[0]
        p.fraction(0.0, 1.0)  # the first rate: 1e-4 below is half way to the tolerance
        for i, t in enumerate(times):
            clock[0] = float(i)
            p.fraction(t, 1e-4)  # the rate stalls: it predicts nothing
            p.sample(t, 1e-4)
        if expected is None:
            assert p.eta(times[-1]) is None
        else:
            assert p.eta(times[-1]) == pytest.approx(expected)
