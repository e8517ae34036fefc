"""``splitbottom compare RUN_DIR -o DIR``: a DEM run's w(γ) against the calibrated band model.

Analyzes the run when ``RUN_DIR/analysis`` is missing or stale (the run changed since),
calibrates the band model against its surface w(γ) (cached in DIR/cache) and writes
comparison.csv/png next to the calibration files.  A run that has not completed is named
PARTIAL at the start and the end of the output and in calibration.json (``target_run``).
An ensemble directory (``ensemble.json``) is analysed and pooled first
(:func:`analysis.pipelines.analyze.analyze_ensemble`); the calibration uses the pooled w(γ) with the
jackknife errors over realizations.
"""

from __future__ import annotations

from analysis.cli._args import add_output
from analysis.cli.commands.calibrate import add_fit_args, calibrate_command, partial_note


def _compare(args) -> int:
    done = calibrate_command(args, args.run_dir, compare=True)
    print("\n".join(done.result.summary_lines()))
    rms, n_used = done.rms
    print(f"RMS(data − model) of w/w_s = {rms:.3f} over the {n_used} fitted points; "
          f"{done.wall_s:.1f} s")
    for role, path in done.files.items():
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
