"""The numba deposit against the dense numpy reference, and the kernels' normalisation."""

import math

import numpy as np
import pytest
from naive import coarse_grain_dense

from analysis.fields import Grid, Kernel, deposit


@pytest.mark.parametrize("name,cutoff", [("gaussian", 3.0), ("gaussian", 2.0), ("lucy", 1.0)])
def test_deposit_matches_dense_reference(name, cutoff):
    rng = np.random.default_rng(3)
    n = 300
    # grains inside, at and beyond the grid's edges
    a = rng.uniform(-0.3, 1.3, n)
    z = rng.uniform(-0.2, 0.7, n)
    w = rng.normal(size=(2, n))
    grid = Grid(0.0, 0.04, 25, 0.0, 0.05, 10)
    kernel = Kernel(name, 0.11, cutoff)
    got = deposit(a, z, w, grid, kernel)
    ref = coarse_grain_dense(a, z, w, grid.a, grid.z, name, 0.11, cutoff)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-12, atol=1e-12 * np.abs(r).max())
    assert np.abs(ref[0]).max() > 1  # the comparison is not of zeros


def test_deposit_accumulates_into_out():
    grid = Grid(0.0, 0.1, 10, 0.0, 0.1, 10)
    k = Kernel("gaussian", 0.1)
    once = deposit([0.5], [0.5], [[1.0]], grid, k)
    twice = deposit([0.5], [0.5], [[1.0]], grid, k, out=tuple(x.copy() for x in once))
    np.testing.assert_allclose(twice[0], 2 * once[0])


@pytest.mark.parametrize("kernel", [Kernel("gaussian", 0.1, 3.0), Kernel("gaussian", 0.1, 1.5),
                                    Kernel("lucy", 0.1)])
def test_kernel_integrates_to_one_and_has_its_stated_std(kernel):
    h = 0.002
    grid = Grid(-0.5, h, 500, -0.5, h, 500)
    val, ga, gz = deposit([0.0], [0.0], [[1.0]], grid, kernel)
    assert val.sum() * h * h == pytest.approx(1.0, abs=2e-4)
    var = (val[0] * grid.a[:, None] ** 2).sum() * h * h
    assert math.sqrt(var) == pytest.approx(kernel.std, rel=1e-3)
    # the kernel is continuous, so ∫ a ∂ψ/∂a = −∫ψ = −1 (no term from a jump at the cutoff)
    assert (ga[0] * grid.a[:, None]).sum() * h * h == pytest.approx(-1.0, abs=3e-3)
    assert abs(gz.sum()) * h * h < 1e-9


def test_kernel_rejects_bad_values():
    with pytest.raises(ValueError, match="kernel name = 'box' is invalid"):
        Kernel("box", 1.0)
    with pytest.raises(ValueError, match="kernel width = -1"):
        Kernel("gaussian", -1)
    with pytest.raises(ValueError, match="weights"):
        deposit([0.0, 1.0], [0.0, 1.0], [[1.0]], Grid(0, 1, 2, 0, 1, 2), Kernel())
