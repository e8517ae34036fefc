"""Grain geometry: rods, clumps, size classes, union volumes, the rough bottom."""

from __future__ import annotations

import math

import naive
import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from dem_cases.grains import (
    clump_templates,
    largest_hole,
    rod_ripple,
    rod_template,
    rough_base,
    sphere_classes,
    union_volume,
)


def lens_union(r: float, s: float) -> float:
    """Analytic volume of two equal spheres (radius r) with centres s apart."""
    if s >= 2 * r:
        return 2 * 4 / 3 * math.pi * r**3
    cap = math.pi * (4 * r + s) * (2 * r - s) ** 2 / 12  # lens volume
    return 2 * 4 / 3 * math.pi * r**3 - cap


@pytest.mark.parametrize("s", [0.0, 0.3, 1.0, 1.9, 2.5])
def test_union_volume_two_spheres(s):
    v = union_volume(np.array([[0, 0, 0], [s, 0, 0]], float), np.array([1.0, 1.0]))
    assert math.isclose(v, lens_union(1.0, s), rel_tol=0.01)


@given(aspect=st.floats(1.5, 8.0), spacing=st.floats(0.1, 0.9))
@settings(max_examples=examples(40), deadline=None)
def test_rod_geometry(aspect, spacing):
    d = 0.002
    t = rod_template(d, aspect, spacing)
    xs = t.centers[:, 0]
    # end to end length L, spacing within the requested maximum, centred
    assert math.isclose(xs.max() - xs.min() + d, aspect * d, rel_tol=1e-9)
    assert np.all(np.diff(xs) <= spacing * d * (1 + 1e-9))
    assert abs(xs.mean()) < 1e-12
    # union volume between the sphere chain bound and the spherocylinder of the same L
    sphero = math.pi / 4 * d**2 * (aspect - 1) * d + math.pi / 6 * d**3
    assert t.volume <= sphero * (1 + 1e-6)
    ripple = rod_ripple(np.diff(xs)[0] / d)
    # the chain loses at most the ripple's share of the cross-section
    assert t.volume >= sphero * (1 - 2 * ripple) - 1e-15


def test_rod_volume_matches_monte_carlo():
    t = rod_template(0.002, 3.5, 0.35)
    assert math.isclose(t.volume, union_volume(t.centers, t.radii, n_points=400_000),
                        rel_tol=0.01)


def test_rod_ripple_default_is_small():
    assert rod_ripple(0.35) < 0.032
    assert rod_ripple(0.0) == 0.0


def test_clumps_have_the_equivalent_diameter_and_are_seeded():
    ts = clump_templates(0.0018, 5, 3, 0.6, seed=11)
    assert len(ts) == 3
    for t in ts:
        assert t.n_spheres == 5
        assert math.isclose(t.equivalent_diameter, 0.0018, rel_tol=1e-9)
        # the stated volume is the union volume of the spheres (to Monte Carlo precision)
        assert math.isclose(union_volume(t.centers, t.radii, seed=99), t.volume, rel_tol=0.02)
        # centred on the centre of volume, irregular (not a sphere)
        assert t.bounding_radius > 0.55 * 0.0018
    again = clump_templates(0.0018, 5, 3, 0.6, seed=11)
    assert all(np.array_equal(a.centers, b.centers) for a, b in zip(ts, again, strict=True))
    other = clump_templates(0.0018, 5, 3, 0.6, seed=12)
    assert not np.allclose(other[0].centers, ts[0].centers)


@pytest.mark.parametrize("poly", [0.0, 0.05, 0.15])
def test_sphere_classes(poly):
    cls = sphere_classes(0.002, poly, 5)
    assert math.isclose(sum(c.number_fraction for c in cls), 1.0)
    assert math.isclose(sum(c.mass_fraction for c in cls), 1.0)
    mean = sum(c.number_fraction * c.diameter for c in cls)
    assert math.isclose(mean, 0.002, rel_tol=1e-6)
    if poly:
        std = math.sqrt(sum(c.number_fraction * (c.diameter - mean) ** 2 for c in cls))
        # a normal truncated at 2 sigma, binned: std a little below sigma
        assert 0.75 * poly * 0.002 < std < poly * 0.002
        assert min(c.diameter for c in cls) >= 0.002 * (1 - 2 * poly)


def test_rough_base_straight_is_periodic_and_has_no_holes():
    d, length, width = 0.002, 0.012, 0.028
    pts = rough_base("straight", d, 0.8, 0.25, seed=3, length=length, width=width)
    assert np.all((pts[:, 0] >= 0) & (pts[:, 0] < length))
    assert np.all(np.abs(pts[:, 1]) <= width / 2)
    assert np.all((pts[:, 2] >= d / 2) & (pts[:, 2] <= 0.65 * d))
    # periodic images included: a grain of diameter d touching the floor at a point farther than
    # ~d from every base centre would be needed to reach the floor; holes stay well below that
    xy = np.concatenate([pts[:, :2] + [s * length, 0] for s in (-1, 0, 1)])
    gx, gy = np.meshgrid(np.linspace(0, length, 60), np.linspace(-width / 2 + d / 2,
                                                                   width / 2 - d / 2, 120))
    hole = naive.largest_hole(xy, np.column_stack([gx.ravel(), gy.ravel()]))
    assert hole < 0.7 * d


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rough_base_for_rods_keeps_rods_off_the_floor(seed):
    # spacing 1.0 (the rods' default): a rod sphere (diameter d) touching the floor would need
    # a hole of radius >= d around it (bottom spheres sit at z >= d/2)
    d, length, width = 0.002, 0.016, 0.036
    pts = rough_base("straight", d, 1.0, 0.25, seed=seed, length=length, width=width)
    xy = np.concatenate([pts[:, :2] + [s * length, 0] for s in (-1, 0, 1)])
    gx, gy = np.meshgrid(np.linspace(0, length, 60), np.linspace(-width / 2 + d / 2,
                                                                   width / 2 - d / 2, 150))
    assert naive.largest_hole(xy, np.column_stack([gx.ravel(), gy.ravel()])) < 0.85 * d


@pytest.mark.parametrize("ro", [0.016, 0.064])  # 8 d and 32 d: large disks had bare rims
def test_rough_base_cylinder_fills_the_disk(ro):
    d = 0.002
    pts = rough_base("cylinder", d, 0.8, 0.25, seed=3, outer_radius=ro)
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert r.max() <= ro
    if ro < 0.03:
        g = np.linspace(-ro + d, ro - d, 70)
        gx, gy = np.meshgrid(g, g)
        grid = np.column_stack([gx.ravel(), gy.ravel()])
    else:  # about one random sample per d² (the brute force of a fine grid takes ~40 s)
        grid = np.random.default_rng(0).uniform(-ro, ro, (4000, 2))
    grid = grid[np.hypot(grid[:, 0], grid[:, 1]) < ro - d / 2]  # up to the wall contact
    assert naive.largest_hole(pts[:, :2], grid) < 0.7 * d


@pytest.mark.parametrize(("kind", "kw"), [
    ("straight", {"length": 0.016, "width": 0.036}),
    ("cylinder", {"outer_radius": 0.02}),
])
def test_largest_hole_matches_brute_force(kind, kw):
    d = 0.002
    pts = rough_base(kind, d, 1.0, 0.25, seed=5, **kw)
    fast = largest_hole(pts, kind, margin=d / 2, **kw)
    if kind == "straight":
        xy = np.concatenate([pts[:, :2] + [s * kw["length"], 0] for s in (-1, 0, 1)])
        gx, gy = np.meshgrid(np.linspace(0, kw["length"], 80),
                             np.linspace(-kw["width"] / 2 + d / 2, kw["width"] / 2 - d / 2, 180))
        grid = np.column_stack([gx.ravel(), gy.ravel()])
    else:
        xy = pts[:, :2]
        g = np.linspace(-kw["outer_radius"], kw["outer_radius"], 160)
        gx, gy = np.meshgrid(g, g)
        grid = np.column_stack([gx.ravel(), gy.ravel()])
        grid = grid[np.hypot(grid[:, 0], grid[:, 1]) <= kw["outer_radius"] - d / 2]
    slow = naive.largest_hole(xy, grid)
    assert fast == pytest.approx(slow, rel=0.05)
    assert fast < 0.85 * d  # a rod sphere (radius d/2) needs h >= 2 sqrt(r_b R) = d


def test_rough_base_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind"):
        rough_base("annulus", 0.002, 0.8, 0.2, seed=1)


def test_sphere_classes_match_scipy_truncnorm():
    """The size classes' number fractions are those of scipy's truncated normal (the module
    computes them with math.erf to keep scipy.stats out of the CLI start-up)."""
    from scipy.stats import truncnorm

    for pd, n in ((0.05, 5), (0.2, 7), (0.01, 2)):
        d = 1e-3
        got = sphere_classes(d, pd, n)
        edges = np.linspace(d * (1 - 2 * pd), d * (1 + 2 * pd), n + 1)
        ref = np.diff(truncnorm(-2.0, 2.0, loc=d, scale=pd * d).cdf(edges))
        np.testing.assert_allclose([k.number_fraction for k in got], ref / ref.sum(), rtol=1e-12)
        centres = 0.5 * (edges[1:] + edges[:-1])
        np.testing.assert_allclose([k.diameter for k in got], centres, rtol=1e-15)
        m = ref * centres**3
        np.testing.assert_allclose([k.mass_fraction for k in got], m / m.sum(), rtol=1e-12)
    assert [(k.diameter, k.number_fraction) for k in sphere_classes(2e-3, 0.0)] == [(2e-3, 1.0)]
