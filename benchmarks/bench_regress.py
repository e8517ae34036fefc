"""``splitbottom bench regress``: does ``regress check`` separate real changes from seed noise?

Three parts, on one preset (default ``tiny_spheres_straight``), every run at one MPI rank:

1. Baseline: ``regress record`` of the preset with ``--n-baseline`` realizations.
2. False alarms: ``--k`` independent checks of the unchanged preset against it, each with
   ``--m`` fresh realizations (seed blocks 0 … K-1, :func:`analysis.regress.workflow.check_seed`).
   A check that flags any observable at the family-wise rate ``--alpha`` is a false alarm;
   the benchmark reports the count with its Clopper–Pearson 95 % interval next to the stated
   rate, the same at a few larger rates (recomputed from the stored p-values, Holm), and the
   fraction of the raw per-observable p-values below 0.05 and 0.01 (a calibrated test gives
   0.05 and 0.01; the observables are correlated, so its error is larger than the binomial
   one printed).
3. Power: real changes of the case — friction 0.5 → 0.3, polydispersity 0 → 10 %, Young's
   modulus 5e6 → 2e7 Pa, a shorter settle (``settle_ke`` 1e-4 → 1e-2 and ``settle_check``
   0.01 → 0.002 s), Young's modulus 5e6 → 1e8 Pa (the stiffest of ``bench accuracy``) — with
   ``--power-m`` fresh realizations each; for m = 1, 2, 4, …
   (the first m of them) whether the check flags the change, which observables it flags and
   which observable came closest (its difference in errors, p and Holm p).

Resumable: every realization is a content-addressed run directory under ``-o DIR/runs`` (an
interrupted benchmark started again runs only what is missing).  Sized for about 40 CPU-minutes
with the defaults (8 + 10·2 + 4·4 runs of ~25 s LIGGGHTS CPU and ~8 s of analysis; the stiffer
case costs twice).  ``--quick`` is a smoke run (3 + 2·1 + 1·1 runs).

Outputs: ``DIR/false_alarms.csv``, ``DIR/power.csv`` and the JSON result under
``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import claim_directory, write_result  # noqa: E402

CHANGES = {
    "friction 0.5->0.3": {"material": {"friction": 0.3}},
    "polydispersity 0->10%": {"grains": {"polydispersity": 0.10}},
    "youngs_modulus 5e6->2e7": {"material": {"youngs_modulus": 2e7}},
    "shorter settle": {"protocol": {"settle_ke": 1e-2, "settle_check": 0.002}},
    # the stiffest modulus of bench accuracy (docs/dem/accuracy.rst): the E of the presets
    # (5e6, the soft limit of the Debian build) is on that study's front, this one off it
    "youngs_modulus 5e6->1e8": {"material": {"youngs_modulus": 1e8}},
}
QUICK_CHANGES = ("friction 0.5->0.3",)
ALPHAS = (0.01, 0.05, 0.1, 0.2)


def _changed(case, change: dict):
    from dem_cases.case import Case

    d = case.to_dict()
    for section, fields in change.items():
        d[section] = dict(d[section]) | fields
    return Case.from_dict(d)


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact binomial interval of k successes in n."""
    a = (1 - level) / 2
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


def _summaries(dirs, gammas):
    from analysis.regress.stats import summarise
    from analysis.regress.workflow import _rows

    return summarise(_rows(dirs, gammas))


def _compare(cb, dirs, alpha):
    from analysis.regress.stats import compare

    return compare({cb.name: cb.observables}, {cb.name: _summaries(dirs, cb.gamma_points)},
                   alpha, cb.units)


def _closest(rows) -> str:
    """The observable nearest to being flagged: name, difference in errors, Holm p."""
    tested = [r for r in rows if math.isfinite(r.p_holm)]
    if not tested:
        return ""
    r = min(tested, key=lambda r: (r.p_holm, r.p))
    return f"{r.observable} ({r.z:+.2g} err, p {r.p:.2g}, Holm {r.p_holm:.2g})"


def _runs(case, n, root, executor):
    from analysis.regress.workflow import _observe_all, run_realizations

    dirs = run_realizations(case, n, root / "runs", executor=executor,
                            cache_dir=root / "runs" / ".cache")
    _observe_all(dirs, executor)
    return dirs


def main(argv=None) -> int:
    from analysis.regress import load_baseline, record
    from analysis.regress.stats import holm
    from analysis.regress.workflow import check_seed
    from dem_cases.case import Case

    ap = argparse.ArgumentParser(prog="splitbottom bench regress",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", dest="out", type=Path, default=None,
                    help="benchmark directory (resumable; default runs/bench_regress[-quick])")
    ap.add_argument("--preset", default="tiny_spheres_straight")
    ap.add_argument("--n-baseline", type=int, default=8, help="baseline realizations")
    ap.add_argument("--k", type=int, default=10, help="independent false-alarm checks (>= 10)")
    ap.add_argument("--m", type=int, default=2, help="realizations per false-alarm check")
    ap.add_argument("--power-m", type=int, default=4, help="realizations per changed case")
    ap.add_argument("--alpha", type=float, default=0.01, help="stated family-wise rate")
    ap.add_argument("--quick", action="store_true", help="smoke run, a few minutes")
    ap.add_argument("--changes", nargs="+", choices=list(CHANGES), default=None,
                    metavar="CHANGE", help="only these changes of the power part (default all: "
                    + "; ".join(CHANGES).replace("%", "%%") + ")")
    ap.add_argument("--power-only", action="store_true",
                    help="the baseline and the power part, no false-alarm checks")
    ap.add_argument("--workers", type=int, default=None,
                    help="run on the dask engine with this many single-core workers "
                    "(default: one run at a time here)")
    args = ap.parse_args(argv)
    if args.quick:
        args.n_baseline, args.k, args.m, args.power_m = 3, 2, 1, 1
    root = args.out or Path("runs/bench_regress" + ("-quick" if args.quick else ""))
    # the baseline (and every table compared with it) is of one preset and N: another preset
    # into the same directory would silently replace the baseline and power.csv
    claim_directory(root, {"preset": args.preset, "n_baseline": args.n_baseline},
                    "bench regress", "bench.json")
    started = datetime.datetime.now(datetime.UTC)
    wanted = args.changes or (QUICK_CHANGES if args.quick else list(CHANGES))
    changes = {k: v for k, v in CHANGES.items() if k in wanted}
    if args.power_only:
        args.k = 0
    n_runs = args.n_baseline + args.k * args.m + len(changes) * args.power_m
    print(f"bench regress: {args.preset}, baseline {args.n_baseline}, {args.k} checks x "
          f"{args.m}, {len(changes)} changes x {args.power_m}: {n_runs} runs in {root}",
          flush=True)

    executor, eng = None, None
    if args.workers:
        from analysis.sweep.engine import Engine

        eng = Engine(n_workers=args.workers).start()
        executor = eng.executor(cores=1)
    try:
        base_dir = root / "baseline"
        record([args.preset], base_dir, args.n_baseline, runs_root=root / "runs",
               executor=executor, cache_dir=root / "runs" / ".cache",
               overwrite=True, notify=lambda s: print("  " + s, flush=True))
        cb = load_baseline(base_dir).cases[args.preset]
        print(f"baseline: {len(cb.observables)} observables, seeds {cb.seeds}", flush=True)

        # ---- false alarms ------------------------------------------------------------------
        fa_rows, raw_p = [], []
        for k in range(args.k):
            case = Case.from_dict(cb.case.to_dict() | {"seed": check_seed(cb.case.seed, cb.n,
                                                                          k)})
            dirs = _runs(case, args.m, root, executor)
            rows = _compare(cb, dirs, args.alpha)
            p = np.array([r.p for r in rows])
            raw_p.append(p)
            flagged = [r.observable for r in rows if r.verdict == "REGRESSION"]
            rec = {"check": k, "seed": case.seed, "flagged": ";".join(flagged),
                   "min_p": float(np.nanmin(p)), "closest": _closest(rows)}
            for a in ALPHAS:
                rec[f"alarm@{a:g}"] = bool(np.nanmin(holm(p)) <= a)
            fa_rows.append(rec)
            print(f"  check {k}: seed {case.seed}, min p {rec['min_p']:.3g}, "
                  f"flagged {flagged or 'nothing'}", flush=True)
        fa_table, calib = [], {}
        stale = root / "false_alarms.csv"
        if not args.k and stale.is_file():  # an earlier full run's table: not of this run
            stale.unlink()
            print(f"removed {stale} of an earlier run (this run has no false-alarm checks)")
        if args.k:
            fa = pd.DataFrame(fa_rows)
            fa.to_csv(root / "false_alarms.csv", index=False)
            allp = np.concatenate(raw_p)
            allp = allp[np.isfinite(allp)]
            for a in ALPHAS:
                k_alarm = int(fa[f"alarm@{a:g}"].sum())
                lo, hi = clopper_pearson(k_alarm, args.k)
                fa_table.append({"alpha (stated)": a, "false alarms": k_alarm,
                                 "checks": args.k, "rate": k_alarm / args.k, "95% lo": lo,
                                 "95% hi": hi, "consistent": bool(lo <= a <= hi)})
            calib = {f"raw p < {q:g}": float(np.mean(allp < q)) for q in (0.01, 0.05, 0.2)}
            calib["raw p-values"] = int(allp.size)
            print("\nfalse alarms (family-wise, Holm over the observables of a check):")
            print(pd.DataFrame(fa_table).to_string(index=False,
                                                   float_format=lambda v: f"{v:.3g}"))
            print("calibration of the single tests: " + ", ".join(
                f"{k} = {v:.3g}" if isinstance(v, float) else f"{k} = {v}"
                for k, v in calib.items()), flush=True)

        # ---- power -------------------------------------------------------------------------
        power_rows = []
        ms = sorted({m for m in (1, 2, 4, 8) if m <= args.power_m} | {args.power_m})
        for label, change in changes.items():
            j = list(CHANGES).index(label)  # its seed block does not depend on --changes
            case = _changed(cb.case, change)
            case = Case.from_dict(case.to_dict() | {"seed": check_seed(cb.case.seed, cb.n,
                                                                       1000 + j)})
            dirs = _runs(case, args.power_m, root, executor)
            first = None
            for m in ms:
                rows = _compare(cb, dirs[:m], args.alpha)
                flagged = [r.observable for r in rows if r.verdict == "REGRESSION"]
                if flagged and first is None:
                    first = m
                power_rows.append({"change": label, "m": m, "detected": bool(flagged),
                                   "n flagged": len(flagged), "flagged": ";".join(flagged),
                                   "closest": _closest(rows)})
                print(f"  {label}, m = {m}: {'DETECTED' if flagged else 'not detected'} "
                      f"{flagged}", flush=True)
        power = pd.DataFrame(power_rows)
        power.to_csv(root / "power.csv", index=False)
        print("\npower (m fresh realizations of the changed case against the baseline, alpha "
              f"{args.alpha:g}):")
        with pd.option_context("display.max_colwidth", 120, "display.width", 200):
            print(power.to_string(index=False))
    finally:
        if eng is not None:
            eng.close()
    figures = {"false_alarms": fa_table, "calibration": calib,
               "false_alarm_checks": fa_rows, "power": power_rows,
               "setup": {"preset": args.preset, "n_baseline": args.n_baseline, "k": args.k,
                         "m": args.m, "power_m": args.power_m, "alpha": args.alpha,
                         "changes": list(changes),
                         "observables": len(cb.observables)}}
    # a part of the benchmark (some changes, no false alarms) is stored under its own name, so
    # that the documentation's newest full run stays the whole benchmark
    part = args.power_only or (args.changes is not None and set(changes) != set(CHANGES))
    path = write_result("regress_power" if part else "regress", figures, args=args,
                        quick=args.quick, started=started)
    print(f"wrote {root / 'power.csv'}" + (f", {root / 'false_alarms.csv'}" if args.k else "")
          + f"; result: {path}")
    return 0 if all(math.isfinite(r["rate"]) for r in fa_table) else 1


if __name__ == "__main__":
    sys.exit(main())
