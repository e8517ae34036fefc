"""The w(γ) pipeline on small real runs of the kernel."""

import warnings

import numpy as np
import pytest

import bandmodel
from analysis.band import BandRun, NotStationaryWarning, simulate, surface_profile
from analysis.strain import local_strain, zone_strain


@pytest.fixture(scope="module")
def small_run():
    p = bandmodel.BandParams(H=8, R=128, T=400, bulk_every=4, zone_stats=True,
                             snapshot_events=(0, 10, 400))
    return simulate(p, seed=11, progress=False)


def test_profiles_are_the_kernels_displacement_with_half_path_site(small_run):
    res = small_run.result
    disp = res.surface_displacement()  # accumulated mean displacement, sites beyond the path
    step = np.diff(np.vstack([np.zeros(disp.shape[1]), disp]), axis=0) / res.params.delta
    for n in (1, 50, 400):
        d, _ = small_run.profile(n)
        h = res.surface_hist[n - 1] / res.params.R
        np.testing.assert_allclose(d, step[n - 1] + 0.5 * h, atol=1e-12)


def test_count_strain_is_the_gradient_of_the_displacement(small_run):
    """Count-based local strain vs du/dy of the kernel's own displacement field."""
    st = small_run.stationary
    y = small_run.y
    R, delta = small_run.R, small_run.delta
    hist = small_run.result.surface_hist
    disp = small_run.result.surface_displacement()  # sites strictly beyond the path
    for n in (100, 400):
        # with the path's own site counted 1/2, the central difference of u is exactly the
        # count strain smoothed by [1/4, 1/2, 1/4]
        u = disp[n - 1] + 0.5 * delta * hist[:n].sum(axis=0) / R
        grad = local_strain(y, u)
        count = small_run.local_strain[n - 1]
        smooth = 0.25 * count[:-2] + 0.5 * count[1:-1] + 0.25 * count[2:]
        np.testing.assert_allclose(grad[1:-1], smooth, atol=1e-9)
        g_grad = zone_strain(y, grad, st.y0, st.w)
        # the [1/4, 1/2, 1/4] smoothing moves strain across the zone's edges: ≈ 11 % at
        # H̃ = 8 with the default refresh path+neighbours (measured: 26.8 vs 24.2 at n = 400)
        assert small_run.gamma([n])[0] == pytest.approx(g_grad, rel=0.15)


def test_wgamma_pipeline(small_run):
    st = small_run.stationary
    assert st.ok, st.reason
    assert abs(st.y0 - small_run.W // 2) < 2
    wg = small_run.wgamma(n_log=30)
    assert wg["fit_ok"].all()
    assert np.all(np.diff(wg["gamma"]) > 0)
    # the paper's transient: the prepared sample shears in a wider zone than the stationary one
    early = small_run.wgamma_binned(20).iloc[0]
    assert early["w_over_w_stationary"] > 1 + 3 * early["w_over_w_stationary_err"]
    # the erf describes the stationary single-event profiles: fit residuals stay small
    prof = small_run.profiles([400])
    assert np.nanmax(np.abs(prof["D"] - prof["D_fit"])) < 0.15


def test_bulk_mu_and_snapshots(small_run):
    bw = small_run.bulk_widths()
    assert len(bw) == 8 and bw["fit_ok"].iloc[2:].all()
    # the zone narrows towards the split at the bottom
    assert bw["w_lattice"].iloc[1] < bw["w_lattice"].iloc[-1]
    zs = small_run.zone_mu_stats()
    assert 0 < zs.loc["zone", "mu_mean"] < zs.loc["outside", "mu_mean"]
    assert set(small_run.snapshots()) == {0, 10, 400}


def test_combined_runs_equal_one_larger_ensemble(small_run):
    p = small_run.result.params
    q = bandmodel.BandParams.from_dict({**p.to_dict(), "R": 8, "T": 50, "snapshot_events": ()})
    a, b = simulate(q, 1, False), simulate(q, 2, False)
    c = BandRun.combine([a, b])
    assert c.R == 16
    np.testing.assert_array_equal(c.result.surface_hist,
                                  a.result.surface_hist + b.result.surface_hist)
    d, _ = c.profile(5)
    np.testing.assert_allclose(d, surface_profile(c.result.surface_hist[4], 16)[0])
    assert c.result.mu_final.shape[0] == 16


def test_short_run_is_flagged_not_stationary():
    p = bandmodel.BandParams(H=12, R=16, T=12)
    r = simulate(p, seed=0, progress=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NotStationaryWarning)
        st = r.stationary
    assert not st.ok and "only 3 events" in st.reason
    assert any(issubclass(w.category, NotStationaryWarning) for w in caught)


def test_cylinder_profiles_move_on_the_disk_side():
    p = bandmodel.BandParams(H=8, R=64, T=200, geometry="cylinder", R_tilde=40.0)
    r = simulate(p, seed=5, progress=False)
    d, _ = r.profile(200)
    assert d[0] == 1.0 and d[-1] == 0.0  # small y (small radius) moves, large y stays
    assert np.all(np.diff(d) <= 0)
    wg = r.wgamma(events=[1, 100, 200])
    assert wg["fit_ok"].all() and (wg["w_lattice"] > 0).all()
    st = r.stationary
    assert abs(st.y0 - r.W // 2) < r.W / 4
