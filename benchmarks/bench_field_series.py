"""``splitbottom bench field_series``: the cost of the γ-resolved fields against the time average.

On an analysed run or ensemble directory (``--target``; default, and with ``--quick``, an
analysed copy of the shipped ``analysis/data/contacts_run``) the same run times, best of
``--repeat``, alternating:

1. :func:`analysis.fields.run_fields`: the time-averaged fields (what the report's maps cost
   before the series);
2. :func:`analysis.fields.windows.field_series` with the windows of the w(γ) frame pairs:
   the series *and* the time average in one pass (what the report's maps and its fields
   against γ cost now).

It checks that the series' time average equals ``run_fields`` (relative difference ≤ 1e-9)
and writes the times, their ratio and the setup as JSON under ``benchmarks/results/``.

Usage: ``splitbottom bench field_series [--quick] [--target DIR] [--spacing 0.5]``
"""

from __future__ import annotations

import argparse
import datetime
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from analysis.fields import FieldOptions, run_fields
from analysis.fields.windows import field_series
from analysis.pipelines.analyze import analyze_run

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_result  # noqa: E402

SHIPPED = HERE.parent / "analysis" / "data" / "contacts_run"


def _parse(argv):
    p = argparse.ArgumentParser(prog="splitbottom bench field_series",
                                description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="the shipped run, one repeat")
    p.add_argument("--target", default=None,
                   help="an analysed run or ensemble directory (default: the shipped run)")
    p.add_argument("--spacing", type=float, default=0.5, help="grid spacing [d] (the report's)")
    p.add_argument("--repeat", type=int, default=2, help="best of this many runs of each")
    args = p.parse_args(argv)
    if args.quick:
        args.target, args.repeat = None, 1
    return args


def _max_rel(a, b) -> float:
    scale = float(np.nanmax(np.abs(b))) or 1.0
    return float(np.nanmax(np.abs(np.asarray(a) - np.asarray(b)))) / scale


def main(argv=None) -> int:
    args = _parse(argv)
    started = datetime.datetime.now(datetime.UTC)
    with tempfile.TemporaryDirectory() as tmp:
        target = args.target
        if target is None:
            target = Path(tmp) / "contacts_run"
            shutil.copytree(SHIPPED, target)
            analyze_run(target)
        opts = FieldOptions(spacing=args.spacing)
        t_avg, t_ser = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            whole = run_fields(target, opts)
            t1 = time.perf_counter()
            series = field_series(target, opts)
            t_avg.append(t1 - t0)
            t_ser.append(time.perf_counter() - t1)
    diff = max(_max_rel(getattr(series.total.fields, n), getattr(whole.fields, n))
               for n in whole.fields.NAMES)
    if whole.stress is not None:
        diff = max(diff, _max_rel(series.total.stress.sigma, whole.stress.sigma))
    f = whole.fields
    setup = {"target": str(args.target or "analysis/data/contacts_run (analysed copy)"),
             "realizations": series.n_realizations, "windows": len(series.windows),
             "samples": int(f.n_samples), "contact frames": int(series.n_contacts.sum()),
             "grid points": int(f.a.size * f.z.size), "spacing [d]": args.spacing,
             "max relative difference total/run_fields": diff}
    rows = [{"step": "time average (run_fields)", "s": min(t_avg), "ratio": 1.0},
            {"step": "series + time average (field_series)", "s": min(t_ser),
             "ratio": min(t_ser) / min(t_avg)}]
    print(f"{setup['target']}: {setup['realizations']} realization(s), {setup['windows']} γ "
          f"windows, {setup['samples']} samples, {setup['contact frames']} contact frames, "
          f"{setup['grid points']} grid points (spacing {args.spacing:g} d)")
    for r in rows:
        print(f"{r['step']:<40} {r['s']:>8.2f} s  x{r['ratio']:.2f}")
    print(f"max relative difference of the series' time average to run_fields: {diff:.1e}")
    path = write_result("field_series", {"setup": setup, "timings": rows}, args=args,
                        quick=args.quick, started=started)
    print(f"results: {path}", file=sys.stderr)
    return 0 if diff <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
