"""Rod order: analytic limits of S, the director and Θ_av; axes from spheres and inertia."""

import numpy as np
import pytest

from analysis.observables import (
    Nematic,
    NotComputedError,
    axes_from_inertia,
    axes_from_spheres,
    cylinder_tangent,
)


def _isotropic(rng, n):
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def test_perfectly_aligned_rods_give_s_1():
    nem = Nematic().compute(np.tile([[-2.0, 0, 0]], (50, 1)))
    assert nem.S == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(nem.director, [1, 0, 0], atol=1e-12)
    assert nem.theta_av == pytest.approx(0.0, abs=1e-6)
    across = Nematic().compute(np.tile([[0, 1.0, 0]], (10, 1)))
    assert across.S == pytest.approx(1.0) and across.theta_av == pytest.approx(90.0)


def test_head_tail_symmetry():
    rng = np.random.default_rng(0)
    u = _isotropic(rng, 200)
    flips = np.where(rng.random(200) < 0.5, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(Nematic().compute(u).Q, Nematic().compute(u * flips).Q,
                               atol=1e-14)


def test_isotropic_rods_s_vanishes_as_one_over_sqrt_n():
    rng = np.random.default_rng(1)
    means = {}
    for n in (100, 400, 1600):
        means[n] = np.mean([Nematic().compute(_isotropic(rng, n)).S for _ in range(200)])
    assert means[1600] < 0.05
    # <S> ∝ N^(-1/2): quadrupling N halves the mean S
    assert means[100] / means[400] == pytest.approx(2.0, rel=0.1)
    assert means[400] / means[1600] == pytest.approx(2.0, rel=0.1)
    slope = np.polyfit(np.log(list(means)), np.log(list(means.values())), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)


def test_rods_isotropic_in_a_plane_give_s_quarter():
    phi = np.linspace(0, np.pi, 36, endpoint=False)
    u = np.column_stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)])  # x-z plane
    nem = Nematic().compute(u)
    assert nem.S == pytest.approx(0.25, abs=1e-12)
    np.testing.assert_allclose(nem.eigenvalues, [-0.5, 0.25, 0.25], atol=1e-12)
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 2 * np.pi, 20000)
    rand = Nematic().compute(np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)]))
    assert rand.S == pytest.approx(0.25, abs=0.02)


def test_theta_av_of_a_tilted_population():
    rng = np.random.default_rng(3)
    tilt = np.radians(17.0)
    base = np.array([np.cos(tilt), np.sin(tilt), 0.0])
    u = base + rng.normal(0, 0.15, (5000, 3))
    nem = Nematic().compute(u * np.where(rng.random(5000) < 0.5, -1, 1)[:, None])
    assert nem.theta_av == pytest.approx(17.0, abs=0.5)
    assert nem.theta_mean > nem.theta_av  # the per-rod spread adds to the mean angle
    assert 0.7 < nem.S < 1


def test_cylinder_rods_along_the_local_tangent_are_aligned():
    rng = np.random.default_rng(4)
    n = 400
    ang = rng.uniform(-np.pi, np.pi, n)
    rad = rng.uniform(5, 10, n)
    centres = np.column_stack([rad * np.cos(ang) + 1, rad * np.sin(ang) - 2, np.ones(n)])
    t = cylinder_tangent(centres, (1, -2))
    lab = Nematic().compute(t)
    assert lab.S < 0.3  # in the lab frame a ring of tangents looks planar-isotropic
    local = Nematic().compute(t, flow=t)
    assert local.S == pytest.approx(1.0, abs=1e-12) and local.theta_av == pytest.approx(0)
    # rotate every rod by 25° towards the outward radius: Θ_av = 25°
    e_r = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)])
    tilted = np.cos(np.radians(25)) * t + np.sin(np.radians(25)) * e_r
    assert Nematic().compute(tilted, flow=t).theta_av == pytest.approx(25.0, abs=1e-9)


def _rods(rng, nb, k=4, spacing=0.5, box=10.0):
    centres = rng.uniform(0, box, (nb, 3))
    axes = _isotropic(rng, nb)
    t = (np.arange(k) - (k - 1) / 2) * spacing
    pos = (centres[:, None] + t[None, :, None] * axes[:, None]).reshape(-1, 3)
    return centres, axes, pos


def test_axes_from_spheres_across_periodic_faces():
    rng = np.random.default_rng(5)
    nb = 200
    centres, axes, pos = _rods(rng, nb)
    wrapped = np.mod(pos, 10.0)
    mol = np.repeat(np.arange(10, 10 + nb), 4)
    perm = rng.permutation(len(mol))  # spheres of a body in any order
    box = np.array([[0, 10.0]] * 3)
    bodies, got_c, got = axes_from_spheres(mol[perm], wrapped[perm], box, (True,) * 3)
    np.testing.assert_array_equal(bodies, np.arange(10, 10 + nb))
    np.testing.assert_allclose(np.abs(np.sum(got * axes, axis=1)), 1.0, atol=1e-9)
    shift = got_c - centres
    np.testing.assert_allclose(shift - 10 * np.round(shift / 10), 0, atol=1e-9)
    single = axes_from_spheres([1, 2, 2], [[0, 0, 0], [1, 1, 1], [1, 1, 2]])[2]
    assert np.all(np.isnan(single[0])) and np.allclose(np.abs(single[1]), [0, 0, 1])


def test_axes_from_inertia_pick_the_smallest_moment():
    rng = np.random.default_rng(6)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    ex, ey, ez = (np.tile(q[:, i], (3, 1)) for i in range(3))
    inertia = np.array([[5.0, 1.0, 5.0], [0.2, 3.0, 3.0], [2.0, 2.0, 0.5]])
    u = axes_from_inertia(ex, ey, ez, inertia)
    np.testing.assert_allclose(u, [q[:, 1], q[:, 0], q[:, 2]])


def test_nematic_errors():
    with pytest.raises(NotComputedError):
        _ = Nematic().S
    with pytest.raises(ValueError, match="no finite"):
        Nematic().compute(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="zero-length"):
        Nematic().compute(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="parallel"):
        Nematic().compute(np.ones((3, 3)), flow=(0, 0, 1))
    with pytest.raises(ValueError, match="axes must have shape"):
        Nematic().compute(np.ones((3, 2)))
