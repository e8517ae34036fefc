"""Benchmark of the band model: exact minimal paths per second, H scaling, run time vs error.

Run with ``splitbottom bench band [--quick] [--threads N]`` (or directly with python).

1. Throughput for H = 30, W = 120, P_p = G(1.5, 0.85), P_r = G(0.8, 0.2) on all numba threads:
   the fast exact solver (``solver="exact"``, pruned row sweeps finished by a bucket queue)
   next to a plain binary-heap Dijkstra written in numba (``solver="dijkstra"``), both inside
   the same event loop (draws, refresh, bookkeeping included), so "paths/s" is events/s of the
   whole model; also the exact solver on 1 thread.  Every run starts from the prepared state
   (the transient is included); the three runs are repeated interleaved and the best of each
   kept.  The CPU seconds of each numba thread (from /proc) show whether all threads worked,
   and the CPU time per path with 2 threads against 1 thread shows the parallel overhead
   (false sharing, memory bandwidth).  Both solvers are exact: the script checks that they give
   the same costs on a common run.
2. CPU time per event vs H from 10 to 200 (W = 4H): one run per H with a progress report every
   max(5, 2000 // H) events, median over the reports after a warm-up of 4H events, normalised
   by the area.  From H = 48 on (from H = 28 with one full-height strip, refresh ``path``), the
   solver also prunes with the strip bounds (``bandmodel._path.strip_values``); the baseline
   next to it is the same run with the row-crossing bound only (strip bounds switched off),
   interleaved, best of the repeats; with ``--baseline``, that tree's band model on the same runs
   (interleaved, best of the repeats) and its growth exponent.
3. Run time vs error of the w(γ) curve: the erf width w at a common γ grid against a large
   reference ensemble, as a function of R.  There is no inexact solver option (both solvers
   are exact and give identical results), so R is the only accuracy knob.
4. The calibration's own runs (H = 4 .. 15, refresh ``path+neighbours``, R = 256): CPU and
   wall time per event, beside ``--baseline``'s kernel (``--only calibration`` runs it alone).

Every run refreshes the path only (``refresh = "path"``, :data:`REFRESH`): the model's default
until it became ``"path+neighbours"``, kept here so that the recorded results stay comparable
(``--refresh path+neighbours`` measures the new default).

Wall-clock figures depend on what else runs on the machine: the load average is printed, and
so is the CPU time per path (per-core efficiency, less sensitive to other users).  Every
printed figure is also written as JSON under ``benchmarks/results/`` (see ``_results.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib
import os
import sys
import time
import warnings
from pathlib import Path

import numba
import numpy as np

from bandmodel import BandParams, run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

#: Refresh mode of every run (``--refresh``); ``path`` keeps the recorded results comparable.
REFRESH = "path"


#: Another tree's band model (``--baseline``), timed beside this one in sections 1, 2, 4.
BASELINE = None


def timed(p, seed=0, mod=None):
    """Wall and process CPU time of ``run(p, seed)`` (of module ``mod``'s band model)."""
    if mod is not None:
        p = mod.BandParams(**dataclasses.asdict(p))
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = (mod.run if mod is not None else run)(p, seed=seed)
    return time.perf_counter() - t0, time.process_time() - c0, res


def thread_cpu():
    """CPU seconds (user + system) of every thread of this process, from /proc (Linux)."""
    out = {}
    tick = os.sysconf("SC_CLK_TCK")
    try:
        tids = os.listdir("/proc/self/task")
    except OSError:
        return out
    for tid in tids:
        try:
            with open(f"/proc/self/task/{tid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[tid] = (int(fields[11]) + int(fields[12])) / tick
    return out


def timed_threads(p, seed, threads, mod=None):
    """Like :func:`timed` with ``threads`` numba threads; also the CPU seconds of the busiest
    ``threads`` threads during the run (shows whether every thread really worked)."""
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        before = thread_cpu()
        wall, cpu, res = timed(p, seed, mod)
        after = thread_cpu()
    finally:
        numba.set_num_threads(old)
    per = sorted((after[t] - before.get(t, 0.0) for t in after), reverse=True)[:threads]
    return wall, cpu, per, res


def throughput(quick):
    """Section 1: paths per second of both solvers; returns its figures."""
    base = BandParams(H=30, W=120, m_p=1.5, sigma_p=0.85, m_r=0.8, sigma_r=0.2,
                      refresh=REFRESH)
    # compile (numba cache) and check that both solvers agree on a common run
    a = run(dataclasses.replace(base, R=4, T=60), seed=1)
    b = run(dataclasses.replace(base, R=4, T=60, solver="dijkstra"), seed=1)
    same = np.allclose(a.path_cost, b.path_cost, rtol=1e-9, atol=0)
    R, T = (16, 100) if quick else (256, 1000)
    Rd, Td = (8, 50) if quick else (64, 500)
    R1, T1 = (8, 100) if quick else (128, 1000)
    nthreads = numba.get_num_threads()
    reps = 1 if quick else 3
    best = {}
    last = {}
    runs = [
        ("exact", dataclasses.replace(base, R=R, T=T), nthreads, None),
        ("dijkstra", dataclasses.replace(base, R=Rd, T=Td, solver="dijkstra"), nthreads, None),
        ("exact1", dataclasses.replace(base, R=R1, T=T1), 1, None),
    ]
    if BASELINE is not None:  # the other tree's exact solver, same runs, interleaved
        runs.insert(1, ("baseline", dataclasses.replace(base, R=R, T=T), nthreads, BASELINE[0]))
        timed(dataclasses.replace(base, R=2, T=5), 0, BASELINE[0])  # compile or load
    # interleaved repetitions, best wall time of each kept: the machine's load changes between
    # runs, and the best of several is the least disturbed one
    for _ in range(reps):
        for key, p, threads, mod in runs:
            got = timed_threads(p, 2, threads, mod)
            last[key] = got[3]
            if key not in best or got[0] < best[key][0]:
                best[key] = got[:3]
    wall, cpu, per = best["exact"]
    wall1, cpu1, _ = best["exact1"]
    wall_d, cpu_d, _ = best["dijkstra"]
    n, n1, nd = R * T, R1 * T1, Rd * Td
    rate, rate_d = n / wall, nd / wall_d
    print("1. exact minimal paths per second, H=30, W=120, P_p=G(1.5,0.85), P_r=G(0.8,0.2)")
    print(
        f"   numba threads: {nthreads}, load average: {os.getloadavg()[0]:.2f}; "
        f"best of {reps} interleaved runs each, every run from the prepared state"
    )
    print(f"   {'solver':<30} {'R x T':>10} {'paths/s':>10} {'CPU us/path':>12}")
    rows = [
        (f"exact, {nthreads} threads", R, T, rate, cpu / n),
        ("exact, 1 thread", R1, T1, n1 / wall1, cpu1 / n1),
        (f"dijkstra (binary heap), {nthreads} thr", Rd, Td, rate_d, cpu_d / nd),
    ]
    for name, r_, t_, rt, c in rows:
        print(f"   {name:<30} {f'{r_}x{t_}':>10} {rt:>10,.0f} {c * 1e6:>12.2f}")
    speed_cpu = (cpu_d / nd) / (cpu / n)
    print(f"   speed-up over dijkstra: {rate / rate_d:.1f}x wall, {speed_cpu:.1f}x CPU")
    share = ", ".join(f"{c:.2f}" for c in per)
    print(
        f"   exact, {nthreads} threads: CPU s of the {nthreads} busiest threads: {share} "
        f"(wall {wall:.2f} s); CPU per path {nthreads} threads / 1 thread: "
        f"{(cpu / n) / (cpu1 / n1):.2f}"
    )
    print(
        f"   CPU-bound rate ({nthreads} threads x 1 / CPU per path), reached when no other "
        f"process competes for the cores: {nthreads / (cpu / n):,.0f} paths/s"
    )
    print(f"   solvers agree on a common run (60 events x 4): {same}")
    extra = {}
    if BASELINE is not None:
        wall_b, cpu_b, _ = best["baseline"]
        ident = (last["baseline"].path_cost.tobytes() == last["exact"].path_cost.tobytes()
                 and last["baseline"].surface_hist.tobytes()
                 == last["exact"].surface_hist.tobytes())
        extra = {"baseline_tree": BASELINE[1], "baseline_commit": BASELINE[2],
                 "baseline_paths_per_s": n / wall_b, "baseline_cpu_us_per_path": cpu_b / n * 1e6,
                 "speedup_over_baseline_cpu": cpu_b / cpu,
                 "speedup_over_baseline_wall": wall_b / wall,
                 "baseline_bit_identical": bool(ident)}
        print(f"   baseline exact solver ({BASELINE[1]}, commit {str(BASELINE[2])[:10]}), "
              f"{nthreads} threads, same runs interleaved: {n / wall_b:,.0f} paths/s, "
              f"{cpu_b / n * 1e6:.2f} CPU us/path; this tree / baseline: {cpu_b / cpu:.2f}x "
              f"CPU, {wall_b / wall:.2f}x wall; results bit for bit the same: {ident}")
    print()
    return {**extra,
        "H": 30, "W": 120, "numba_threads": nthreads, "repeats": reps,
        "load_average_1min": os.getloadavg()[0],
        "solvers": [{"solver": name, "R": r_, "T": t_, "paths_per_s": rt,
                     "cpu_us_per_path": c * 1e6} for name, r_, t_, rt, c in rows],
        "speedup_wall": rate / rate_d, "speedup_cpu": speed_cpu,
        "busiest_thread_cpu_s": per, "exact_wall_s": wall,
        "cpu_per_path_ratio_threads": (cpu / n) / (cpu1 / n1),
        "cpu_bound_rate_paths_per_s": nthreads / (cpu / n),
        "solvers_agree": bool(same),
    }  # fmt: skip


def profile_section(quick):
    """Section 0: CPU time per event by piece, and the search's inner loops (one thread)."""
    from _band_profile import line_counts, profile

    p = BandParams(H=30, W=120, m_p=1.5, sigma_p=0.85, m_r=0.8, sigma_r=0.2, refresh=REFRESH)
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        us, plen = profile(p, S=40 if quick else 300, reps=2 if quick else 10,
                           repeat=1 if quick else 3)
    finally:
        numba.set_num_threads(old)
    loops, labelled = line_counts(p, S=3 if quick else 20)
    print("0. profile of one event, H=30, W=120 (1 thread, CPU us per event, pieces timed apart "
          f"on the same captured fields; mean path {plen:.1f} sites)")
    # shares of the sum of the pieces timed apart (the whole event, timed as a whole at
    # another moment of a shared machine, can come out below that sum)
    parts = sum(v for k, v in us.items() if k not in ("whole event", "bookkeeping (the rest)"))
    for k, v in us.items():
        share = f"{v / parts:6.1%} of the timed pieces" if k != "whole event" else ""
        print(f"   {k:<24} {v:8.2f} us  {share}")
    print(f"   the search's busiest loops, iterations per event ({labelled} sites labelled in "
          "the last search):")
    for c, fn, line in loops:
        print(f"   {c:8.1f}  {fn:<15} {line}")
    print()
    return {"us_per_event": us, "mean_path_sites": plen, "labelled_sites": labelled,
            "loops": [{"iterations_per_event": c, "function": fn, "line": line}
                      for c, fn, line in loops]}


def _per_event(H, R, quick, strips=True, mod=None):
    """Median CPU time per event after the warm-up (see :func:`scaling`); of module ``mod``'s
    band model when given (``--baseline``)."""
    if mod is not None:
        _events = importlib.import_module(mod.__name__ + "._events")
        run_, params = mod.run, mod.BandParams
    else:
        from bandmodel import _events

        run_, params = run, BandParams

    T1 = 4 * H if not quick else 10
    # >= ~20 progress reports after the warm-up, each >= ~0.1 ms of work (kernel-call
    # overhead negligible)
    step = max(5, 2000 // H) if not quick else 5
    # measured events: 2H, at least 20 reports, at most 200 beyond that (short at large H)
    n = max(20 * step, min(2 * H, 200)) if not quick else 10
    stamps = []
    saved = _events.STRIP_MIN_H, _events.FULL_STRIP_MIN_H
    if not strips:
        _events.STRIP_MIN_H = _events.FULL_STRIP_MIN_H = 10**9
    try:
        run_(
            params(H=H, R=R, T=T1 + n, refresh=REFRESH),
            seed=3,
            chunk=step,
            progress=lambda k, stamps=stamps: stamps.append((k, time.process_time())),
        )
    finally:
        _events.STRIP_MIN_H, _events.FULL_STRIP_MIN_H = saved
    k, t = np.array(stamps).T
    keep = k > R * T1
    return float(np.median(np.diff(t[keep]) / np.diff(k[keep]))), n


def scaling(quick, repeat=2, Hs=None):
    """CPU time per event (per core) after a warm-up of 4H events, vs H (W = 4H).

    One run per H; the progress callback after every chunk of events gives the process CPU
    time per chunk, and the median over the chunks after the warm-up is robust to other
    users' load; best of ``repeat`` runs.  Where the strip bounds are active, the same run
    without them is the baseline (interleaved, best of ``repeat`` too).
    """
    from bandmodel import _events

    if Hs is None:
        Hs = (10, 20) if quick else (10, 20, 30, 50, 100, 200, 400)
    R = numba.get_num_threads()
    print("2. time per event vs H (W = 4H), exact solver, events after a warm-up of 4H events")
    print(
        f"   {'H':>5} {'W':>5} {'events':>7} {'CPU us/event':>13} {'ns/event/site':>14} "
        f"{'rel. to H=10':>13} {'row bound only: us/event':>25} {'speed-up':>9}"
        + (f" {'baseline us':>13} {'ratio':>9}" if BASELINE is not None else "")
    )
    first = None
    times = []
    others = []
    table = []
    if BASELINE is not None:
        _per_event(10, R, True, mod=BASELINE[0])  # compile or load
    for H in Hs:
        # the row-bound-only baseline up to H = 200 (beyond, it alone would take minutes)
        strips = len(_events.strip_heights(H, _events.SOLVER_SWEEP, REFRESH)) > 0 and H <= 200
        per, base, other = [], [], []
        for _ in range(repeat):
            t, n = _per_event(H, R, quick)
            per.append(t)
            if strips:
                base.append(_per_event(H, R, quick, strips=False)[0])
            if BASELINE is not None:
                other.append(_per_event(H, R, quick, mod=BASELINE[0])[0])
        per = min(per)
        if other:
            others.append(min(other))
        times.append(per)
        per_site = per / (H * 4 * H)
        first = first or per_site
        extra = (f"{min(base) * 1e6:>25.1f} {min(base) / per:>8.2f}x" if strips
                 else f"{'-':>25} {'':>9}")
        table.append({"H": H, "W": 4 * H, "events": n, "cpu_us_per_event": per * 1e6,
                      "ns_per_event_per_site": per_site * 1e9, "rel_to_first": per_site / first,
                      "row_bound_only_us_per_event": min(base) * 1e6 if strips else None,
                      "strip_speedup": min(base) / per if strips else None})  # fmt: skip
        if others:
            table[-1] |= {"baseline_cpu_us_per_event": others[-1] * 1e6,
                          "speedup_over_baseline": others[-1] / per}
            extra += f" {others[-1] * 1e6:>13.1f} {others[-1] / per:>8.2f}x"
        print(
            f"   {H:>5} {4 * H:>5} {n:>7} {per * 1e6:>13.1f} {per_site * 1e9:>14.2f} "
            f"{per_site / first:>13.2f} {extra}"
        )
    lh = np.log(np.array(Hs, dtype=float))
    lt = np.log(np.array(times))
    slope = np.polyfit(lh, lt, 1)[0] if len(Hs) > 1 else np.nan
    local = np.diff(lt) / np.diff(lh)
    end = (lt[-1] - lt[0]) / (lh[-1] - lh[0]) if len(Hs) > 1 else np.nan
    print(
        f"   growth exponent d log(time) / d log(H): {slope:.2f} fitted over H = "
        f"{Hs[0]}..{Hs[-1]}, {end:.2f} end to end, between neighbours "
        + ", ".join(f"{x:.2f}" for x in local)
        + " (lattice area: 2)"
    )
    extra = {}
    if others:
        lo = np.log(np.array(others))
        extra = {"baseline_tree": BASELINE[1], "baseline_commit": BASELINE[2],
                 "baseline_growth_exponent_fit": float(np.polyfit(lh, lo, 1)[0]),
                 "baseline_growth_exponent_end_to_end":
                     float((lo[-1] - lo[0]) / (lh[-1] - lh[0]))}  # fmt: skip
        print(f"   baseline ({BASELINE[1]}, commit {str(BASELINE[2])[:10]}), same runs "
              f"interleaved: growth exponent {extra['baseline_growth_exponent_fit']:.2f} fitted, "
              f"{extra['baseline_growth_exponent_end_to_end']:.2f} end to end")
    print("   (median CPU time of all threads per event; a constant or falling 'rel.' column =")
    print("   growth no faster than the lattice area; strip bounds from H = "
          f"{_events.STRIP_MIN_H} on, one full-height strip from H = "
          f"{_events.FULL_STRIP_MIN_H} with refresh path)")
    print()
    return {**extra, "table": table, "growth_exponent_fit": slope,
            "growth_exponent_end_to_end": end,
            "growth_exponent_neighbours": [float(x) for x in local],
            "strip_min_H": _events.STRIP_MIN_H,
            "full_strip_min_H": _events.FULL_STRIP_MIN_H}  # fmt: skip


def wgamma_error(quick):
    """Section 3: RMS error of w(γ) against a large reference ensemble, vs R."""
    from analysis.band import BandRun

    H, T = (10, 60) if quick else (30, 400)
    R_ref = 64 if quick else 4096
    Rs = (4, 16) if quick else (16, 64, 256, 1024)
    seeds = (11,) if quick else (11, 12, 13)
    base = BandParams(H=H, T=T, refresh=REFRESH)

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
    table = []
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
        table.append({"solver": "exact", "R": R, "wall_s": float(np.mean(walls)),
                      "rms_error": float(np.mean(errs))})
    print("   (no inexact solver exists: 'dijkstra' is exact too and gives the same curves)")
    return {"H": H, "T": T, "R_ref": R_ref, "ref_wall_s": wall_ref, "w_stationary": w_s,
            "seeds": list(seeds), "table": table}


def calibration_cases(quick, repeat=3, Hs=(4, 8, 12, 15, 30)):
    """Section 4: the calibration's band-model runs (``splitbottom calibrate``'s defaults:
    refresh ``path+neighbours``, W = 4H, T = 10H events, σ_r/m_r = 0.5, γ0 = 0), R = 256, all
    numba threads, from the prepared state: process CPU time and wall time per event, best of
    ``repeat`` interleaved runs; beside the ``--baseline`` tree's kernel when given (the same
    runs, interleaved; bit-for-bit comparison of the costs and histograms)."""
    from analysis.calibration.config import CalibrationConfig
    from analysis.calibration.model import _band_params

    R = 16 if quick else 256
    cfg = CalibrationConfig()
    mods = [("this tree", None)] + ([("baseline", BASELINE[0])] if BASELINE else [])
    print(f"4. the calibration's runs (R = {R}, refresh {cfg.refresh}, W = 4H, T = 10H, "
          f"{numba.get_num_threads()} threads, best of {repeat} interleaved runs)")
    print(f"   {'H':>3} {'W':>4} {'T':>4} {'CPU us/event':>13} {'wall us/event':>14}"
          + (f" {'baseline CPU':>13} {'CPU ratio':>10} {'wall ratio':>11} {'identical':>9}"
             if BASELINE else ""))
    table = []
    for H in Hs:
        d = _band_params(cfg, H, 0.5, 0.0, 5.0) | {"R": R}
        if quick:
            d["T"] = 20
        p = BandParams.from_dict(d)
        best, last = {}, {}
        for _name, mod in mods:
            timed(dataclasses.replace(p, R=2, T=3), 0, mod)  # compile or load
        for _ in range(repeat):
            for name, mod in mods:
                wall, cpu, res = timed(p, 0, mod)
                last[name] = res
                b = best.setdefault(name, [np.inf, np.inf])
                b[0], b[1] = min(b[0], cpu), min(b[1], wall)
        n = p.R * p.T
        row = {"H": H, "W": p.W, "T": p.T, "R": p.R,
               "cpu_us_per_event": best["this tree"][0] / n * 1e6,
               "wall_us_per_event": best["this tree"][1] / n * 1e6}
        line = (f"   {H:>3} {p.W:>4} {p.T:>4} {row['cpu_us_per_event']:>13.2f} "
                f"{row['wall_us_per_event']:>14.2f}")
        if BASELINE:
            a, b = last["this tree"], last["baseline"]
            ident = all(getattr(a, k).tobytes() == getattr(b, k).tobytes()
                        for k in ("path_cost", "surface_hist"))
            row |= {"baseline_cpu_us_per_event": best["baseline"][0] / n * 1e6,
                    "baseline_wall_us_per_event": best["baseline"][1] / n * 1e6,
                    "speedup_cpu": best["baseline"][0] / best["this tree"][0],
                    "speedup_wall": best["baseline"][1] / best["this tree"][1],
                    "bit_identical": bool(ident)}
            line += (f" {row['baseline_cpu_us_per_event']:>13.2f} {row['speedup_cpu']:>9.2f}x"
                     f" {row['speedup_wall']:>10.2f}x {str(ident):>9}")
        print(line)
        table.append(row)
    print()
    return table


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    ap.add_argument(
        "--H", type=int, nargs="+", default=None,
        help="only the time-per-event table, for these lattice heights (e.g. --H 300 400)",
    )  # fmt: skip
    ap.add_argument("--refresh", choices=("path", "path+neighbours"), default="path",
                    help="band-model refresh of every run (default path, as the recorded runs)")
    ap.add_argument("--only", nargs="+", default=None,
                    choices=("profile", "throughput", "scaling", "wgamma_error", "calibration"),
                    help="run only these sections")
    ap.add_argument("--baseline", metavar="TREE", default=None,
                    help="also time TREE's band model (a source tree, e.g. main's checkout) in "
                         "sections 1, 2 and 4, interleaved with this one")
    args = ap.parse_args(argv)
    global REFRESH, BASELINE
    REFRESH = args.refresh
    if args.baseline:
        from _baseline import import_band_model

        mod, commit = import_band_model(args.baseline)
        BASELINE = (mod, args.baseline, commit)
    started = datetime.datetime.now(datetime.UTC)
    if args.threads:
        numba.set_num_threads(args.threads)
    if args.H:
        figures = {"scaling": scaling(args.quick, Hs=tuple(args.H))}
    else:
        sections = {"profile": profile_section, "throughput": throughput, "scaling": scaling,
                    "wgamma_error": wgamma_error, "calibration": calibration_cases}
        figures = {k: f(args.quick) for k, f in sections.items()
                   if args.only is None or k in args.only}
    name = "band_scaling" if args.H else "band"
    path = write_result(name, figures, args=args, quick=args.quick, started=started)
    print(f"results: {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
