"""Exact minimal paths on the 8-connected lattice (numba kernels, arrays and scalars only).

Problem: lattice of H rows (z, 0 = bottom) and W columns (y), site costs ``c >= 0``; a path
starts at the bottom-row site ``(0, src)`` and ends at any top-row site; steps go to the 8
neighbours (length 1 or √2), any direction; a step between sites i and j costs
``dl * (c_i + c_j) / 2``.  Both solvers return the exact minimum.

Storage shared by the kernels: ``hc`` is the *half* cost ``c / 2`` in a column-padded array of
shape (H, W + 2) (column ``y`` of the lattice is column ``y + 1``; pad columns hold 0), so that a
straight step costs ``hc_i + hc_j`` and a diagonal one ``SQ2 * (hc_i + hc_j)``.  Distances ``g``
use the same padded layout with ``inf`` in the pad columns.

Hand-written: no library provides a shortest path with these lattice semantics at this speed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from splitbase.jit import NJIT

SQ2 = math.sqrt(2.0)
INF = np.inf
#: Relative safety margin of the pruning bound (covers rounding of sums of <= H*W terms).
PRUNE_MARGIN = 1e-9

# predecessor direction codes: the predecessor of (z, y) is (z + DZ[k], y + DY[k])
DZ = np.array([0, -1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
DY = np.array([0, -1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


@njit(**NJIT)
def path_cost_padded(hc, pz, py, n):
    """Cost of the path ``(pz[k], py[k]), k < n`` (padded columns) on half costs ``hc``."""
    tot = 0.0
    for k in range(1, n):
        z0 = pz[k - 1]
        y0 = py[k - 1]
        z1 = pz[k]
        y1 = py[k]
        s = hc[z0, y0] + hc[z1, y1]
        if z0 != z1 and y0 != y1:
            tot += SQ2 * s
        else:
            tot += s
    return tot


@njit(**NJIT)
def vertical_cost(hc, src):
    """Cost of the straight vertical path from ``(0, src)`` (padded column) to the top."""
    tot = 0.0
    for z in range(1, hc.shape[0]):
        tot += hc[z - 1, src] + hc[z, src]
    return tot


@njit(**NJIT)
def directed_cost(hc, src, buf):
    """Cost of the cheapest *directed* path (one site per row: up or diagonal steps only).

    A valid path, so an upper bound of the optimum; used as the pruning bound of the first
    event, when no previous path exists.  ``buf`` is an (2, W + 2) work array.  O(H W).
    """
    H = hc.shape[0]
    Wp = hc.shape[1]
    for y in range(Wp):
        buf[0, y] = INF
        buf[1, y] = INF
    buf[0, src] = 0.0
    for z in range(1, H):
        a = (z - 1) & 1
        b = z & 1
        lo = src - z if src - z > 1 else 1
        hi = src + z if src + z < Wp - 2 else Wp - 2
        # (no reset per row: the cone [lo, hi] only grows, so row b's entries from two rows
        # before lie inside it and are overwritten; the rest of the row stays inf)
        for y in range(lo, hi + 1):
            h = hc[z, y]
            c0 = buf[a, y] + (hc[z - 1, y] + h)
            cl = buf[a, y - 1] + SQ2 * (hc[z - 1, y - 1] + h)
            cr = buf[a, y + 1] + SQ2 * (hc[z - 1, y + 1] + h)
            m = c0 if c0 < cl else cl
            buf[b, y] = m if m < cr else cr
    best = INF
    for y in range(Wp):
        v = buf[(H - 1) & 1, y]
        best = v if v < best else best
    return best


@njit(**NJIT)
def _reverse(pz, py, n):
    """Reverse the first ``n`` sites of a path in place."""
    i = 0
    j = n - 1
    while i < j:
        t = pz[i]
        pz[i] = pz[j]
        pz[j] = t
        t = py[i]
        py[i] = py[j]
        py[j] = t
        i += 1
        j -= 1


@njit(**NJIT)
def _extract(pred, zt, yt, pz, py):
    """Follow predecessor codes from ``(zt, yt)`` to the source; path written source first."""
    n = 0
    z = zt
    y = yt
    while True:
        pz[n] = z
        py[n] = y
        n += 1
        k = pred[z, y]
        if k == 0:
            break
        z += DZ[k]
        y += DY[k]
    _reverse(pz, py, n)
    return n


# ----------------------------------------------------------------------------------------------
# lower bound on the cost to the top: cheapest step across each row boundary


# Performance note: numba keeps reference counting of array arguments around calls of helpers
# that branch (even when inlined), which costs ~25 ns per call: far too much for per-row or
# per-site helpers.  The hot loops below are therefore written out by hand (one code location
# each), and only once-per-solve helpers take arrays.


@njit(**NJIT)
def cross_init(hc, mc, bc):
    """Fill ``mc[k, y]`` (cheapest step from row k into (k+1, y)) and ``bc[k] = min_y mc[k]``.

    ``mc`` has shape (H - 1, W + 2) (padded columns), ``bc`` shape (H - 1,).  Every path from
    row z to the top crosses each boundary k >= z at least once, with distinct steps, so
    ``sum(bc[z:])`` is a lower bound of its remaining cost.
    """
    H = hc.shape[0]
    W = hc.shape[1] - 2
    for k in range(H - 1):
        best = INF
        for y in range(1, W + 1):
            h = hc[k + 1, y]
            m = hc[k, y] + h
            if y > 1:
                d = SQ2 * (hc[k, y - 1] + h)
                m = d if d < m else m
            if y < W:
                d = SQ2 * (hc[k, y + 1] + h)
                m = d if d < m else m
            mc[k, y] = m
            best = m if m < best else best
        bc[k] = best


@njit(**NJIT)
def cross_sites_changed(hc, mc, bc, stale, sz, sy, ns, hrow):
    """Update the crossing bounds after the half costs of sites ``(sz[j], sy[j]), j < ns``
    (padded columns) changed, then ``hrow[z] = sum(bc[z:])`` (``hrow[H-1] = 0``).

    A row minimum is recomputed in full only when the entry that held it increased.
    ``stale`` is an (H - 1,) bool work array (all False on entry and exit).
    """
    H = hc.shape[0]
    W = hc.shape[1] - 2
    for j in range(ns):
        z = sz[j]
        y = sy[j]
        # entries touched: (z - 1, y) [steps into (z, y)] and (z, y - 1 .. y + 1)
        for t in range(4):
            if t == 0:
                k = z - 1
                x = y
            else:
                k = z
                x = y + t - 2
            if k < 0 or k > H - 2 or x < 1 or x > W:
                continue
            h = hc[k + 1, x]
            m = hc[k, x] + h
            if x > 1:
                d = SQ2 * (hc[k, x - 1] + h)
                m = d if d < m else m
            if x < W:
                d = SQ2 * (hc[k, x + 1] + h)
                m = d if d < m else m
            old = mc[k, x]
            mc[k, x] = m
            if m < bc[k]:
                bc[k] = m
            elif m > old and old == bc[k]:
                stale[k] = True
    _rescan_stale_rows(mc, bc, stale, hrow)


@njit(**NJIT)
def _rescan_stale_rows(mc, bc, stale, hrow):
    """The end of :func:`cross_sites_changed` and :func:`cross_sites_changed_once`: each
    stale row's minimum ``bc`` rescanned from ``mc``, then ``hrow`` (the rows' minima summed
    from the top) rebuilt."""
    H = mc.shape[0] + 1
    W = mc.shape[1] - 2
    for k in range(H - 1):
        if stale[k]:
            # four independent minima (min is exact in any order; one chain would wait on
            # the compare-select latency at every entry)
            b0 = INF
            b1 = INF
            b2 = INF
            b3 = INF
            y = 1
            while y + 3 <= W:
                m = mc[k, y]
                b0 = m if m < b0 else b0
                m = mc[k, y + 1]
                b1 = m if m < b1 else b1
                m = mc[k, y + 2]
                b2 = m if m < b2 else b2
                m = mc[k, y + 3]
                b3 = m if m < b3 else b3
                y += 4
            while y <= W:
                m = mc[k, y]
                b0 = m if m < b0 else b0
                y += 1
            b0 = b1 if b1 < b0 else b0
            b2 = b3 if b3 < b2 else b2
            bc[k] = b2 if b2 < b0 else b0
            stale[k] = False
    hrow[H - 1] = 0.0
    for k in range(H - 2, -1, -1):
        hrow[k] = hrow[k + 1] + bc[k]


@njit(**NJIT)
def cross_sites_changed_once(hc, mc, bc, stale, sz, sy, ns, hrow, mark, tag):
    """:func:`cross_sites_changed` computing each touched entry once (same results).

    ``mark`` is an (H - 1, W + 2) int64 work array holding, per entry, the last ``tag`` it
    was recomputed with; ``tag`` must differ from every value in it (e.g. the event number,
    with ``mark`` zeroed once).  A second recomputation of an entry in the same update finds
    the value it stored (all half costs changed before the call), so it can neither lower
    ``bc`` nor raise the entry: skipping it leaves ``mc``, ``bc`` and ``stale`` as they are.
    Refreshing a path and its neighbours touches most entries three to four times.
    """
    H = hc.shape[0]
    W = hc.shape[1] - 2
    for j in range(ns):
        z = sz[j]
        y = sy[j]
        # entries touched: (z - 1, y) [steps into (z, y)] and (z, y - 1 .. y + 1)
        for t in range(4):
            if t == 0:
                k = z - 1
                x = y
            else:
                k = z
                x = y + t - 2
            if k < 0 or k > H - 2 or x < 1 or x > W or mark[k, x] == tag:
                continue
            mark[k, x] = tag
            h = hc[k + 1, x]
            m = hc[k, x] + h
            if x > 1:
                d = SQ2 * (hc[k, x - 1] + h)
                m = d if d < m else m
            if x < W:
                d = SQ2 * (hc[k, x + 1] + h)
                m = d if d < m else m
            old = mc[k, x]
            mc[k, x] = m
            if m < bc[k]:
                bc[k] = m
            elif m > old and old == bc[k]:
                stale[k] = True
    _rescan_stale_rows(mc, bc, stale, hrow)


@njit(**NJIT)
def _extract_tight(g, hc, src, top, yt, pz, py):
    """Path from the source to (top, yt) along tight steps, source first; returns its length.

    A step u -> v is tight when ``g[u] + w(u, v) == g[v]`` bit for bit, with ``w`` computed by
    exactly the expression used when labelling: at the fixpoint the last improvement of every
    labelled site is tight.  Fast path: walk back along tight steps with strictly decreasing
    labels (first in the fixed neighbour order).  If it gets stuck (zero-cost plateaus, where
    labels tie), a breadth-first search over tight steps finds the path with fewest sites.
    """
    z = top
    y = yt
    pz[0] = z
    py[0] = y
    n = 1
    while z != 0 or y != src:
        gv = g[z, y]
        hv = hc[z, y]
        found = False
        for k in range(1, 9):
            z2 = z + DZ[k]
            if z2 < 0 or z2 >= top:
                continue
            y2 = y + DY[k]
            gu = g[z2, y2]
            if gu < gv:
                s = hc[z2, y2] + hv
                if z2 != z and y2 != y:
                    s = SQ2 * s
                if gu + s == gv:
                    z = z2
                    y = y2
                    found = True
                    break
        if not found:
            return _extract_bfs(g, hc, src, top, yt, pz, py)
        pz[n] = z
        py[n] = y
        n += 1
    _reverse(pz, py, n)
    return n


@njit(**NJIT)
def _extract_bfs(g, hc, src, top, yt, pz, py):
    """Breadth-first search over tight steps (ties allowed) from the target to the source."""
    H = g.shape[0]
    Wp = g.shape[1]
    par = np.full(H * Wp, -1, dtype=np.int64)
    queue = np.empty(H * Wp, dtype=np.int64)
    t = top * Wp + yt
    par[t] = t
    queue[0] = t
    head = 0
    tail = 1
    s = src  # flat index of (0, src)
    while head < tail and par[s] < 0:
        v = queue[head]
        head += 1
        z = v // Wp
        y = v - z * Wp
        gv = g[z, y]
        hv = hc[z, y]
        for k in range(1, 9):
            z2 = z + DZ[k]
            if z2 < 0 or z2 >= top:
                continue
            y2 = y + DY[k]
            u = z2 * Wp + y2
            gu = g[z2, y2]
            if par[u] < 0 and gu <= gv:
                w = hc[z2, y2] + hv
                if z2 != z and y2 != y:
                    w = SQ2 * w
                if gu + w == gv:
                    par[u] = v
                    queue[tail] = u
                    tail += 1
    if par[s] < 0:
        return 0
    n = 0
    v = s
    while True:
        z = v // Wp
        pz[n] = z
        py[n] = v - z * Wp
        n += 1
        if v == t:
            break
        v = par[v]
    return n


#: Up/down iterations of :func:`sweep_solve` before the bucket queue takes over.
SWEEPS = 3
#: Buckets of the queue of :func:`_queue_finish`.
QBUCKETS = 256


# length: a numba kernel; the bucket queue's relaxation steps are written out inline, like
# the sweeps of sweep_solve below (per-step helper calls cost speed there).
@njit(**NJIT)
def _queue_finish(hc, hrow, lim, g, rows, qnext, inq):
    """Finish :func:`sweep_solve` by label correcting with an approximate-priority bucket queue.

    Only the steps across rows out of the ranges pending propagation in ``rows`` may still
    lower a label (rows are consistent along themselves after every sweep): those steps are
    relaxed first and the sites they lower seed the queue.  A popped site relaxes its 8
    neighbours (pruned at ``lim - hrow[z]``; top sites are terminal); a neighbour whose label
    drops is queued unless it already is.  Buckets are intervals of tentative distance (a
    dropped label goes to its bucket, or the current one if that is earlier), so the order is
    approximately Dijkstra's;
    the result does not depend on the order: the queue empties only when no step can lower a
    label, the same fixpoint as the sweeps.  ``qnext`` holds the per-site links then the bucket
    heads (all ``-1`` on entry and exit), ``inq`` the in-queue flags (all 0 on entry and exit).
    """
    H = hc.shape[0]
    Wp = hc.shape[1]
    W = Wp - 2
    top = H - 1
    NB = qnext.shape[0] - H * Wp
    hb = H * Wp  # offset of the bucket heads
    # key range of the buckets: from about the smallest pending label to the pruning limit
    lo = INF
    for z in range(top - 1):
        if rows[z, 2] <= rows[z, 3]:
            a = rows[z, 2]
            while a <= rows[z, 3] and g[z, a] == INF:
                a += 1
            if a <= rows[z, 3]:
                v = g[z, a]
                lo = v if v < lo else lo
    if lo == INF:
        lo = 0.0
    width = (lim - lo) / NB
    if not (width > 0.0):
        width = 1.0
    inv = 1.0 / width
    for pi in range(2, 6, 2):
        for z in range(top):
            pa = rows[z, pi]
            pb = rows[z, pi + 1]
            if pa > pb:
                continue
            rows[z, pi] = W + 1
            rows[z, pi + 1] = 0
            n = z + 1 if pi == 2 else z - 1
            if n < 0:
                continue
            limz = lim - hrow[n]
            a = pa - 1 if pa > 1 else 1
            b = pb + 1 if pb < W else W
            for y in range(a, b + 1):
                h = hc[n, y]
                c0 = g[z, y] + (hc[z, y] + h)
                cl = g[z, y - 1] + SQ2 * (hc[z, y - 1] + h)
                cr = g[z, y + 1] + SQ2 * (hc[z, y + 1] + h)
                m = c0 if c0 < cl else cl
                m = m if m < cr else cr
                if m < g[n, y] and m <= limz:
                    g[n, y] = m
                    if y < rows[n, 0]:
                        rows[n, 0] = y
                    if y > rows[n, 1]:
                        rows[n, 1] = y
                    u = n * Wp + y
                    if n < top and inq[u] == 0:
                        x = (m - lo) * inv
                        k = int(x) if x < NB - 1 else NB - 1
                        k = k if k > 0 else 0
                        inq[u] = 1
                        qnext[u] = qnext[hb + k]
                        qnext[hb + k] = u
    cur = 0
    while cur < NB:
        u = qnext[hb + cur]
        if u < 0:
            cur += 1
            continue
        qnext[hb + cur] = qnext[u]
        qnext[u] = -1
        inq[u] = 0
        z = u // Wp
        y = u - z * Wp
        gu = g[z, y]
        hu = hc[z, y]
        for z2 in range(z - 1, z + 2):
            if z2 < 0 or z2 > top:
                continue
            limz = lim - hrow[z2]
            for y2 in range(y - 1, y + 2):
                if y2 < 1 or y2 > W or (z2 == z and y2 == y):
                    continue
                w = hc[z2, y2] + hu
                if z2 != z and y2 != y:
                    w = SQ2 * w
                cand = gu + w
                if cand < g[z2, y2] and cand <= limz:
                    g[z2, y2] = cand
                    if y2 < rows[z2, 0]:
                        rows[z2, 0] = y2
                    if y2 > rows[z2, 1]:
                        rows[z2, 1] = y2
                    v = z2 * Wp + y2
                    if z2 < top and inq[v] == 0:
                        x = (cand - lo) * inv
                        k = int(x) if x < NB - 1 else NB - 1
                        k = k if k > cur else cur
                        inq[v] = 1
                        qnext[v] = qnext[hb + k]
                        qnext[hb + k] = v


# length: a numba kernel; the up/down sweeps are written out by hand because a per-row
# helper cost speed (numba reference counting, measured when the solver was written).
@njit(**NJIT)
def sweep_solve(hc, src, ubound, hrow, g, rows, qnext, inq, pz, py, sweeps=SWEEPS):
    """Exact minimal path by pruned label-correcting row sweeps.

    Parameters
    ----------
    hc : ndarray, shape (H, W + 2)
        Padded half costs (see module docstring).
    src : int
        Padded column of the source in row 0; ``0`` (the pad column) makes every site of row
        0 a source and returns the cost only (``n = 0``): the cheapest crossing of the lattice
        from its bottom row to its top row (used for the strip bounds).
    ubound : float
        Cost of any valid path (or ``inf``).
    hrow : ndarray, shape (H,)
        Lower bound of the cost from any site of row z to the top (e.g. from
        :func:`cross_sites_changed`; zeros are valid).
    g : ndarray, shape (H, W + 2), float64
        Work array; ``inf`` everywhere outside the windows recorded in ``rows`` on entry (the
        first time: all ``inf`` and ``rows[:, 0] = W + 1, rows[:, 1] = 0``); left so.
    rows : ndarray, shape (H, 6), int64
        Work array: per row the labelled window [0, 1] and the column ranges pending
        propagation up [2, 3] and down [4, 5].
    qnext : ndarray, shape (H * (W + 2) + QBUCKETS,), int64
        Work array of the bucket queue: all ``-1`` on entry (the first time), left so.
    inq : ndarray, shape (H * (W + 2),), uint8
        Work array: all 0 on entry (the first time), left so.
    pz, py : ndarray, shape (>= H * W,), int64
        Output: the path's rows and padded columns, source first.
    sweeps : int
        Up/down iterations before the remaining changes are finished by the bucket queue
        (:func:`_queue_finish`); a large value means sweeps only.

    Returns
    -------
    cost : float
        Exact minimal cost (``inf`` with ``n = 0`` only if ``ubound`` is below the optimum).
    n : int
        Number of sites of the path.

    Notes
    -----
    A site of row z is labelled only if its tentative distance g satisfies
    ``g <= ubound * (1 + PRUNE_MARGIN) - hrow[z]``.  Every site of an optimal path has
    ``g + (true cost to the top) <= optimum <= ubound`` and ``hrow[z]`` is at most its true cost
    to the top, so pruning never removes it.  Row z is relaxed from row z - 1 (up pass) or
    z + 1 (down pass) over the columns that changed there, and the changes are propagated along
    the row (right, then left; a scan stops at the first site outside the changed range that it
    does not improve).  Up and down passes alternate until no label changes; then every
    labelled site holds the exact distance restricted to labelled sites, which include an
    optimal path.  Top sites are terminal (a path through the top row has a prefix ending there
    that costs no more).  Labels only improve strictly, candidates are visited in a fixed order,
    and the path is read back along tight steps, so the result is deterministic.  Updates are
    branch-free where the improvement pattern is unpredictable.
    """
    H = hc.shape[0]
    W = hc.shape[1] - 2
    top = H - 1
    for z in range(H):
        for y in range(rows[z, 0], rows[z, 1] + 1):
            g[z, y] = INF
        rows[z, 0] = W + 1
        rows[z, 1] = 0
        rows[z, 2] = W + 1
        rows[z, 3] = 0
        rows[z, 4] = W + 1
        rows[z, 5] = 0
    lim = ubound + ubound * PRUNE_MARGIN
    if not (hrow[0] <= lim):
        return INF, 0
    if src == 0:  # every site of row 0 is a source (strip crossings)
        for y in range(1, W + 1):
            g[0, y] = 0.0
    else:
        g[0, src] = 0.0
    # the source row is processed as if relaxed from an (empty) row below
    first = True
    it = 0
    while True:
        if it == sweeps:
            _queue_finish(hc, hrow, lim, g, rows, qnext, inq)
            break
        it += 1
        changed = False
        for d in range(2):
            if d == 0:
                z = 0 if first else 1
                zend = H
                dz = 1
                pi = 2
            else:
                z = H - 3
                zend = -1
                dz = -1
                pi = 4
            while z != zend:
                limz = lim - hrow[z]
                source = first
                if first:
                    ca = src if src > 0 else 1
                    cb = src if src > 0 else W
                    rb = cb
                    first = False
                else:
                    n = z - dz
                    pa = rows[n, pi]
                    pb = rows[n, pi + 1]
                    if pa > pb:
                        z += dz
                        continue
                    rows[n, pi] = W + 1
                    rows[n, pi + 1] = 0
                    a = pa - 1 if pa > 1 else 1
                    b = pb + 1 if pb < W else W
                    ca = W + 1
                    cb = 0
                    if z < top:
                        # relax row z from row n over [a, b] and propagate along the row to
                        # the right in the same scan (the row is consistent along itself
                        # before, so the left neighbour improves a site only once a change
                        # reached it; the scan stops at the first site beyond [a, b] that it
                        # does not improve); rb: the last site of [a, b] improved
                        rb = 0
                        prev = g[z, a - 1]
                        y = a
                        while y <= W:
                            h = hc[z, y]
                            cand = prev + (hc[z, y - 1] + h)
                            if y <= b:
                                c0 = g[n, y] + (hc[n, y] + h)
                                cl = g[n, y - 1] + SQ2 * (hc[n, y - 1] + h)
                                cr = g[n, y + 1] + SQ2 * (hc[n, y + 1] + h)
                                m = c0 if c0 < cl else cl
                                m = m if m < cr else cr
                                cand = m if m < cand else cand
                            cur = g[z, y]
                            imp = (cand < cur) & (cand <= limz)
                            new = cand if imp else cur
                            g[z, y] = new
                            ca = y if (imp & (y < ca)) else ca
                            cb = y if imp else cb
                            rb = y if (imp & (y <= b)) else rb
                            if (not imp) & (y > b):
                                break
                            prev = new
                            y += 1
                    else:
                        # the top row (terminal sites: no propagation along it); vectorisable:
                        # selects and integer min/max reductions only
                        for y in range(a, b + 1):
                            h = hc[z, y]
                            c0 = g[n, y] + (hc[n, y] + h)
                            cl = g[n, y - 1] + SQ2 * (hc[n, y - 1] + h)
                            cr = g[n, y + 1] + SQ2 * (hc[n, y + 1] + h)
                            m = c0 if c0 < cl else cl
                            m = m if m < cr else cr
                            cur = g[z, y]
                            imp = (m < cur) & (m <= limz)
                            g[z, y] = m if imp else cur
                            ya = y if imp else W + 1
                            yb = y if imp else 0
                            ca = ya if ya < ca else ca
                            cb = yb if yb > cb else cb
                    if ca > cb:
                        z += dz
                        continue
                changed = True
                if z < top:
                    # (branch-free updates: the improvement pattern is unpredictable)
                    a = ca
                    if source:
                        # the source row: propagate right from the sources
                        prev = g[z, a]
                        y = a + 1
                        while y <= W:
                            cand = prev + (hc[z, y - 1] + hc[z, y])
                            cur = g[z, y]
                            imp = (cand < cur) & (cand <= limz)
                            new = cand if imp else cur
                            g[z, y] = new
                            cb = y if (imp & (y > cb)) else cb
                            if (not imp) & (y > rb):
                                break
                            prev = new
                            y += 1
                    # propagate left from the last changed site of the relaxed range (the
                    # sites beyond it were improved from their left: they cannot improve it)
                    prev = g[z, rb]
                    y = rb - 1
                    while y >= 1:
                        cand = prev + (hc[z, y + 1] + hc[z, y])
                        cur = g[z, y]
                        imp = (cand < cur) & (cand <= limz)
                        new = cand if imp else cur
                        g[z, y] = new
                        ca = y if (imp & (y < ca)) else ca
                        if (not imp) & (y < a):
                            break
                        prev = new
                        y -= 1
                    rows[z, 2] = min(rows[z, 2], ca)
                    rows[z, 3] = max(rows[z, 3], cb)
                    if z > 0:
                        rows[z, 4] = min(rows[z, 4], ca)
                        rows[z, 5] = max(rows[z, 5], cb)
                rows[z, 0] = min(rows[z, 0], ca)
                rows[z, 1] = max(rows[z, 1], cb)
                z += dz
        if not changed:
            break
    best = INF
    yt = -1
    for y in range(rows[top, 0], rows[top, 1] + 1):
        if g[top, y] < best:
            best = g[top, y]
            yt = y
    if yt < 0:
        return INF, 0
    if src == 0:
        return best, 0
    n = _extract_tight(g, hc, src, top, yt, pz, py)
    return best, n


# ----------------------------------------------------------------------------------------------
# strip bounds: the cheapest crossing of k consecutive rows, kept valid between recomputations


#: A site's half cost enters a simple path's cost with a factor of at most 2 * sqrt(2) (the
#: steps into and out of it); a change of the half cost by d < 0 lowers any path by <= -C * d.
STRIP_SITE_FACTOR = 2.0 * SQ2


@njit(**NJIT)
def strip_values(hc, kk, pz, py, n, tval, fb, g, rows, qnext, inq, wz, wy):
    """Cheapest way from each row of a strip to the strip's top row, for the strips
    ``[j k, (j + 1) k]`` (``(j + 1) k <= H - 1``) of each strip height ``k = kk[p]``.

    ``tval[p, z]`` (``j k <= z < (j + 1) k``) is the minimum over the sites of row z of the
    cheapest path to row ``(j + 1) k`` that stays inside the strip (rows above the last
    strip: untouched).  Every path from row z to the top contains such a path (from its last
    visit of row z before its first visit of row ``(j + 1) k``), so ``tval[p, z]`` plus a
    bound from row ``(j + 1) k`` bounds it from below.

    Each strip is solved once, backwards: every site of its top row is a source, on the strip
    copied upside down into ``fb`` ((max(kk) + 1, W + 2) work array), with
    :func:`sweep_solve` (``g``, ``rows``, ``qnext``, ``inq``: its work arrays for
    max(kk) + 1 rows; ``wz``/``wy`` unused path buffers).  Labels are pruned only at the cost
    of the strip's crossing by the path ``(pz, py, n)`` (any valid path, e.g. the previous
    event's) re-costed, ``ub``: every site whose cost to the strip top is at most ``ub`` then
    holds it exactly, so a row minimum is exact, or above ``ub`` when no site of the row is
    labelled (``tval = ub`` then).
    """
    H = hc.shape[0]
    Wp = hc.shape[1]
    zero = np.zeros(H)
    for p in range(kk.shape[0]):
        k = kk[p]
        for j in range((H - 1) // k):
            z0 = j * k
            z1 = z0 + k
            i1 = 0
            while pz[i1] != z1:
                i1 += 1
            i0 = i1
            while pz[i0] > z0:
                i0 -= 1
            ub = path_cost_padded(hc, pz[i0:], py[i0:], i1 - i0 + 1)
            for r in range(k + 1):
                for y in range(Wp):
                    fb[r, y] = hc[z1 - r, y]
            sweep_solve(
                fb[: k + 1], 0, ub, zero[: k + 1], g[: k + 1], rows[: k + 1],
                qnext[: (k + 1) * Wp + QBUCKETS], inq[: (k + 1) * Wp], wz, wy,
            )  # fmt: skip
            for r in range(1, k + 1):
                m = ub
                for y in range(rows[r, 0], rows[r, 1] + 1):
                    v = g[r, y]
                    m = v if v < m else m
                tval[p, z1 - r] = m


@njit(**NJIT)
def strip_hrow(bc, kk, tval, rowbud, cbud, hrow):
    """Lower bound of the cost to the top from each row, with the strip values.

    ``hrow[z] = max(bc[z] + hrow[z + 1], max_p (tval[p, z] + B_p(z) + hrow[z1_p]))`` over
    the strip heights ``k = kk[p]`` for which row z lies in a strip ``[j k, z1_p = (j + 1) k]``
    (``z1_p <= H - 1``); ``hrow[H - 1] = 0``.  The path to the strip top and the rest above it
    use disjoint steps.  ``B_p(z) = sum(rowbud[z : z1_p + 1]) <= 0`` is the largest decrease
    of any such path since ``tval`` was computed (``rowbud[r]``: ``STRIP_SITE_FACTOR`` times
    the sum over row r of ``min(0, hc - hc_at_computation)``).  ``cbud``: (H + 1,) work
    array.  Returns the row-only bound ``sum(bc)`` of row 0.  (``hrow`` and ``cbud`` may be
    longer than H and H + 1.)
    """
    H = bc.shape[0] + 1
    cbud[H] = 0.0
    for z in range(H - 1, -1, -1):
        cbud[z] = cbud[z + 1] + rowbud[z]
    hrow[H - 1] = 0.0
    hb = 0.0
    for z in range(H - 2, -1, -1):
        hb += bc[z]
        v = hrow[z + 1] + bc[z]
        for p in range(kk.shape[0]):
            k = kk[p]
            z1 = (z // k + 1) * k
            if z1 <= H - 1:
                t = tval[p, z] + (cbud[z] - cbud[z1 + 1])
                if t > 0.0:
                    t += hrow[z1]
                    v = t if t > v else v
        hrow[z] = v
    return hb


# ----------------------------------------------------------------------------------------------
# plain binary-heap Dijkstra (the speed baseline; exact)


@njit(**NJIT)
def _heap_push(hk, hv, size, key, val):
    i = size
    hk[i] = key
    hv[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] > hk[i] or (hk[p] == hk[i] and hv[p] > hv[i]):
            t = hk[p]
            hk[p] = hk[i]
            hk[i] = t
            u = hv[p]
            hv[p] = hv[i]
            hv[i] = u
            i = p
        else:
            break
    return size + 1


@njit(**NJIT)
def _heap_pop(hk, hv, size):
    key = hk[0]
    val = hv[0]
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    i = 0
    while True:
        lft = 2 * i + 1
        if lft >= size:
            break
        c = lft
        rgt = lft + 1
        if rgt < size and (hk[rgt] < hk[lft] or (hk[rgt] == hk[lft] and hv[rgt] < hv[lft])):
            c = rgt
        if hk[c] < hk[i] or (hk[c] == hk[i] and hv[c] < hv[i]):
            t = hk[c]
            hk[c] = hk[i]
            hk[i] = t
            u = hv[c]
            hv[c] = hv[i]
            hv[i] = u
            i = c
        else:
            break
    return key, val, size


@njit(**NJIT)
def dijkstra_solve(hc, src, g, pred, done, hk, hv, pz, py):
    """Plain Dijkstra with a binary heap (lazy deletion), stopping at the first top-row pop.

    Same conventions as :func:`sweep_solve`; ``g`` and ``pred`` are (H, W + 2) work arrays
    (fully reset here), ``done`` an (H, W + 2) uint8 work array, ``hk``/``hv`` heap arrays of
    length >= 8 * H * W + 1.  Ties in the heap are broken by the site index.
    """
    H = hc.shape[0]
    Wp = hc.shape[1]
    W = Wp - 2
    top = H - 1
    for z in range(H):
        for y in range(Wp):
            g[z, y] = INF
            done[z, y] = 0
    g[0, src] = 0.0
    pred[0, src] = 0
    size = _heap_push(hk, hv, 0, 0.0, src)
    while size > 0:
        d, v, size = _heap_pop(hk, hv, size)
        z = v // Wp
        y = v - z * Wp
        if done[z, y]:
            continue
        done[z, y] = 1
        if z == top:
            n = _extract(pred, z, y, pz, py)
            return d, n
        hz = hc[z, y]
        for k in range(1, 9):
            # neighbour (z2, y2) whose predecessor would be (z, y): code k means pred offset
            z2 = z - DZ[k]
            y2 = y - DY[k]
            if z2 < 0 or z2 > top or y2 < 1 or y2 > W or done[z2, y2]:
                continue
            s = hz + hc[z2, y2]
            if DZ[k] != 0 and DY[k] != 0:
                s = SQ2 * s
            nd = d + s
            if nd < g[z2, y2]:
                g[z2, y2] = nd
                pred[z2, y2] = k
                size = _heap_push(hk, hv, size, nd, z2 * Wp + y2)
    return INF, 0
