"""Diagnostics of the exact solver's pruning: window sizes and bounds vs H (not a timing).

Run with ``splitbottom bench band_window [--quick] [--H 100 200]``.

Replays the band model's event loop (refresh of the path, P_p = G(1.5, 0.85), P_r = G(0.8, 0.2),
W = 4H; numpy's generator, so not the realizations of ``bandmodel.run``) with the solver's own
kernels, the strip bounds maintained exactly as ``bandmodel._events.run_chunk`` does.  For the
events 4H .. 6H it prints the pruned window (sites labelled by the solve) with the strip bounds
and with the row-crossing bound only on the same fields, ``h(0)`` as a fraction of the optimum
for both, the number and CPU cost of the strip recomputations (over the whole run) and the
median ``h(0)`` of the solves right after one.  The README's figures on the
window and the bound come from this script.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.stats import truncnorm

from bandmodel import _events, _path


def _work(H, W):
    Wp = W + 2
    rows = np.empty((H, 6), dtype=np.int64)
    rows[:, 0] = W + 1
    rows[:, 1] = 0
    return (
        np.full((H, Wp), np.inf),
        rows,
        np.full(H * Wp + _path.QBUCKETS, -1, dtype=np.int64),
        np.zeros(H * Wp, dtype=np.uint8),
        np.empty(H * W, dtype=np.int64),
        np.empty(H * W, dtype=np.int64),
    )


def _draw(rng, m, s, n):
    return truncnorm.rvs(-m / s, np.inf, loc=m, scale=s, size=n, random_state=rng)


def diagnose(H, seed=1, quick=False):
    W = 4 * H
    Wp = W + 2
    rng = np.random.default_rng(seed)
    fac = np.repeat(((H - np.arange(H) - 0.5) / 2.0)[:, None], W, axis=1)
    hc = np.zeros((H, Wp))
    hc[:, 1:-1] = _draw(rng, 1.5, 0.85, H * W).reshape(H, W) * fac
    src = W // 2 + 1
    kk = _events.strip_heights(H)
    K = int(kk.max()) if len(kk) else 1
    mc = np.zeros((H - 1, Wp))
    bc = np.zeros(H - 1)
    _path.cross_init(hc, mc, bc)
    stale = np.zeros(H - 1, dtype=np.bool_)
    hrow = np.zeros(H)
    hrow_only = np.zeros(H)
    g, rows, qn, inq, pz, py = _work(H, W)
    g2, rows2, qn2, inq2, pz2, py2 = _work(H, W)
    sg, srows, sq, sinq, _, _ = _work(K + 1, W)
    fb = np.empty((K + 1, Wp))
    tval = np.zeros((len(kk), H))
    rowbud = np.zeros(H)
    cbud = np.empty(H + 1)
    sref = hc.copy()
    last, gap, gain0 = -1, _events.STRIP_MIN_EVENTS, 0.0
    prev = None
    t_rec = []
    fresh = []
    out = []
    T0, T1 = (4 * H, 6 * H) if not quick else (10, 14)
    for n in range(1, T1 + 1):
        _path.cross_sites_changed(hc, mc, bc, stale, pz, py, 0, hrow_only)
        ub = _path.vertical_cost(hc, src)
        if prev is not None:
            ub = min(ub, _path.path_cost_padded(hc, prev[0], prev[1], len(prev[0])))
        else:
            ub = min(ub, _path.directed_cost(hc, src, np.empty((2, Wp))))
        hb0 = _path.strip_hrow(bc, kk, tval, rowbud, cbud, hrow) if len(kk) else 0.0
        due = last < 0 or n - last >= _events.STRIP_RENEW_EVENTS
        if not due and len(kk) and hrow[0] - hb0 < _events.STRIP_KEEP * gain0:
            if n - last >= gap:
                due = True
                if n - last < 2 * gap:
                    gap = min(2 * gap, _events.STRIP_MAX_EVENTS)
                else:
                    gap = max(gap // 2, _events.STRIP_MIN_EVENTS)
        if len(kk) and prev is not None and due:
            t = time.process_time()
            _path.strip_values(hc, kk, prev[0], prev[1], len(prev[0]), tval, fb, sg, srows, sq,
                               sinq, pz, py)  # fmt: skip
            t_rec.append(time.process_time() - t)
            sref[:] = hc
            rowbud[:] = 0.0
            hb0 = _path.strip_hrow(bc, kk, tval, rowbud, cbud, hrow)
            gain0 = hrow[0] - hb0
            last = n
        if not len(kk):
            hrow[:] = hrow_only
        cost, npath = _path.sweep_solve(hc, src, ub, hrow, g, rows, qn, inq, pz, py)
        if last == n:
            fresh.append(hrow[0] / cost)
        if n > T0:
            _path.sweep_solve(hc, src, ub, hrow_only, g2, rows2, qn2, inq2, pz2, py2)
            out.append((np.isfinite(g).sum(), np.isfinite(g2).sum(), hrow[0] / cost,
                        hrow_only[0] / cost))  # fmt: skip
        zz = pz[:npath].copy()
        yy = py[:npath].copy()
        new = _draw(rng, 0.8, 0.2, npath) * fac[zz, yy - 1]
        for z, y, v in zip(zz, yy, new, strict=True):
            if len(kk):
                _events._budget(rowbud, sref, hc, z, y, v)
            hc[z, y] = v
        _path.cross_sites_changed(hc, mc, bc, stale, zz, yy, npath, hrow_only)
        prev = (zz, yy)
    a = np.array(out)
    return dict(
        H=H, heights=[int(k) for k in kk],
        window=np.median(a[:, 0]), window_rows=np.median(a[:, 1]),
        h0=np.median(a[:, 2]), h0_rows=np.median(a[:, 3]), recomputes=len(t_rec),
        h0_fresh=float(np.median(fresh)) if fresh else float("nan"),
        recompute_ms=1e3 * float(np.mean(t_rec)) if t_rec else float("nan"),
    )  # fmt: skip


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny lattices (smoke test)")
    ap.add_argument("--H", type=int, nargs="+", default=None, help="lattice heights")
    args = ap.parse_args(argv)
    Hs = args.H or ((50,) if args.quick else (50, 100, 200))
    print("pruned window (labelled sites) and h(0)/optimum, events 4H..6H, refresh of the path")
    print(f"   {'H':>4} {'strip heights':>18} {'window':>8} {'% area':>7} {'rows only':>10} "
          f"{'h0/opt':>7} {'rows only':>10} {'recomputes':>11} {'ms each':>8} "
          f"{'h0/opt after one':>17}")  # fmt: skip
    for H in Hs:
        d = diagnose(H, quick=args.quick)
        print(f"   {H:>4} {str(d['heights']):>18} {d['window']:>8.0f} "
              f"{100 * d['window'] / (4 * H * H):>6.1f}% {d['window_rows']:>10.0f} "
              f"{d['h0']:>7.2f} {d['h0_rows']:>10.2f} {d['recomputes']:>11} "
              f"{d['recompute_ms']:>8.1f} {d['h0_fresh']:>17.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
