"""The ensemble driver: validation, replay against tests/naive.py, reproducibility, stability."""

from __future__ import annotations

import dataclasses

import naive
import numba
import numpy as np
import pytest

from bandmodel import BandParams, run

SMALL = dict(H=6, W=9, R=3, T=25)


# --------------------------------------------------------------------------- parameters
@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(sigma_p=-0.1), "sigma_p"),
        (dict(sigma_r=-1.0), "sigma_r"),
        (dict(H=1), "H"),
        (dict(W=2), "W"),
        (dict(delta=0.0), "delta"),
        (dict(delta=-1.0), "delta"),
        (dict(R=0), "R"),
        (dict(T=0), "T"),
        (dict(geometry="annulus"), "geometry"),
        (dict(refresh="all"), "refresh"),
        (dict(solver="fast"), "solver"),
        (dict(gamma0=-1.0), "gamma0"),
        (dict(snapshot_events=(5,), T=4), "snapshot_events"),
        (dict(snapshot_events=(-1,)), "snapshot_events"),
        (dict(geometry="cylinder", W=20, R_tilde=10.0), "R_tilde"),
        (dict(bulk_every=-2), "bulk_every"),
        (dict(m_p=float("nan")), "m_p"),
        (dict(H=3.5), "H"),
    ],
)
def test_invalid_parameters_name_the_field(kw, name):
    with pytest.raises(ValueError, match=rf"BandParams\.{name} .*allowed"):
        BandParams(**kw)


def test_defaults_and_dict_round_trip():
    p = BandParams(H=12)
    assert p.W == 48 and p.split == 24 and p.R_tilde is None
    c = BandParams(H=12, geometry="cylinder", snapshot_events=[3, 0, 3])
    assert c.R_tilde == 48.0 and c.snapshot_events == (0, 3)
    for q in (p, c):
        assert BandParams.from_dict(q.to_dict()) == q
    with pytest.raises(ValueError, match="unknown key.*'Hx'.*allowed keys: H, W"):
        BandParams.from_dict({"Hx": 3})


def test_run_rejects_bad_seed():
    with pytest.raises(ValueError, match="seed"):
        run(BandParams(**SMALL), seed=-1)


# --------------------------------------------------------------------------- replay vs naive
@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(geometry="cylinder"),
        dict(refresh="path+neighbours", gamma0=3.0),
        dict(gamma0=0.5, m_r=-0.5, sigma_r=0.3, delta=0.7),
    ],
)
def test_run_replays_the_naive_event_loop(kw):
    """Every event's minimal cost, end column and the final fields equal a pure-Python replay
    (same random streams, naive Dijkstra, same refresh rules)."""
    p = BandParams(**{**SMALL, **kw}, zone_stats=True)
    res = run(p, seed=11)
    costs, tops, mus, gams, _ = naive.run_events(p, 11)
    np.testing.assert_allclose(res.path_cost, costs, rtol=1e-9)
    hist = np.zeros((p.T, p.W), dtype=np.int64)
    for r in range(p.R):
        hist[np.arange(p.T), tops[r]] += 1
    np.testing.assert_array_equal(res.surface_hist, hist)
    np.testing.assert_allclose(res.mu_final, mus.astype(np.float32), rtol=1e-6)
    np.testing.assert_allclose(res.gamma_loc_final, gams.astype(np.float32), rtol=1e-6)


def test_outputs_are_consistent():
    p = BandParams(**SMALL, bulk_every=5, snapshot_events=(0, 7, 25), zone_stats=True)
    res = run(p, seed=2)
    assert res.surface_hist.shape == (p.T, p.W) and res.surface_hist.dtype == np.int64
    assert np.all(res.surface_hist.sum(axis=1) == p.R)
    np.testing.assert_array_equal(res.bulk_events, [5, 10, 15, 20, 25])
    assert res.bulk_hist.shape == (5, p.H, p.W)
    assert np.all(res.bulk_hist.sum(axis=2) == p.R)
    # the path touches the top row once, so the top row of the bulk histogram is the surface one
    np.testing.assert_array_equal(res.bulk_hist[:, -1], res.surface_hist[res.bulk_events - 1])
    # the bottom row always contains the split; the straight cell's boundary is >= the split
    assert res.bulk_hist[:, 0, : p.split].sum() == 0
    assert sorted(res.snapshots) == [0, 7, 25]
    np.testing.assert_allclose(res.snapshots[25], res.mu_final[0], rtol=1e-6)
    assert not np.array_equal(res.snapshots[0], res.snapshots[7])
    # local strain: multiples of delta, total = delta * total number of path sites >= H per event
    assert np.all(res.gamma_loc_final >= 0)
    assert res.gamma_loc_final.sum() >= p.delta * p.H * p.T * p.R
    # mean displacement: increments of one event sum to delta * (number of moving columns)
    d = res.surface_displacement()
    assert d.shape == (p.T, p.W)
    assert np.all(np.diff(d, axis=0) >= 0) and np.all(d[:, 0] == 0)


def test_snapshot_zero_is_the_prepared_field():
    p = BandParams(**SMALL, snapshot_events=(0,))
    res = run(p, seed=4)
    rng = naive.Xoshiro(4, 0)
    mu0 = [[naive.trunc_normal(rng, p.m_p, p.sigma_p) for _ in range(p.W)] for _ in range(p.H)]
    np.testing.assert_allclose(res.snapshots[0], mu0, rtol=1e-14)


def test_dijkstra_solver_gives_the_same_run():
    p = BandParams(H=10, W=25, R=4, T=40)
    a = run(p, seed=5)
    b = run(dataclasses.replace(p, solver="dijkstra"), seed=5)
    np.testing.assert_allclose(a.path_cost, b.path_cost, rtol=1e-9)
    np.testing.assert_array_equal(a.surface_hist, b.surface_hist)


# --------------------------------------------------------------------------- reproducibility
def test_bit_identical_for_any_thread_count_and_batch(monkeypatch):
    p = BandParams(H=8, W=20, R=7, T=30, bulk_every=3, zone_stats=True)
    n = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = run(p, seed=123)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        b = run(p, seed=123)
    finally:
        numba.set_num_threads(n)
    import bandmodel.model as model

    monkeypatch.setattr(model, "BATCH", 3)
    monkeypatch.setattr(model, "CHUNK_WORK", 20)  # many chunks of few events
    c = run(p, seed=123)
    for other in (b, c):
        np.testing.assert_array_equal(a.path_cost, other.path_cost)
        np.testing.assert_array_equal(a.surface_hist, other.surface_hist)
        np.testing.assert_array_equal(a.bulk_hist, other.bulk_hist)
        np.testing.assert_array_equal(a.mu_final, other.mu_final)
    assert not np.array_equal(a.path_cost, run(p, seed=124).path_cost)


@pytest.mark.parametrize("refresh", ["path", "path+neighbours"])
def test_fixed_seed_regression(refresh):
    """Values produced once by this kernel (verified against tests/naive.py by the replay test
    above) with ``run(BandParams(H=10, R=4, T=50, refresh=...), seed=2026)``; they must never
    change.  (``path`` was the default when its values were recorded; ``path+neighbours``,
    the default since, recorded when it became the default.)"""
    res = run(BandParams(H=10, R=4, T=50, refresh=refresh), seed=2026)
    got = [res.path_cost[0, 0], res.path_cost[3, 49], res.path_cost.sum()]
    np.testing.assert_allclose(got, REGRESSION[refresh], rtol=1e-12)
    assert int((res.surface_hist * np.arange(40)).sum()) == REGRESSION_COLSUM[refresh]


def test_default_refresh_is_path_and_neighbours():
    assert BandParams().refresh == "path+neighbours"
    res = run(BandParams(H=10, R=4, T=50), seed=2026)
    np.testing.assert_allclose(res.path_cost.sum(), REGRESSION["path+neighbours"][2], rtol=1e-12)


REGRESSION = {"path": [54.234972498679376, 41.897716658476725, 8534.989213089973],
              "path+neighbours": [54.234972498679376, 32.70756057236933, 6804.638285347493]}
REGRESSION_COLSUM = {"path": 4070, "path+neighbours": 4030}


# --------------------------------------------------------------------------- stability
@pytest.mark.parametrize(
    "kw",
    [
        dict(H=500, W=9, R=2, T=3, sigma_p=1e-9, m_p=-50e-9, sigma_r=1e-9, m_r=-50e-9),
        dict(H=40, R=2, T=20, m_p=0.0, sigma_p=0.0, m_r=0.0, sigma_r=0.0),
        dict(H=20, R=2, T=20, m_p=1.0, sigma_p=0.0, m_r=1.0, sigma_r=0.0, geometry="cylinder"),
        dict(H=20, R=2, T=20, gamma0=1e-300),
        dict(H=20, R=2, T=20, gamma0=1e300, refresh="path+neighbours"),
    ],
)
def test_extreme_parameters_finish_with_finite_outputs(kw):
    res = run(BandParams(**kw, zone_stats=True), seed=0)
    assert np.all(np.isfinite(res.path_cost)) and np.all(res.path_cost >= 0)
    assert np.all(np.isfinite(res.mu_final)) and np.all(res.mu_final >= 0)
    assert np.all(res.surface_hist.sum(axis=1) == res.params.R)


def test_progress_callback_reaches_total():
    seen = []
    p = BandParams(**SMALL)
    run(p, seed=0, progress=seen.append)
    assert seen and seen[-1] == p.R * p.T and seen == sorted(seen)


def test_chunk_size_changes_nothing_and_is_validated():
    p = BandParams(**SMALL)
    a = run(p, seed=8)
    b = run(p, seed=8, chunk=3)
    np.testing.assert_array_equal(a.path_cost, b.path_cost)
    np.testing.assert_array_equal(a.surface_hist, b.surface_hist)
    with pytest.raises(ValueError, match="chunk"):
        run(p, chunk=0)


# --------------------------------------------------------------------------- strip bounds
@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(geometry="cylinder", R_tilde=200.0),
        dict(refresh="path+neighbours", gamma0=2.0),
        dict(m_p=0.8, sigma_p=0.7, m_r=0.3, sigma_r=0.7),
    ],
)
def test_strip_bounds_change_no_result(monkeypatch, kw):
    """Lattices tall enough for the strip bounds give bit-for-bit the run without them (the
    bounds only prune), and the costs agree with the independent Dijkstra solver."""
    from bandmodel import _events

    p = BandParams(H=50, W=120, R=2, T=40, bulk_every=10, zone_stats=True, **kw)
    assert len(_events.strip_heights(p.H)) > 0
    a = run(p, seed=9)
    monkeypatch.setattr(_events, "STRIP_MIN_H", 10**9)
    assert len(_events.strip_heights(p.H)) == 0
    b = run(p, seed=9)
    np.testing.assert_array_equal(a.path_cost, b.path_cost)
    np.testing.assert_array_equal(a.surface_hist, b.surface_hist)
    np.testing.assert_array_equal(a.bulk_hist, b.bulk_hist)
    np.testing.assert_array_equal(a.mu_final, b.mu_final)
    c = run(dataclasses.replace(p, solver="dijkstra", T=12), seed=9)
    np.testing.assert_allclose(a.path_cost[:, :12], c.path_cost, rtol=1e-9)


@pytest.mark.parametrize("H, kw", [(30, {}), (40, dict(geometry="cylinder", R_tilde=90.0)),
                                   (28, dict(m_r=0.3, sigma_r=0.7, gamma0=1.0))])
def test_full_height_strip_changes_no_result(monkeypatch, H, kw):
    """With refresh ``path``, lattices of FULL_STRIP_MIN_H <= H < STRIP_MIN_H rows prune with
    one strip of the whole height: bit for bit the run without it."""
    from bandmodel import _events

    p = BandParams(H=H, W=3 * H, R=2, T=200, refresh="path", bulk_every=20, zone_stats=True,
                   **kw)
    assert list(_events.strip_heights(p.H, _events.SOLVER_SWEEP, p.refresh)) == [H - 1]
    assert len(_events.strip_heights(p.H, _events.SOLVER_SWEEP, "path+neighbours")) == 0
    a = run(p, seed=4)
    monkeypatch.setattr(_events, "FULL_STRIP_MIN_H", 10**9)
    assert len(_events.strip_heights(p.H, _events.SOLVER_SWEEP, p.refresh)) == 0
    b = run(p, seed=4)
    for k in ("path_cost", "surface_hist", "bulk_hist", "mu_final", "gamma_loc_final"):
        assert getattr(a, k).tobytes() == getattr(b, k).tobytes(), k
