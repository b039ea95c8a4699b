"""Jump conditions at a phase boundary (eq. 52-54 with line tension): residuals on sharp
equilibria, the fits' error estimates, failures where they must fail, the 3D residuals
against the cylindrical ones, and ``phasefield-vesicle check``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from phasefield_vesicle import check
from phasefield_vesicle.analysis import boundary as bd
from phasefield_vesicle.analysis import jumps
from phasefield_vesicle.cli import main
from phasefield_vesicle.config import builtin_config, load_scene
from phasefield_vesicle.grids import CartesianBackend, CylindricalBackend
from phasefield_vesicle.sharp import run_scene, solve_closed, solve_two_phase
from phasefield_vesicle.sharp import twophase as sharp_twophase

SHARP_CASES = {
    # name: (v, f, sigma, k, C, kG)
    "sigma>0, one material": (0.9, 0.3, 2.0, (1.0, 1.0), (0.0, 0.0), (0.0, 0.0)),
    "sigma=0, k C kG differ": (0.9, 0.3, 0.0, (2.0, 1.0), (0.5, 0.0), (0.3, 0.0)),
    "sigma>0, k C kG differ": (0.95, 0.2, 1.5, (1.5, 1.0), (0.5, 0.0), (0.3, 0.0)),
}


def _materials(k, c, g):
    return tuple((k[i], c[i], g[i]) for i in (0, 1))


@pytest.fixture(scope="module")
def sharp_solutions():
    out = {}
    for name, (v, f, sig, k, c, g) in SHARP_CASES.items():
        out[name] = solve_two_phase(v, f, sig, bending_modulus=k, spontaneous_curvature=c,
                                    gaussian_modulus=g)  # fmt: skip
    return out


# --------------------------------------------------------------------------- sharp
@pytest.mark.parametrize("name", list(SHARP_CASES))
def test_sharp_two_phase_equilibria_pass_below_1e_6(sharp_solutions, name):
    *_, k, c, g = SHARP_CASES[name]
    report = jumps.check_solution(sharp_solutions[name], _materials(k, c, g))
    assert report.passed
    (b,) = report.boundaries
    assert {c.name for c in b.conditions} == set(jumps.CONDITIONS) - {"twist"}
    for cond in b.conditions:
        assert abs(cond.residual) < 1e-6, cond
    # the one-sided values are those of the stored duplicated boundary node
    assert b.inputs["A"]["r"] == pytest.approx(sharp_solutions[name].boundary_radius)


def test_sharp_one_phase_cuts_pass_below_1e_6():
    sol = solve_closed(0.8, "prolate", 0.0)
    report = jumps.check_solution(sol, ((1.0, 0.0, 0.0),) * 2, sigma=0.0)
    assert report.passed and [b.kind for b in report.boundaries] == ["cut"] * 3
    assert max(abs(c.residual) for b in report.boundaries for c in b.conditions) < 1e-6


def test_sharp_solution_with_a_perturbed_moment_condition_fails(monkeypatch):
    """Solve the BVP with [M] = 0.05 imposed instead of 0: the check flags the moment
    condition (and the W-E conditions, which contain it), not the force balances."""
    original = sharp_twophase.interface_residuals

    def perturbed(*args):
        res = original(*args)
        res[3] -= 0.05 * args[0][0]  # r [M] = 0.05 r
        return res

    monkeypatch.setattr(sharp_twophase, "interface_residuals", perturbed)
    sol = solve_two_phase(0.9, 0.3, 1.0, bending_modulus=(2.0, 1.0))
    monkeypatch.undo()
    report = jumps.check_solution(sol, ((2.0, 0.0, 0.0), (1.0, 0.0, 0.0)))
    by = {c.name: c for c in report.boundaries[0].conditions}
    assert not report.passed and report.verdict == "FAIL" and report.exit_code == 1
    assert by["moment"].status == "FAIL"
    assert not by["moment"].passed and by["moment"].residual == pytest.approx(
        0.05 / by["moment"].inputs["scale"], rel=1e-6)
    assert by["conormal"].passed and by["normal"].passed and by["tangent"].passed


def test_sharp_solution_checked_with_the_wrong_line_tension_fails(sharp_solutions):
    sol = sharp_solutions["sigma>0, one material"]
    report = jumps.check_solution(sol, ((1.0, 0.0, 0.0),) * 2, sigma=2.2)
    by = {c.name: c for c in report.boundaries[0].conditions}
    assert not report.passed
    assert not by["conormal"].passed and not by["normal"].passed
    assert by["moment"].passed and by["gauss"].passed


# ---------------------------------------------------------------------------- fits
@pytest.mark.parametrize("band", [0.1, 0.3])
def test_one_sided_fits_bound_their_extrapolation_error(sharp_solutions, band):
    """Fits of a sharp meridian from outside a band, against its exact boundary values:
    within 3 estimated errors (the tolerance's fit factor) but for a rare miss, and never
    beyond 5 (calibration over bands 0.05-0.4: 99 % within 3.4 errors)."""
    ratios = []
    for name, (_, _, _, k, _, _) in SHARP_CASES.items():
        sol = sharp_solutions[name]
        exact_m = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H, sol.L, sol.lam,
                                    sol.phase)  # fmt: skip
        loc = bd.locate_boundaries(exact_m)[0]
        ea, eb = bd.sharp_limits(exact_m, loc, k)
        data = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H, phase=sol.phase)
        fa, fb = bd.one_sided_limits(data, loc, band)
        for exact, fit in ((ea, fa), (eb, fb)):
            for q in ("r", "z", "psi", "H", "kappa_tau", "dH"):
                ratios.append(abs(fit[q] - exact[q]) / (fit.error(q) + 1e-12))
    ratios = np.array(ratios)
    assert np.sum(ratios > 3) <= 1 and ratios.max() < 5, np.sort(ratios)[-4:]


@pytest.mark.parametrize("band", [0.2, 0.3])
def test_continued_limits_reproduce_the_sharp_boundary_values(sharp_solutions, band):
    """A sharp meridian (u = +-1 by phase, no stored L) continued from outside a band by
    the shape equations with its own tensions and pressure: the boundary values of the
    BVP to 1e-6, within 3 estimated errors (and the BVP's residual); the slope dH/dnu
    too, which the polynomial fits extrapolate worst."""
    for name, (_, _, _, k, c, g) in SHARP_CASES.items():
        sol = sharp_solutions[name]
        exact_m = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H, sol.L, sol.lam,
                                    sol.phase)  # fmt: skip
        loc = bd.locate_boundaries(exact_m)[0]
        exact = bd.sharp_limits(exact_m, loc, k)
        data = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H)
        data.u = np.where(sol.phase == 0, 1.0, -1.0)
        with np.errstate(invalid="ignore"):  # kappa_tau is 0 / 0 at the poles
            continued = bd.continued_limits(data, loc, band, _materials(k, c, g),
                                            tuple(sol.tension), sol.pressure)  # fmt: skip
        for ex, co in zip(exact, continued, strict=True):
            for q in ("r", "z", "psi", "H", "kappa_tau", "dH"):
                miss = abs(co[q] - ex[q])
                floor = max(sol.residual, 1e-8)  # the BVP's own accuracy
                assert miss < 1e-6 and miss <= 3 * co.error(q) + floor, (name, q, miss)


def test_continued_limits_fail_the_wrong_line_tension(sharp_solutions):
    """The check on continued limits (u = +-1 on a sharp meridian): passes with the
    solution's sigma, and fails both force balances with sigma 10 % off."""
    sol = sharp_solutions["sigma>0, one material"]
    data = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H)
    data.u = np.where(sol.phase == 0, 1.0, -1.0)
    mats = [jumps.PhaseMaterial(1.0, 0.0, 0.0, t) for t in sol.tension]
    tol = jumps.phase_field_tolerance(0.05, 0.05, 0.02)
    by = {}
    for sigma in (2.0, 2.2):
        with np.errstate(invalid="ignore"):
            (b,) = jumps.check_meridian(data, *mats, sigma, tol, 0.2, pressure=sol.pressure)
        assert b.location["limits"] == "continuation"
        by[sigma] = {c.name: c.status for c in b.conditions}
    assert set(by[2.0].values()) == {"pass"}
    assert by[2.2]["conormal"] == by[2.2]["normal"] == "FAIL"
    assert by[2.2]["moment"] == by[2.2]["tangent"] == "pass"


def test_continuation_needs_room_and_points():
    """Too few points in the local windows: ValueError, which the check answers with
    the polynomial fits."""
    sol = solve_two_phase(0.9, 0.3, 2.0)
    data = bd.sharp_meridian(sol.s[::8], sol.r[::8], sol.z[::8], sol.psi[::8], sol.H[::8])
    data.u = np.where(sol.phase[::8] == 0, 1.0, -1.0)
    loc = bd.locate_boundaries(data)[0]
    with pytest.raises(ValueError, match="usable starts"), np.errstate(invalid="ignore"):
        bd.continued_limits(data, loc, 0.1, ((1.0, 0.0, 0.0),) * 2, tuple(sol.tension),
                            sol.pressure)  # fmt: skip


def test_fit_of_a_polynomial_is_exact_and_slopes_are_oriented():
    x = np.linspace(-2, 2, 801)
    y = np.where(x < 0, 1 + 2 * x - x**3, -1 + 0.5 * x + x**2)
    a = bd.fit_one_sided(x, y, -1, 0.2)
    b = bd.fit_one_sided(x, y, 1, 0.2)
    assert a.value == pytest.approx(1, abs=1e-9) and a.slope == pytest.approx(2, abs=1e-7)
    assert b.value == pytest.approx(-1, abs=1e-9) and b.slope == pytest.approx(0.5, abs=1e-7)
    with pytest.raises(ValueError, match="too few points"):
        bd.fit_one_sided(x, y, 1, 1.95)


def test_phase_field_tensions_from_the_summary():
    """summary.json's tension is lambda_B and the jump is [lambda] = -mu_A, so lambda_A =
    lambda_B + mu_A."""
    assert jumps.summary_tensions(-0.8, -0.47) == pytest.approx((-1.27, -0.8))


# ------------------------------------------------------------------- phase field
def _sharp_field(sol, grid, eps, xi):
    """A two-phase field whose phi = 0 surface is a sharp solution's and whose u = 0 line
    is its boundary: tanh of the distance to the meridian, and tanh of the height above
    the boundary (smooth everywhere, so that the spectral derivatives do not ring)."""
    from phasefield_vesicle.shapes import MeridianDistance

    shift = 0.5 * (sol.z.max() + sol.z.min())
    mer = np.stack([sol.r, sol.z - shift], 1)
    mer = mer[np.r_[True, np.hypot(*np.diff(mer, axis=0).T) > 1e-9]]
    rho, z = grid.meridian_coordinates()
    dist = MeridianDistance(mer)(rho, z)
    z_b = float(sol.z[np.nonzero(np.diff(sol.phase))[0][0]]) - shift
    return np.stack([np.tanh(dist / (math.sqrt(2) * eps)),
                     np.tanh((z - z_b) / (math.sqrt(2) * xi))])  # fmt: skip


def _flipped(arrays: dict) -> dict:
    """The same vesicle upside down, its meridian again from the (new) top pole: phase A
    now lies after the boundary."""
    s = arrays["s"]
    return {"s": s[-1] - s[::-1], "r": arrays["r"][::-1], "z": -arrays["z"][::-1],
            "psi": -np.pi - arrays["psi"][::-1], "H": arrays["H"][::-1],
            "lam": arrays["lam"][::-1], "L": -arrays["L"][::-1],
            "phase": arrays["phase"][::-1]}  # fmt: skip


def test_residuals_do_not_depend_on_which_pole_phase_a_surrounds(sharp_solutions):
    name = "sigma>0, k C kG differ"
    *_, k, c, g = SHARP_CASES[name]
    sol = sharp_solutions[name]
    up = jumps.check_sharp(sol.arrays(), _materials(k, c, g), 1.5)
    down = jumps.check_sharp(_flipped(sol.arrays()), _materials(k, c, g), 1.5)
    assert down.passed and down.boundaries[0].location["A_side"] == "s > s_b"
    for a, b in zip(up.boundaries[0].conditions, down.boundaries[0].conditions, strict=True):
        assert b.residual == pytest.approx(a.residual, abs=1e-12), a.name
        if a.name != "tangent":  # psi itself is mirrored (psi_AB -> -psi_AB)
            assert b.side_a == pytest.approx(a.side_a, rel=1e-9, abs=1e-12), a.name
            assert b.side_b == pytest.approx(a.side_b, rel=1e-9, abs=1e-12), a.name
    # phase field, fitted (no pressure given) and continued (band 0.3: the default
    # 3 x 0.15 leaves no room for three starts here): the field mirrored in z gives the
    # same residuals
    grid = CylindricalBackend((32, 92), (1.6, 4.6))
    state = _sharp_field(sol, grid, 0.15, 0.15)
    phases = load_scene(builtin_config("sharp_two-phase"),
                        ["phases.line_tension=1.5", "phases.interface_width=0.15",
                         "phases.bending_modulus=[1.5, 1.0]",
                         "phases.spontaneous_curvature=[0.5, 0.0]"]).phases  # fmt: skip
    kw = dict(eps=0.15, tension=-1.46, phases=phases, phase_area_multiplier=-0.12)
    lam_a, lam_b = sol.tension
    continued = dict(kw, tension=lam_b, phase_area_multiplier=lam_a - lam_b,
                     pressure=sol.pressure, band=0.3)  # fmt: skip
    for args, limits in ((kw, "fits"), (continued, "continuation")):
        r_up = jumps.check_phase_field(grid, state, **args)
        r_down = jumps.check_phase_field(grid, state[:, :, ::-1], **args)
        assert r_up.boundaries[0].location["limits"] == limits
        assert r_down.boundaries[0].location["limits"] == limits
        for a, b in zip(r_up.boundaries[0].conditions, r_down.boundaries[0].conditions,
                        strict=True):  # fmt: skip
            sign = -1.0 if a.name == "tangent" else 1.0  # a signed angle, mirrored
            assert b.residual == pytest.approx(sign * a.residual, abs=1e-6), a.name


def test_3d_residuals_match_the_cylindrical_ones(sharp_solutions):
    """A two-phase field on the cylindrical grid, revolved onto a 3D box: the 3D check
    (normal sections along the boundary curve) gives the cylindrical residuals within
    the fit errors, at every station."""
    sol = sharp_solutions["sigma>0, one material"]
    eps = xi = 0.15
    h = 0.05
    grid = CylindricalBackend((32, 92), (32 * h, 92 * h))
    state = _sharp_field(sol, grid, eps, xi)
    phases = load_scene(builtin_config("sharp_two-phase"),
                        ["phases.line_tension=2.0", f"phases.interface_width={xi}"]).phases
    kw = dict(eps=eps, tension=-0.65, phases=phases, phase_area_multiplier=-0.5)
    r2 = jumps.check_phase_field(grid, state, **kw)
    g3 = CartesianBackend((60, 60, 92), (60 * h, 60 * h, 92 * h))
    r3 = jumps.check_phase_field(g3, bd.revolve(grid, state, g3), points=4, **kw)
    c2 = {c.name: c for c in r2.boundaries[0].conditions}
    c3 = {c.name: c for c in r3.boundaries[0].conditions}
    assert set(c3) == set(c2) | {"twist"}
    assert abs(c3["twist"].residual) < 1e-3
    assert r3.boundaries[0].location["radius_mean"] == pytest.approx(
        r2.boundaries[0].location["r"], abs=2e-3)
    for name, c in c2.items():
        assert abs(c3[name].residual - c.residual) <= c.error + c3[name].error + 1e-4, name
        assert abs(c3[name].mean - abs(c.residual)) <= c.error + c3[name].error + 1e-4, name


# ----------------------------------------------------------------------- the CLI
def test_cli_check_on_a_sharp_continuation(tmp_path, capsys):
    scene = load_scene(builtin_config("sharp_two-phase"), ["sharp.points=3", "sharp.stop=0.3"])
    run_scene(scene, tmp_path)
    assert main(["check", str(tmp_path)]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["check", str(tmp_path), "--snapshot", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pass"] and data["state"] == "continuation point 1"
    rows = data["boundaries"][0]["conditions"]
    assert max(abs(r["residual"]) for r in rows) < 1e-6
    assert main(["check", str(tmp_path), "--snapshot", "7"]) == 2
    assert main(["check", str(tmp_path), "--time", "1.0"]) == 2
    assert main(["check", str(tmp_path / "nope")]) == 2


# ------------------------------------------------------------------ phase field
def _budding_scene(eps: float, **dynamics):
    """Domain-induced budding (the shipped sharp budding parameters v = 0.85, f = 0.1,
    sigma = 2.5) on the cylindrical grid at eps, xi = 1.25 eps, h = eps / 2.7."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    import jumps_convergence as jc

    jc.SCENES.setdefault("B1", {"v": 0.85, "phases": {"fraction": 0.1, "line_tension": 2.5}})
    from phasefield_vesicle.config import scene_from_dict, scene_to_dict

    data = scene_to_dict(jc.scene("B1", eps))
    data["dynamics"].update(dynamics)
    data["output"]["every"] = 1
    return scene_from_dict(data)


@pytest.fixture(scope="module")
def early_budding(tmp_path_factory):
    from phasefield_vesicle.run import run

    out = tmp_path_factory.mktemp("budding-early")
    run(_budding_scene(0.08, max_steps=2), out)
    return out


def test_early_snapshot_of_a_budding_run_fails(early_budding):
    """The initial cap on a prolate is no equilibrium: the force balance fails beyond
    its tolerance (conormal, eq. 53, and both forms of eq. 54), and no force row
    passes; its outer solution is no solution of the sharp equations, so the continued
    limits spread and the normal force is undecided rather than passed."""
    report = check.check_result(early_budding, snapshot=0)
    assert not report.passed and report.verdict == "FAIL" and report.exit_code == 1
    assert report.not_converged is not None and "dissipation rate" in report.not_converged
    assert report.boundaries[0].location["limits"] == "continuation"
    by = {c.name: c for c in report.boundaries[0].conditions}
    for name in ("conormal", "we_A", "we_B"):
        assert by[name].status == "FAIL"
        assert abs(by[name].residual) > by[name].tolerance > 0.3
    assert by["normal"].status != "pass"
    assert report.settings["multipliers"]["tension"] != 0.0


def _cassini_meridian(a: float, c: float = 1.0, n: int = 2001) -> np.ndarray:
    """(r, z) from the top pole down of the Cassini oval about the z axis: two lobes
    joined by a neck of radius sqrt(a^2 - c^2)."""
    theta = np.linspace(0.0, np.pi, n)
    c2 = np.cos(2 * theta)
    rho = np.sqrt(c**2 * c2 + np.sqrt(c**4 * c2**2 + a**4 - c**4))
    return np.stack([rho * np.sin(theta), rho * np.cos(theta)], axis=1)


def test_a_neck_below_the_resolvable_width_is_unresolvable():
    """A two-lobed vesicle whose neck (radius 0.2) is below 4 eps: whatever the residuals,
    the check says unresolvable (exit 4) and why, never pass (0) or FAIL (1)."""
    from phasefield_vesicle.shapes import MeridianDistance

    eps = xi = 0.08
    mer = _cassini_meridian(math.sqrt(1.04))
    grid = CylindricalBackend((48, 112), (1.8, 4.2))
    rho, z = grid.meridian_coordinates()
    phi = np.tanh(MeridianDistance(mer)(rho, z) / (math.sqrt(2) * eps))
    u = np.tanh((z - 0.7) / (math.sqrt(2) * xi))
    phases = load_scene(builtin_config("budding"), [f"phases.interface_width={xi}"]).phases
    report = jumps.check_phase_field(grid, np.stack([phi, u]), eps=eps, tension=1.0,
                                     phases=phases, phase_area_multiplier=-0.5)
    assert report.verdict == "unresolvable" and report.exit_code == 4
    assert any(r.startswith("neck radius 0.2") and "< 4 eps = 0.32" in r
               for r in report.reasons()), report.reasons()
    assert all(c.status == "unresolvable" for b in report.boundaries for c in b.conditions)
    assert "eps <= 0.05" in report.table()


def test_cli_check_selects_snapshots_and_exits_1_on_failure(early_budding, capsys):
    assert main(["check", str(early_budding), "--time", "0"]) == 1
    out = capsys.readouterr().out
    assert "snapshot 0 (step 0" in out and "FAIL" in out
    assert main(["check", str(early_budding), "--snapshot", "-1", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["state"].startswith("snapshot 2") and data["pass"] is False
    row = data["boundaries"][0]["conditions"][0]
    assert {"condition", "side_A", "side_B", "residual", "tolerance", "pass"} <= set(row)
    assert main(["check", str(early_budding), "--snapshot", "3"]) == 2


def test_one_phase_field_is_checked_at_cuts():
    """A smooth one-phase field (a prolate spheroid's tanh profile): no boundary, three
    cuts without a band, every condition satisfied to the fits' accuracy."""
    from .exact import spheroid_axes, spheroid_distance

    a, c = spheroid_axes(1.3)
    grid = CylindricalBackend((40, 100), (1.6, 4.0))
    phi = np.tanh(spheroid_distance(a, c, *grid.meridian_coordinates()) / (math.sqrt(2) * 0.1))
    report = jumps.check_phase_field(grid, phi[None], eps=0.1, tension=0.5)
    assert report.passed and [b.kind for b in report.boundaries] == ["cut"] * 3
    assert report.settings["band"] == 0.0
    assert max(abs(c.residual) for b in report.boundaries for c in b.conditions) < 1e-2


def test_moment_field_fits_remove_the_diffuse_interpolation_tail():
    """A meridian with the phase field's inner layer in H: a sharp solution (k, C, kG
    all jump, [C] = 2) whose H near the boundary is C(u) + (M - kG(u) kappa_tau) / k(u),
    u = tanh of the arclength distance / (sqrt2 xi) and M the sharp moment (continuous,
    eq. 53): what the phase field's H does when M is smooth across the layer. The fits
    of the moment field (``materials``) recover the exact one-sided limits of the
    sharp solution (the independent truth) within 3 estimated errors; fitting H itself
    sees the tail [C] (1 - h(u)) of the interpolation beyond the band, which biases
    dH/dnu and inflates its error estimate."""
    from phasefield_vesicle.model.composition import interpolate

    k, c, g = (1.5, 1.0), (2.0, 0.0), (-0.5, 0.0)
    sol = solve_two_phase(0.95, 0.2, 1.5, bending_modulus=k, spontaneous_curvature=c,
                          gaussian_modulus=g)  # fmt: skip
    mats = _materials(k, c, g)
    exact_m = bd.sharp_meridian(sol.s, sol.r, sol.z, sol.psi, sol.H, sol.L, sol.lam,
                                sol.phase)  # fmt: skip
    loc = bd.locate_boundaries(exact_m)[0]
    ea, eb = bd.sharp_limits(exact_m, loc, k)
    keep = np.abs(sol.s - loc.s) > 1e-12  # no node on the boundary: u changes sign
    s, kt = sol.s[keep], exact_m.kappa_tau[keep]
    kt = np.where(np.isfinite(kt), kt, sol.H[keep])  # = H at the poles
    ph = np.asarray(sol.phase)[keep]
    kk, cc, gg = (np.where(ph == 0, q[0], q[1]) for q in (k, c, g))
    moment = kk * (sol.H[keep] - cc) + gg * kt
    xi = 0.04
    u = np.tanh(-(s - loc.s) / (math.sqrt(2) * xi))
    ku, cu, gu = (interpolate(q, u)[0] for q in (k, c, g))
    h_diffuse = cu + (moment - gu * kt) / ku
    m = bd.MeridianData(s, sol.r[keep], sol.z[keep], sol.psi[keep], h_diffuse,
                        2 * h_diffuse - kt, kt, (2 * h_diffuse - kt) * kt, u=u)
    (loc_u,) = bd.locate_boundaries(m)
    assert loc_u.s == pytest.approx(loc.s, abs=1e-6)  # linear interpolation of u
    band = 3 * xi
    fixed = bd.one_sided_limits(m, loc_u, band, materials=mats)
    plain = bd.one_sided_limits(m, loc_u, band)
    for exact, fit in zip((ea, eb), fixed, strict=True):
        for q in ("H", "dH"):
            assert abs(fit[q] - exact[q]) <= 3 * fit.error(q) + 1e-9, (q, fit[q], exact[q])
    # the tail biases the plain fits: side B's dH/dnu misses by 0.39 (8 % of it) and
    # its error estimate grows to 0.21, against 3e-3 and 8e-3 from the moment field
    miss_plain = abs(plain[1]["dH"] - eb["dH"])
    miss_fixed = abs(fixed[1]["dH"] - eb["dH"])
    assert miss_plain > 0.1 and miss_fixed < 0.01
    assert plain[1].error("dH") > 10 * fixed[1].error("dH")
    # the 3D normal sections fit the same moment field: the meridian as a section
    sec = {"x": s - loc_u.s, "H": h_diffuse, "kappa_tau": kt, "twist": np.zeros_like(s),
           "u": u}
    sec_fixed = bd.section_limits(sec, band, materials=mats)
    sec_plain = bd.section_limits(sec, band)
    for exact, fit in zip((ea, eb), sec_fixed, strict=True):
        for q in ("H", "dH"):
            assert abs(fit[q] - exact[q]) <= 3 * fit.error(q) + 1e-9, (q, fit[q], exact[q])
    assert abs(sec_plain[1]["dH"] - eb["dH"]) > 0.1
    assert abs(sec_fixed[1]["dH"] - eb["dH"]) < 0.01


def test_the_boundary_circle_is_read_from_the_outer_limits(sharp_solutions):
    """kappa_g = cos(psi) / r comes from the sides' limits: a turn of psi inside the
    excluded band (what a diffuse boundary's inner layer does: kappa_nu changes there
    over ~ xi, O(xi [kappa_nu]) = 0.05 rad here) leaves every residual of a sharp
    solution (the truth) unchanged and small. Read on the meridian at s_b, it moved
    sigma kappa_g by sigma 0.05 |sin psi| / r = 0.11 and failed the conormal row."""
    name = "sigma>0, k C kG differ"
    *_, sig, k, c, g = SHARP_CASES[name]
    arrays = dict(sharp_solutions[name].arrays())
    s = np.asarray(arrays["s"])
    s_b = s[np.nonzero(np.diff(arrays["phase"]))[0][0]]
    xi = 0.04
    bump = 0.05 * np.clip(1 - ((s - s_b) / (2 * xi)) ** 2, 0, None) ** 2
    turned = dict(arrays, psi=np.asarray(arrays["psi"]) + bump)
    kw = dict(band=3 * xi, exact=False)
    plain = jumps.check_sharp(arrays, _materials(k, c, g), sig, **kw)
    inner = jumps.check_sharp(turned, _materials(k, c, g), sig, **kw)
    assert inner.passed
    for a, b in zip(plain.boundaries[0].conditions, inner.boundaries[0].conditions,
                    strict=True):  # fmt: skip
        assert b.residual == pytest.approx(a.residual, abs=1e-12)
        assert abs(b.residual) < 3 * b.error + 1e-3, b


def test_the_distance_bound_holds_every_residual_and_only_its_own_inputs(sharp_solutions):
    """distance_bound: zero (to the sharp floor) at the sharp solution itself, never below
    |residual| (telescoping sum and triangle inequality, exact), here on a phase-field
    field of the sharp shape at eps = 0.15 with fitted limits (residuals 1e-3 - 1e-1); a
    tension moved alone enters only the rows that hold the tensions."""
    import copy

    name = "sigma>0, k C kG differ"
    *_, sig, k, c, g = SHARP_CASES[name]
    sol = sharp_solutions[name]
    sharp = jumps.check_sharp(sol.arrays(), _materials(k, c, g), sig).boundaries[0]
    assert max(jumps.distance_bound(sharp.inputs, sharp.inputs).values()) < 1e-6
    grid = CylindricalBackend((32, 92), (1.6, 4.6))
    phases = load_scene(builtin_config("sharp_two-phase"),
                        ["phases.line_tension=1.5", "phases.interface_width=0.15",
                         "phases.bending_modulus=[1.5, 1.0]",
                         "phases.spontaneous_curvature=[0.5, 0.0]",
                         "phases.gaussian_modulus=[0.3, 0.0]"]).phases  # fmt: skip
    lam_a, lam_b = sol.tension
    state = jumps.check_phase_field(grid, _sharp_field(sol, grid, 0.15, 0.15), eps=0.15,
                                    tension=lam_b, phases=phases,
                                    phase_area_multiplier=lam_a - lam_b).boundaries[0]
    bound = jumps.distance_bound(state.inputs, sharp.inputs)
    for cond in state.conditions:
        assert bound[cond.name] >= abs(cond.residual) - 1e-12, cond.name
    assert max(abs(cond.residual) for cond in state.conditions) > 1e-3
    moved = copy.deepcopy(sharp.inputs)
    moved["materials"]["A"]["tension"] += 0.1
    bound = jumps.distance_bound(moved, sharp.inputs)
    assert {n for n, b in bound.items() if b > 1e-6} == {"conormal", "we_A", "we_B"}
