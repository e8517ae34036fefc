"""Analysis layer of the band model on constructed histograms (no kernel needed)."""

from types import SimpleNamespace

import naive
import numpy as np
import pytest
from hyp import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.band import (
    BandRun,
    NotStationaryWarning,
    profile_covariance,
    quarter_circle,
    select_events,
    surface_profile,
)
from analysis.strain import zone_strain


@pytest.mark.parametrize("geometry", ["straight", "cylinder"])
def test_single_path_profile_is_a_step_with_half_site(geometry):
    h = np.zeros(7, dtype=np.int64)
    h[3] = 1
    d, _ = surface_profile(h, 1, geometry)
    step = [0, 0, 0, 0.5, 1, 1, 1]
    assert d.tolist() == (step if geometry == "straight" else step[::-1])


def test_two_paths_profile():
    h = np.array([0, 1, 0, 1, 0])
    d, d_err = surface_profile(h, 2)
    np.testing.assert_allclose(d, [0, 0.25, 0.5, 0.75, 1.0])
    # site 2 moved in exactly one of two realizations: X in {0, 1}, std 1/2, error 1/(2 sqrt 2)
    assert d_err[2] == pytest.approx(0.5 / np.sqrt(2))
    # all realizations agree on site 0: error floored at half a realization
    p = 0.25
    assert d_err[0] == pytest.approx(np.sqrt(p * (1 - p) / 2))


@settings(max_examples=examples(200), deadline=None)
@given(
    cols=st.lists(st.integers(0, 8), min_size=1, max_size=30),
    geometry=st.sampled_from(["straight", "cylinder"]),
)
def test_profile_matches_brute_force(cols, geometry):
    W = 9
    h = np.bincount(cols, minlength=W)
    d, d_err = surface_profile(h, len(cols), geometry)
    np.testing.assert_allclose(d, naive.moved_fraction(cols, W, geometry), atol=1e-12)
    # the standard error is the spread of the per-realization values (or the floor)
    vals = np.array([[naive.moved_fraction([c], W, geometry)[y] for y in range(W)] for c in cols])
    n = len(cols)
    p = 0.5 / n
    expect = np.sqrt(np.maximum(vals.var(axis=0), p * (1 - p)) / n)
    np.testing.assert_allclose(d_err, expect, atol=1e-12)


def test_profile_rejects_bad_input():
    with pytest.raises(ValueError, match="counts must be >= 0"):
        surface_profile([1, -1, 0], 1)
    with pytest.raises(ValueError, match="geometry"):
        surface_profile([1, 0, 0], 1, "annulus")
    with pytest.raises(ValueError, match="more counts than n_real"):
        surface_profile([1, 2, 0], 2)


def test_select_events():
    assert select_events(5).tolist() == [1, 2, 3, 4, 5]
    assert select_events(10, every=4).tolist() == [4, 8, 10]
    ev = select_events(1000, n_log=20)
    assert ev[0] == 1 and ev[-1] == 1000 and np.all(np.diff(ev) > 0)
    with pytest.raises(ValueError, match="1..5"):
        select_events(5, events=[0, 3])
    with pytest.raises(ValueError, match="at most one"):
        select_events(5, every=2, n_log=3)


def test_quarter_circle_limits():
    assert quarter_circle(0.0) == 0.0 and quarter_circle(1.0) == 1.0
    assert quarter_circle(0.5) == pytest.approx(np.sqrt(0.75))


def _synthetic(
    T=400, R=400, W=81, geometry="straight", tau=60.0, seed=1, bulk_every=0, H=20, amp=1.5
):
    """Paths whose top column is a rounded Gaussian of known, decaying width."""
    rng = np.random.default_rng(seed)
    w_true = 4.0 * (1 + amp * np.exp(-np.arange(1, T + 1) / tau))
    centre = W // 2
    cols = np.clip(np.rint(centre + rng.normal(0, 1, (T, R)) * w_true[:, None]), 0, W - 1)
    hist = np.stack([np.bincount(c.astype(int), minlength=W) for c in cols])
    res = SimpleNamespace(surface_hist=hist, bulk_hist=None, bulk_events=None,
                          mu_final=None, gamma_loc_final=None, snapshots={})
    if bulk_every:
        ev = np.arange(bulk_every, T + 1, bulk_every)
        zr = quarter_circle((np.arange(H) + 0.5) / H)
        bulk = np.zeros((ev.size, H, W), dtype=np.int64)
        for i, e in enumerate(ev):
            for z in range(H):
                c = np.rint(centre + rng.normal(0, 1, R) * w_true[e - 1] * zr[z])
                bulk[i, z] = np.bincount(np.clip(c, 0, W - 1).astype(int), minlength=W)
        res.bulk_hist, res.bulk_events = bulk, ev
    params = dict(H=H, W=W, R=R, T=T, delta=1.0, geometry=geometry)
    return res, params, w_true, cols


@pytest.mark.parametrize("geometry", ["straight", "cylinder"])
def test_wgamma_recovers_known_widths(geometry):
    res, params, w_true, cols = _synthetic(geometry=geometry)
    run = BandRun(res, params)
    st_ = run.stationary
    assert st_.ok, st_.reason
    assert st_.w == pytest.approx(4.0, rel=0.03)
    assert st_.y0 == pytest.approx(40.0, abs=0.1)
    df = run.wgamma(every=5)
    assert list(df.columns[:4]) == ["event", "slider_displacement_lattice", "gamma", "w_lattice"]
    assert df["fit_ok"].all()
    pull = (df["w_lattice"] - w_true[df["event"] - 1]) / df["w_err_lattice"]
    # rounding to columns widens the profile slightly (sqrt(w^2 + 1/12)); allow for it
    assert abs(np.median(pull)) < 1.0
    assert np.mean(np.abs(pull) < 3) > 0.9
    early = df[df["event"] <= 10]["w_over_w_stationary"].mean()
    assert early == pytest.approx(2.2, rel=0.1)
    assert df.attrs["w_stationary_lattice"] == st_.w


def test_gamma_is_zone_strain_of_counted_local_strain():
    res, params, _, cols = _synthetic(T=50, R=30, W=41, tau=10)
    run = BandRun(res, params)
    st_ = run.stationary
    # brute force: per realization, each event adds delta/a to the column its path ends in
    local = np.zeros((50, 41))
    acc = np.zeros(41)
    for n in range(50):
        for c in cols[n]:
            acc[int(c)] += 1.0
        local[n] = acc / 30
    expect = [zone_strain(np.arange(41.0), local[n], st_.y0, st_.w) for n in range(50)]
    np.testing.assert_allclose(run.gamma(), expect, rtol=1e-12)
    assert np.all(np.diff(run.gamma()) > 0)
    assert run.event_at_gamma(run.gamma()[19]) == 20


def test_short_drifting_run_is_flagged():
    res, params, _, _ = _synthetic(T=200, tau=200.0, amp=5.0, W=161)
    run = BandRun(res, params)
    with pytest.warns(NotStationaryWarning, match="drifts"):
        st_ = run.stationary
    assert not st_.ok and "run longer" in st_.reason


def test_profiles_table_has_fit_curves():
    res, params, _, _ = _synthetic(T=100)
    run = BandRun(res, params)
    df = run.profiles([1, 100])
    assert set(df["event"]) == {1, 100}
    one = df[df["event"] == 100]
    assert np.nanmax(np.abs(one["D"] - one["D_fit"])) < 0.1
    assert (one["D"].diff().dropna() >= 0).all()


def test_bulk_widths_follow_quarter_circle():
    res, params, _, _ = _synthetic(T=300, R=300, bulk_every=10, tau=20.0)
    run = BandRun(res, params)
    bw = run.bulk_widths()
    assert (bw["event"] == -1).all() and len(bw) == 20
    upper = bw[bw["z_over_H"] > 0.3]
    np.testing.assert_allclose(upper["w_over_w_top"], upper["quarter_circle"], atol=0.06)
    each = run.bulk_widths("each")
    assert len(each) == 30 * 20


@pytest.mark.filterwarnings("ignore::analysis.band.NotStationaryWarning")
def test_zone_mu_stats_on_constructed_field():
    res, params, _, _ = _synthetic(T=100, R=20, W=41, H=10, tau=10.0)
    rng = np.random.default_rng(0)
    run = BandRun(res, params)
    mask = run.zone_mask()
    mu = np.where(mask, 0.8, 1.5) + 0 * rng.normal(size=(20, 10, 41))
    mu = mu + np.where(mask, rng.normal(0, 0.05, (20, 10, 41)), 0.0)
    res.mu_final = mu.astype(np.float32)
    res.gamma_loc_final = np.where(mask, 1.0, 0.0) * np.ones((20, 1, 1))
    stats = run.zone_mu_stats()
    assert stats.loc["zone", "mu_mean"] == pytest.approx(0.8, abs=0.01)
    assert stats.loc["zone", "mu_std"] == pytest.approx(0.05, rel=0.1)
    assert stats.loc["outside", "mu_mean"] == pytest.approx(1.5, abs=1e-6)
    assert stats.loc["zone_visited", "fraction_of_zone"] == 1.0


def test_missing_outputs_are_named():
    res, params, _, _ = _synthetic(T=40, R=10)
    run = BandRun(res, params)
    with pytest.raises(ValueError, match="bulk_every"):
        run.bulk_widths()
    with pytest.raises(ValueError, match="zone_stats=True"):
        run.zone_mu_stats()
    res.surface_hist = res.surface_hist[:, :]
    bad = SimpleNamespace(surface_hist=res.surface_hist * 2)
    with pytest.raises(ValueError, match="sum to R"):
        BandRun(bad, params)


def test_profile_covariance_matches_sampling():
    rng = np.random.default_rng(3)
    n = 50
    probs = np.array([0.05, 0.1, 0.2, 0.3, 0.2, 0.1, 0.05, 0.0, 0.0])
    samples = []
    for _ in range(4000):
        h = rng.multinomial(n, probs)
        samples.append(surface_profile(h, n)[0])
    emp = np.cov(np.array(samples).T)
    d, _ = surface_profile(probs * n, n)
    np.testing.assert_allclose(profile_covariance(d, probs, n), emp, atol=6e-4)


def _binned(gamma, r):
    import pandas as pd

    return pd.DataFrame({"gamma": gamma, "event": gamma * 10, "w_over_w_stationary": r,
                         "fit_ok": True})


def test_curve_features_of_an_exponential_decay():
    from analysis.band.reproduce import curve_features

    g = np.geomspace(0.01, 1000, 60)
    f1 = curve_features(_binned(g, 1 + 0.5 * np.exp(-g / 2.0)))
    f2 = curve_features(_binned(g, 1 + 0.5 * np.exp(-g / 8.0)))
    assert f1["r0"] == pytest.approx(1.5, abs=0.01)
    assert f2["gamma_c"] / f1["gamma_c"] == pytest.approx(4.0, rel=0.05)
    assert np.isnan(f1["gamma_min"])  # monotonic: no interior minimum
    r = 1 + 0.5 * np.exp(-g / 2.0) - 0.2 * np.exp(-np.log(g / 20) ** 2)
    dip = curve_features(_binned(g, r))
    assert dip["gamma_min"] == pytest.approx(20, rel=0.3) and dip["depth"] > 0.15


def test_collapse_beta_recovers_a_known_shift():
    from analysis.band.reproduce import collapse_beta, power_law_fit

    g = np.geomspace(0.01, 1e4, 80)
    curves = [(H, _binned(g, 1 + 0.6 * np.exp(-g / (0.5 * H**0.7)))) for H in (10, 20, 40)]
    beta, cost = collapse_beta(curves)
    assert beta == pytest.approx(0.7, abs=0.03)
    p, p_err, c = power_law_fit([10, 20, 40], [2 * 10**0.6, 2 * 20**0.6, 2 * 40**0.6])
    assert p == pytest.approx(0.6) and c == pytest.approx(2.0)
