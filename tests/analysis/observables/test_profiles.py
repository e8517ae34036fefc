"""Displacement profiles, surface layer and strain: analytic limits on synthetic grains."""

import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.erffit import erf_profile
from analysis.observables import (
    CylinderProfile,
    NotComputedError,
    StraightProfile,
    binned_mean,
    cumulative_strain,
    match_displacements,
    select_layer,
    surface_height,
)

D = 1.0  # grain diameter (length unit of the synthetic cells)
BOX = np.array([[0.0, 8.0], [-20.0, 20.0], [0.0, 10.0]])
PERIODIC = (True, False, False)


def _grains(rng, n=20000, box=BOX):
    pos = rng.uniform(box[:, 0], box[:, 1], size=(n, 3))
    return np.arange(1, n + 1), pos


def _wrap_x(pos, box=BOX):
    out = pos.copy()
    length = box[0, 1] - box[0, 0]
    out[:, 0] = box[0, 0] + np.mod(out[:, 0] - box[0, 0], length)
    return out


def _erf_step(rng, y0=1.5, w=3.0, dx=0.4, noise=0.05, n=20000):
    ids, pos0 = _grains(rng, n)
    disp = dx * erf_profile(pos0[:, 1], y0, w) + rng.normal(0, noise, n)
    pos1 = pos0.copy()
    pos1[:, 0] += disp
    return ids, pos0, _wrap_x(pos1), dx


def test_noisy_erf_field_gives_w_within_its_standard_error():
    pulls = []
    for seed in range(12):
        rng = np.random.default_rng(seed)
        ids, p0, p1, dx = _erf_step(rng)
        prof = StraightProfile(np.linspace(-20, 20, 41), layer="all").compute(
            ids, p0, ids, p1, dx, box=BOX, periodic=PERIODIC)
        fit = prof.fit
        assert fit.ok, fit.reason
        pulls.append((fit.w - 3.0) / fit.w_err)
        assert abs(fit.y0 - 1.5) < 4 * fit.y0_err
    pulls = np.abs(pulls)
    assert np.all(pulls < 4)
    # the errors are honest: roughly 68 % of fits lie within one standard error
    assert 0.4 <= np.mean(pulls < 1) <= 0.95


def test_profile_table_has_units_and_errors():
    rng = np.random.default_rng(1)
    ids, p0, p1, dx = _erf_step(rng, n=4000)
    prof = StraightProfile(np.linspace(-20, 20, 21), layer="all", unit="d").compute(
        ids, p0, ids, p1, dx, box=BOX, periodic=PERIODIC)
    df = prof.profile
    assert list(df.columns) == ["y [d]", "D [1]", "D_err [1]", "u [d]", "u_err [d]", "n [1]"]
    assert df["n [1]"].sum() == 4000
    np.testing.assert_allclose(df["D [1]"], df["u [d]"] / dx)
    assert np.all(df["D_err [1]"] > 0)


def test_result_before_compute_raises():
    prof = StraightProfile(np.linspace(-1, 1, 5), layer="all")
    with pytest.raises(NotComputedError, match="compute"):
        _ = prof.profile


def test_image_flags_and_minimum_image_agree():
    rng = np.random.default_rng(2)
    ids, p0 = _grains(rng, 500)
    true = rng.uniform(-1.5, 1.5, size=(500, 3)) * [1, 0, 0]
    raw = p0 + true
    img1 = np.zeros((500, 3), int)
    img1[:, 0] = np.floor((raw[:, 0] - BOX[0, 0]) / 8.0).astype(int)
    p1 = _wrap_x(raw)
    assert np.any(img1[:, 0] != 0)
    _, _, d_min = match_displacements(ids, p0, ids, p1, BOX, PERIODIC)
    _, _, d_img = match_displacements(ids, p0, ids, p1, BOX, PERIODIC,
                                      np.zeros((500, 3), int), img1)
    np.testing.assert_allclose(d_min, true, atol=1e-12)
    np.testing.assert_allclose(d_img, true, atol=1e-12)


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 40), st.integers(1, 40))
def test_matching_by_id_against_a_loop(seed, n0, n1):
    rng = np.random.default_rng(seed)
    ids0 = rng.choice(60, n0, replace=False) + 1
    ids1 = rng.choice(60, n1, replace=False) + 1
    p0 = rng.uniform(0, 8, (n0, 3))
    p1 = rng.uniform(0, 8, (n1, 3))
    box = np.array([[0, 8.0]] * 3)
    ids, start, disp = match_displacements(ids0, p0, ids1, p1, box, (True, True, False))
    ref = {}
    for i, a in enumerate(ids0):
        for j, b in enumerate(ids1):
            if a == b:
                dd = p1[j] - p0[i]
                for ax in (0, 1):
                    while dd[ax] > 4:
                        dd[ax] -= 8
                    while dd[ax] < -4:
                        dd[ax] += 8
                ref[a] = (p0[i], dd)
    assert sorted(ref) == list(ids)
    for k, a in enumerate(ids):
        np.testing.assert_allclose(start[k], ref[a][0])
        np.testing.assert_allclose(disp[k], ref[a][1], atol=1e-12)


def test_counts_may_change_between_frames():
    rng = np.random.default_rng(3)
    ids, p0 = _grains(rng, 100)
    new_ids = np.concatenate([ids[10:], [1000, 1001]])
    p1 = np.concatenate([p0[10:] + [0.1, 0, 0], rng.uniform(0, 1, (2, 3))])
    order = rng.permutation(new_ids.size)  # unsorted ids
    got, _, disp = match_displacements(ids, p0, new_ids[order], p1[order])
    np.testing.assert_array_equal(got, ids[10:])
    np.testing.assert_allclose(disp[:, 0], 0.1)


def test_rigid_translation_gives_zero_strain_and_a_flagged_fit():
    rng = np.random.default_rng(4)
    ids, p0 = _grains(rng, 5000)
    edges = np.linspace(-20, 20, 41)
    incs = []
    for _ in range(5):
        p1 = _wrap_x(p0 + [0.3, 0, 0])
        prof = StraightProfile(edges, layer="all").compute(ids, p0, ids, p1, 0.3, box=BOX,
                                                           periodic=PERIODIC)
        np.testing.assert_allclose(prof.normalised, 1.0, atol=1e-12)
        incs.append(prof.displacement)
        p0 = p1
    gamma = cumulative_strain(prof.centres, incs, y0_s=0.0, w_s=3.0)
    np.testing.assert_allclose(gamma, 0.0, atol=1e-12)
    assert not prof.fit.ok and "flat" in prof.fit.reason


def test_linear_shear_gives_its_strain():
    y = np.linspace(-10, 10, 21)
    incs = np.tile(0.05 * y, (4, 1))
    np.testing.assert_allclose(cumulative_strain(y, incs, 0.0, 3.0), 0.05 * np.arange(1, 5))
    incs[1, 3] = np.nan  # an empty bin is interpolated
    np.testing.assert_allclose(cumulative_strain(y, incs, 0.0, 3.0), 0.05 * np.arange(1, 5))


def test_net_and_path_strain_of_a_reversal():
    """Two increments one way, then three the other: the net strain goes 1, 2, 1, 0, 1 (its
    |Σ|), the path length 1 ... 5 (Σ|·|, never decreasing); both agree while the sign holds,
    also in the cylinder (local strain r ∂Δθ/∂r)."""
    y = np.linspace(-10, 10, 21)
    sign = np.array([1, 1, -1, -1, -1])
    incs = 0.05 * sign[:, None] * y[None, :]
    np.testing.assert_allclose(cumulative_strain(y, incs, 0.0, 3.0),
                               0.05 * np.array([1, 2, 1, 0, 1]), atol=1e-12)
    np.testing.assert_allclose(cumulative_strain(y, incs, 0.0, 3.0, accumulation="path"),
                               0.05 * np.arange(1, 6))
    r = np.linspace(1, 11, 21)
    rot = 0.05 * np.log(r)[None, :] * np.ones((3, 1))  # r ∂θ/∂r = 0.05 per step
    for acc in ("net", "path"):
        np.testing.assert_allclose(
            cumulative_strain(r, rot, 6.0, 3.0, "cylinder", acc), 0.05 * np.arange(1, 4),
            rtol=5e-3)  # the finite-difference gradient of log r: 0.3 %
    with pytest.raises(ValueError, match="accumulation must be one of"):
        cumulative_strain(y, incs, 0.0, 3.0, accumulation="abs")


def test_surface_layer_follows_a_sloped_surface():
    # simple cubic pile whose height rises with y: 5 layers at y<0, 8 layers at y>=0
    xs, ys, zs = np.meshgrid(np.arange(8) + 0.5, np.arange(-10, 10) + 0.5, np.arange(8) + 0.5,
                             indexing="ij")
    pos = np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])
    pos = pos[(pos[:, 1] >= 0) | (pos[:, 2] < 5)]
    rad = np.full(len(pos), 0.5)
    edges = np.arange(-10, 11, 2.0)
    h = surface_height(pos[:, 1], pos[:, 2], rad, edges)
    np.testing.assert_allclose(h, np.where(edges[:-1] < 0, 5.0, 8.0))
    mask = select_layer(pos[:, 1], pos[:, 2], rad, edges, depth=1.5 * D)
    top = np.where(pos[:, 1] < 0, 4.5, 7.5)
    np.testing.assert_array_equal(mask, pos[:, 2] == top)
    sl = select_layer(pos[:, 1], pos[:, 2], rad, edges, layer="slice", z_range=(2, 3))
    np.testing.assert_array_equal(sl, pos[:, 2] == 2.5)


def test_surface_profile_uses_only_the_top_layer():
    # the top layer moves with an erf profile, the grains below do not move
    xs, ys, zs = np.meshgrid(np.arange(8) + 0.5, np.arange(-20, 20) + 0.5, np.arange(6) + 0.5,
                             indexing="ij")
    pos = np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])
    ids = np.arange(len(pos)) + 1
    top = pos[:, 2] == 5.5
    p1 = pos.copy()
    p1[top, 0] += 0.2 * erf_profile(pos[top, 1], -2.0, 2.5)
    edges = np.arange(-20, 21, 1.0)
    prof = StraightProfile(edges, depth=1.5).compute(ids, pos, ids, _wrap_x(p1), 0.2,
                                                     radius=0.5, box=BOX, periodic=PERIODIC)
    assert prof.n_grains == top.sum()
    np.testing.assert_allclose(prof.normalised, erf_profile(prof.centres, -2.0, 2.5),
                               atol=1e-12)
    assert prof.fit.ok and abs(prof.fit.w - 2.5) < 1e-6
    bulk = StraightProfile(edges, layer="slice", z_range=(0, 3)).compute(
        ids, pos, ids, _wrap_x(p1), 0.2, box=BOX, periodic=PERIODIC)
    np.testing.assert_allclose(bulk.normalised, 0.0)


def _rotate(pos, angle, centre=(0.0, 0.0)):
    c = np.asarray(centre)
    xy = pos[:, :2] - c
    ca, sa = np.cos(angle), np.sin(angle)
    out = pos.copy()
    out[:, 0] = c[0] + ca * xy[:, 0] - sa * xy[:, 1]
    out[:, 1] = c[1] + sa * xy[:, 0] + ca * xy[:, 1]
    return out


def test_cylinder_rigid_rotation_of_the_disk_side():
    rng = np.random.default_rng(5)
    n = 20000
    r = np.sqrt(rng.uniform(0, 20**2, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    centre = (3.0, -2.0)
    pos = np.column_stack([centre[0] + r * np.cos(phi), centre[1] + r * np.sin(phi),
                           rng.uniform(0, 5, n)])
    ids = np.arange(n) + 1
    dtheta = 0.05
    inner = r < 12.0
    p1 = pos.copy()
    p1[inner] = _rotate(pos[inner], dtheta, centre)
    edges = np.arange(0, 21, 1.0)
    prof = CylinderProfile(edges, centre=centre, layer="all").compute(ids, pos, ids, p1, dtheta)
    expect = np.where(edges[1:] <= 12, 1.0, np.where(edges[:-1] >= 12, 0.0, np.nan))
    sharp = np.isfinite(expect)
    np.testing.assert_allclose(prof.normalised[sharp], expect[sharp], atol=1e-9)
    assert list(prof.profile.columns)[:2] == ["r [m]", "D [1]"]
    # the whole cell rotating rigidly: D = 1 everywhere and no strain, also across ±π
    whole = CylinderProfile(edges, centre=centre, layer="all").compute(
        ids, pos, ids, _rotate(pos, -0.3, centre), -0.3)
    np.testing.assert_allclose(whole.normalised, 1.0, atol=1e-9)
    crossing = np.abs(phi) > np.pi - 0.3
    assert crossing.sum() > 100
    gamma = cumulative_strain(whole.centres, [whole.displacement] * 3, 12.0, 2.0, "cylinder")
    np.testing.assert_allclose(gamma, 0.0, atol=1e-9)


def test_cylinder_erf_profile_is_fitted_as_a_falling_zone():
    rng = np.random.default_rng(6)
    n = 30000
    r = np.sqrt(rng.uniform(0, 20**2, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    pos = np.column_stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(0, 5, n)])
    frac = 1 - erf_profile(r, 11.0, 2.0)
    p1 = pos.copy()
    for k in range(n):
        p1[k] = _rotate(pos[k:k + 1], 0.1 * frac[k])[0]
    prof = CylinderProfile(np.arange(0, 21, 0.5), layer="all").compute(
        np.arange(n), pos, np.arange(n), p1, 0.1)
    fit = prof.fit
    # averaging a curved profile over 0.5-wide bins biases w slightly
    assert fit.ok and abs(fit.w - 2.0) < 0.02 and abs(fit.y0 - 11.0) < 0.02


def test_binned_mean_against_pandas():
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 10, 300)
    v = rng.normal(size=300)
    edges = np.linspace(0, 10, 8)
    mean, sem, n = binned_mean(x, v, edges)
    g = pd.DataFrame({"b": np.digitize(x, edges) - 1, "v": v}).groupby("b")["v"]
    np.testing.assert_allclose(mean, g.mean().to_numpy())
    np.testing.assert_allclose(sem, g.sem().to_numpy())
    np.testing.assert_array_equal(n, g.count().to_numpy())


@pytest.mark.parametrize("kwargs, match", [
    (dict(layer="surface"), "depth"),
    (dict(layer="slice"), "z_range"),
    (dict(layer="top"), "layer"),
])
def test_bad_layer_options_are_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StraightProfile(np.linspace(0, 1, 3), **kwargs)


def test_bad_inputs_are_value_errors():
    prof = StraightProfile(np.linspace(-1, 1, 3), layer="all")
    ids = np.arange(3)
    with pytest.raises(ValueError, match="pos0"):
        prof.compute(ids, np.zeros((3, 2)), ids, np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match="drive"):
        prof.compute(ids, np.zeros((3, 3)), ids, np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match="box"):
        prof.compute(ids, np.zeros((3, 3)), ids, np.zeros((3, 3)), 1.0, periodic=PERIODIC)
    with pytest.raises(ValueError, match="edges"):
        StraightProfile([1.0, 0.0], layer="all")


def test_fit_zone_flags_a_zone_outside_the_profile():
    from analysis.observables import fit_zone

    y = np.linspace(-10, 10, 21)
    inside = fit_zone(y, erf_profile(y, 2.0, 1.5))
    assert inside.ok and inside.w == pytest.approx(1.5, rel=1e-6)
    falling = fit_zone(y, 1 - erf_profile(y, 2.0, 1.5))
    assert falling.ok and falling.y0 == pytest.approx(2.0, rel=1e-6)
    outside = fit_zone(y, erf_profile(y, 14.0, 2.0) + 0.3 * (y > 9))
    assert not outside.ok and "outside" in outside.reason
