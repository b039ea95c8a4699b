"""Fused kernels of the stepper against their plain numpy definitions."""

import numpy as np
import pytest

from phasefield_vesicle.model import kernels

MASK = np.array([[True, False], [True, True], [True, False]])


@pytest.mark.parametrize("uniform", [True, False])
def test_gram_is_the_masked_weighted_inner_product(uniform):
    rng = np.random.default_rng(0)
    g, d = rng.standard_normal((2, 3, 2, 5000))
    w = np.array([0.3]) if uniform else rng.random(5000)
    g[~MASK], d[~MASK] = 0.0, 0.0  # the blocks the masks skip are zero
    out = np.empty((3, 3))
    kernels.gram(g, d, w, MASK, MASK, out)
    np.testing.assert_allclose(out, np.einsum("cfi,efi,i->ce", g, d, np.broadcast_to(w, 5000)),
                               rtol=1e-12)


def test_accumulate_adds_the_masked_blocks():
    rng = np.random.default_rng(1)
    x, arrays, coef = rng.standard_normal((2, 100)), rng.standard_normal((3, 2, 100)), \
        np.array([0.5, -2.0, 0.0])
    expected = x + np.einsum("c,cfi->fi", coef, arrays * MASK[..., None])
    kernels.accumulate(x, coef, arrays, MASK)
    np.testing.assert_allclose(x, expected, rtol=1e-14)


def test_max_abs_flags_non_finite_states():
    a = np.array([0.5, -1.5, 1.0])
    assert kernels.max_abs(a) == 1.5
    for bad in (np.nan, np.inf, -np.inf):
        a[1] = bad
        assert kernels.max_abs(a) == np.inf
