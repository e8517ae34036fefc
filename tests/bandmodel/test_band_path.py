"""Exactness of the minimal-path solvers against the pure-Python Dijkstra in tests/naive.py."""

from __future__ import annotations

import naive
import numpy as np
import pytest
from hyp import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bandmodel import BandParams, cost_factor, minimal_path, site_cost


@st.composite
def lattices(draw):
    """Random small lattices: H, W, geometry and a mu_eff field with zeros and ties."""
    H = draw(st.integers(2, 9))
    W = draw(st.integers(3, 11))
    geometry = draw(st.sampled_from(["straight", "cylinder"]))
    p = BandParams(H=H, W=W, geometry=geometry, R=1, T=1)
    kind = draw(st.sampled_from(["continuous", "ties", "zeros", "mixed", "constant"]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if kind == "continuous":
        mu = rng.gamma(2.0, 0.7, size=(H, W))
    elif kind == "ties":
        mu = rng.integers(0, 3, size=(H, W)).astype(float)
    elif kind == "zeros":
        mu = np.where(rng.random((H, W)) < 0.5, 0.0, rng.random((H, W)))
    elif kind == "mixed":
        mu = np.where(rng.random((H, W)) < 0.2, 0.0, rng.lognormal(0.0, 2.0, size=(H, W)))
    else:
        mu = np.full((H, W), float(rng.integers(0, 2)))
    return p, mu


def _check(p, mu, solver, upper_bound=np.inf, sweeps=None):
    c = site_cost(p, mu)
    ref, _ = naive.shortest_path(c)
    cost, path = minimal_path(c, solver=solver, upper_bound=upper_bound, sweeps=sweeps)
    assert cost == pytest.approx(ref, rel=1e-9, abs=1e-12)
    naive.check_path(path, p.H, p.W)
    assert naive.path_cost(c, path) == pytest.approx(cost, rel=1e-9, abs=1e-12)
    return ref


@pytest.mark.slow
@settings(max_examples=examples(1500), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattices())
def test_sweep_solver_is_exact(lat):
    p, mu = lat
    _check(p, mu, "exact")


@settings(max_examples=examples(600), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattices(), st.sampled_from(["vertical", "optimum", "random"]))
def test_sweep_solver_with_pruning_bound_is_exact(lat, which):
    """The pruning bound may equal the optimum exactly (ties at the bound) or any path cost."""
    p, mu = lat
    c = site_cost(p, mu)
    ref, ref_path = naive.shortest_path(c)
    s = p.W // 2
    if which == "vertical":
        ub = naive.path_cost(c, [(z, s) for z in range(p.H)])
    elif which == "optimum":
        ub = ref
    else:
        ub = ref * 1.01
    _check(p, mu, "exact", upper_bound=ub)


@settings(max_examples=examples(800), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattices(), st.sampled_from([1, 2]), st.sampled_from(["none", "optimum", "random"]))
def test_sweeps_finished_by_bucket_queue_are_exact(lat, sweeps, which):
    """After 1 or 2 up/down iterations the bucket queue finishes the labels (the default 3
    rarely reaches it on small lattices); with and without a tight pruning bound."""
    p, mu = lat
    ref, _ = naive.shortest_path(site_cost(p, mu))
    ub = {"none": np.inf, "optimum": ref, "random": ref * 1.01}[which]
    _check(p, mu, "exact", upper_bound=ub, sweeps=sweeps)


def test_sweeps_argument_is_validated():
    with pytest.raises(ValueError, match="sweeps"):
        minimal_path(np.ones((3, 4)), sweeps=0)


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattices())
def test_dijkstra_solver_is_exact(lat):
    p, mu = lat
    _check(p, mu, "dijkstra")


def test_detour_down_is_found():
    """The only cheap route goes up, sideways, down to the bottom row and up again: the
    sweep solver needs down passes and repeated up passes to find it."""
    H, W = 7, 9
    mu = np.full((H, W), 100.0)
    mu[0:6, 4] = 0.0  # up column 4 from the split to row 5
    mu[5, 4:7] = 0.0  # right along row 5 to column 6
    mu[1:6, 6] = 0.0  # down column 6 to row 1
    mu[1, 7] = 0.0  # right to the wall column
    mu[1:, 8] = 0.0  # up the wall column to the top
    p = BandParams(H=H, W=W, R=1, T=1)
    cost = _check(p, mu, "exact")
    _, path = minimal_path(site_cost(p, mu))
    assert any(b[0] < a[0] for a, b in zip(path[:-1], path[1:], strict=True)), "no down step"
    assert cost == 0.0


def test_all_zero_and_constant_fields():
    for H, W in [(2, 3), (5, 7), (30, 120)]:
        p = BandParams(H=H, W=W, R=1, T=1)
        cost, path = minimal_path(np.zeros((H, W)))
        assert cost == 0.0
        naive.check_path(path, H, W)
        cost, path = minimal_path(site_cost(p, np.ones((H, W))))
        # constant mu: the vertical path, cost sum over steps of (p_z + p_{z+1}) / 2
        expect = sum((H - z - 0.5 + H - z - 1.5) / 2 for z in range(H - 1))
        assert cost == pytest.approx(expect, rel=1e-12)


def test_larger_random_lattices_match_naive():
    rng = np.random.default_rng(7)
    for H, W, geometry in [(30, 120, "straight"), (20, 40, "cylinder"), (40, 25, "straight")]:
        p = BandParams(H=H, W=W, geometry=geometry, R=1, T=1)
        for _ in range(3):
            mu = rng.gamma(1.5, 0.6, size=(H, W))
            for sweeps in (None, 1, 2):
                _check(p, mu, "exact", sweeps=sweeps)


def test_bound_below_optimum_is_an_error():
    p = BandParams(H=4, W=5, R=1, T=1)
    c = site_cost(p, np.ones((4, 5)))
    with pytest.raises(ValueError, match="upper_bound"):
        minimal_path(c, upper_bound=0.5)


def test_cost_factor_geometry():
    p = BandParams(H=3, W=5, geometry="cylinder", R_tilde=10.0, R=1, T=1)
    f = cost_factor(p)
    assert f[0, 2] == pytest.approx(2.5 * 100.0)
    assert f[2, 0] == pytest.approx(0.5 * 64.0)
    np.testing.assert_allclose(f, naive.cost_factor(p))


def test_crossing_bound_update_once_matches_the_plain_update():
    """The event loop's update (each touched entry recomputed once, marked by a tag) leaves
    the crossing bounds, the stale flags and the row bounds bit for bit as the plain update
    does, on site lists with many repeats (a path and its neighbours) and changes that both
    raise and lower row minima."""
    from bandmodel import _path

    rng = np.random.default_rng(11)
    H, W = 8, 12
    hc = np.zeros((H, W + 2))
    hc[:, 1:-1] = rng.gamma(1.5, 0.6, size=(H, W))
    state = []
    for _ in range(2):
        mc, bc = np.zeros((H - 1, W + 2)), np.zeros(H - 1)
        _path.cross_init(hc, mc, bc)
        state.append((mc, bc, np.zeros(H - 1, dtype=np.bool_), np.zeros(H)))
    mark = np.zeros((H - 1, W + 2), dtype=np.int64)
    for tag in range(1, 301):
        k = rng.integers(1, 6)
        zc, yc = rng.integers(0, H, size=k), rng.integers(1, W + 1, size=k)
        # each site with its 3 x 3 block (clipped), blocks overlapping: repeated entries
        sz = np.clip((zc[:, None] + np.arange(-1, 2)[None, :]).repeat(3, axis=1), 0, H - 1)
        sy = np.clip((yc[:, None] + np.tile(np.arange(-1, 2), 3)[None, :]), 1, W)
        sz, sy = sz.ravel(), sy.ravel()
        low = rng.random(sz.size) < 0.5
        hc[sz, sy] = np.where(low, 0.1 * rng.random(sz.size), rng.gamma(3.0, 1.0, sz.size))
        (mc, bc, stale, hrow), (mc1, bc1, stale1, hrow1) = state
        _path.cross_sites_changed(hc, mc, bc, stale, sz, sy, sz.size, hrow)
        _path.cross_sites_changed_once(hc, mc1, bc1, stale1, sz, sy, sz.size, hrow1, mark, tag)
        for a, b in ((mc, mc1), (bc, bc1), (stale, stale1), (hrow, hrow1)):
            assert a.tobytes() == b.tobytes()
    full_mc, full_bc = np.zeros((H - 1, W + 2)), np.zeros(H - 1)
    _path.cross_init(hc, full_mc, full_bc)
    np.testing.assert_array_equal(state[1][1], full_bc)


def test_crossing_bound_is_maintained_incrementally():
    """After random site changes, the incrementally updated crossing bounds equal a full
    recomputation, and the bound never exceeds the true cost to the top."""
    from bandmodel import _path

    rng = np.random.default_rng(3)
    H, W = 9, 14
    hc = np.zeros((H, W + 2))
    hc[:, 1:-1] = rng.gamma(1.5, 0.6, size=(H, W))
    mc = np.zeros((H - 1, W + 2))
    bc = np.zeros(H - 1)
    _path.cross_init(hc, mc, bc)
    stale = np.zeros(H - 1, dtype=np.bool_)
    hrow = np.zeros(H)
    for _ in range(200):
        k = rng.integers(1, 12)
        sz = rng.integers(0, H, size=k)
        sy = rng.integers(1, W + 1, size=k)
        hc[sz, sy] = np.where(rng.random(k) < 0.2, 0.0, rng.gamma(1.5, 0.6, size=k))
        _path.cross_sites_changed(hc, mc, bc, stale, sz, sy, k, hrow)
        mc2 = np.zeros_like(mc)
        bc2 = np.zeros_like(bc)
        _path.cross_init(hc, mc2, bc2)
        np.testing.assert_array_equal(mc, mc2)
        np.testing.assert_array_equal(bc, bc2)
        np.testing.assert_allclose(hrow[:-1], np.cumsum(bc2[::-1])[::-1], rtol=1e-12)
        assert not stale.any()
    c = 2 * hc[:, 1:-1]
    for z in range(H - 1):
        for y in range(W):
            # true cost to the top from (z, y): shortest path from that source on rows z..H-1
            ref, _ = naive.shortest_path(c[z:], source=y)
            assert hrow[z] <= ref * (1 + 1e-12)


@settings(max_examples=examples(300), deadline=None)
@given(lattices())
def test_directed_bound_is_the_best_directed_path(lat):
    """The first event's pruning bound: the cheapest path with one site per row (brute-force
    dynamic programme here), never below the optimum."""
    from bandmodel import _path

    p, mu = lat
    c = site_cost(p, mu)
    H, W = c.shape
    hc = np.zeros((H, W + 2))
    hc[:, 1:-1] = 0.5 * c
    got = _path.directed_cost(hc, p.split + 1, np.empty((2, W + 2)))
    best = {p.split: 0.0}
    for z in range(1, H):
        nxt = {}
        for y0, g0 in best.items():
            for y1 in (y0 - 1, y0, y0 + 1):
                if 0 <= y1 < W:
                    dl = 1.0 if y1 == y0 else np.sqrt(2.0)
                    v = g0 + dl * (c[z - 1, y0] + c[z, y1]) / 2
                    nxt[y1] = min(nxt.get(y1, np.inf), v)
        best = nxt
    assert got == pytest.approx(min(best.values()), rel=1e-9, abs=1e-12)
    assert got >= naive.shortest_path(c)[0] * (1 - 1e-12)


# --------------------------------------------------------------------------- strip bounds
def _strip_work(k, W):
    from bandmodel import _path

    Wp = W + 2
    rows = np.empty((k + 1, 6), dtype=np.int64)
    rows[:, 0] = W + 1
    rows[:, 1] = 0
    return (
        np.empty((k + 1, Wp)),
        np.full((k + 1, Wp), np.inf),
        rows,
        np.full((k + 1) * Wp + _path.QBUCKETS, -1, dtype=np.int64),
        np.zeros((k + 1) * Wp, dtype=np.uint8),
        np.empty(1, dtype=np.int64),
        np.empty(1, dtype=np.int64),
    )


def _padded(c, path):
    hc = np.zeros((c.shape[0], c.shape[1] + 2))
    hc[:, 1:-1] = 0.5 * c
    pz = np.ascontiguousarray(path[:, 0], dtype=np.int64)
    py = np.ascontiguousarray(path[:, 1] + 1, dtype=np.int64)
    return hc, pz, py


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lattices(), st.lists(st.integers(1, 8), min_size=1, max_size=3))
def test_strip_values_are_the_exact_costs_to_the_strip_top(lat, heights):
    """Every row's strip value equals the pure-Python minimum over the row of the cheapest
    path to the strip's top row inside the strip, or exceeds the strip's crossing cost."""
    from bandmodel import _path

    p, mu = lat
    H, W = mu.shape
    kk = np.array([min(k, H - 1) for k in heights], dtype=np.int64)
    c = site_cost(p, mu)
    _, path = minimal_path(c)
    hc, pz, py = _padded(c, path)
    tval = np.full((len(kk), H), -1.0)
    _path.strip_values(hc, kk, pz, py, len(pz), tval, *_strip_work(int(kk.max()), W))
    for q, k in enumerate(kk):
        ns = (H - 1) // k
        for j in range(ns):
            d = naive.distances_to_top(c[j * k : (j + 1) * k + 1]).min(axis=1)
            for r in range(k):
                got = tval[q, j * k + r]
                if d[r] <= d[0]:
                    assert got == pytest.approx(d[r], rel=1e-9, abs=1e-12)
                else:
                    assert d[0] * (1 - 1e-9) - 1e-12 <= got <= d[r] * (1 + 1e-9) + 1e-12
        assert np.all(tval[q, ns * k :] == -1.0)


def test_strip_bound_with_budget_stays_below_the_cost_to_the_top():
    """After random changes of site costs (budgeted as the event loop does), the strip bound of
    every row stays at most the true minimal cost from that row to the top, and it is the
    recursion of its docstring; right after a recomputation it is tighter than the rows."""
    from bandmodel import _events, _path

    rng = np.random.default_rng(8)
    H, W = 23, 17
    kk = np.array([3, 4, 8], dtype=np.int64)
    gained = 0
    for rep in range(25):
        c = rng.gamma(1.5, 0.6, size=(H, W)) * (H - np.arange(H) - 0.5)[:, None]
        _, path = minimal_path(c)
        hc, pz, py = _padded(c, path)
        mc = np.zeros((H - 1, W + 2))
        bc = np.zeros(H - 1)
        _path.cross_init(hc, mc, bc)
        tval = np.zeros((len(kk), H))
        _path.strip_values(hc, kk, pz, py, len(pz), tval, *_strip_work(8, W))
        sref = hc.copy()
        rowbud = np.zeros(H)
        cbud = np.empty(H + 1)
        hrow = np.zeros(H)
        hb0 = _path.strip_hrow(bc, kk, tval, rowbud, cbud, hrow)
        assert hb0 == pytest.approx(bc.sum(), rel=1e-12)
        gained += hrow[0] > hb0 * (1 + 1e-9)
        for _ in range(4):
            dtop = naive.distances_to_top(2 * hc[:, 1:-1]).min(axis=1)
            assert np.all(hrow <= dtop * (1 + 1e-12) + 1e-12)
            # slow recursion of the documented formula
            ref = np.zeros(H)
            for z in range(H - 2, -1, -1):
                ref[z] = ref[z + 1] + bc[z]
                for q, k in enumerate(kk):
                    z1 = (z // k + 1) * k
                    if z1 <= H - 1:
                        t = tval[q, z] + rowbud[z : z1 + 1].sum()
                        if t > 0:
                            ref[z] = max(ref[z], t + ref[z1])
            np.testing.assert_allclose(hrow, ref, rtol=1e-12)
            # change some sites (mostly along the last path, as an event does)
            n = rng.integers(1, 2 * H)
            pick = rng.integers(0, len(pz), size=n)
            sz = pz[pick]
            sy = py[pick]
            if rep % 3 == 0:
                sz = rng.integers(0, H, size=n)
                sy = rng.integers(1, W + 1, size=n)
            for z, y in zip(sz, sy, strict=True):
                new = hc[z, y] * rng.choice([0.0, 0.3, 0.9, 1.5])
                _events._budget(rowbud, sref, hc, z, y, new)
                hc[z, y] = new
            stale = np.zeros(H - 1, dtype=np.bool_)
            _path.cross_sites_changed(hc, mc, bc, stale, sz, sy, len(sz), hrow)
            _path.strip_hrow(bc, kk, tval, rowbud, cbud, hrow)
    assert gained >= 20
