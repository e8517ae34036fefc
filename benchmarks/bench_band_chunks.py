"""``splitbottom bench band_chunks``: the band model's kernel calls against Ctrl-C and speed.

1. Wall time of single events (one realization, one event per kernel call) for lattice heights
   ``--H`` (W = 4H), next to :func:`bandmodel.model.event_seconds`, the estimate that sizes a
   run's first kernel call and its time check (:func:`analysis.band.config.estimate_seconds`).
   The first event of a run starts from the prepared state and is the slowest.
2. Speed of time-sized kernel calls (``chunk=None``, about ``CHUNK_SECONDS`` each) against one
   call for the whole run (``chunk=T``, what the event-count chunks gave small runs), in the
   same process, interleaved, ``--repeat`` times: wall and process CPU time, their ratio.

Wall-clock figures depend on what else runs on the machine (the load average is printed and
recorded).  Every printed figure is written as JSON under ``benchmarks/results/``.

Usage: ``splitbottom bench band_chunks [--quick] [--H 200 400] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import sys
import time
from pathlib import Path

from bandmodel import BandParams, run
from bandmodel.model import CHUNK_SECONDS, event_seconds

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_result  # noqa: E402

DIST = dict(m_p=1.5, sigma_p=0.85, m_r=0.8, sigma_r=0.2, refresh="path")


def event_times(H: int, T: int) -> dict:
    """Wall time of each of ``T`` events of one realization, one kernel call each."""
    run(BandParams(H=H, R=1, T=2, **DIST))  # compiled, caches warm
    times, last = [], [time.perf_counter()]

    def tick(_):
        now = time.perf_counter()
        times.append(now - last[0])
        last[0] = now

    run(BandParams(H=H, R=1, T=T, **DIST), progress=tick, chunk=1)
    return {"H": H, "W": 4 * H, "first_s": times[0], "mean_rest_s": statistics.mean(times[1:]),
            "max_rest_s": max(times[1:]), "estimate_s": event_seconds(H, 4 * H)}


def chunk_speed(H: int, R: int, T: int, repeat: int) -> dict:
    """Time-sized calls against one call per run: wall and CPU seconds of each repeat."""
    p = BandParams(H=H, R=R, T=T, **DIST)
    run(BandParams(H=H, R=2, T=3, **DIST))
    run(p, chunk=None)  # a warm-up of each mode: first-run effects stay out of the figures
    run(p, chunk=T)
    rows = {"time-sized": [], "one call": []}
    for _ in range(repeat):
        for name, chunk in (("time-sized", None), ("one call", T)):
            calls = [0]

            def count(_, calls=calls):
                calls[0] += 1

            t0, c0 = time.perf_counter(), time.process_time()
            run(p, progress=count, chunk=chunk)
            rows[name].append((time.perf_counter() - t0, time.process_time() - c0, calls[0]))
    med = {k: (statistics.median(w for w, _, _ in v), statistics.median(c for _, c, _ in v),
               v[0][2]) for k, v in rows.items()}
    return {"H": H, "R": R, "T": T, "repeat": repeat,
            "wall_s": {k: m[0] for k, m in med.items()}, "cpu_s": {k: m[1] for k, m in med.items()},
            "calls": {k: m[2] for k, m in med.items()},
            "wall_ratio": med["time-sized"][0] / med["one call"][0],
            "cpu_ratio": med["time-sized"][1] / med["one call"][1]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    ap.add_argument("--H", type=int, nargs="+", default=None, help="heights of section 1")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of section 2")
    args = ap.parse_args(argv)
    started = datetime.datetime.now(datetime.UTC)
    heights = args.H or ([10, 20] if args.quick else [100, 200, 400])
    print(f"load average: {os.getloadavg()[0]:.2f}; CHUNK_SECONDS = {CHUNK_SECONDS:g}")
    print("1. single events (R = 1, one call each), W = 4H")
    print(f"   {'H':>5} {'first s':>9} {'mean s':>9} {'max s':>9} {'estimate s':>11}")
    ev = []
    for H in heights:
        r = event_times(H, 6 if args.quick else 12)
        ev.append(r)
        print(f"   {H:>5} {r['first_s']:>9.4f} {r['mean_rest_s']:>9.4f} {r['max_rest_s']:>9.4f} "
              f"{r['estimate_s']:>11.4f}")
    print("2. time-sized calls vs one call per run (median of repeats, same process)")
    sp = []
    for H, R, T in ([(10, 8, 60)] if args.quick else [(30, 64, 600), (100, 8, 600)]):
        r = chunk_speed(H, R, T, 1 if args.quick else args.repeat)
        sp.append(r)
        print(f"   H={H} R={R} T={T}: wall {r['wall_s']['time-sized']:.3f} s "
              f"({r['calls']['time-sized']} calls) vs {r['wall_s']['one call']:.3f} s: ratio "
              f"{r['wall_ratio']:.3f}; CPU ratio {r['cpu_ratio']:.3f}")
    path = write_result("band_chunks", {"load_average": os.getloadavg()[0], "events": ev,
                                        "chunk_speed": sp}, args=args, quick=args.quick,
                        started=started)
    print(f"results: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
