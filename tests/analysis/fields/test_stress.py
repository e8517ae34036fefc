"""Contact stress: a two-grain contact by hand, the Love–Weber integral, periodic images and
the cylinder's local basis."""

import math

import numpy as np
import pytest
from scipy.special import erf

from analysis.fields import Grid, Kernel, contact_stress, contacts_of_frame
from analysis.fields.stress import CONTACT_COLUMNS
from analysis.io import Frame

GRID = Grid(-5.25, 0.5, 21, -0.25, 0.5, 21)  # centres -5 .. 5 (a), 0 .. 10 (z)
X1 = np.array([[0.0, 0.5, 5.0]])
X2 = np.array([[0.0, -0.5, 5.0]])
F = np.array([[0.3, 2.0, 0.0]])  # on grain 1: repulsive along y, tangential along x
L = 2.0


def test_two_grain_contact_by_hand():
    c = 1.0
    kernel = Kernel("gaussian", c, 3.0)
    st = contact_stress([(X1, X2, F)], GRID, kernel, "straight", length=L, n_quad=8)
    ia, iz = 10, 10  # the grid point (0, 5) at the contact
    assert (GRID.a[ia], GRID.z[iz]) == (0.0, 5.0)
    # ∫₀¹ ψ(|½ − s|) ds for the shifted Gaussian, |b| = 1
    integral = kernel.norm * (math.sqrt(2 * math.pi) * c * erf(1 / (2 * math.sqrt(2) * c))
                              - kernel.shift)
    sig = st.sigma[:, :, ia, iz]
    expect = np.zeros((3, 3))
    expect[0, 1] = 0.3 * 1.0 * integral / L  # f_x b_y
    expect[1, 1] = 2.0 * 1.0 * integral / L  # f_y b_y
    np.testing.assert_allclose(sig, expect, rtol=1e-9, atol=1e-15)
    assert st.pressure[ia, iz] == pytest.approx(expect[1, 1] / 3, rel=1e-9)
    assert st.shear_stress[ia, iz] == pytest.approx(0.15 * integral / L, rel=1e-9)
    assert st.mu[ia, iz] == pytest.approx(0.225, rel=1e-9)


@pytest.mark.parametrize("kernel", [Kernel("gaussian", 0.6, 3.0), Kernel("lucy", 0.4)])
def test_stress_integrates_to_love_weber(kernel):
    # ∫σ L da dz = f ⊗ b for any kernel, also one narrower than the branch vector
    grid = Grid(-3.0, 0.02, 300, 2.0, 0.02, 300)
    x1 = np.array([[0.1, 0.4, 5.3]])
    x2 = np.array([[-0.2, -0.5, 4.9]])
    f = np.array([[0.7, 1.9, 0.8]])
    st = contact_stress([(x1, x2, f)], grid, kernel, "straight", length=L, n_quad=6)
    total = st.sigma.sum(axis=(2, 3)) * grid.da * grid.dz * L
    np.testing.assert_allclose(total, np.outer(f[0], x1[0] - x2[0]), rtol=2e-3, atol=1e-6)
    # the line integral puts stress between the centres, not only at the grains
    mid = np.argmin(np.abs(grid.a + 0.05)), np.argmin(np.abs(grid.z - 5.1))
    assert st.pressure[mid] > 0


def _frame(rows):
    data = {name: np.array([r[k] for r in rows], float) for k, name in
            enumerate(CONTACT_COLUMNS)}
    box = np.array([[-1.0, 1.0], [-5.0, 5.0], [0.0, 10.0]])
    return Frame(0, box, (True, True, False), data)


def test_periodic_contact_uses_the_minimum_image():
    # the same contact, once inside the box and once across the periodic y boundary
    inside = _frame([[0, 0.5, 5, 0, -0.5, 5, 1, 2, 0, 0.3, 2.0, 0]])
    across = _frame([[0, -4.8, 5, 0, 4.2, 5, 1, 2, 1, 0.3, 2.0, 0]])
    x1, x2, f = contacts_of_frame(across)
    np.testing.assert_allclose(x1 - x2, [[0, 1.0, 0]])
    np.testing.assert_allclose(contacts_of_frame(inside)[0] - contacts_of_frame(inside)[1],
                               [[0, 1.0, 0]])
    k = Kernel("gaussian", 1.0)
    wrapped = contact_stress([(x1, x2, f)], GRID, k, length=L).sigma
    by_hand = contact_stress([(x1, x1 - [0, 1.0, 0], f)], GRID, k, length=L).sigma
    np.testing.assert_allclose(wrapped, by_hand)
    assert wrapped[1, 1].max() > 0
    with pytest.raises(ValueError, match="columns"):
        contacts_of_frame(Frame(0, np.zeros((3, 2)), (False,) * 3, {"x1": np.zeros(1)}))


def test_cylinder_contact_in_the_local_basis():
    r0, z0 = 5.0, 3.0
    # a contact along the azimuth at (r0, 0): e_θ = y; an azimuthal force
    x1 = np.array([[r0, 0.25, z0]])
    x2 = np.array([[r0, -0.25, z0]])
    f = np.array([[0.0, 1.5, 0.0]])
    grid = Grid(2.0, 0.05, 120, 0.0, 0.05, 120)
    st = contact_stress([(x1, x2, f)], grid, Kernel("gaussian", 0.5), "cylinder", n_quad=6)
    total = (st.sigma * (2 * math.pi * grid.a)[None, None, :, None]).sum(axis=(2, 3)) \
        * grid.da * grid.dz
    expect = np.zeros((3, 3))
    expect[1, 1] = 1.5 * 0.5
    np.testing.assert_allclose(total, expect, atol=2e-3)


def test_contacts_among_base_grains_are_dropped():
    fr = _frame([[0, 0.5, 5, 0, -0.5, 5, 1, 2, 0, 0.3, 2.0, 0],
                 [0, 0.5, 1, 0, -0.5, 1, 3, 4, 0, 0.0, 900.0, 0],   # two base grains
                 [0, 0.5, 2, 0, -0.5, 2, 3, 2, 0, 0.0, 1.0, 0]])   # base grain 3, flowing 2
    x1, _, f = contacts_of_frame(fr, ids=[1, 2])
    np.testing.assert_allclose(f[:, 1], [2.0, 1.0])
    assert len(contacts_of_frame(fr)[0]) == 3
