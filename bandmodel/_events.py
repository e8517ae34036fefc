"""The ensemble event loop (numba, ``prange`` over realizations).

All state of a realization (``mu_eff``, half costs, local strain, RNG state, previous path) lives
in per-batch arrays so that a run can be cut into chunks of events (for a progress bar) without
changing a single number: each realization only ever draws from its own generator.
"""

from __future__ import annotations

import math

import numpy as np
from numba import config, get_thread_id, njit, prange

from bandmodel._path import (
    INF,
    QBUCKETS,
    STRIP_SITE_FACTOR,
    cross_init,
    cross_sites_changed,
    cross_sites_changed_once,
    dijkstra_solve,
    directed_cost,
    path_cost_padded,
    strip_hrow,
    strip_values,
    sweep_solve,
    vertical_cost,
)
from bandmodel._rng import trunc_normal, uniform
from splitbase.jit import NJIT, NJIT_PARALLEL

SOLVER_SWEEP = 0
SOLVER_DIJKSTRA = 1

#: Strip bounds (``bandmodel._path.strip_values``) are used from this lattice height on; below
#: it the row-crossing bound already leaves a window that costs less than the strips.
STRIP_MIN_H = 48
#: Strip heights: k0 = max(STRIP_ROWS, H // 10) and its doublings up to H - 1 (each height adds
#: rows' bounds over a longer range; a recomputation solves every strip of every height
#: backwards, about 20 event solves at H = 200: ``splitbottom bench band_window``).
STRIP_ROWS = 16
#: The strip crossings are recomputed when the budget of the changes since the last
#: computation has eaten more than half of their gain over the row-crossing bound at row 0 ...
STRIP_KEEP = 0.5
#: ... but not within a spacing of events that starts here and doubles whenever the bound
#: decayed within twice the spacing (fields that change fast, e.g. refreshes of the path's
#: neighbours, would otherwise pay a recomputation every few events for little gain), halves
#: (down to the start) when it lasted longer, at most:
STRIP_MIN_EVENTS = 16
STRIP_MAX_EVENTS = 1024
#: A recomputation after this many events in any case: the decay test above compares with the
#: gain the strips had when computed, on an older field (at H = 400 the strips of event ~170
#: were still in use at event 1600, and a recomputation then cut the events' CPU time from
#: ~2 to ~1.5 ms at ~20 events' cost).  It also resets the rounding of the incrementally summed
#: budget, far below the solver's 1e-9 relative pruning margin anyway.
STRIP_RENEW_EVENTS = 256

#: The cheapest directed path is costed for the pruning bound at every event while it is
#: below this fraction of the other bounds, else at intervals doubling up to DIRECTED_GAP events.
DIRECTED_GAIN = 0.98
DIRECTED_GAP = 64


#: With refresh ``path`` (a field that changes little per event), lattices from this height
#: up to STRIP_MIN_H use one strip of the whole height (each row's exact cheapest way to the
#: top, within the pruning bound): 1.2-1.3x at H = 30-40 (measured with ``splitbottom bench
#: band``), a loss below about 24 rows and with refresh ``path+neighbours``.
FULL_STRIP_MIN_H = 28


def strip_heights(H, solver=SOLVER_SWEEP, refresh="path+neighbours"):
    """Strip heights used for an H-row lattice (empty: no strip bounds), int64 array."""
    kk = []
    if solver == SOLVER_SWEEP and H >= STRIP_MIN_H:
        k = max(STRIP_ROWS, H // 10)
        while k <= H - 1:
            kk.append(k)
            k *= 2
    elif solver == SOLVER_SWEEP and refresh == "path" and H >= FULL_STRIP_MIN_H:
        kk.append(H - 1)
    return np.array(kk, dtype=np.int64)


def workspace(H, W, kk, solver):
    """Work arrays of :func:`run_chunk`, one set per numba thread.

    Their invariants hold between any two events, so one set serves every realization and
    kernel call of a run: the solver's labels ``g`` are ``inf`` outside the windows in
    ``rows`` (empty), the bucket queues empty; ``stamp`` and ``cmark`` mark sites and
    crossing entries with a per-thread event tag (``tag``, counting up from 1, so that stale
    marks never match).  Thread ``t`` uses slot ``2 t`` of each array: the unused slot between
    two threads' slots (every slot at least 64 bytes) keeps them off each other's cache lines.
    Returns a tuple (see the unpacking in :func:`run_chunk`).
    """
    nt = 2 * config.NUMBA_NUM_THREADS  # numba.get_thread_id() < get_num_threads() <= this / 2
    Wp = W + 2
    L = H * W
    P = 64  # padding of the short arrays (their length is not used by the kernels)
    dij = solver == SOLVER_DIJKSTRA
    nd = H if dij else 1
    nh = 8 * L + 1 if dij else 1
    ks = int(kk.max()) + 1 if kk.shape[0] > 0 else 1
    rows = np.zeros((nt, H, 6), dtype=np.int64)
    rows[:, :, 0] = W + 1
    srows = np.zeros((nt, ks, 6), dtype=np.int64)
    srows[:, :, 0] = W + 1
    return (
        np.full((nt, H, Wp), INF), np.zeros((nt, nd, Wp + P), dtype=np.int8),
        np.zeros((nt, H + P)), np.empty((nt, 2, Wp)),
        np.full((nt, H * Wp + QBUCKETS), -1, dtype=np.int64),
        np.zeros((nt, H * Wp + P), dtype=np.uint8), np.zeros((nt, H - 1 + P), dtype=np.bool_),
        np.empty((nt, L), dtype=np.int64), np.empty((nt, L), dtype=np.int64), rows,
        np.empty((nt, L), dtype=np.int64), np.empty((nt, L), dtype=np.int64),
        np.zeros((nt, H, W), dtype=np.int64), np.zeros((nt, H - 1, Wp), dtype=np.int64),
        np.zeros((nt, nd, Wp + P), dtype=np.uint8), np.empty((nt, nh + P)),
        np.empty((nt, nh + P), dtype=np.int64), np.empty((nt, H + P), dtype=np.int64),
        np.empty((nt, H + 1 + P)), np.empty((nt, ks, Wp)), np.full((nt, ks, Wp), INF), srows,
        np.full((nt, ks * Wp + QBUCKETS), -1, dtype=np.int64),
        np.zeros((nt, ks * Wp + P), dtype=np.uint8), np.zeros((nt, 8), dtype=np.int64),
    )  # fmt: skip


@njit(**NJIT)
def _draw(s, gam, gamma0, m_p, sigma_p, m_r, sigma_r):
    """One refreshed value: from P_p with probability exp(-gam/gamma0), else from P_r."""
    if gamma0 > 0.0:
        if uniform(s) < math.exp(-gam / gamma0):
            return trunc_normal(s, m_p, sigma_p)
    return trunc_normal(s, m_r, sigma_r)


@njit(**NJIT)
def _budget(rowbud, sref, hc, z, y, new):
    """Budget of the strip bounds when the half cost of (z, y) (padded) becomes ``new``."""
    r = sref[z, y]
    d0 = hc[z, y] - r
    d1 = new - r
    d0 = d0 if d0 < 0.0 else 0.0
    d1 = d1 if d1 < 0.0 else 0.0
    rowbud[z] += STRIP_SITE_FACTOR * (d1 - d0)


@njit(**NJIT_PARALLEL)
def prepare(mu, hc, gam, rng, fac, m_p, sigma_p, mc, bc):
    """Preparation: every site of every realization of the batch drawn from P_p (row-major);
    then the crossing bounds ``mc``, ``bc`` (see ``bandmodel._path.cross_init``)."""
    B, H, W = mu.shape
    for i in prange(B):
        s = rng[i]
        for z in range(H):
            for y in range(W):
                v = trunc_normal(s, m_p, sigma_p)
                mu[i, z, y] = v
                hc[i, z, y + 1] = v * fac[z, y]
                gam[i, z, y] = 0.0
            hc[i, z, 0] = 0.0
            hc[i, z, W + 1] = 0.0
        cross_init(hc[i], mc[i], bc[i])


# length: the event loop of a numba kernel; helper calls per event cost speed (numba
# reference counting), measured when the solver was written.
@njit(**NJIT_PARALLEL)
def run_chunk(
    mu, hc, gam, rng, prev_n, prev_z, prev_y, fac, mc, bc,
    kk, tval, rowbud, sref, slast, sex0, dstate,
    n0, n1, r0,
    m_p, sigma_p, m_r, sigma_r, delta, gamma0, neighbours, cylinder, solver,
    bulk_every, snap_mask, snap_index, snaps,
    top_col, bulk_col, path_cost, work,
):  # fmt: skip
    """Events ``n0+1 .. n1`` (1-based) for every realization of the batch.

    Parameters
    ----------
    mu, gam : (B, H, W) float64
        ``mu_eff`` and accumulated local strain (state, updated).
    hc : (B, H, W + 2) float64
        Padded half costs ``mu * fac`` (state, updated).
    rng : (B, 4) uint64
        xoshiro256** states (updated).
    prev_n, prev_z, prev_y : (B,), (B, H*W), (B, H*W) int64
        Previous path (padded columns) of each realization, ``prev_n = 0`` before the first.
    fac : (H, W) float64
        Half-cost factor ``p(z) * r(y)**2 / 2``.
    mc, bc : (B, H - 1, W + 2), (B, H - 1) float64
        Crossing bounds of the current field (state, updated with every refreshed site).
    kk : (n_k,) int64
        Strip heights of the strip bounds (empty: row-crossing bound only).
    tval, rowbud, sref, slast, sex0 : (B, n_k, H), (B, H), (B, H, W + 2), (B, 2), (B,)
        Strip-bound state (``bandmodel._path.strip_values``): the rows' costs to their strip
        top, the per-row budget of changes since they were computed, the half costs then, the
        event then (-1: never) with the current spacing of recomputations, and the bound's
        gain over the row-crossing bound at row 0 then (``sref`` may be (B, 1, 1) when off).
    dstate : (B, 2) int64
        Events between two costings of the directed path and events until the next one
        (speed only; kept across calls, else every call would start costing it at each event).
    snap_mask, snap_index : (T + 1,) bool / int64; snaps : (n_snap, H, W) float64
        Snapshot of realization ``r0 + i == 0`` after event n when ``snap_mask[n]``.
    top_col : (B, n1 - n0) int64
        Output: top-row column (0-based) of each event's path.
    bulk_col : (B, n_bulk_chunk, H) int64
        Output at events that are multiples of ``bulk_every``: per row, the path's boundary
        column (largest column of the path in that row for the straight cell, smallest for the
        cylinder: the moving side is beyond it).
    path_cost : (B, n1 - n0) float64
        Output: minimal cost of each event.
    work : tuple
        Work arrays of every numba thread, from :func:`workspace` (the same for every call of
        a run: they are allocated once, not per call and realization; at H = 400 the fresh
        pages of per-call arrays cost more CPU time than the events of a progress-sized call).
    """
    B, H, W = mu.shape
    Wp = W + 2
    first_bulk = 0
    if bulk_every > 0:
        first_bulk = (n0 // bulk_every) + 1  # index (1-based multiple) of first bulk event
    (wg, wpred, whrow, wdbuf, wq, winq, wstale, wrz, wry, wrows, wpz, wpy, wstamp, wcmark,
     wdone, whk, whv, wbcol, wcbud, wsfb, wsg, wsrows, wsq, wsinq, wtag) = work
    strips = kk.shape[0] > 0
    for i in prange(B):
        s = rng[i]
        # this thread's work arrays (see workspace): their invariants hold between events
        t = 2 * get_thread_id()
        g = wg[t]
        pred = wpred[t]
        hrow = whrow[t]
        dbuf = wdbuf[t]
        qnext = wq[t]
        inq = winq[t]
        stale = wstale[t]
        rz = wrz[t]  # sites refreshed in the current event
        ry = wry[t]
        rows = wrows[t]
        pz = wpz[t]
        py = wpy[t]
        stamp = wstamp[t]  # sites already refreshed, by event tag
        cmark = wcmark[t]  # crossing entries recomputed, by event tag
        done = wdone[t]
        hk = whk[t]
        hv = whv[t]
        bcol = wbcol[t]
        cbud = wcbud[t]
        sfb = wsfb[t]
        sg = wsg[t]
        srows = wsrows[t]
        sq = wsq[t]
        sinq = wsinq[t]
        hci = hc[i]
        mci = mc[i]
        bci = bc[i]
        cross_sites_changed(hci, mci, bci, stale, rz, ry, 0, hrow)
        src = W // 2 + 1
        dgap = dstate[i, 0]  # events between two costings of the directed path (speed only)
        dwait = dstate[i, 1]
        tag = wtag[t, 0]  # counts this thread's events (stamp, cmark); stored back below
        for n in range(n0 + 1, n1 + 1):
            tag += 1
            # --- exact minimal path
            if solver == SOLVER_DIJKSTRA:
                cost, npath = dijkstra_solve(hci, src, g, pred, done, hk, hv, pz, py)
            else:
                # pruning bound: the cheapest of the vertical path, the previous path re-costed
                # on the refreshed field and the cheapest directed path (one site per row).
                # Any valid path bounds the optimum, and the labels of the sites of optimal
                # paths do not depend on the bound (see sweep_solve): only the speed does.
                # The directed path is mostly optimal, the previous path ~1.5 x the optimum
                # with path+neighbours refresh (its re-drawn sites) but mostly optimal with
                # path refresh: the directed path is costed at every event while it beats
                # the others by DIRECTED_GAIN, else at intervals doubling up to DIRECTED_GAP.
                ub = vertical_cost(hci, src)
                if prev_n[i] > 0:
                    u2 = path_cost_padded(hci, prev_z[i], prev_y[i], prev_n[i])
                    if u2 < ub:
                        ub = u2
                dwait -= 1
                if prev_n[i] == 0 or dwait <= 0:
                    u2 = directed_cost(hci, src, dbuf)
                    if u2 < DIRECTED_GAIN * ub:
                        dgap = 1
                    else:
                        dgap = min(2 * dgap, DIRECTED_GAP)
                    dwait = dgap
                    if u2 < ub:
                        ub = u2
                if strips:
                    hb0 = strip_hrow(bci, kk, tval[i], rowbud[i], cbud, hrow)
                    due = slast[i, 0] < 0 or n - slast[i, 0] >= STRIP_RENEW_EVENTS
                    if not due and hrow[0] - hb0 < STRIP_KEEP * sex0[i]:
                        age = n - slast[i, 0]
                        gap = slast[i, 1]
                        if age >= gap:
                            due = True
                            if age < 2 * gap:
                                gap = min(2 * gap, STRIP_MAX_EVENTS)
                            else:
                                gap = max(gap // 2, STRIP_MIN_EVENTS)
                            slast[i, 1] = gap
                    if prev_n[i] > 0 and due:
                        strip_values(
                            hci, kk, prev_z[i], prev_y[i], prev_n[i], tval[i],
                            sfb, sg, srows, sq, sinq, pz, py,
                        )  # fmt: skip
                        for z in range(H):
                            rowbud[i, z] = 0.0
                            for y in range(Wp):
                                sref[i, z, y] = hci[z, y]
                        hb0 = strip_hrow(bci, kk, tval[i], rowbud[i], cbud, hrow)
                        sex0[i] = hrow[0] - hb0
                        slast[i, 0] = n
                cost, npath = sweep_solve(hci, src, ub, hrow, g, rows, qnext, inq, pz, py)
                if npath == 0:  # defensive only: the 1e-9 margin keeps the bound valid
                    cost, npath = sweep_solve(
                        hci, src, INF, hrow * 0.0, g, rows, qnext, inq, pz, py
                    )
            k = n - n0 - 1
            path_cost[i, k] = cost
            top_col[i, k] = py[npath - 1] - 1
            # --- bulk boundary columns (the moving side lies beyond them)
            if bulk_every > 0 and n % bulk_every == 0:
                for z in range(H):
                    bcol[z] = -1 if not cylinder else W
                for j in range(npath):
                    z = pz[j]
                    y = py[j] - 1
                    if cylinder:
                        if y < bcol[z]:
                            bcol[z] = y
                    elif y > bcol[z]:
                        bcol[z] = y
                kb = n // bulk_every - first_bulk
                for z in range(H):
                    bulk_col[i, kb, z] = bcol[z]
            # --- strain, then refresh (path sites first, in path order, then neighbours)
            for j in range(npath):
                z = pz[j]
                y = py[j] - 1
                gam[i, z, y] += delta
                stamp[z, y] = tag
            # the sites to refresh (padded columns): the path, then its new neighbours
            for j in range(npath):
                rz[j] = pz[j]
                ry[j] = py[j]
            nref = npath
            if neighbours:
                for j in range(npath):
                    zc = pz[j]
                    yc = py[j] - 1
                    for dz in range(-1, 2):
                        z = zc + dz
                        if z < 0 or z >= H:
                            continue
                        for dy in range(-1, 2):
                            y = yc + dy
                            if y < 0 or y >= W or stamp[z, y] == tag:
                                continue
                            stamp[z, y] = tag
                            rz[nref] = z
                            ry[nref] = y + 1
                            nref += 1
            for j in range(nref):
                z = rz[j]
                y = ry[j] - 1
                v = _draw(s, gam[i, z, y], gamma0, m_p, sigma_p, m_r, sigma_r)
                mu[i, z, y] = v
                c = v * fac[z, y]
                if strips:
                    _budget(rowbud[i], sref[i], hci, z, y + 1, c)
                hci[z, y + 1] = c
            cross_sites_changed_once(hci, mci, bci, stale, rz, ry, nref, hrow, cmark, tag)
            # --- keep the path for the next upper bound
            for j in range(npath):
                prev_z[i, j] = pz[j]
                prev_y[i, j] = py[j]
            prev_n[i] = npath
            if r0 + i == 0 and snap_mask[n]:
                snaps[snap_index[n]] = mu[i]
        wtag[t, 0] = tag
        dstate[i, 0] = dgap
        dstate[i, 1] = dwait
