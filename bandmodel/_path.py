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

from bandmodel._config import NJIT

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
    # reverse in place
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
    return n


@njit(**NJIT)
def _hscan(g, hc, pred, z, a, b, W, lim):
    """Propagate the changes of row z in columns [a, b] along the row (both directions).

    Returns the extended range of changed columns.  Stops once a site is not improved and lies
    outside [a, b]: nothing beyond it can change (non-negative weights).
    """
    nb = b
    y = a + 1
    while y <= W:
        cand = g[z, y - 1] + (hc[z, y - 1] + hc[z, y])
        if cand < g[z, y] and cand <= lim:
            g[z, y] = cand
            pred[z, y] = 4
            if y > nb:
                nb = y
        elif y > b:
            break
        y += 1
    na = a
    y = b - 1
    while y >= 1:
        cand = g[z, y + 1] + (hc[z, y + 1] + hc[z, y])
        if cand < g[z, y] and cand <= lim:
            g[z, y] = cand
            pred[z, y] = 5
            if y < na:
                na = y
        elif y < a:
            break
        y -= 1
    return na, nb


@njit(**NJIT)
def _vrelax(g, hc, pred, z, n, a, b, lim, kl, k0, kr):
    """Relax row z from the neighbouring row n over columns [a, b]; returns changed range."""
    ca = b + 1
    cb = a - 1
    for y in range(a, b + 1):
        hz = hc[z, y]
        best = g[n, y] + (hc[n, y] + hz)
        code = k0
        cl = g[n, y - 1] + SQ2 * (hc[n, y - 1] + hz)
        if cl < best:
            best = cl
            code = kl
        cr = g[n, y + 1] + SQ2 * (hc[n, y + 1] + hz)
        if cr < best:
            best = cr
            code = kr
        if best < g[z, y] and best <= lim:
            g[z, y] = best
            pred[z, y] = code
            if y < ca:
                ca = y
            cb = y
    return ca, cb


@njit(**NJIT)
def sweep_solve(hc, src, ubound, g, pred, rows, pz, py):
    """Exact minimal path by pruned label-correcting row sweeps.

    Parameters
    ----------
    hc : ndarray, shape (H, W + 2)
        Padded half costs (see module docstring).
    src : int
        Padded column of the source in row 0.
    ubound : float
        Cost of any valid path (or ``inf``).  Sites whose tentative distance exceeds
        ``ubound * (1 + PRUNE_MARGIN)`` are never labelled: every site of an optimal path has
        distance <= optimum <= ubound, so pruning cannot change the result.
    g : ndarray, shape (H, W + 2), float64
        Work array; must be ``inf`` everywhere outside the windows recorded in ``rows`` on
        entry (call with all-``inf`` and ``rows[:, 0] = W + 1, rows[:, 1] = 0`` the first time);
        left in the same state for the next call.
    pred : ndarray, shape (H, W + 2), int8
        Work array of predecessor direction codes.
    rows : ndarray, shape (H, 6), int64
        Work array: per row the labelled window ``[lo, hi]`` and the pending ranges to
        propagate up and down.
    pz, py : ndarray, shape (>= H * W,), int64
        Output: the path's rows and padded columns, source first.

    Returns
    -------
    cost : float
        Exact minimal cost.
    n : int
        Number of sites of the path.

    Notes
    -----
    Label-correcting: row z is relaxed from row z-1 (up pass) or z+1 (down pass) over the
    columns that changed there, then the changes are propagated along the row to the right and
    left.  Up and down passes alternate until no label changes: then every labelled site holds
    the exact distance restricted to paths through labelled sites, and every site of an optimal
    path is labelled (it is within the bound).  Top-row sites are terminal: they are never
    relaxed from (any path through the top row has a prefix ending there that costs no more).
    Ties are broken deterministically (strict improvement only; candidates in a fixed order).
    The predecessor graph is acyclic even with zero-cost steps because labels only improve
    strictly, so the path is simple.
    """
    H = hc.shape[0]
    W = hc.shape[1] - 2
    top = H - 1
    # reset the previous windows
    for z in range(H):
        lo = rows[z, 0]
        hi = rows[z, 1]
        for y in range(lo, hi + 1):
            g[z, y] = INF
        rows[z, 0] = W + 1
        rows[z, 1] = 0
        rows[z, 2] = W + 1
        rows[z, 3] = 0
        rows[z, 4] = W + 1
        rows[z, 5] = 0
    lim = ubound + ubound * PRUNE_MARGIN
    g[0, src] = 0.0
    pred[0, src] = 0
    a, b = _hscan(g, hc, pred, 0, src, src, W, lim)
    rows[0, 0] = a
    rows[0, 1] = b
    rows[0, 2] = a
    rows[0, 3] = b
    while True:
        changed = False
        # up pass: row z from row z-1
        for z in range(1, H):
            pa = rows[z - 1, 2]
            pb = rows[z - 1, 3]
            if pa > pb:
                continue
            rows[z - 1, 2] = W + 1
            rows[z - 1, 3] = 0
            a = pa - 1 if pa > 1 else 1
            b = pb + 1 if pb < W else W
            ca, cb = _vrelax(g, hc, pred, z, z - 1, a, b, lim, 1, 2, 3)
            if ca > cb:
                continue
            changed = True
            if z < top:
                ca, cb = _hscan(g, hc, pred, z, ca, cb, W, lim)
                if ca < rows[z, 2]:
                    rows[z, 2] = ca
                if cb > rows[z, 3]:
                    rows[z, 3] = cb
                if ca < rows[z, 4]:
                    rows[z, 4] = ca
                if cb > rows[z, 5]:
                    rows[z, 5] = cb
            if ca < rows[z, 0]:
                rows[z, 0] = ca
            if cb > rows[z, 1]:
                rows[z, 1] = cb
        # down pass: row z from row z+1 (the top row is terminal, never a source)
        for z in range(H - 3, -1, -1):
            pa = rows[z + 1, 4]
            pb = rows[z + 1, 5]
            if pa > pb:
                continue
            rows[z + 1, 4] = W + 1
            rows[z + 1, 5] = 0
            a = pa - 1 if pa > 1 else 1
            b = pb + 1 if pb < W else W
            ca, cb = _vrelax(g, hc, pred, z, z + 1, a, b, lim, 6, 7, 8)
            if ca > cb:
                continue
            changed = True
            ca, cb = _hscan(g, hc, pred, z, ca, cb, W, lim)
            if ca < rows[z, 2]:
                rows[z, 2] = ca
            if cb > rows[z, 3]:
                rows[z, 3] = cb
            if z > 0:
                if ca < rows[z, 4]:
                    rows[z, 4] = ca
                if cb > rows[z, 5]:
                    rows[z, 5] = cb
            if ca < rows[z, 0]:
                rows[z, 0] = ca
            if cb > rows[z, 1]:
                rows[z, 1] = cb
        if not changed:
            break
    # pending-down of rows near the bottom that were never consumed: clear (row 0 has none)
    best = INF
    yt = -1
    for y in range(rows[top, 0], rows[top, 1] + 1):
        if g[top, y] < best:
            best = g[top, y]
            yt = y
    if yt < 0:
        # only possible when ubound is below the optimum (an invalid bound): no path labelled
        return INF, 0
    n = _extract(pred, top, yt, pz, py)
    return best, n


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
