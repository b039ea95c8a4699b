"""Grid backends: operators against py-pde, symmetry, sparse form and the linear solve."""

import numpy as np
import pde
import pytest

from phasefield_vesicle.grids import CartesianBackend, CylindricalBackend

GRIDS = {
    "cylindrical": lambda: CylindricalBackend((12, 20), (1.5, 3.0)),
    "cartesian": lambda: CartesianBackend((8, 10, 12), (2.0, 2.5, 3.0)),
}


@pytest.fixture(params=sorted(GRIDS))
def grid(request):
    return GRIDS[request.param]()


def test_laplace_matches_py_pde(grid):
    a = np.random.default_rng(0).standard_normal(grid.shape)
    bc = {"derivative": 0} if grid.geometry == "axisymmetric" else "periodic"
    ref = pde.ScalarField(grid.pde_grid, a).laplace(bc, backend="numba").data
    np.testing.assert_allclose(grid.laplace(a), ref, atol=1e-10 * np.abs(ref).max())


def test_laplace_symmetric_in_cell_volume_product(grid):
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((2, *grid.shape))
    lhs, rhs = grid.integrate(a * grid.laplace(b)), grid.integrate(b * grid.laplace(a))
    assert abs(lhs - rhs) < 1e-12 * abs(lhs)
    assert grid.integrate(a * grid.laplace(a)) < 0  # negative semidefinite


def test_volume_factors_give_the_cell_volumes(grid):
    w0, w1, w2 = grid.volume_factors
    view = (*grid.shape, 1, 1)[:3]
    np.testing.assert_allclose((w0[:, None, None] * w1[None, :, None] * w2[None, None, :]),
                               grid.cell_volumes.reshape(view), rtol=1e-15)
    box = np.pi * 1.5**2 * 3.0 if grid.geometry == "axisymmetric" else 2.0 * 2.5 * 3.0
    assert grid.integrate(np.ones(grid.shape)) == pytest.approx(box, rel=1e-12)


def test_sparse_matrix_equals_kernel(grid):
    a = np.random.default_rng(2).standard_normal(grid.shape)
    lap = grid.laplace(a)
    np.testing.assert_allclose(grid.laplace_matrix() @ a.ravel(), lap.ravel(),
                               atol=1e-10 * np.abs(lap).max())


def test_weighted_operators_match_the_table_form(grid):
    """The periodic box's direct stencil loops equal the shared neighbour-table forms;
    with c = 1 the weighted Laplacian is L, and -<a, L a> = <|grad a|^2, 1>."""
    from phasefield_vesicle.grids.base import StencilGrid

    rng = np.random.default_rng(4)
    a, c = rng.standard_normal(grid.shape), rng.uniform(0.5, 2.0, grid.shape)
    for name in ("weighted_laplace", "gradient_square"):
        args = (c, a) if name == "weighted_laplace" else (a,)
        got, ref = getattr(grid, name)(*args), getattr(StencilGrid, name)(grid, *args)
        np.testing.assert_allclose(got, ref, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(grid.weighted_laplace(np.ones(grid.shape), a), grid.laplace(a),
                               atol=1e-12 * np.abs(grid.laplace(a)).max())
    dirichlet = -grid.integrate(a * grid.laplace(a))
    assert abs(grid.integrate(grid.gradient_square(a)) - dirichlet) < 1e-12 * dirichlet


@pytest.mark.parametrize("tau", [1e-3, 0.7, 1e4])
def test_solver_inverts_the_stabilized_operator(grid, tau):
    a2, a1, a0 = 0.3, 2.0, 5.0
    b = np.random.default_rng(3).standard_normal(grid.shape)
    x = grid.make_solver(a2, a1, a0)(b, tau)
    lap = grid.laplace
    residual = x + tau * (a2 * lap(lap(x)) - a1 * lap(x) + a0 * x) - b
    assert np.abs(residual).max() < 1e-9 * max(1.0, tau) * np.abs(b).max()


def test_cylindrical_volume_is_the_cylinder():
    grid = CylindricalBackend((10, 16), (1.5, 3.0))
    assert grid.integrate(np.ones(grid.shape)) == pytest.approx(np.pi * 1.5**2 * 3.0, rel=1e-13)
