"""``splitbottom compare RUN_DIR -o DIR``: a DEM run's w(γ) against the calibrated band model.

Analyzes the run when ``RUN_DIR/analysis`` is missing or stale (the run changed since),
calibrates the band model against its surface w(γ) (cached in DIR/cache) and writes
comparison.csv/png next to the calibration files.  A run that has not completed is named
PARTIAL at the start and the end of the output and in calibration.json (``target_run``).
An ensemble directory (``ensemble.json``) is analysed and pooled first
(:func:`analysis.ensemble.analyze_ensemble`); the calibration uses the pooled w(γ) with the
jackknife errors over realizations.
"""

from __future__ import annotations

import time
from pathlib import Path

from analysis.cli._args import add_output
from analysis.cli.commands.calibrate import (
    add_fit_args,
    claim_output,
    fit_options,
    fit_target,
    load_target,
    partial_note,
)


def _compare(args) -> int:
    from analysis.calibration.compare import rms_residual, write_calibration, write_comparison
    from analysis.pipeline import run_status

    options = fit_options(args)  # checked before the dumps are analysed
    out = Path(args.output)
    curve, meta = load_target(args.run_dir, args.no_progress)
    if meta.get("n_realizations"):
        print(f"{meta['ensemble_dir']}: pooled w(γ) of {meta['n_realizations']} realizations "
              f"(errors: jackknife over realizations)")
    t0 = time.perf_counter()
    with claim_output(args, "compare", args.run_dir):
        res = fit_target(curve, meta, options, out, args.no_progress)
        files = write_calibration(res, out, label="DEM", run=run_status(args.run_dir))
        files.update(write_comparison(res, out, label="DEM"))
    print("\n".join(res.summary_lines()))
    rms, n_used = rms_residual(res)
    print(f"RMS(data − model) of w/w_s = {rms:.3f} over the {n_used} fitted points; "
          f"{time.perf_counter() - t0:.1f} s")
    for role, path in files.items():
        print(f"  {role:16s} {path}")
    partial_note(args.run_dir)
    return 0


def register(sub) -> None:
    p = sub.add_parser("compare", help="DEM w(γ) against the calibrated band model (PNG, CSV)",
                       description=__doc__)
    p.add_argument("run_dir", metavar="RUN_DIR", help="dem_cases run dir, ensemble dir (the "
                   "pooled curve with its jackknife errors) or analyze output dir")
    add_output(p)
    add_fit_args(p)
    p.set_defaults(func=_compare)
