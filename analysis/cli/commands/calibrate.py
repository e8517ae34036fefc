"""``splitbottom calibrate CURVE.csv|ANALYZE_DIR|RUN_DIR -o DIR``: fit the band model to w(γ).

The curve is a CSV with ``gamma, w[, w_err]`` (w in grain diameters), a ``splitbottom
analyze`` output directory (``widths.csv`` + ``summary.json``) or a dem_cases run directory
(analyzed first when ``analysis/`` is missing; its filling height comes from run.json).
Writes calibration.csv/json, landscape.csv, model_curve.csv and calibration.png; the model
evaluations are cached in DIR/cache, so a rerun (or a resumed, interrupted one) is fast.
"""

from __future__ import annotations

import time
from pathlib import Path

from analysis.cli._args import add_no_progress, add_output, add_overwrite


def add_fit_args(p) -> None:
    """Options shared by ``calibrate``, ``compare`` and ``demo``."""
    g = p.add_argument_group("calibration")
    g.add_argument("--height-d", type=float,
                   help="filling height H in grain diameters (default: from run.json)")
    g.add_argument("--w-stationary", type=float,
                   help="stationary width in d (default: analyze's stationary zone, or the "
                        "mean w of the last third of the γ range)")
    g.add_argument("--H-tilde", type=int, dest="H_tilde",
                   help="fix H̃ = H/a instead of solving it from the height")
    g.add_argument("--fit", choices=("ratio", "gamma0"), default="ratio",
                   help="'gamma0': fit γ0 as well as σ_r/m_r (default: only σ_r/m_r)")
    g.add_argument("--gamma0", type=float, default=0.0,
                   help="γ0 when not fitted (0 = off; default 0)")
    g.add_argument("--refresh", choices=("path", "path+neighbours"), default="path+neighbours",
                   help="band-model refresh mode (default path+neighbours: the paper's transient)")
    g.add_argument("--geometry", choices=("straight", "cylinder"),
                   help="band-model cell (default: the run's geometry, else straight)")
    g.add_argument("--split-radius-d", type=float,
                   help="cylinder: split radius R_s in d (default: from run.json)")
    g.add_argument("--R", type=int, help="realizations per model evaluation (default 1024, "
                                         "quick 96)")
    g.add_argument("--seed", type=int, default=0, help="seed of all evaluations (default 0)")
    g.add_argument("--seed-boot", type=int,
                   help="refits with N further seeds for the model-noise spread (default 3, "
                        "quick 0)")
    g.add_argument("--unweighted", action="store_true",
                   help="ignore w_err: σ_i = 1 and errors scaled by the residuals (when the "
                        "per-fit errors understate the frame-to-frame scatter)")
    g.add_argument("--strain-scale", type=float, dest="strain_scale",
                   help="fix the strain scale s (measured γ = s × model strain at one lattice "
                        "displacement per event; default: fitted)")
    g.add_argument("--gamma-min", type=float, dest="gamma_min",
                   help="fit only points at γ >= this (the others are shown, not fitted: the "
                        "band model has no elastic loading); default from the run's grains, "
                        "the paper's onset of the transient: 0.05 for spheres, 0.1 for other "
                        "shapes; 0 for a CSV")
    g.add_argument("--boot", type=int, dest="n_boot",
                   help="bootstrap refits over the DEM realizations (default 20, quick 10; "
                        "0 = off; needs an ensemble)")
    g.add_argument("--force", action="store_true",
                   help="return the numbers of a calibration that is not meaningful (H̃ at "
                        "the edge, H̃·a ≠ H, transient below the model's first event, χ²/dof "
                        "too large), flagged UNRELIABLE, instead of failing")
    g.add_argument("--quick", action="store_true", help="coarse grid and R (smoke runs)")
    g.add_argument("--model-cache", dest="model_cache", metavar="DIR",
                   help="band-model evaluation cache to use instead of OUTPUT/cache, e.g. "
                        "another calibration's: an evaluation depends on the model's parameters, "
                        "seed and R, not on the data, so calibrations of related curves share "
                        "most of their evaluations")
    add_overwrite(p, note="a rerun on the same input keeps the cache")
    add_no_progress(p)


def fit_options(args):
    """The :class:`~analysis.pipeline.FitOptions` of the parsed calibration options (a
    ``--model-cache`` that is a file is refused here, before any work)."""
    from analysis.pipeline import FitOptions, check_model_cache

    check_model_cache(args.model_cache)

    return FitOptions(
        height_d=args.height_d, w_stationary=args.w_stationary, H_tilde=args.H_tilde,
        fit=args.fit, gamma0=args.gamma0, refresh=args.refresh, geometry=args.geometry,
        split_radius_d=args.split_radius_d, R=args.R, seed=args.seed, seed_boot=args.seed_boot,
        unweighted=args.unweighted, quick=args.quick, strain_scale=args.strain_scale,
        n_boot=args.n_boot, force=args.force, gamma_min=args.gamma_min,
        model_cache=args.model_cache)


def load_target(target: str, no_progress: bool = False):
    """(curve, meta) of a CSV, an analyze directory or a run directory (analyzed if needed);
    a partial run is warned about first (:func:`partial_note`)."""
    from analysis.cli._progress import Counter
    from analysis.pipeline import load_target as load
    from analysis.pipeline import needs_analysis

    partial_note(target)
    if needs_analysis(target):
        print(f"{target}: no current analysis/ (missing, or the run changed since): analyzing "
              f"the dumps (as `splitbottom analyze {target}`)")
    return load(target, progress=Counter("frames", "frame", enabled=not no_progress).wrap)


def partial_note(target: str) -> None:
    """Print the ``warning: ... PARTIAL run`` line of a run that has not completed (at the
    start of the output, and again at its end)."""
    from analysis.pipeline import partial_run_note

    note = partial_run_note(target)
    if note:
        print(f"warning: {note}")


def fit_target(curve, meta, options, out: Path, no_progress: bool = False):
    """Calibrate with a progress bar over the model evaluations; returns the result."""
    from analysis.cli._progress import Counter
    from analysis.pipeline import fit_curve

    with Counter("band-model evaluations", "eval", enabled=not no_progress) as bar:
        return fit_curve(curve, meta, options, out, progress=bar)


def claim_output(args, command: str, target: str):
    """The output directory's manifest (:func:`analysis.outputs.open_output`) of
    ``calibrate``/``compare``: the model-evaluation cache survives a rerun on the same input."""
    from analysis.outputs import arguments_of, open_output, target_inputs

    return open_output(args.output, command, arguments_of(args), target_inputs(target),
                       overwrite=args.overwrite, keep=("cache",))


def _calibrate(args) -> int:
    from analysis.calibration.compare import write_calibration
    from analysis.pipeline import run_status

    options = fit_options(args)  # checked before the dumps are analysed
    out = Path(args.output)
    curve, meta = load_target(args.target, args.no_progress)
    print(f"{meta['source']}: {len(curve)} points, γ = {curve['gamma'].min():.3g} .. "
          f"{curve['gamma'].max():.3g}")
    t0 = time.perf_counter()
    with claim_output(args, "calibrate", args.target):
        res = fit_target(curve, meta, options, out, args.no_progress)
        files = write_calibration(res, out, label=Path(meta["source"]).name,
                                  run=run_status(args.target))
    print("\n".join(res.summary_lines()))
    print(f"calibration took {time.perf_counter() - t0:.1f} s")
    for role, path in files.items():
        print(f"  {role:10s} {path}")
    partial_note(args.target)
    return 0


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit band-model parameters (σ_r/m_r, γ0, a, H̃) to a "
                                         "measured w(γ)", description=__doc__)
    p.add_argument("target", metavar="CURVE_OR_DIR",
                   help="CSV (gamma, w[, w_err] in d), analyze output dir or run dir")
    add_output(p)
    add_fit_args(p)
    p.set_defaults(func=_calibrate)
