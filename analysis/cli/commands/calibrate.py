"""``splitbottom calibrate CURVE.csv|ANALYZE_DIR|RUN_DIR -o DIR``: fit the band model to w(γ).

The curve is a CSV with ``gamma, w[, w_err]`` (w in grain diameters), a ``splitbottom
analyze`` output directory (``widths.csv`` + ``summary.json``) or a dem_cases run directory
(analyzed first when ``analysis/`` is missing; its filling height comes from run.json).
Writes calibration.csv/json, landscape.csv, model_curve.csv, calibration.png and the profile
over H̃ (profile.csv, profile.png); the model evaluations are cached in DIR/cache, so a rerun
(or a resumed, interrupted one) is fast.  With several targets (``calibrate ENS1 ENS2 ...
--height-d H1 --height-d H2``): the joint calibration of one material at several depths
(joint.json, joint_targets.csv, joint_profile.csv, joint_curves.csv, joint.png).
"""

from __future__ import annotations

from analysis.cli._args import add_force, add_no_progress, add_output, add_overwrite, flag_errors
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

calibrate_pipeline = load("analysis.pipelines.calibrate")
status_pipeline = load("analysis.pipelines.status")
outputs = load("analysis.outputs")


def add_fit_args(p, several: bool = False, R_default: int = 1024) -> None:
    """Options shared by ``calibrate``, ``compare`` and ``demo`` (``several``: calibrate's
    ``--height-d`` may be given once per target; ``R_default``: the default ``--R`` the help
    names)."""
    g = p.add_argument_group("calibration")
    if several:
        g.add_argument("--height-d", type=float, action="append",
                       help="filling height H in grain diameters (default: from run.json); "
                            "with several targets give it once per target, in order")
    else:
        g.add_argument("--height-d", type=float,
                       help="filling height H in grain diameters (default: from run.json)")
    g.add_argument("--w-stationary", type=float, dest="w_stationary_d",
                   help="stationary width in d (default: analyze's stationary zone, or the "
                        "mean w of the last third of the γ range)")
    g.add_argument("--H-tilde", type=int, dest="H_tilde",
                   help="fix H̃ = H/a (an integer >= 2) instead of profiling over it")
    g.add_argument("--fit", choices=("ratio", "gamma0"), default="ratio",
                   help="'gamma0': fit γ0 as well as σ_r/m_r (default: only σ_r/m_r)")
    g.add_argument("--gamma0", type=float,
                   help="γ0 when not fitted (0 = off; default 0)")
    g.add_argument("--refresh", choices=("path", "path+neighbours"),
                   help="band-model refresh mode (default path+neighbours: the paper's transient)")
    g.add_argument("--geometry", choices=("straight", "cylinder"),
                   help="band-model cell (default: the run's geometry, else straight)")
    g.add_argument("--split-radius-d", type=float,
                   help="cylinder: split radius R_s in d (default: from run.json)")
    g.add_argument("--R", type=int, help=f"realizations per model evaluation (default "
                                         f"{R_default}, quick 96)")
    g.add_argument("--no-survey", dest="survey", action="store_false", default=None,
                   help="fit every lattice of the H̃ profile in full (default: survey each on "
                        "the coarse σ_r/m_r grid first, fit in full only those it cannot "
                        "exclude)")
    g.add_argument("--seed", type=int, help="seed of all evaluations (default 0)")
    g.add_argument("--seed-boot", type=int,
                   help="N further model seeds: every lattice's χ²_tot is their mean and "
                        "their spread the model-noise allowance (default 8, quick 0)")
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
    add_force(g, "return the numbers of a calibration that is not meaningful (the height "
                 "condition fails at the best lattice, transient below the model's first "
                 "event, χ²/dof too large), flagged UNRELIABLE, instead of failing")
    g.add_argument("--quick", action="store_true", help="coarse grid and R (smoke runs)")
    g.add_argument("--no-posterior", dest="no_posterior", action="store_true",
                   help="skip the posterior over the cached model evaluations (its intervals "
                        "in calibration.json and corner.png; ~1 s, no model run)")
    g.add_argument("--model-cache", dest="model_cache", metavar="DIR",
                   help="band-model evaluation cache to use instead of OUTPUT/cache, e.g. "
                        "another calibration's: an evaluation depends on the model's parameters, "
                        "seed and R, not on the data, so calibrations of related curves share "
                        "most of their evaluations")
    add_overwrite(p, note="a rerun on the same input keeps the cache")
    add_no_progress(p)


#: the parameters of FitOptions and CalibrationConfig that errors name, and their flags
FLAGS = {"height_d": "--height-d", "w_stationary_d": "--w-stationary", "H_tilde": "--H-tilde",
         "split_radius_d": "--split-radius-d", "model_cache": "--model-cache",
         "n_seed_boot": "--seed-boot", "n_boot": "--boot", "gamma_min": "--gamma-min",
         "strain_scale": "--strain-scale", "survey": "--no-survey"}

#: calibration options that are fields of CalibrationConfig (dest -> field); the rest of
#: add_fit_args' options are those of FitOptions, under their own names
_SETTINGS = {"gamma0": "gamma0", "refresh": "refresh", "geometry": "geometry", "R": "R",
             "seed": "seed", "seed_boot": "n_seed_boot", "gamma_min": "gamma_min",
             "n_boot": "n_boot", "survey": "survey"}


def fit_options(args):
    """The :class:`~analysis.pipelines.calibrate.FitOptions` of the parsed calibration
    options, validated (a ``--model-cache`` that is a file is refused here, before any
    work)."""
    with flag_errors(FLAGS):
        return _fit_options(args)


def _fit_options(args):
    settings = {field: getattr(args, dest) for dest, field in _SETTINGS.items()
                if getattr(args, dest) is not None}
    settings["fit_gamma0"] = args.fit == "gamma0"
    if args.strain_scale is not None:  # a fixed strain scale; None fits it
        settings.update(fit_strain_scale=False, strain_scale=args.strain_scale)
    if args.force:
        settings["allow_unreliable"] = True
    height = args.height_d
    if isinstance(height, list):  # calibrate's --height-d (once per target)
        height = height[0] if len(height) == 1 else None
    return calibrate_pipeline.FitOptions(
        height_d=height, w_stationary_d=args.w_stationary_d, H_tilde=args.H_tilde,
        split_radius_d=args.split_radius_d, unweighted=args.unweighted, quick=args.quick,
        model_cache=args.model_cache, posterior=not getattr(args, "no_posterior", False),
        settings=settings)


def partial_note(target: str) -> None:
    """Print the ``warning: ... PARTIAL run`` line of a run that has not completed (at the
    start of the output, and again at its end)."""
    note = status_pipeline.partial_run_note(target)
    if note:
        print(f"warning: {note}")


def calibrate_command(args, target: str, compare: bool):
    """``calibrate`` and ``compare``: the pipeline with a progress bar over the model
    evaluations; prints the partial-run warning first and last; returns the result."""
    options = fit_options(args)  # checked before the dumps are analysed
    partial_note(target)
    frames = Counter("frames", "frame", enabled=not args.no_progress)
    with flag_errors(FLAGS), \
            Counter("band-model evaluations", "eval", enabled=not args.no_progress) as bar:
        done = calibrate_pipeline.calibrate_target(
            target, args.output, options, compare=compare, overwrite=args.overwrite,
            arguments=outputs.arguments_of(args), progress=bar, frames=frames.wrap,
            notify=print)
    frames.close()
    return done


def _joint(args) -> int:
    """Several targets: the joint calibration (one a, one σ_r/m_r)."""
    if args.H_tilde is not None or args.w_stationary_d is not None or args.fit == "gamma0":
        raise ValueError("--H-tilde, --w-stationary and --fit gamma0 apply to one target; a "
                         "joint calibration profiles over the shared a with γ0 fixed")
    options = fit_options(args)
    with flag_errors(FLAGS), \
            Counter("band-model evaluations", "eval", enabled=not args.no_progress) as bar:
        res, files = calibrate_pipeline.calibrate_joint_targets(
            args.target, args.output, options, heights=args.height_d or [],
            overwrite=args.overwrite, arguments=outputs.arguments_of(args), progress=bar,
            notify=print)
    print("\n".join(res.summary_lines()))
    for role, path in files.items():
        print(f"  {role:10s} {path}")
    return 0


def _calibrate(args) -> int:
    if len(args.target) > 1:
        return _joint(args)
    args.target = args.target[0]
    done = calibrate_command(args, args.target, compare=False)
    print("\n".join(done.result.summary_lines()))
    print(f"calibration took {done.wall_s:.1f} s")
    for role, path in done.files.items():
        print(f"  {role:10s} {path}")
    partial_note(args.target)
    return 0


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit band-model parameters (σ_r/m_r, γ0, a, H̃) to a "
                                         "measured w(γ)", description=__doc__)
    p.add_argument("target", metavar="CURVE_OR_DIR", nargs="+",
                   help="CSV (gamma, w[, w_err] in d), analyze output dir, run dir or ensemble "
                        "dir; several: a joint calibration of depths of one material (one a, "
                        "one σ_r/m_r; --height-d once per target)")
    add_output(p)
    add_fit_args(p, several=True)
    p.set_defaults(func=_calibrate)
