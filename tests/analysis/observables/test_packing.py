"""Packing fraction with exact sphere–slab overlaps: lattices, caps, multisphere bodies."""

import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.observables import (
    NotComputedError,
    PackingProfile,
    body_volume,
    chain_volume,
    slab_overlap,
    sphere_cylinder_volume,
    sphere_weights,
)


def _lattice(basis, cells):
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in cells], indexing="ij"), -1)
    grid = grid.reshape(-1, 1, 3) + np.asarray(basis)[None]
    return grid.reshape(-1, 3).astype(float)


def test_simple_cubic_gives_pi_over_6():
    a = 1.0
    pos = _lattice([[0, 0, 0]], (5, 6, 7)) * a  # spheres straddle every periodic face
    box = np.array([[0, 5], [0, 6], [0, 7]], float)
    for axis in "xyz":
        ax = "xyz".index(axis)
        edges = np.arange(box[ax, 0], box[ax, 1] + 1e-9, a)  # bins of one lattice period
        phi = PackingProfile(edges, axis=axis).compute(pos, a / 2, box, (True,) * 3).phi
        np.testing.assert_allclose(phi, np.pi / 6, rtol=1e-12)
    # bins narrower than a period: the slab average over the box is still exact
    edges = np.linspace(0, 7, 29)
    prof = PackingProfile(edges, axis="z").compute(pos, a / 2, box, (True,) * 3)
    np.testing.assert_allclose(np.average(prof.phi, weights=np.diff(edges)), np.pi / 6,
                               rtol=1e-12)
    assert prof.phi.max() > np.pi / 6 > prof.phi.min()


def test_fcc_gives_pi_over_3_sqrt2():
    a = 2.0
    basis = [[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]
    pos = (_lattice(basis, (4, 4, 4)) + 0.13) * a  # shifted: spheres cross the box faces
    box = np.array([[0, 8], [0, 8], [0, 8]], float)
    r = a * np.sqrt(2) / 4
    edges = np.arange(0, 8 + 1e-9, a)
    prof = PackingProfile(edges, axis="y").compute(pos, r, box, (True, True, True))
    np.testing.assert_allclose(prof.phi, np.pi / (3 * np.sqrt(2)), rtol=1e-12)
    df = prof.profile
    assert list(df.columns) == ["y [m]", "width [m]", "phi [1]"]


def test_region_selects_by_centre_and_sets_the_cross_section():
    pos = _lattice([[0.5, 0.5, 0.5]], (4, 10, 10)).astype(float)
    box = np.array([[0, 4], [0, 10], [0, 10]], float)
    edges = np.arange(0, 10.5, 1.0)
    prof = PackingProfile(edges, axis="y", region={"z": (2, 6)}).compute(
        pos, 0.5, box, (True, False, False))
    np.testing.assert_allclose(prof.phi, np.pi / 6, rtol=1e-12)
    assert prof.n_spheres == 4 * 10 * 4
    with pytest.raises(ValueError, match="profile axis"):
        PackingProfile(edges, axis="y", region={"y": (0, 1)})


@settings(max_examples=examples(50), deadline=None)
@given(st.floats(-3, 3), st.floats(0.1, 2), st.floats(-3, 3), st.floats(0.01, 3))
def test_slab_overlap_against_numerical_integration(c, r, lo, width):
    hi = lo + width
    t = np.linspace(max(lo, c - r), min(hi, c + r), 20001)
    ref = np.trapezoid(np.pi * np.clip(r * r - (t - c) ** 2, 0, None), t) if t[0] < t[-1] else 0
    assert slab_overlap(lo, hi, c, r) == pytest.approx(ref, rel=1e-6, abs=1e-9 * r**3)


def test_chain_volume_limits_and_monte_carlo():
    r = 0.5
    sphere = 4 / 3 * np.pi * r**3
    assert chain_volume([0, 0], r) == pytest.approx(sphere)
    assert chain_volume([0, 1.0], r) == pytest.approx(2 * sphere)
    assert chain_volume([0, 5.0], r) == pytest.approx(2 * sphere)
    # a 5-sphere rod with spacing 0.4 r: the exact chain formula against quasi-Monte Carlo
    t = np.arange(5) * 0.2
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    centres = t[:, None] * axis
    exact = body_volume(centres, np.full(5, r))
    assert exact == pytest.approx(chain_volume(t, r), rel=1e-12)
    bent = centres + np.array([0, 0, 1e-3])[None] * (np.arange(5) == 2)[:, None]
    mc = body_volume(bent, np.full(5, r), line_tol=0)
    assert mc == pytest.approx(exact, rel=2e-3)
    # unequal radii go through Monte Carlo: a small sphere inside a big one adds nothing
    assert body_volume([[0, 0, 0], [0.1, 0, 0]], [1.0, 0.2]) == pytest.approx(
        4 / 3 * np.pi, rel=2e-3)


def test_multisphere_rods_count_each_body_once_with_its_true_volume():
    rng = np.random.default_rng(0)
    r, k, spacing = 0.5, 4, 0.5
    nb = 300
    box = np.array([[0, 10], [0, 10], [0, 10]], float)
    centres = rng.uniform(0, 10, (nb, 3))
    axes = rng.normal(size=(nb, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    t = (np.arange(k) - (k - 1) / 2) * spacing
    pos = (centres[:, None] + t[None, :, None] * axes[:, None]).reshape(-1, 3)
    pos = np.mod(pos, 10.0)  # wrapped: bodies straddle the periodic faces
    mol = np.repeat(np.arange(1, nb + 1), k)
    vbody = chain_volume(t, r)
    w = sphere_weights(mol, pos, np.full(len(pos), r), box, (True,) * 3)
    np.testing.assert_allclose(w, vbody / (k * 4 / 3 * np.pi * r**3))
    edges = np.linspace(0, 10, 11)
    prof = PackingProfile(edges, axis="z").compute(pos, r, box, (True,) * 3, mol=mol)
    np.testing.assert_allclose(prof.solid_volume.sum(), nb * vbody, rtol=1e-12)
    given = PackingProfile(edges, axis="z").compute(pos, r, box, (True,) * 3, mol=mol,
                                                    volumes=vbody)
    np.testing.assert_allclose(given.phi, prof.phi)
    with pytest.raises(ValueError, match="no entry"):
        sphere_weights(mol, pos, np.full(len(pos), r), box, (True,) * 3, volumes={1: 1.0})


def test_errors_and_not_computed():
    prof = PackingProfile(np.linspace(0, 1, 3), axis="z")
    with pytest.raises(NotComputedError):
        _ = prof.phi
    with pytest.raises(ValueError, match="axis"):
        PackingProfile(np.linspace(0, 1, 3), axis="w")
    with pytest.raises(ValueError, match="radius"):
        prof.compute(np.zeros((2, 3)), -1.0, np.array([[0, 1]] * 3))
    with pytest.raises(ValueError, match="box"):
        prof.compute(np.zeros((2, 3)), 0.1, np.zeros((3, 3)))


def test_select_and_area_define_a_custom_cross_section():
    # simple cubic lattice cut to a disk of radius 4.6 a about the centre: the height
    # profile over that disk, with the disk's spheres and the disk area
    pos = _lattice([[0.5, 0.5, 0.5]], (10, 10, 6)).astype(float)
    box = np.array([[0, 10], [0, 10], [0, 6]], float)
    rho = np.hypot(pos[:, 0] - 5, pos[:, 1] - 5)
    inside = rho < 4.6
    edges = np.arange(0, 6.5, 1.0)
    prof = PackingProfile(edges, axis="z").compute(pos, 0.5, box, select=inside,
                                                   area=inside.sum() / 6)
    np.testing.assert_allclose(prof.phi, np.pi / 6, rtol=1e-12)
    same = PackingProfile(edges, axis="z").compute(pos, 0.5, box, select=np.ones(600, bool),
                                                   area=100.0)
    np.testing.assert_allclose(same.phi, PackingProfile(edges, axis="z").compute(
        pos, 0.5, box).phi)
    with pytest.raises(ValueError, match="area"):
        PackingProfile(edges, axis="z").compute(pos, 0.5, box, area=0.0)


def test_body_volumes_vectorised_against_one_by_one():
    rng = np.random.default_rng(3)
    pos, mol, rad, expect = [], [], [], []
    body = 0
    for k in (1, 2, 3, 4):
        for shape in ("chain", "bent", "mixed"):
            body += 1
            r = np.full(k, 0.5) if shape != "mixed" else rng.uniform(0.3, 0.6, k)
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            c = np.arange(k)[:, None] * 0.4 * axis + rng.uniform(0, 5, 3)
            if shape == "bent" and k > 2:
                c[1] += 0.2 * np.cross(axis, [0, 0, 1])
            pos.append(c)
            mol += [body] * k
            rad.append(r)
            expect.append(body_volume(c, r) / np.sum(4 / 3 * np.pi * r**3))
    pos, rad = np.concatenate(pos), np.concatenate(rad)
    w = sphere_weights(np.array(mol), pos, rad)
    got = [w[np.array(mol) == b][0] for b in range(1, body + 1)]
    # chains exactly; other shapes via the shape cache (key rounded to 1e-3 radii)
    np.testing.assert_allclose(got, expect, rtol=3e-3)


def test_radial_profile_conserves_volume_and_approximates_annuli():
    from analysis.observables import RadialPackingProfile

    rng = np.random.default_rng(4)
    n = 400
    rho = rng.uniform(2, 9, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    pos = np.column_stack([1 + rho * np.cos(ang), 2 + rho * np.sin(ang), rng.uniform(1, 4, n)])
    box = np.array([[-10, 12], [-9, 13], [0, 5]], float)
    edges = np.linspace(0, 10, 21)
    prof = RadialPackingProfile(edges, centre=(1, 2)).compute(pos, 0.5, box)
    np.testing.assert_allclose(prof.solid_volume.sum(), n * np.pi / 6, rtol=1e-12)
    assert list(prof.profile.columns) == ["r [m]", "width [m]", "phi [1]"]
    # a sphere near the axis split by cylinders: quadrature against quasi-Monte Carlo
    from scipy.stats import qmc

    pts = qmc.Sobol(3, seed=5).random(2**20) - 0.5
    pts = pts[np.sum(pts**2, axis=1) <= 0.25]
    vol = np.pi / 6
    for rho in (0.0, 0.3, 0.75, 1.5):
        r_pts = np.hypot(pts[:, 0] + rho, pts[:, 1])
        for a in (0.2, 0.5, rho, rho + 0.3, 1.2):
            got = sphere_cylinder_volume(a, rho, 0.5)
            assert got == pytest.approx(vol * np.mean(r_pts < a), abs=1e-3 * vol), (rho, a)
