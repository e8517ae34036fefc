"""``splitbottom bench regress_power``: the stated power of a statistical check, on real DEM.

For baselines of M = 2, 4, 8 realizations of a preset (default ``tiny_spheres_straight``; the
first M of 8 realizations, the seeds ``regress record`` would use) and checks of N = 1, 2, 4
fresh realizations of the unchanged case and of four changes — friction 0.5 → 0.3 and 0.5 →
0.05, Young's modulus 5e6 → 2e7 Pa, drive speed 0.02 → 0.04 m/s — it prints, per (change, M,
N): whether the statistical check (alpha, Holm) flags the change and by which observables, and
for the key observables (w_s, the drive's force, the sheared bulk packing fraction) the change
the check states it detects with 80 % power, the shift actually measured and the power the
formula gives for that shift (:func:`analysis.regress.stats.power`, with the baseline's
spread).

Every run is a content-addressed, resumable run directory under ``-o DIR/runs`` (an interrupted
benchmark started again runs only what is missing), one LIGGGHTS process at a time. 8 + 5 x 4 =
28 tiny runs (~10 s of LIGGGHTS and ~3 s of analysis each on one core: 6.3 CPU-minutes in all,
measured); ``--quick`` is a smoke run (M = 2, N = 1, one change: 3 runs).

False alarms: the unchanged case's rows are one check each; the false-alarm rate per observable
is measured over many checks drawn from the pool of unchanged realizations (the baseline's
max(M) and the unchanged check's max(N), and those of ``--pool-runs``; all distinct seeds): for
each (M, N), ``--splits`` random disjoint draws of M baseline and N check realizations, the
fraction in which the observable's own p < alpha (a per-observable test at alpha) and in which
Holm flags it, and the fraction of draws with any flag (the family-wise rate, at most alpha if
the t-test's assumptions hold). For comparison, the median and 95th percentile of the first
fraction for an observable with normal scatter in a pool of the same size (400 simulated
pools). The draws share realizations, so they are not independent: with P pooled realizations
there are at most P / (M + N) disjoint checks, and a rate is known only to about its binomial
error for that many (stated in the output).

Outputs: ``DIR/power_table.csv``, ``DIR/false_alarms.csv`` (per observable),
``DIR/false_alarm_family.csv`` (family-wise, normal reference) and the JSON result under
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import claim_directory, write_result  # noqa: E402

CHANGES = {
    "none": {},
    "friction 0.5->0.3": {"material": {"friction": 0.3}},
    "youngs_modulus 5e6->2e7": {"material": {"youngs_modulus": 2e7}},
    "speed 0.02->0.04": {"protocol": {"speed": 0.04}},
    "friction 0.5->0.05": {"material": {"friction": 0.05}},  # last: keeps the others' seeds
}
KEYS = ("w_s", "drive_force", "phi_bulk_sheared")


def _changed(case, change: dict):
    from dem_cases.case import Case

    d = case.to_dict()
    for section, fields in change.items():
        d[section] = dict(d[section]) | fields
    return Case.from_dict(d)


def _runs(case, n: int, root: Path) -> list[Path]:
    from analysis.regress.workflow import _observe_all, run_realizations

    dirs = run_realizations(case, n, root / "runs", cache_dir=root / "runs" / ".cache")
    _observe_all(dirs, None)
    return dirs


def _row(label: str, m: int, n: int, rows, alpha: float) -> dict:
    from analysis.regress.stats import power

    flagged = [r.observable for r in rows if r.verdict == "REGRESSION"]
    out = {"change": label, "M": m, "N": n, "detected": bool(flagged),
           "flagged": ";".join(flagged), "tested": sum(math.isfinite(r.p) for r in rows)}
    fam = max(1, out["tested"])
    for r in rows:
        if r.observable not in KEYS:
            continue
        mean = abs(r.baseline.mean)
        out[f"{r.observable} detects"] = r.detectable_relative
        out[f"{r.observable} shift"] = r.difference / mean if mean else math.nan
        out[f"{r.observable} power@shift"] = power(r.difference, r.baseline.std, r.baseline.n,
                                                   r.now.n, alpha, fam)
        out[f"{r.observable} z"] = r.z
    return out


def false_alarms(pool: list[dict], ms, ns, alpha: float, splits: int, seed: int = 0,
                 reference_pools: int = 400) -> tuple[list[dict], list[dict]]:
    """False-alarm rates of the statistical check of unchanged realizations (the module
    docstring): ``(per_observable, family)`` rows for every (M, N) with M + N <= len(pool)."""
    from analysis.regress.stats import compare, summarise

    rng = np.random.default_rng(seed)
    per_obs, family = [], []
    for m in ms:
        for n in ns:
            if m + n > len(pool):
                continue
            below: dict[str, int] = {}
            flagged: dict[str, int] = {}
            tested: dict[str, int] = {}
            any_flag = 0
            for _ in range(splits):
                idx = rng.permutation(len(pool))
                rows = compare({"c": summarise([pool[i] for i in idx[:m]])},
                               {"c": summarise([pool[i] for i in idx[m:m + n]])}, alpha)
                any_flag += any(r.verdict == "REGRESSION" for r in rows)
                for r in rows:
                    if math.isfinite(r.p):
                        tested[r.observable] = tested.get(r.observable, 0) + 1
                        below[r.observable] = below.get(r.observable, 0) + (r.p < alpha)
                        flagged[r.observable] = flagged.get(r.observable, 0) + (
                            r.verdict == "REGRESSION")
            indep = len(pool) // (m + n)
            med, p95 = normal_reference(len(pool), m, n, alpha, splits, reference_pools)
            family.append({"M": m, "N": n, "pool": len(pool), "draws": splits,
                           "independent_checks": indep,
                           "family_wise": any_flag / splits, "alpha": alpha,
                           "normal p<alpha median": med, "normal p<alpha p95": p95})
            for k, t in tested.items():
                per_obs.append({"M": m, "N": n, "observable": k, "draws": t,
                                "p<alpha": below[k] / t, "flagged (Holm)": flagged[k] / t,
                                "alpha": alpha})
    return per_obs, family


def extra_unchanged(roots, base_case, seen: set[str], gammas) -> list[dict]:
    """Observables of the completed realizations under ``roots`` (runs roots holding ensemble
    directories, or ensemble directories) of the unchanged ``base_case`` (same physics, any
    seed) whose case hash is not in ``seen`` (distinct seeds only; ``seen`` is updated)."""
    from analysis.regress.baseline import case_key
    from analysis.regress.workflow import _observe_all, _rows, _run_dirs_of
    from dem_cases.case import Case
    from dem_cases.ensemble import is_ensemble_dir

    key, dirs = case_key(base_case), []
    for root in map(Path, roots):
        ens = [root] if is_ensemble_dir(root) else sorted(
            p for p in root.iterdir() if p.is_dir() and is_ensemble_dir(p))
        for d in _run_dirs_of(ens):
            c = Case.from_toml(d / "case.toml")
            if case_key(c) == key and c.hash() not in seen:
                seen.add(c.hash())
                dirs.append(d)
    _observe_all(dirs, None)
    return _rows(dirs, gammas)


def normal_reference(size: int, m: int, n: int, alpha: float, draws: int, pools: int = 400,
                     seed: int = 1) -> tuple[float, float]:
    """Median and 95th percentile of the fraction of ``draws`` (M baseline, N check, disjoint)
    from a pool of ``size`` normal values in which the pooled Student test gives p < alpha:
    what :func:`false_alarms` reads for an observable with normal scatter, given that the
    draws share one pool (vectorised; df = M + N - 2)."""
    from scipy import stats

    rng = np.random.default_rng(seed)
    frac = np.empty(pools)
    for k in range(pools):
        v = rng.normal(size=size)
        idx = np.argsort(rng.random((draws, size)), axis=1)
        a, b = v[idx[:, :m]], v[idx[:, m:m + n]]
        ss = (a.var(axis=1, ddof=1) * (m - 1) if m > 1 else 0.0) + \
             (b.var(axis=1, ddof=1) * (n - 1) if n > 1 else 0.0)
        sp = np.sqrt(ss / (m + n - 2))
        t = (b.mean(axis=1) - a.mean(axis=1)) / (sp * np.sqrt(1 / m + 1 / n))
        frac[k] = np.mean(2 * stats.t.sf(np.abs(t), m + n - 2) < alpha)
    return float(np.median(frac)), float(np.percentile(frac, 95))


def _print_false_alarms(per_obs: list[dict], family: list[dict], alpha: float) -> None:
    fo = pd.DataFrame(per_obs)
    keys = [k for k in (*KEYS, "gamma_final") if k in set(fo["observable"])]
    wide = fo.pivot_table(index=["M", "N"], columns="observable", values="p<alpha")
    worst = fo.loc[fo.groupby(["M", "N"])["p<alpha"].idxmax()].set_index(["M", "N"])
    out = pd.DataFrame(family).set_index(["M", "N"])[[
        "independent_checks", "family_wise", "normal p<alpha median", "normal p<alpha p95"]]
    out = out.join(wide[keys].add_prefix("p<a: ")).join(
        worst[["observable", "p<alpha"]].rename(columns={"observable": "worst",
                                                         "p<alpha": "p<a: worst"}))
    print(f"false alarms of the unchanged case (draws from the pooled unchanged "
          f"realizations; alpha = {alpha}; 'p<a' = fraction of draws with the observable's "
          f"own p < alpha, expected alpha; 'normal p<alpha': that fraction for an observable "
          f"with normal scatter and a pool of this size, median and 95th percentile):")
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(out.to_string(float_format=lambda v: f"{v:.3g}"))


def main(argv=None) -> int:
    from analysis.regress.observables import gamma_points
    from analysis.regress.stats import compare, state_power, summarise
    from analysis.regress.workflow import _rows, check_seed
    from dem_cases.case import Case

    ap = argparse.ArgumentParser(prog="splitbottom bench regress_power",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--out", type=Path, default=None,
                    help="benchmark directory (resumable; default runs/bench_regress_power)")
    ap.add_argument("--preset", default="tiny_spheres_straight")
    ap.add_argument("--m", type=int, nargs="+", default=[2, 4, 8],
                    help="baseline sizes (the first M of max(M) realizations)")
    ap.add_argument("--n", type=int, nargs="+", default=[1, 2, 4],
                    help="check sizes (the first N of max(N) fresh realizations)")
    ap.add_argument("--changes", nargs="+", choices=list(CHANGES), default=list(CHANGES),
                    metavar="CHANGE", help="; ".join(CHANGES))
    ap.add_argument("--alpha", type=float, default=0.01, help="family-wise rate (Holm)")
    ap.add_argument("--pool-runs", nargs="+", type=Path, default=[], metavar="DIR",
                    help="more realizations of the unchanged preset (runs roots or ensemble "
                    "directories, e.g. a `regress record`'s) for the false-alarm pool")
    ap.add_argument("--splits", type=int, default=400,
                    help="draws per (M, N) for the false-alarm rates (default 400)")
    ap.add_argument("--quick", action="store_true", help="smoke run (3 runs)")
    args = ap.parse_args(argv)
    if args.quick:
        args.m, args.n, args.changes = [2], [1], ["friction 0.5->0.3"]
    root = args.out or Path("runs/bench_regress_power" + ("-quick" if args.quick else ""))
    claim_directory(root, {"preset": args.preset}, "bench regress_power", "bench.json")
    started = datetime.datetime.now(datetime.UTC)
    m_max, n_max = max(args.m), max(args.n)
    print(f"bench regress_power: {args.preset}, baseline {m_max}, {len(args.changes)} "
          f"change(s) x {n_max}: {m_max + len(args.changes) * n_max} runs in {root}",
          flush=True)
    base_case = Case.from_preset(args.preset)
    base_dirs = _runs(base_case, m_max, root)
    first = _rows(base_dirs, None)
    gammas = gamma_points([r.get("gamma_final", math.nan) for r in first])
    base_rows = _rows(base_dirs, gammas)
    table, pool = [], list(base_rows)
    seen = {Case.from_toml(d / "case.toml").hash() for d in base_dirs}
    for label in args.changes:
        j = list(CHANGES).index(label)  # its seed block does not depend on --changes
        case = _changed(base_case, CHANGES[label])
        case = Case.from_dict(case.to_dict() | {"seed": check_seed(base_case.seed, m_max,
                                                                   100 + j)})
        dirs = _runs(case, n_max, root)
        rows_c = _rows(dirs, gammas)
        if label == "none":
            pool += rows_c
            seen |= {Case.from_toml(d / "case.toml").hash() for d in dirs}
        for m in args.m:
            b = {"c": summarise(base_rows[:m])}
            for n in args.n:
                rows = state_power(compare(b, {"c": summarise(rows_c[:n])}, args.alpha),
                                   args.alpha)
                table.append(_row(label, m, n, rows, args.alpha))
                t = table[-1]
                print(f"  {label}, M = {m}, N = {n}: "
                      f"{'DETECTED ' + t['flagged'] if t['detected'] else 'not detected'}",
                      flush=True)
    df = pd.DataFrame(table)
    df.to_csv(root / "power_table.csv", index=False, float_format="%.4g")
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(df.drop(columns=[c for c in df if c.endswith(" z")]).to_string(
            index=False, float_format=lambda v: f"{v:.3g}"))
    if args.pool_runs:
        extra = extra_unchanged(args.pool_runs, base_case, seen, gammas)
        print(f"false-alarm pool: {len(pool)} + {len(extra)} realizations from "
              f"{', '.join(map(str, args.pool_runs))}", flush=True)
        pool += extra
    per_obs, family = false_alarms(pool, args.m, args.n, args.alpha, args.splits)
    pd.DataFrame(per_obs).to_csv(root / "false_alarms.csv", index=False, float_format="%.4g")
    pd.DataFrame(family).to_csv(root / "false_alarm_family.csv", index=False,
                                float_format="%.4g")
    _print_false_alarms(per_obs, family, args.alpha)
    path = write_result("regress_power_table", {
        "table": table, "false_alarm_family": family, "false_alarm_observables": per_obs,
        "setup": {"preset": args.preset, "m": args.m, "n": args.n, "changes": args.changes,
                  "alpha": args.alpha, "gamma_points": gammas, "splits": args.splits,
                  "pooled_unchanged": len(pool),
                  "pool_runs": [str(p) for p in args.pool_runs]}}, args=args, quick=args.quick,
        started=started)
    print(f"wrote {root / 'power_table.csv'}, {root / 'false_alarms.csv'}, "
          f"{root / 'false_alarm_family.csv'}; result: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
