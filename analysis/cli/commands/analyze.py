"""``splitbottom analyze``: zone profiles, w(γ), density(γ), S(γ) and Θ_av(γ) of a run.

The target is a dump (file or glob pattern), a run directory or an ensemble directory (each
realization analysed as a run, then pooled, output ``ENSEMBLE/analysis/``); the pipeline is
:func:`analysis.pipelines.analyze.analyze`.  Run parameters come from a ``run.json`` in the
run directory (or beside the dump) — keys listed by ``splitbottom analyze --help-keys`` — and
explicit options override them, so dumps from any input script work with options alone.

``analyze T1 T2 ... --ensemble`` pools dumps from anywhere as realizations of one case: each
target (a dump file, a quoted glob pattern of one run's frames, or a run directory) is analysed
with the same options into ``OUTPUT/realizations/rNN/`` and the analyses are pooled as an
ensemble directory's are (default output ``./analysis-ensemble``).
"""

from __future__ import annotations

from analysis.cli._args import add_fresh, add_no_progress, add_output, add_overwrite
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

analyze_pipeline = load("analysis.pipelines.analyze")
status_pipeline = load("analysis.pipelines.status")
observables = load("analysis.observables")
outputs = load("analysis.outputs")
dem_ensemble = load("dem_cases.ensemble")

#: options that change a single run's analysis; an ensemble's realizations use their defaults
_RUN_OPTIONS = ("format", "periodic", "geometry", "d", "timestep", "speed",
                "fixed_speed", "angular_velocity", "axis", "z_bottom", "bin_width", "surface_depth",
                "slice", "zone_halfwidth", "density_z", "stationary_fraction",
                "stationary_zone", "every", "local", "local_names", "profile", "shear_start",
                "types", "no_bin_correction")


def _print_result(res) -> None:
    """The summary lines of ``analyze``: frames, stationary zone, final strain, γc fits."""
    series, params = res.series, res.params
    y0_s, w_s = series.stationary_zone
    d = params.d
    print(f"{res.trajectory!r}: {res.n_frames} frames, geometry {params.geometry}, d = {d:g} m")
    print(f"stationary zone: y0 = {y0_s / d:.3f} d, w = {w_s / d:.3f} d; "
          f"final strain γ = {series.gamma[-1]:.4g}"
          + (f" (γ0 = {series.gamma0:.4g} before the first frame)" if series.gamma0 else ""))
    for name, fit in series.relaxation.items():
        if fit.ok:
            print(f"γc[{name}] = {fit.gamma_c:.4g} ± {fit.gamma_c_err:.2g} "
                  f"(x0 = {fit.x0:.4g}, x∞ = {fit.x_inf:.4g})")
        else:
            print(f"γc[{name}]: no fit ({fit.reason})")


def _cell_overrides(args) -> dict:
    """The run parameters and analysis choices given on the command line (keywords of
    :meth:`~analysis.observables.cell.CellParams.from_mapping`; None: not given)."""
    if args.types and args.types != ["all"] and not all(t.isdigit() for t in args.types):
        raise ValueError(f"--types must be atom types (integers >= 0) or 'all', got "
                         f"{' '.join(args.types)}")
    cell = dict(
        geometry=args.geometry, d=args.d, timestep=args.timestep,
        speed=args.speed, fixed_speed=args.fixed_speed,
        angular_velocity=args.angular_velocity,
        axis=tuple(args.axis) if args.axis else None, z_bottom=args.z_bottom,
        bin_width=args.bin_width, surface_depth=args.surface_depth,
        slices=[tuple(s) for s in args.slice] if args.slice else None,
        zone_halfwidth=args.zone_halfwidth,
        density_z=tuple(args.density_z) if args.density_z else None,
        stationary_fraction=args.stationary_fraction,
        stationary_zone=tuple(args.stationary_zone) if args.stationary_zone else None,
        every=args.every, profile=args.profile, shear_start=args.shear_start,
        types=None if args.types in (None, ["all"]) else [int(t) for t in args.types],
        bin_correction=False if args.no_bin_correction else None,
    )
    if args.types == ["all"]:
        cell["types"] = None  # every grain (not: the default types)
    elif args.types is None:
        del cell["types"]
    return cell


def _periodic(text: str | None):
    """``--periodic pff`` as (True, False, False)."""
    if text is None:
        return None
    flags = text.lower()
    if len(flags) != 3 or set(flags) - {"p", "f"}:
        raise ValueError(f"--periodic must be 3 letters p (periodic) or f (fixed) for x y z, "
                         f"e.g. 'pff'; got {text!r}")
    return tuple(c == "p" for c in flags)


def _analyze(args) -> int:
    if args.help_keys:
        for key, text in observables.RUN_JSON_KEYS.items():
            print(f"{key:<17} {text}")
        return 0
    if args.target is None:
        raise ValueError("give a dump file, a dump pattern, a run directory or an ensemble "
                         "directory")
    targets = [args.target, *args.more]
    if len(targets) > 1 and not args.ensemble:
        raise ValueError(f"{len(targets)} targets given ({', '.join(targets[:3])}"
                         f"{' ...' if len(targets) > 3 else ''}): pass --ensemble to pool them "
                         f"as realizations of one case, or analyse one at a time (quote a "
                         f"glob pattern of one run's frames)")
    if args.ensemble:
        return _analyze_realizations(args, targets)
    ensemble = dem_ensemble.is_ensemble_dir(args.target)
    given = [f"--{k.replace('_', '-')}" for k in _RUN_OPTIONS
             if getattr(args, k) not in (None, False)]
    if ensemble and given:
        raise ValueError(f"{args.target} is an ensemble directory: {', '.join(given)} cannot be "
                         f"applied (each realization is analysed with its run's defaults)")
    note = None if ensemble else status_pipeline.partial_run_note(args.target)
    if note:
        print(f"warning: {note}")
    dumps = _dump_options(args)
    frames = Counter("frames", "frame", enabled=not args.no_progress)
    with Counter("realizations", "run", enabled=not args.no_progress and ensemble) as runs:
        res = analyze_pipeline.analyze(args.target, args.output, cell=_cell_overrides(args),
                                       force=args.fresh, overwrite=args.overwrite,
                                       arguments=outputs.arguments_of(args),
                                       progress=frames.wrap, realizations=runs,
                                       branch=args.branch, **dumps)
    frames.close()
    if ensemble:
        result, out = res
        print("\n".join(result.summary_lines()))
        print(f"wrote the pooled tables and plots to {out}")
        return 0
    for line in res.skipped:
        print(f"warning: {line}")
    _print_result(res)
    print(f"wrote {len(res.files)} files to {res.out}")
    if note:
        print(f"warning: {note}")
    return 0


def _dump_options(args) -> dict:
    names = (dict(item.split("=", 1) for item in args.local_names.split(","))
             if args.local_names else None)
    return {"format": args.format, "periodic": _periodic(args.periodic), "local": args.local,
            "local_names": names, "skip_nonfinite": args.skip_nonfinite}


def _analyze_realizations(args, targets) -> int:
    """``analyze T1 T2 ... --ensemble``: every target one realization, pooled."""
    frames = Counter("frames", "frame", enabled=not args.no_progress)
    with Counter("realizations", "run", enabled=not args.no_progress) as runs:
        result, out = analyze_pipeline.analyze_realizations(
            targets, args.output, cell=_cell_overrides(args), overwrite=args.overwrite,
            arguments=outputs.arguments_of(args), progress=frames.wrap, realizations=runs,
            **_dump_options(args))
    frames.close()
    print("\n".join(result.summary_lines()))
    print(f"wrote the pooled tables and plots to {out} (each realization's analysis in "
          f"{out / 'realizations'})")
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "analyze",
        help="profiles, zone width, strain, density and rod order of a dump or run directory",
        description=__doc__,
    )
    p.add_argument("target", nargs="?", metavar="DUMP_OR_RUN_DIR",
                   help="dump file, glob pattern (quote it), run directory or ensemble "
                        "directory")
    p.add_argument("more", nargs="*", metavar="MORE",
                   help="--ensemble: further realizations (dump, quoted pattern or run "
                        "directory each)")
    p.add_argument("--ensemble", action="store_true",
                   help="pool the targets as realizations of one case (each a dump file, a "
                        "quoted glob pattern of one run's frames, or a run directory; the run "
                        "parameters below apply to every one); default output "
                        "./analysis-ensemble")
    add_output(p, required=False,
               help="output directory (default: <run or ensemble dir>/analysis; for dumps "
                    "./analysis-<dump name> under the working directory)")
    add_fresh(p, "an ensemble's analyses of its realizations (re-analyse every one)")
    p.add_argument("--branch", choices=("forward", "reverse"), default="forward",
                   help="ensemble: the branch pooled; reverse = after the reversal of the "
                        "drive, γ from the reversal (default: <ensemble>/analysis-reverse)")
    add_overwrite(p)
    p.add_argument("--format", help="dump format (default: detected)")
    p.add_argument("--periodic", metavar="XYZ",
                   help="override the periodicity, e.g. 'pff' (VTK dumps carry none)")
    p.add_argument("--help-keys", action="store_true", help="list the run.json keys and exit")
    g = p.add_argument_group("run parameters (override run.json)")
    g.add_argument("--geometry", choices=("straight", "cylinder"))
    g.add_argument("--d", type=float, help="grain diameter [m]")
    g.add_argument("--timestep", type=float, help="DEM timestep [s]")
    g.add_argument("--speed", "--slider-speed", dest="speed", type=float,
                   help="straight: relative slider speed [m/s] (run.json 'speed'; "
                        "--slider-speed is the deprecated old spelling)")
    g.add_argument("--fixed-speed", type=float, help="straight: x-speed of the fixed side [m/s]")
    g.add_argument("--angular-velocity", "--omega", dest="angular_velocity", type=float,
                   help="cylinder: disk angular velocity [rad/s] (run.json "
                        "'angular_velocity'; --omega is the deprecated old spelling)")
    g.add_argument("--axis", type=float, nargs=2, metavar=("X", "Y"),
                   help="cylinder: axis position [m] (default: box centre)")
    g.add_argument("--z-bottom", type=float, help="cell bottom [m] (default: lowest grain)")
    a = p.add_argument_group("analysis choices")
    a.add_argument("--bin-width", type=float, help="profile bin width [d] (default 1)")
    a.add_argument("--surface-depth", type=float, help="surface layer depth [d] (default 1.5)")
    a.add_argument("--slice", type=float, nargs=2, action="append", metavar=("ZLO", "ZHI"),
                   help="horizontal slice above the bottom [d]; repeatable")
    a.add_argument("--zone-halfwidth", type=float,
                   help="half width of the zone-centre region for density and S [d] (default 2)")
    a.add_argument("--density-z", type=float, nargs=2, metavar=("ZLO", "ZHI"),
                   help="height window for density and S above the bottom [d]")
    a.add_argument("--stationary-fraction", type=float,
                   help="fraction of the last frame pairs that define the stationary zone "
                        "(default 1/3)")
    a.add_argument("--stationary-zone", type=float, nargs=2, metavar=("Y0", "W"),
                   help="stationary zone centre and width [m] instead of fitting it")
    a.add_argument("--every", type=int, help="use every k-th frame (default 1)")
    a.add_argument("--profile", choices=("increment", "cumulative"),
                   help="transient profile: displacement between consecutive frames over the "
                        "drive's (default, the paper's) or since the first frame")
    a.add_argument("--shear-start", type=int, metavar="STEP",
                   help="timestep at which the drive started, γ = 0 (default: run.json "
                        "shear_start_step, else the first frame)")
    a.add_argument("--types", nargs="+", metavar="TYPE",
                   help="atom types of the flowing grains to keep (default 1; 'all' keeps "
                        "every grain, e.g. the rough base too)")
    a.add_argument("--no-bin-correction", action="store_true",
                   help="do not correct the fitted widths for the bin width (w² − b²/12)")
    a.add_argument("--local", metavar="DUMP_LOCAL",
                   help="dump local of compute multisphere: rod axes from ex/ey/ez_space and "
                        "the principal moments instead of the sphere centres")
    a.add_argument("--local-names", metavar="KEY=COLUMN,...",
                   help="compute names in the dump local (default ex=c_msex,ey=c_msey,"
                        "ez=c_msez,inertia=c_msi,body_id=c_msid,xcm=c_msx)")
    p.add_argument("--skip-nonfinite", action="store_true",
                   help="skip frames with NaN/inf positions, velocities or radii (with a "
                        "warning naming each) instead of refusing the dump")
    add_no_progress(p)
    p.set_defaults(func=_analyze)
