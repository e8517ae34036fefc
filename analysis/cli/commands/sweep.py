"""``splitbottom sweep SWEEP.toml -o DIR`` and ``splitbottom sweep status DIR``."""

from __future__ import annotations

import sys

from analysis.cli._args import add_no_progress, add_overwrite
from analysis.cli._engine import (
    EXIT_STOPPED,
    add_engine_options,
    dashboard_line,
    engine,
    stop_line,
)
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

sweep_runner = load("analysis.sweep.runner")
sweep_spec = load("analysis.sweep.spec")
sweep_table = load("analysis.sweep.table")
outputs = load("analysis.outputs")


def _status(args) -> int:
    if not args.output and not args.dir:
        raise ValueError("sweep status: give the sweep directory (splitbottom sweep status DIR)")
    st = sweep_table.sweep_status(args.dir or args.output)
    for p in st["points"]:
        msg = f"  {p['message'].splitlines()[0]}" if p["message"] else ""
        print(f"{p['point']:>4}  {p['state']:<8} {p['label']}{msg}")
    c = st["counts"]
    print(f"{len(st['points'])} points: {c['done']} done, {c['running']} running, "
          f"{c['failed']} failed, {c['pending']} pending")
    return 0


def _stopped(sweep, args) -> str:
    """The one line of a sweep stopped by Ctrl-C: what is complete, and how to resume."""
    try:
        done = sweep_table.sweep_status(args.output)["counts"]["done"]
    except (OSError, ValueError, KeyError):  # stopped before sweep.json was written
        done = 0
    return stop_line(f"sweep {sweep.name}", done, len(sweep.points), "points", args.output,
                     drop=("--overwrite",))


def _run(args) -> int:
    if args.dir is not None:
        raise ValueError(f"sweep: unexpected argument {args.dir!r} (did you mean -o DIR?)")
    if not args.output:
        raise ValueError("sweep: give the output directory with -o DIR")
    sweep = sweep_spec.load_sweep(args.target)
    if args.np is not None:
        if args.np < 1:
            raise ValueError(f"--np: expected an integer >= 1, got {args.np}")
        sweep.options = sweep.options.model_copy(update={"np": args.np})
    if not args.keep_going:
        sweep.check()
    if args.scheduler is None and args.scheduler_file is None:
        sweep_runner.check_cores(sweep)  # this machine's cores, before any cluster starts
    print(f"sweep {sweep.name}: {len(sweep.points)} points -> {args.output}")
    manifest = outputs.open_output(args.output, "sweep", outputs.arguments_of(args),
                                   outputs.target_inputs(args.target, "sweep"),
                                   overwrite=args.overwrite, clear=False)
    try:
        with manifest, Counter("points", "point", enabled=not args.no_progress) as bar, \
                engine(args, threads_per_worker=sweep.options.np,
                       warmup=sweep_runner.kernel_warmup(sweep)) as eng:
            if (line := dashboard_line(eng)) is not None:
                print(line, flush=True)
            res = sweep_runner.run_sweep(sweep, args.output, eng, keep_going=args.keep_going,
                                         progress=bar)
    except KeyboardInterrupt:
        print(_stopped(sweep, args), file=sys.stderr)
        return EXIT_STOPPED
    print(res.table.drop(columns=[c for c in ("message", "run_dir", "band_dir")
                                  if c in res.table]).to_string(index=False))
    for _, row in res.table[res.table["status"] != "completed"].iterrows():
        print(f"point {row['point']}: {row['status']}: {str(row['message']).splitlines()[0]}")
    print(f"{res.ran} run, {res.skipped} already complete, {res.failed} failed in "
          f"{res.wall_s:.1f} s; table: {', '.join(str(p) for p in res.files.values())}")
    return 1 if res.failed else 0


def _sweep(args) -> int:
    return _status(args) if args.target == "status" else _run(args)


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a sweep of DEM cases / band models on dask "
                       "(SWEEP.toml -o DIR), or show its status (status DIR)")
    p.add_argument("target", help="the sweep file, or 'status'")
    p.add_argument("dir", nargs="?", default=None, help="with 'status': the sweep directory")
    p.add_argument("-o", "--output", help="sweep directory")
    p.add_argument("--np", type=int, default=None,
                   help="MPI ranks (cores held) of each DEM point (default: the file's np)")
    add_engine_options(p, "points")
    p.add_argument("--keep-going", action="store_true",
                   help="run the valid points even if some are invalid (recorded as failed)")
    add_overwrite(p, "another sweep's", note="the same sweep resumes")
    add_no_progress(p)
    p.set_defaults(func=_sweep)
