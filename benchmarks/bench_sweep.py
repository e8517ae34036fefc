"""``splitbottom bench sweep``: speed-up of a sweep on a 2-worker LocalCluster, and overhead.

The same work twice, from fresh directories (and fresh packing caches):

1. sequential: four tiny DEM points (``tiny_spheres_straight`` with four frictions, each run
   and analysed) and one band-model ensemble on one numba thread, one after another in this
   process (``run_sweep(..., engine=None)`` and ``bandmodel.run``);
2. distributed: the same sweep on an embedded ``LocalCluster`` of ``--workers`` processes
   (one core each), and the band ensemble in ``--workers`` shards
   (``analysis.sweep.shards.run_sharded``).

Reported: wall times, the speed-up sequential / distributed of each part and of the total, and
the engine's overhead per task: the wall time of ``--trivial`` trivial tasks submitted through
the engine divided by their number, and the round trip of one task.  Cluster start-up and a
warm-up (one extra DEM point per worker and a tiny band run, in both legs alike: the first
LIGGGHTS start and numba's compile or cache load) are timed apart.  For context the band
ensemble is also timed on numba's threads in this process (``prange`` over realizations
already uses every core of one machine; shards pay off across machines).  ``--quick``: two
DEM points with a 1 d shear and a small band ensemble (a smoke run).
On a shared machine the speed-up is bounded by the idle cores: the load average is printed and
stored with the figures, and so is the CPU steal of each leg (``/proc/stat``: the time a
virtual machine's hypervisor gave to other guests).  Speed is printed, never asserted; every
figure is also written as JSON (``_results.py``).

``--cold``: the first sweep on a fresh install instead (issue 26's goal: within 1.5x of a
direct run, both on an empty cache).  Side by side, ``--repeat`` times (the order of the two
swapped every other time, on a noisy machine): ``splitbottom sweep`` of one band-model point
(``--workers`` shards on the embedded cluster) in an empty ``NUMBA_CACHE_DIR`` and
``splitbottom band run`` of the same configuration in another empty one; then both again on
their now warm caches.  Reported: each command's wall time (what the user waits: start-up,
compilation, cluster, run, writes, shutdown) and each point's own run time (``run_time_s``
of its ``summary.json``: the simulation from the point's start, the kernel loading on the
workers included), the ratios sweep / direct of each, and the best and median over the
repeats.  ``point_ratio`` keeps the figure of earlier runs: the first sweep's point time
against the direct run's on a warm cache.  ``--tree DIR`` runs the commands of another source
tree (e.g. main's checkout, to compare side by side).
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

FRICTIONS = (0.3, 0.4, 0.5, 0.6)
WARM_FRICTIONS = (0.35, 0.45, 0.55, 0.65, 0.25, 0.7, 0.2, 0.75)


def _sweep_file(root: Path, frictions, quick: bool, name: str = "bench.toml") -> Path:
    grid = ", ".join(str(f) for f in frictions)
    extra = '"protocol.shear_displacement" = ["1 d"]\n' if quick else ""
    path = root / name
    path.write_text(f'[sweep]\ncase = "tiny_spheres_straight"\n[grid]\n'
                    f'"material.friction" = [{grid}]\n{extra}')
    return path


def _band_params(quick: bool):
    import bandmodel

    return bandmodel.BandParams(H=12 if quick else 20, R=8 if quick else 512,
                                T=100 if quick else 800, refresh="path+neighbours")


def _warm_band(params) -> float:
    """Compile (or load) the band kernels of ``params`` with a tiny run; its wall time."""
    import dataclasses

    import bandmodel

    t0 = time.perf_counter()
    bandmodel.run(dataclasses.replace(params, R=2, T=5), seed=0)
    return time.perf_counter() - t0


def _proc_stat() -> tuple[int, int] | None:
    """(steal, total) jiffies of all CPUs from ``/proc/stat`` (None off Linux)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def _steal(before, after) -> float | None:
    """Fraction of the CPU time the hypervisor gave to other guests between two samples:
    on a shared VM it slows both legs unevenly, so it is stored with the figures."""
    if before is None or after is None or after[1] <= before[1]:
        return None
    return (after[0] - before[0]) / (after[1] - before[1])


def _own_cpu_s() -> float:
    """CPU seconds of the calling process itself (not of its children, e.g. LIGGGHTS)."""
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def _noop(x):
    return x


def _overhead(eng, n: int) -> dict:
    eng.submit(_noop, 0).result()  # the task function is known to the workers
    t0 = time.perf_counter()
    eng.submit(_noop, 1).result()
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    futs = eng.map(_noop, range(n))
    eng.client.gather(futs)
    many = time.perf_counter() - t0
    return {"round_trip_one_task_s": one, "trivial_tasks": n, "per_task_s": many / n}


def _sequential(sweep_path: Path, warm_path: Path, work: Path, params) -> dict:
    import numba

    import bandmodel
    from analysis.sweep.runner import run_sweep
    from analysis.sweep.spec import load_sweep

    t0 = time.perf_counter()  # warm-up, not timed: kernels compiled or loaded, first LIGGGHTS
    run_sweep(load_sweep(warm_path), work / "seq-warm", None)
    _warm_band(params)
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = run_sweep(load_sweep(sweep_path), work / "seq", None)
    t_dem = time.perf_counter() - t0
    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # sequential: one core, as one worker has
    try:
        t0 = time.perf_counter()
        ref = bandmodel.run(params, seed=3)
        t_band = time.perf_counter() - t0
    finally:
        numba.set_num_threads(threads)
    t0 = time.perf_counter()  # context: the same ensemble on numba's threads in this process
    bandmodel.run(params, seed=3)
    t_band_threads = time.perf_counter() - t0
    return {"warm_s": t_warm, "dem_s": t_dem, "band_s": t_band, "failed": res.failed,
            "ref": ref, "band_threads_s": t_band_threads, "numba_threads": threads}


def _distributed(sweep_path: Path, warm_path: Path, work: Path, params, workers: int,
                 trivial: int) -> dict:
    from analysis.sweep.engine import Engine
    from analysis.sweep.runner import run_sweep
    from analysis.sweep.shards import run_sharded
    from analysis.sweep.spec import load_sweep

    t0 = time.perf_counter()
    with Engine(n_workers=workers, threads_per_worker=1) as eng:
        t_start = time.perf_counter() - t0
        over = _overhead(eng, trivial)
        t0 = time.perf_counter()  # warm-up, not timed: the same as the sequential leg's
        run_sweep(load_sweep(warm_path), work / "dist-warm", eng)
        eng.client.run(_warm_band, params)
        t_warm = time.perf_counter() - t0
        cpu0 = _own_cpu_s() + sum(eng.client.run(_own_cpu_s).values())
        t0 = time.perf_counter()
        res = run_sweep(load_sweep(sweep_path), work / "dist", eng)
        t_dem = time.perf_counter() - t0
        # dask's own CPU (scheduler, client and worker processes, LIGGGHTS excluded) during
        # the DEM points, as a share of one core: what the engine takes from LIGGGHTS
        engine_cpu = (_own_cpu_s() + sum(eng.client.run(_own_cpu_s).values()) - cpu0) / t_dem
        t0 = time.perf_counter()
        merged = run_sharded(params, seed=3, shards=workers, executor=eng.executor(cores=1))
        t_band = time.perf_counter() - t0
    return {"start_s": t_start, "warm_s": t_warm, "dem_s": t_dem, "band_s": t_band,
            "engine_cpu_share": engine_cpu,
            "failed": res.failed, "merged": merged, **over}


COLD_MODEL = ('[model]\nH = 20\nR = 256\nT = 800\nrefresh = "path+neighbours"\nbulk_every = 0\n'
              'zone_stats = false\n[run]\nseed = 3\n')


def _command(tree: Path, cache: Path, *argv: str) -> float:
    """Wall time of ``splitbottom ARGV`` of ``tree`` in a fresh process with ``cache``."""
    import subprocess

    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "analysis.cli", *argv], env=env, cwd=tree,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"bench sweep --cold: splitbottom {' '.join(argv)} failed:\n"
                         f"{proc.stdout}\n{proc.stderr}")
    if proc.stderr.strip():
        print("   " + proc.stderr.strip().replace("\n", "\n   "))
    return wall


def _run_time(root: Path) -> float:
    import json

    (summary,) = root.rglob("summary.json")
    return float(json.loads(summary.read_text())["run_time_s"])


def _pair(tree: Path, root: Path, caches: dict, tag: str, workers: int,
          direct_first: bool) -> dict:
    """The sweep and the direct run of one configuration, each on its own cache."""
    legs = {
        "sweep": ("sweep", str(root / "sweep.toml"), "-o", str(root / f"sweep-{tag}"),
                  "--workers", str(workers), "--no-progress"),
        "direct": ("band", "run", str(root / "band.toml"), "-o", str(root / f"direct-{tag}")),
    }
    out = {}
    for leg in (("direct", "sweep") if direct_first else ("sweep", "direct")):
        wall = _command(tree, caches[leg], *legs[leg])
        out[f"{leg}_wall_s"] = wall
        out[f"{leg}_point_s"] = _run_time(root / f"{leg}-{tag}")
    out["wall_ratio"] = out["sweep_wall_s"] / out["direct_wall_s"]
    out["point_ratio"] = out["sweep_point_s"] / out["direct_point_s"]
    return out


def _cold_once(tree: Path, workers: int, direct_first: bool) -> dict:
    """One repeat of ``--cold``: both commands on empty caches, then on the warm ones."""
    with tempfile.TemporaryDirectory(prefix="bench_cold_") as tmp:
        root = Path(tmp)
        caches = {"sweep": root / "numba-sweep", "direct": root / "numba-direct"}
        (root / "band.toml").write_text(COLD_MODEL)
        model = COLD_MODEL.replace("[model]", "[band.model]").replace("[run]", "[band.run]")
        (root / "sweep.toml").write_text(f"[sweep]\nshards = {workers}\n{model}")
        load = os.getloadavg()[0]
        cold = _pair(tree, root, caches, "cold", workers, direct_first)
        warm = _pair(tree, root, caches, "warm", workers, direct_first)
    return {"direct_first": direct_first, "load_average_1min": load,
            **{f"cold_{k}": v for k, v in cold.items()},
            **{f"warm_{k}": v for k, v in warm.items()},
            "point_ratio": cold["sweep_point_s"] / warm["direct_point_s"]}


def cold(tree: Path, workers: int, repeat: int = 2) -> dict:
    """The ``--cold`` figures (see the module docstring)."""
    import statistics

    print(f"first sweep against a direct band run, each on an empty numba cache ({tree}): "
          f"one band point, {workers} workers, {repeat} times")
    print(f"{'':3}{'cache':6}{'sweep wall':>11}{'direct wall':>12}{'ratio':>7}"
          f"{'sweep point':>13}{'direct point':>13}{'ratio':>7}{'load':>6}")
    rows = []
    for k in range(repeat):
        row = _cold_once(tree, workers, direct_first=bool(k % 2))
        rows.append(row)
        for c in ("cold", "warm"):
            print(f"{k + 1:<3}{c:6}{row[f'{c}_sweep_wall_s']:10.1f}s"
                  f"{row[f'{c}_direct_wall_s']:11.1f}s{row[f'{c}_wall_ratio']:7.2f}"
                  f"{row[f'{c}_sweep_point_s']:12.1f}s{row[f'{c}_direct_point_s']:12.1f}s"
                  f"{row[f'{c}_point_ratio']:7.2f}{row['load_average_1min']:6.1f}")
    summary = {"tree": str(tree), "workers": workers, "repeat": repeat}
    for key in ("cold_wall_ratio", "cold_point_ratio", "warm_wall_ratio", "warm_point_ratio",
                "point_ratio"):
        vals = [r[key] for r in rows]
        summary[f"{key}_best"] = min(vals)
        summary[f"{key}_median"] = statistics.median(vals)
    print(f"   first sweep / first band run, wall: best {summary['cold_wall_ratio_best']:.2f}, "
          f"median {summary['cold_wall_ratio_median']:.2f} (goal <= 1.5); on warm caches: "
          f"median {summary['warm_wall_ratio_median']:.2f}; the first sweep's point against "
          f"a warm band run's: median {summary['point_ratio_median']:.2f}")
    return {"summary": summary, "runs": rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="splitbottom bench sweep",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    ap.add_argument("--trivial", type=int, default=200, help="trivial tasks for the overhead")
    ap.add_argument("--quick", action="store_true", help="2 short points, small ensemble")
    ap.add_argument("--keep", metavar="DIR", help="keep the sweep directories under DIR")
    ap.add_argument("--cold", action="store_true",
                    help="the first sweep's band point on an empty numba cache against a "
                         "direct band run")
    ap.add_argument("--repeat", type=int, default=2,
                    help="--cold: times the pair of commands runs (default 2)")
    ap.add_argument("--tree", default=None, help="--cold: the source tree whose commands run "
                    "(default this one)")
    args = ap.parse_args(argv)
    started = datetime.datetime.now(datetime.UTC)
    if args.cold:
        tree = Path(args.tree).resolve() if args.tree else Path(__file__).resolve().parents[1]
        path = write_result("sweep_cold", cold(tree, args.workers, args.repeat), args=args,
                            quick=False, started=started)
        print(f"results: {path}")
        return 0
    frictions = FRICTIONS[:2] if args.quick else FRICTIONS
    params = _band_params(args.quick)
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        os.environ.pop("SPLITBOTTOM_CACHE", None)  # each sweep its own packing cache
        sweep_path = _sweep_file(work, frictions, args.quick)
        # one warm-up point per worker, other frictions: each leg's first LIGGGHTS runs and
        # numba loads are paid before the clock starts, in both legs alike
        warm_path = _sweep_file(work, WARM_FRICTIONS[:args.workers], args.quick, "warm.toml")
        load0 = os.getloadavg()[0]
        st0 = _proc_stat()
        seq = _sequential(sweep_path, warm_path, work, params)
        st1 = _proc_stat()
        dist = _distributed(sweep_path, warm_path, work, params, args.workers, args.trivial)
        st2 = _proc_stat()
        load1 = os.getloadavg()[0]
    steal = {"sequential": _steal(st0, st1), "distributed": _steal(st1, st2)}
    same = (seq["ref"].surface_hist.tobytes() == dist["merged"].surface_hist.tobytes()
            and seq["ref"].path_cost.tobytes() == dist["merged"].path_cost.tobytes())
    tot_seq, tot_dist = seq["dem_s"] + seq["band_s"], dist["dem_s"] + dist["band_s"]
    figures = {
        "work": {"dem_points": len(frictions), "band_H": params.H, "band_R": params.R,
                 "band_T": params.T, "workers": args.workers,
                 "load_average_1min_before": load0, "load_average_1min_after": load1,
                 "steal_fraction": steal},
        "sequential": {"warm_up_s": seq["warm_s"], "dem_s": seq["dem_s"],
                       "band_s": seq["band_s"], "total_s": tot_seq,
                       "band_numba_threads_s": seq["band_threads_s"],
                       "numba_threads": seq["numba_threads"]},
        "distributed": {"cluster_start_s": dist["start_s"], "warm_up_s": dist["warm_s"],
                        "dem_s": dist["dem_s"],
                        "band_s": dist["band_s"], "total_s": tot_dist},
        "speed_up": {"dem": seq["dem_s"] / dist["dem_s"], "band": seq["band_s"] / dist["band_s"],
                     "total": tot_seq / tot_dist},
        "engine_overhead": {"round_trip_one_task_s": dist["round_trip_one_task_s"],
                            "per_task_s": dist["per_task_s"],
                            "cpu_share_during_dem": dist["engine_cpu_share"],
                            "trivial_tasks": dist["trivial_tasks"]},
        "checks": {"failed_points": seq["failed"] + dist["failed"],
                   "sharded_band_bit_for_bit": same},
    }
    print(f"sweep of {len(frictions)} tiny DEM points + band ensemble H={params.H} "
          f"R={params.R} T={params.T}; {args.workers} workers; load average "
          f"{load0:.1f} -> {load1:.1f} on {os.cpu_count()} CPUs")
    if None not in steal.values():
        print(f"CPU steal by the hypervisor: {steal['sequential']:.0%} in the sequential leg, "
              f"{steal['distributed']:.0%} in the distributed one (a shared VM: the speed-up "
              "is bounded by the CPU it is given)")
    print(f"{'':14}{'sequential':>12}{'distributed':>13}{'speed-up':>10}")
    for part, key in (("DEM points", "dem_s"), ("band ensemble", "band_s")):
        print(f"{part:14}{seq[key]:11.1f}s{dist[key]:12.1f}s"
              f"{seq[key] / dist[key]:9.2f}x")
    print(f"{'total':14}{tot_seq:11.1f}s{tot_dist:12.1f}s{tot_seq / tot_dist:9.2f}x")
    print(f"cluster start-up {dist['start_s']:.1f} s; warm-up {seq['warm_s']:.1f} s sequential, "
          f"{dist['warm_s']:.1f} s distributed (neither in the totals)")
    print(f"band ensemble in this process on numba's {seq['numba_threads']} threads: "
          f"{seq['band_threads_s']:.1f} s (sequential leg: 1 thread)")
    print(f"engine overhead: one task round trip {dist['round_trip_one_task_s'] * 1e3:.1f} ms, "
          f"{dist['per_task_s'] * 1e3:.2f} ms per task over {args.trivial} trivial tasks; "
          f"dask's own CPU during the DEM points {dist['engine_cpu_share']:.1%} of a core "
          "(scheduler, client, workers; the runners' polling and analyses included)")
    print(f"failed points {figures['checks']['failed_points']}; sharded band ensemble bit for "
          f"bit the single run: {same}")
    path = write_result("sweep", figures, args=args, quick=args.quick, started=started)
    print(f"results: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
