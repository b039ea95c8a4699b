"""check --refine: certification of an equilibrium by refinement (certify.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from phasefield_vesicle.certify import FACTORS, carry_state, certify, measured_order
from phasefield_vesicle.cli import main
from phasefield_vesicle.config import builtin_config, load_scene
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build

COARSE = ["membrane.reduced_volume=0.9", "grid.interface_width=0.16", "output.progress=false",
          "dynamics.tolerance=1e-8"]


@pytest.fixture(scope="module")
def relaxed(tmp_path_factory):
    out = tmp_path_factory.mktemp("certify") / "run"
    run(load_scene(builtin_config("default"), COARSE), out)
    return out


def test_measured_order_is_the_log_log_slope():
    w = [0.1, 0.05, 0.025]
    assert measured_order(w, [3 * x**1.5 for x in w]) == pytest.approx(1.5)
    assert measured_order([0.1], [1.0]) is None


def test_carried_state_keeps_the_surface_and_takes_the_new_width():
    scene = load_scene(builtin_config("default"), COARSE)
    coarse = build(scene)
    fine = build(load_scene(builtin_config("default"), [*COARSE[1:], "grid.interface_width=0.08",
                                                        "membrane.reduced_volume=0.9"]))
    carried = carry_state(coarse.grid, coarse.state, (0.16,), fine.grid, (0.08,))
    # the fine scene's own initial field is the same surface at the new width
    assert np.abs(carried - fine.state).max() < 0.05


def test_a_relaxed_equilibrium_is_certified_and_the_runs_are_reused(relaxed, capsys):
    cert = certify(relaxed, progress=False)
    assert cert.verdict == "pass" and cert.exit_code == 0
    assert [lv.factor for lv in cert.levels] == list(FACTORS)
    assert all(r["verdict"] == "pass" for r in cert.rows)
    data = json.loads((relaxed / "refine" / "certificate.json").read_text())
    assert data["verdict"] == "pass" and len(data["levels"]) == 3
    again = certify(relaxed, progress=False)  # the refined runs are reused
    assert [lv.steps for lv in again.levels] == [lv.steps for lv in cert.levels]
    assert main(["check", str(relaxed), "--refine"]) == 0
    out = capsys.readouterr().out
    assert "result: CERTIFIED" in out
    png = relaxed / "refine" / "certificate.png"
    assert f"figure: {png}" in out and png.stat().st_size > 10_000


def test_an_unconverged_state_is_not_certified(tmp_path):
    out = tmp_path / "early"
    run(load_scene(builtin_config("default"), [*COARSE, "dynamics.max_steps=2"]), out)
    cert = certify(out, progress=False)
    assert cert.verdict == "FAIL" and cert.exit_code == 1
    assert main(["check", str(out), "--refine"]) == 1  # and its figure is drawn
    assert (out / "refine" / "certificate.png").exists()
    assert len(cert.levels) == 1  # nothing refined
    assert "not an equilibrium" in cert.table()
    # two short steps: the decrement is small (d ~ dt |G|^2) but does not count yet
    reason = cert.levels[0].report.not_converged
    assert "Newton decrement" in reason and "after a step of dt k_max = 0.0002" in reason


def test_levels_extend_the_factors_and_reuse_the_stored_ones(relaxed, capsys):
    """--levels N: factors 1, 1/sqrt2, 1/2, 1/(2 sqrt2), ...; the first three are FACTORS
    bit for bit, so that the levels of an earlier call are recognised (reused, not rerun);
    fewer than two levels is a usage error."""
    from phasefield_vesicle.certify import level_factors

    assert level_factors(3) == FACTORS
    assert level_factors(5)[3:] == pytest.approx((0.5 / np.sqrt(2), 0.25))
    assert main(["check", str(relaxed), "--refine", "--levels", "1"]) == 2
    assert "at least 2 levels" in capsys.readouterr().err


def test_a_level_that_changes_the_boundaries_fails_with_the_reason(relaxed):
    """A refined level whose state has one boundary more than the stored one (the
    Gaussian scene's fourth level nucleated a speck of phase B at its pole) does not
    refine the stored equilibrium: a 'boundaries' row fails and names the levels; the
    conditions are still tabulated for the boundary that continues the stored one."""
    import copy
    import dataclasses

    from phasefield_vesicle.certify import Certificate, summarize

    cert = certify(relaxed, progress=False)
    levels = list(cert.levels)
    report = copy.deepcopy(levels[-1].report)
    speck = copy.deepcopy(report.boundaries[0])
    speck.location = {**speck.location, "r": 0.0056}
    report.boundaries.insert(0, speck)
    levels[-1] = dataclasses.replace(levels[-1], report=report)
    rows, _ = summarize(levels)
    by_name = {r["condition"]: r for r in rows}
    assert by_name["boundaries"]["verdict"] == "FAIL"
    assert "level 1/2" in by_name["boundaries"]["note"]
    assert len(rows) == len(cert.rows) + 1  # every condition row is still there
    changed = Certificate("x", levels, rows)
    assert changed.verdict == "FAIL" and "boundaries" in changed.table()


def test_a_stored_level_is_reused_whatever_its_lu(relaxed):
    """The choice of LU (SuperLU or PARDISO) does not change the equilibrium: a level run
    with one is reused by a call that would run it with the other; a change of the
    physics is not."""
    from phasefield_vesicle.certify import _reusable

    assert _reusable(relaxed, load_scene(builtin_config("default"), COARSE))
    assert _reusable(relaxed, load_scene(builtin_config("default"),
                                         [*COARSE, "dynamics.factorization=pardiso"]))
    assert not _reusable(relaxed, load_scene(builtin_config("default"),
                                             [*COARSE, "membrane.reduced_volume=0.91"]))


def test_a_residual_within_its_fit_errors_needs_no_order(relaxed):
    """A residual indistinguishable from zero at every level (within 3 fit errors, the
    check's own significance) is at the noise floor, even where it rises (the coat's
    moment row: 4.8e-3 -> 1.83e-2 with fit errors 3.7e-2 -> 1.8e-2); the same rise
    beyond its errors does not fall and fails."""
    from phasefield_vesicle.certify import summarize

    levels = list(certify(relaxed, progress=False).levels)

    def with_moment(residuals, errors):
        changed = _with_residuals(levels, "moment", residuals, errors)
        return {row["condition"]: row for row in summarize(changed)[0]}["moment"]

    rising = [4.8e-3, 9.0e-3, 1.83e-2]
    noise = with_moment(rising, [3.7e-2, 2.5e-2, 1.8e-2])
    assert noise["verdict"] == "pass" and noise["note"] == "at the noise floor"
    real = with_moment(rising, [1e-4, 1e-4, 1e-4])
    assert real["statuses"][-1] == "pass"  # it passes at the finest level, yet
    assert real["verdict"] == "FAIL" and real["order"] < 0  # it does not fall


def _with_residuals(levels, name, residuals, errors):
    """The levels with condition ``name``'s residuals and errors replaced (tolerance
    3 error + 0.03, so that each passes where it is below that)."""
    import copy
    import dataclasses

    out = []
    for lv, r, e in zip(levels, residuals, errors, strict=True):
        report = copy.deepcopy(lv.report)
        for b in report.boundaries:
            for c in b.conditions:
                if c.name == name:
                    c.residual, c.error, c.tolerance = r, e, 3 * e + 0.03
        out.append(dataclasses.replace(lv, report=report))
    return out


def test_a_stall_that_falls_with_h_is_the_grids_floor(relaxed):
    """A residual that stalls along the fixed-eps/h levels fails on its order; a level
    at the finest width on 1.5x the cells where it falls at order >= 0.8 in h (beyond
    its fit errors) shows the stall is the grid's and certifies it; one where it does
    not fall leaves the FAIL."""
    import dataclasses

    from phasefield_vesicle.certify import summarize

    levels = list(certify(relaxed, progress=False).levels)
    denser = dataclasses.replace(levels[-1], spacing=1.5)
    stall, errors = [2.0e-2, 2.0e-2, 2.0e-2], [1e-4] * 3

    def row(levels_, residuals):
        changed = _with_residuals(levels_, "moment", residuals, [*errors, 1e-4][:len(levels_)])
        return {r["condition"]: r for r in summarize(changed)[0]}["moment"]

    alone = row(levels, stall)
    assert alone["verdict"] == "FAIL" and "--spacing 1.5" in alone["note"]
    assert "--h-exponent 1.5" in alone["note"]
    floor = row([*levels, denser], [*stall, 0.9e-2])  # (1.5)^2 = 2.25 x smaller
    assert floor["verdict"] == "pass" and floor["order_h"] == pytest.approx(1.97, abs=0.01)
    assert "the grid's floor" in floor["note"]
    kept = row([*levels, denser], [*stall, 1.8e-2])  # order 0.26 in h
    assert kept["verdict"] == "FAIL" and kept["order_h"] < 0.8


def test_the_spacing_level_is_the_finest_width_on_more_cells(relaxed, capsys):
    """check --refine --spacing 1.5: one more level at the finest width on 1.5x its
    cells, relaxed from the finest level, kept beside the others and reused; --spacing
    alone or out of range is a usage error."""
    from phasefield_vesicle.certify import level_factors

    cert = certify(relaxed, factors=level_factors(2), progress=False, spacing=1.5)
    finest, denser = cert.levels[-2], cert.levels[-1]
    assert len(cert.levels) == 3 and denser.spacing == 1.5
    assert denser.eps == finest.eps and denser.xi == finest.xi
    assert all(abs(n - 1.5 * m) <= 1 for n, m in zip(denser.cells, finest.cells, strict=True))
    assert denser.directory.name == "w0.7071_h1.5" and cert.verdict == "pass"
    assert main(["check", str(relaxed), "--refine", "--levels", "2", "--spacing", "1.5"]) == 0
    assert "h/1.5" in capsys.readouterr().out
    assert main(["check", str(relaxed), "--spacing", "1.5"]) == 2
    assert main(["check", str(relaxed), "--refine", "--spacing", "1"]) == 2
    assert "allowed 1 < S <= 3" in capsys.readouterr().err


def test_refined_cells_grow_as_the_width_to_the_minus_h_exponent():
    from phasefield_vesicle.certify import refined_cells

    assert refined_cells((72, 192), 0.5) == [144, 384]  # the same eps / h
    assert refined_cells((72, 192), 0.5, 1.5) == [204, 543]  # 2^1.5: eps / h x sqrt2
    assert refined_cells((72, 192), 0.5, 2.0) == [288, 768]


def test_the_h_exponent_levels_refine_the_grid_faster_than_the_width(relaxed, capsys):
    """check --refine --h-exponent 1.5: the levels' cells grow as w^-1.5, so eps / h
    grows as w^-0.5 (the grid's (h / eps)^2 falls like w); kept under their own name;
    --spacing adds its level on that path; out of range or without --refine a usage
    error."""
    from phasefield_vesicle.certify import level_factors

    cert = certify(relaxed, factors=level_factors(2), progress=False, h_exponent=1.5)
    base, fine = cert.levels
    assert fine.directory.name == "w0.7071_p1.5" and fine.spacing == 1.0
    ratio = [n / m for n, m in zip(fine.cells, base.cells, strict=True)]
    assert ratio == pytest.approx([2 ** 0.75] * 2, abs=0.02)
    # on the same box eps / h is proportional to eps x cells: 2^(-1/2) x 2^(3/4)
    assert fine.eps * fine.cells[1] / (base.eps * base.cells[1]) == pytest.approx(
        2 ** 0.25, abs=0.01)
    assert cert.verdict == "pass"
    data = json.loads((relaxed / "refine" / "certificate.json").read_text())
    assert data["h_exponent"] == 1.5
    # --spacing composes: the finest width on 1.5 x its path's cells, the path reused
    spaced = certify(relaxed, factors=level_factors(2), progress=False, h_exponent=1.5,
                     spacing=1.5)
    denser = spaced.levels[-1]
    assert spaced.levels[1].steps == fine.steps and denser.spacing == 1.5
    assert denser.directory.name == "w0.7071_p1.5_h1.5"
    assert all(abs(n - 1.5 * m) <= 1 for n, m in zip(denser.cells, fine.cells, strict=True))
    assert main(["check", str(relaxed), "--refine", "--levels", "2", "--h-exponent", "1.5"]) == 0
    assert "h ~ w^1.5" in capsys.readouterr().out
    assert main(["check", str(relaxed), "--h-exponent", "1.5"]) == 2
    assert main(["check", str(relaxed), "--refine", "--h-exponent", "2.5"]) == 2
    assert "allowed 1 <= P <= 2" in capsys.readouterr().err


def test_a_refined_level_short_of_steady_state_decides_nothing(relaxed):
    """A refined run that stopped above its tolerance (t_end, max_steps, a rate at its
    round-off floor) is no equilibrium: the certificate is unresolvable and names it,
    whatever its rows say."""
    import copy
    import dataclasses

    from phasefield_vesicle.certify import Certificate, summarize

    levels = list(certify(relaxed, progress=False).levels)
    report = copy.deepcopy(levels[-1].report)
    report.not_converged = "relative dissipation rate 2.30e-09 > dynamics.tolerance 1e-10"
    levels[-1] = dataclasses.replace(levels[-1], report=report)
    rows, reasons = summarize(levels)
    cert = Certificate("x", levels, rows, reasons)
    assert all(r["verdict"] == "pass" for r in rows)
    assert cert.verdict == "unresolvable" and cert.exit_code == 4
    assert any("level 1/2 (eps = 0.08) is not an equilibrium: relative dissipation rate 2.30e-09"
               in r for r in reasons)


def _sharp_levels(widths, offset):
    """Levels at ``widths`` whose boundary is the sharp solution's (v = 0.9, f = 0.3,
    sigma = 2) with H of side A and the tension of B moved by ``offset`` + w, and the
    sharp check itself."""
    import copy
    from pathlib import Path

    from phasefield_vesicle.analysis import jumps
    from phasefield_vesicle.certify import Level
    from phasefield_vesicle.sharp import solve_two_phase

    sol = solve_two_phase(0.9, 0.3, 2.0)
    sharp = jumps.check_sharp(sol.arrays(), ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)), 2.0)
    levels = []
    for w in widths:
        report = copy.deepcopy(sharp)
        inputs = report.boundaries[0].inputs
        inputs["A"]["H"] += offset + w
        inputs["materials"]["B"]["tension"] += offset + w
        levels.append(Level(w / widths[0], w, w, (1, 1), Path("."), report))
    return levels, sharp


def test_a_stalled_row_whose_inputs_approach_the_sharp_solution_is_certified():
    """A row stalled at order 0.1 passes on its distance bound (its inputs' distance from
    the sharp solution, analysis.jumps.distance_bound) when that falls at order >= 0.8,
    with the note that says so; it stays FAIL without a sharp solution and where the
    inputs approach another state (a fixed offset from the sharp one). A row at its noise
    floor still passes there, with a note that its inputs did not converge."""
    from phasefield_vesicle.certify import summarize

    stall = [2.0e-2, 1.9e-2, 1.8e-2]

    def conormal(offset, with_sharp=True, errors=(1e-4,) * 3):
        levels, sharp = _sharp_levels([0.08, 0.08 / 2**0.5, 0.04], offset)
        changed = _with_residuals(levels, "conormal", stall, errors)
        rows = summarize(changed, sharp=sharp if with_sharp else None)[0]
        return {r["condition"]: r for r in rows}["conormal"]

    row = conormal(0.0)
    assert row["order"] < 0.2 and row["order_sharp"] == pytest.approx(1.0, abs=0.05)
    assert row["verdict"] == "pass" and "distance from the sharp solution" in row["note"]
    assert all(b > 0 for b in row["bounds"])
    assert conormal(0.0, with_sharp=False)["verdict"] == "FAIL"
    other = conormal(0.2)
    assert other["order_sharp"] < 0.8 and other["verdict"] == "FAIL"
    # at the noise floor the row passes, and the note says its inputs did not converge
    floor = conormal(0.2, errors=(1e-2,) * 3)
    assert floor["verdict"] == "pass" and floor["note"].startswith("at the noise floor, ")
    assert "not been seen to approach the sharp solution" in floor["note"]


def test_a_one_phase_scene_has_no_sharp_reference(relaxed):
    cert = certify(relaxed, progress=False)
    assert cert.sharp.startswith("none: the sharp solver covers axisymmetric two-phase")
    assert all("order_sharp" not in r for r in cert.rows)


def test_a_two_phase_equilibrium_approaches_the_sharp_solution_under_refinement(tmp_path):
    """The jump study's S1 (v = 0.9, f = 0.3, sigma = 2) at eps = 0.12, certified: the
    sharp solution of the same scene is solved into refine/sharp, every residual lies
    below its distance bound at every level, and every bound falls at order >= 0.8: the
    refined equilibria approach the sharp solver's boundary values (the independent
    truth), not only a zero residual."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import jumps_convergence as jc

    out = tmp_path / "s1"
    run(jc.scene("S1", 0.12), out)
    cert = certify(out, progress=False)
    assert cert.sharp.startswith(str(out / "refine" / "sharp"))
    assert cert.verdict == "pass"
    for row in cert.rows:
        assert all(abs(r) <= b for r, b in zip(row["residuals"], row["bounds"], strict=True))
        assert row["order_sharp"] >= 0.8, row["condition"]
    from matplotlib.image import imread

    from phasefield_vesicle.viz.certificate import plot_certificate

    image = imread(plot_certificate(cert.to_dict(), tmp_path / "certificate.png"))
    assert image.shape[0] > 400 and image.shape[1] > 800  # residuals, bounds, legend
    solved = (out / "refine" / "sharp" / "result.h5").stat().st_mtime_ns
    again = certify(out, progress=False)  # the sharp solution is reused
    assert (out / "refine" / "sharp" / "result.h5").stat().st_mtime_ns == solved
    assert [r["bounds"] for r in again.rows] == [r["bounds"] for r in cert.rows]


def test_a_scene_the_sharp_solver_does_not_cover_has_no_sharp_reference(tmp_path):
    """A two-phase scene on a substrate: the sharp model refuses the [substrate] section,
    so the certificate keeps the residuals' rule and says why there is no bound."""
    from phasefield_vesicle.certify import sharp_reference

    scene = load_scene(builtin_config("adhesion_two-phase"))
    report, why = sharp_reference(scene, tmp_path / "sharp")
    assert report is None and why.startswith("none: ") and "substrate" in why
    assert not (tmp_path / "sharp").exists()
