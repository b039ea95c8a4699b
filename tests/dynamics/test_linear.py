"""The LU backends of the 'jacobian' linear part: PARDISO steps as SuperLU does."""

import numpy as np
import pytest

from phasefield_vesicle.dynamics import TABLEAUX, IMEXStepper
from phasefield_vesicle.dynamics import linear as linear_module
from phasefield_vesicle.errors import ConfigError
from phasefield_vesicle.run import run
from phasefield_vesicle.scene import build


@pytest.fixture(scope="module")
def two_phase(scene_factory):
    return scene_factory(cells=(36, 96), eps=0.12, initial="prolate", v=0.9,
                         phases={"fraction": 0.3, "line_tension": 2.0,
                                 "interface_width": 0.15})  # fmt: skip


def _march(setup, factorization: str, dts=(1e-3, 1e-2, 0.1, 1.0, 10.0)):
    stepper = IMEXStepper(setup.model, TABLEAUX["RK111"], "jacobian",
                          factorization=factorization)  # fmt: skip
    x, ev = setup.state, setup.model.evaluate(setup.state)
    for dt in dts:
        res = stepper.step(x, ev, dt)
        assert res.ok, res.reason
        x, ev = res.state, res.evaluation
    return x, ev.energy, res.multipliers


def test_pardiso_steps_agree_with_superlu(two_phase):
    pytest.importorskip("pypardiso")
    if not linear_module.pardiso_available():
        pytest.skip("MKL's runtime cannot be loaded here")
    x_s, e_s, mu_s = _march(build(two_phase), "superlu")
    x_p, e_p, mu_p = _march(build(two_phase), "pardiso")
    assert np.max(np.abs(x_p - x_s)) < 1e-8
    assert abs(e_p - e_s) < 1e-10 * abs(e_s)
    assert np.allclose(mu_p, mu_s, rtol=1e-7, atol=1e-10)


def test_both_backends_solve_the_same_system(two_phase):
    """A direct check of the factors: residual of (I + tau J) x = b at round-off."""
    from scipy import sparse

    setup = build(two_phase)
    jac = setup.model.hessian(setup.state, np.zeros(len(setup.model.constraints)))
    a = (sparse.identity(jac.shape[0], format="csc") + 10.0 * jac).tocsc()
    b = np.random.default_rng(1).standard_normal(jac.shape[0])
    names = ["superlu"] + (["pardiso"] if linear_module.pardiso_available() else [])
    for name in names:
        lu = linear_module.factorize(a, name)
        x = lu.solve(b)
        assert np.max(np.abs(a @ x - b)) < 1e-10 * np.max(np.abs(b)) * max(1.0, abs(a).max())
        assert lu.nnz >= a.nnz


def test_pardiso_without_mkl_is_a_one_line_config_error(two_phase, tmp_path, monkeypatch):
    from phasefield_vesicle.config import scene_from_dict, scene_to_dict

    data = scene_to_dict(two_phase)
    data["dynamics"]["factorization"] = "pardiso"
    data["dynamics"]["max_steps"] = 1
    scene = scene_from_dict(data, "mine.toml")
    monkeypatch.setattr(linear_module, "pardiso_available", lambda: False)
    with pytest.raises(ConfigError) as err:
        run(scene, tmp_path / "out")
    assert "mine.toml: dynamics.factorization" in str(err.value)
    assert "superlu" in str(err.value) and "\n" not in str(err.value)


def test_pardiso_factorizes_the_symmetric_form_with_half_the_factor(two_phase, monkeypatch):
    """linear.py: with PARDISO the step solves (W + tau S) x = W b, S = W J symmetric, by
    LDL^T: the same x as (I + tau J) x = b, with about half the nonzeros of the LU; a
    Hessian that is not W-symmetric keeps the LU."""
    from scipy import sparse

    if not linear_module.pardiso_available():
        pytest.skip("MKL's runtime cannot be loaded here")
    setup = build(two_phase)
    model, mu = setup.model, np.full(len(setup.model.constraints), 0.3)
    lin = linear_module.JacobianLinear(model, "pardiso")
    lin.prepare(setup.state, mu)
    assert lin.symmetric
    b = np.random.default_rng(2).standard_normal(setup.state.shape)
    x = lin.solver(10.0)(b)
    jac = model.hessian(setup.state, mu)
    a = sparse.identity(jac.shape[0], format="csr") + 10.0 * jac
    assert np.max(np.abs(a @ x.ravel() - b.ravel())) < 1e-9 * np.max(np.abs(b)) * abs(a).max()
    full = linear_module.factorize(a.tocsc(), "pardiso")
    assert lin._lu[10.0].nnz < 0.65 * full.nnz

    skew = sparse.random(*jac.shape, density=1e-4, random_state=3)
    monkeypatch.setattr(model, "hessian", lambda state, m: jac + skew)
    lopsided = linear_module.JacobianLinear(model, "pardiso")
    lopsided.prepare(setup.state, mu)
    assert lopsided.symmetric is False
    assert np.allclose(lopsided.apply(b).ravel(), (jac + skew) @ b.ravel())
