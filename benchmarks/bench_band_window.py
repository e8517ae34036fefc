"""Diagnostics of the exact solver's pruning: window sizes and bounds vs H (not a timing).

Run with ``splitbottom bench band_window [--quick] [--H 100 200]``.

Replays the band model's event loop (refresh of the path, P_p = G(1.5, 0.85), P_r = G(0.8, 0.2),
W = 4H; numpy's generator, so not the realizations of ``bandmodel.run``) with the solver's own
kernels, the strip bounds maintained exactly as ``bandmodel._events.run_chunk`` does.  For the
events 4H .. 6H it prints the pruned window (sites labelled by the solve) with the strip bounds
and with the row-crossing bound only on the same fields, ``h(0)`` as a fraction of the optimum
for both, the number and CPU cost of the strip recomputations (over the whole run) and the
median ``h(0)`` of the solves right after one.  The documentation's figures on the
window and the bound come from this script; they are also written as JSON under
``benchmarks/results/`` (see ``_results.py``).
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import truncnorm

from bandmodel import _events, _path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402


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


class _Replay:
    """State of the replayed event loop: the field, the bounds and the solver's work arrays."""

    def __init__(self, H, seed):
        self.H, self.W = H, 4 * H
        W, Wp = self.W, self.W + 2
        self.rng = np.random.default_rng(seed)
        self.fac = np.repeat(((H - np.arange(H) - 0.5) / 2.0)[:, None], W, axis=1)
        self.hc = np.zeros((H, Wp))
        self.hc[:, 1:-1] = _draw(self.rng, 1.5, 0.85, H * W).reshape(H, W) * self.fac
        self.src = W // 2 + 1
        self.kk = _events.strip_heights(H)
        K = int(self.kk.max()) if len(self.kk) else 1
        self.mc = np.zeros((H - 1, Wp))
        self.bc = np.zeros(H - 1)
        _path.cross_init(self.hc, self.mc, self.bc)
        self.stale = np.zeros(H - 1, dtype=np.bool_)
        self.hrow = np.zeros(H)
        self.hrow_only = np.zeros(H)
        self.work = _work(H, W)
        self.work2 = _work(H, W)
        self.swork = _work(K + 1, W)[:4]
        self.fb = np.empty((K + 1, Wp))
        self.tval = np.zeros((len(self.kk), H))
        self.rowbud = np.zeros(H)
        self.cbud = np.empty(H + 1)
        self.sref = self.hc.copy()
        self.last, self.gap, self.gain0 = -1, _events.STRIP_MIN_EVENTS, 0.0
        self.prev = None
        self.t_rec, self.fresh, self.out = [], [], []

    def upper_bound(self):
        """Cost of a valid path: the vertical one, the previous path or the directed one."""
        hc, src, pz, py = self.hc, self.src, self.work[4], self.work[5]
        _path.cross_sites_changed(hc, self.mc, self.bc, self.stale, pz, py, 0, self.hrow_only)
        ub = _path.vertical_cost(hc, src)
        if self.prev is not None:
            return min(ub, _path.path_cost_padded(hc, self.prev[0], self.prev[1],
                                                  len(self.prev[0])))
        return min(ub, _path.directed_cost(hc, src, np.empty((2, self.W + 2))))

    def strips(self, n):
        """Recompute the strip bounds when they are due (as ``_events.run_chunk`` does)."""
        kk = self.kk
        hb0 = (_path.strip_hrow(self.bc, kk, self.tval, self.rowbud, self.cbud, self.hrow)
               if len(kk) else 0.0)  # fmt: skip
        due = self.last < 0 or n - self.last >= _events.STRIP_RENEW_EVENTS
        if not due and len(kk) and self.hrow[0] - hb0 < _events.STRIP_KEEP * self.gain0:
            if n - self.last >= self.gap:
                due = True
                if n - self.last < 2 * self.gap:
                    self.gap = min(2 * self.gap, _events.STRIP_MAX_EVENTS)
                else:
                    self.gap = max(self.gap // 2, _events.STRIP_MIN_EVENTS)
        if len(kk) and self.prev is not None and due:
            pz, py = self.work[4], self.work[5]
            t = time.process_time()
            _path.strip_values(self.hc, kk, self.prev[0], self.prev[1], len(self.prev[0]),
                               self.tval, self.fb, *self.swork, pz, py)  # fmt: skip
            self.t_rec.append(time.process_time() - t)
            self.sref[:] = self.hc
            self.rowbud[:] = 0.0
            hb0 = _path.strip_hrow(self.bc, kk, self.tval, self.rowbud, self.cbud, self.hrow)
            self.gain0 = self.hrow[0] - hb0
            self.last = n
        if not len(kk):
            self.hrow[:] = self.hrow_only

    def event(self, n, record):
        """Solve event ``n`` (and, when ``record``, the same field with the row bound only),
        then refresh the path's sites."""
        ub = self.upper_bound()
        self.strips(n)
        g, _, _, _, pz, py = self.work
        cost, npath = _path.sweep_solve(self.hc, self.src, ub, self.hrow, *self.work)
        if self.last == n:
            self.fresh.append(self.hrow[0] / cost)
        if record:
            g2 = self.work2[0]
            _path.sweep_solve(self.hc, self.src, ub, self.hrow_only, *self.work2)
            self.out.append((np.isfinite(g).sum(), np.isfinite(g2).sum(), self.hrow[0] / cost,
                             self.hrow_only[0] / cost))  # fmt: skip
        zz = pz[:npath].copy()
        yy = py[:npath].copy()
        new = _draw(self.rng, 0.8, 0.2, npath) * self.fac[zz, yy - 1]
        for z, y, v in zip(zz, yy, new, strict=True):
            if len(self.kk):
                _events._budget(self.rowbud, self.sref, self.hc, z, y, v)
            self.hc[z, y] = v
        _path.cross_sites_changed(self.hc, self.mc, self.bc, self.stale, zz, yy, npath,
                                  self.hrow_only)  # fmt: skip
        self.prev = (zz, yy)


def diagnose(H, seed=1, quick=False):
    """Window sizes and bounds of the events 4H .. 6H (quick: 10 .. 14) of one replay."""
    rep = _Replay(H, seed)
    T0, T1 = (4 * H, 6 * H) if not quick else (10, 14)
    for n in range(1, T1 + 1):
        rep.event(n, n > T0)
    a = np.array(rep.out)
    t_rec, fresh = rep.t_rec, rep.fresh
    return dict(
        H=H, heights=[int(k) for k in rep.kk],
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
    started = datetime.datetime.now(datetime.UTC)
    Hs = args.H or ((50,) if args.quick else (50, 100, 200))
    print("pruned window (labelled sites) and h(0)/optimum, events 4H..6H, refresh of the path")
    print(f"   {'H':>4} {'strip heights':>18} {'window':>8} {'% area':>7} {'rows only':>10} "
          f"{'h0/opt':>7} {'rows only':>10} {'recomputes':>11} {'ms each':>8} "
          f"{'h0/opt after one':>17}")  # fmt: skip
    rows = []
    for H in Hs:
        d = diagnose(H, quick=args.quick)
        rows.append({**d, "window_percent_area": 100 * d["window"] / (4 * H * H)})
        print(f"   {H:>4} {str(d['heights']):>18} {d['window']:>8.0f} "
              f"{100 * d['window'] / (4 * H * H):>6.1f}% {d['window_rows']:>10.0f} "
              f"{d['h0']:>7.2f} {d['h0_rows']:>10.2f} {d['recomputes']:>11} "
              f"{d['recompute_ms']:>8.1f} {d['h0_fresh']:>17.2f}")  # fmt: skip
    path = write_result("band_window", {"window": rows}, args=args, quick=args.quick,
                        started=started)
    print(f"results: {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    main()
