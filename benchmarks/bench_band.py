"""Benchmark of the band model: exact minimal paths per second, H scaling, run time vs error.

Run with ``splitbottom bench band [--quick] [--threads N]`` (or directly with python).

1. Throughput for H = 30, W = 120, P_p = G(1.5, 0.85), P_r = G(0.8, 0.2) on all numba threads:
   the fast exact solver (``solver="exact"``, pruned row sweeps) next to a plain binary-heap
   Dijkstra written in numba (``solver="dijkstra"``), both inside the same event loop (draws,
   refresh, bookkeeping included), so "paths/s" is events/s of the whole model.  Every run
   starts from the prepared state (the transient is included).  Both solvers are exact: the
   script checks that they give the same costs on a common run.
2. Time per event vs H from 10 to 200 (W = 4H), from the difference of runs with T and 2T
   events (preparation and the first events excluded), normalised by the lattice area.
3. Run time vs error of the w(γ) curve: the erf width w at a common γ grid against a large
   reference ensemble, as a function of R.  There is no inexact solver option (both solvers
   are exact and give identical results), so R is the only accuracy knob.

Wall-clock figures depend on what else runs on the machine: the load average is printed, and
so is the CPU time per path (per-core efficiency, less sensitive to other users).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
import warnings

import numba
import numpy as np

from bandmodel import BandParams, run


def timed(p, seed=0):
    """Wall and process CPU time of ``run(p, seed)``."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = run(p, seed=seed)
    return time.perf_counter() - t0, time.process_time() - c0, res


def throughput(quick):
    base = BandParams(H=30, W=120, m_p=1.5, sigma_p=0.85, m_r=0.8, sigma_r=0.2)
    # compile (numba cache) and check that both solvers agree on a common run
    a = run(dataclasses.replace(base, R=4, T=60), seed=1)
    b = run(dataclasses.replace(base, R=4, T=60, solver="dijkstra"), seed=1)
    same = np.allclose(a.path_cost, b.path_cost, rtol=1e-9, atol=0)
    R, T = (16, 100) if quick else (256, 2000)
    Rd, Td = (8, 50) if quick else (64, 500)
    wall, cpu, _ = timed(dataclasses.replace(base, R=R, T=T), seed=2)
    wall_d, cpu_d, _ = timed(dataclasses.replace(base, R=Rd, T=Td, solver="dijkstra"), seed=2)
    n, nd = R * T, Rd * Td
    rate, rate_d = n / wall, nd / wall_d
    print("1. exact minimal paths per second, H=30, W=120, P_p=G(1.5,0.85), P_r=G(0.8,0.2)")
    print(f"   numba threads: {numba.get_num_threads()}, load average: {os.getloadavg()[0]:.2f}")
    print(f"   {'solver':<26} {'R x T':>12} {'paths/s':>10} {'CPU us/path':>12}")
    print(
        f"   {'exact (pruned sweeps)':<26} {f'{R}x{T}':>12} {rate:>10,.0f} {cpu / n * 1e6:>12.2f}"
    )
    print(
        f"   {'dijkstra (binary heap)':<26} {f'{Rd}x{Td}':>12} {rate_d:>10,.0f} "
        f"{cpu_d / nd * 1e6:>12.2f}"
    )
    print(f"   speed-up: {rate / rate_d:.1f}x wall, {(cpu_d / nd) / (cpu / n):.1f}x CPU")
    print(f"   solvers agree on a common run (60 events x 4): {same}")
    print()
    return rate, rate_d


def scaling(quick):
    """CPU time per event (per core) after a warm-up of 4H events, vs H (W = 4H).

    One run per H; the progress callback after every 5 events gives the process CPU time per
    chunk, and the median over the chunks after the warm-up is robust to other users' load.
    """
    Hs = (10, 20) if quick else (10, 20, 30, 50, 100, 200)
    R = numba.get_num_threads()
    print("2. time per event vs H (W = 4H), exact solver, events after a warm-up of 4H events")
    print(
        f"   {'H':>5} {'W':>5} {'events':>7} {'CPU us/event':>13} {'ns/event/site':>14} "
        f"{'rel. to H=10':>13}"
    )
    first = None
    for H in Hs:
        T1 = 4 * H if not quick else 10
        n = max(100, 2 * H) if not quick else 10
        stamps = []
        run(
            BandParams(H=H, R=R, T=T1 + n),
            seed=3,
            chunk=5,
            progress=lambda k, stamps=stamps: stamps.append((k, time.process_time())),
        )
        k, t = np.array(stamps).T
        keep = k > R * T1
        per = float(np.median(np.diff(t[keep]) / np.diff(k[keep])))
        per_site = per / (H * 4 * H)
        first = first or per_site
        print(
            f"   {H:>5} {4 * H:>5} {n:>7} {per * 1e6:>13.1f} {per_site * 1e9:>14.2f} "
            f"{per_site / first:>13.2f}"
        )
    print("   (median CPU time of all threads per event; a constant last column = growth with")
    print("   the lattice area)")
    print()


def wgamma_error(quick):
    from analysis.band import BandRun

    H, T = (10, 60) if quick else (30, 400)
    R_ref = 64 if quick else 4096
    Rs = (4, 16) if quick else (16, 64, 256, 1024)
    seeds = (11,) if quick else (11, 12, 13)
    base = BandParams(H=H, T=T)

    def curve(res):
        with warnings.catch_warnings():
            # short quick runs are not stationary; the table is then only a smoke test
            warnings.simplefilter("ignore")
            df = BandRun(res, res.params).wgamma(n_log=30)
        df = df[df["fit_ok"]]
        return df["gamma"].to_numpy(), df["w_lattice"].to_numpy(), df.attrs

    wall_ref, _, ref = timed(dataclasses.replace(base, R=R_ref), seed=999)
    g_ref, w_ref, attrs = curve(ref)
    w_s = float(attrs["w_stationary_lattice"])
    order = np.argsort(g_ref)
    g_ref, w_ref = g_ref[order], w_ref[order]
    grid = np.geomspace(max(g_ref[0], 1e-3), g_ref[-1], 25)
    w_grid = np.interp(grid, g_ref, w_ref)
    print(
        f"3. run time vs error of w(gamma), H={H}, T={T}; reference R={R_ref} "
        f"({wall_ref:.1f} s), w_stationary={w_s:.2f}"
    )
    print(
        "   error = RMS over a log grid in gamma of |w_R - w_ref| / w_stationary, mean over seeds"
    )
    print(f"   {'solver':<10} {'R':>6} {'wall s':>8} {'RMS error':>10}")
    for R in Rs:
        errs, walls = [], []
        for s in seeds:
            wall, _, res = timed(dataclasses.replace(base, R=R), seed=s)
            g, w, _ = curve(res)
            o = np.argsort(g)
            wi = np.interp(grid, g[o], w[o])
            errs.append(np.sqrt(np.mean((wi - w_grid) ** 2)) / w_s)
            walls.append(wall)
        print(f"   {'exact':<10} {R:>6} {np.mean(walls):>8.2f} {np.mean(errs):>10.4f}")
    print("   (no inexact solver exists: 'dijkstra' is exact too and gives the same curves)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    args = ap.parse_args(argv)
    if args.threads:
        numba.set_num_threads(args.threads)
    throughput(args.quick)
    scaling(args.quick)
    wgamma_error(args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
