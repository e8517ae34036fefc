"""``splitbottom regress record|check``: regression baselines of DEM cases.

``record`` runs each case as an ensemble and writes a baseline directory
(:func:`analysis.regress.record`); ``check`` reruns the baseline's seeds and compares every dump
and observable exactly when it runs on the baseline's LIGGGHTS binary, rank count and machine,
else (or with ``--statistical``) runs fresh realizations (or takes ``--runs``) and compares
them statistically, stating the change each observable can detect
(:func:`analysis.regress.check`).  It prints the table, writes JUnit XML with ``--junit`` and
a JSON summary with ``--json``.  Exit status: 0 passed, 1 a regression (or, with
``--require-power``, a key observable without the power asked for), 2 a usage or input error
(a missing or malformed baseline, a bad option), 130 stopped by Ctrl-C (one line: the
realizations complete, kept under ``--runs-root``, and the command that resumes;
``analysis/cli/_engine.py``).  The realizations run on the dask engine (``--sequential`` for
none).
"""

from __future__ import annotations

import contextlib
import sys

from analysis import regress
from analysis.cli._args import add_no_progress, add_output, add_overwrite
from analysis.cli._engine import EXIT_STOPPED, Tally, add_engine_options, stop_line
from analysis.cli._engine import engine as _engine
from analysis.cli._lazy import load
from analysis.cli._progress import Counter
from analysis.regress.defaults import DEFAULT_REALIZATIONS

regress_baseline = load("analysis.regress.baseline")
outputs = load("analysis.outputs")


def _executor(args, n_tasks: int):
    @contextlib.contextmanager
    def cm():
        with _engine(args, threads_per_worker=args.np, n_tasks=n_tasks) as eng:
            yield None if eng is None else eng.executor(cores=args.np)

    return cm()


def _stopped(action: str, args, done: int, total: int | None) -> int:
    """Print the one line of a ``regress ACTION`` stopped by Ctrl-C; its exit status."""
    print(stop_line(f"regress {action}", done, total, "realizations", args.runs_root,
                    drop=("--overwrite",)), file=sys.stderr)
    return EXIT_STOPPED


def _bar(args) -> Counter:
    """The realizations' bar (one per case: each case's ensemble counts from 0)."""
    return Counter("realizations", "run", enabled=not args.no_progress)


def _notify(say, bar: Counter):
    """``say`` a line between the bars: the finished case's bar is closed first."""
    def notify(line: str) -> None:
        bar.close()
        say(line)

    return notify


def _run_kwargs(args) -> dict:
    return {"cache_dir": args.cache_dir, "use_cache": not args.no_cache}


#: the library's parameter names -> this command's flags (for its input errors, exit 2)
PARAM_FLAGS = {"n_realizations": "--realizations", "alpha": "--alpha", "runs": "--runs",
               "cases": "--case", "junit": "--junit", "json": "--json",
               "seed_offset": "--seed-offset", "require_power": "--require-power",
               "specs": "CASE_OR_PRESET"}


def _record(args) -> int:
    if args.realizations < 2:
        raise regress.RegressError(f"a baseline needs at least 2, got {args.realizations}",
                                   "n_realizations")
    for spec in args.cases:  # bad cases fail now, before the engine starts
        regress_baseline.resolve_case(spec)
    try:
        with _executor(args, args.realizations) as ex, _bar(args) as bar:
            base = regress.record(args.cases, args.output, args.realizations,
                                  runs_root=args.runs_root, np=args.np, executor=ex,
                                  seed=args.seed, overwrite=args.overwrite,
                                  notify=_notify(print, bar), progress=bar,
                                  arguments=outputs.arguments_of(args), **_run_kwargs(args))
    except KeyboardInterrupt:
        return _stopped("record", args, regress.completed_realizations(
            args.cases, args.runs_root, args.realizations, seed=args.seed),
            args.realizations * len(args.cases))
    for name, cb in base.cases.items():
        print(f"{name}: {len(cb.observables)} observables, {cb.n} realizations, hash "
              f"{cb.case_hash}, LIGGGHTS {cb.provenance.get('liggghts')}")
    print(f"baseline {base.path}")
    return 0


def _check(args) -> int:
    regress.load_baseline(args.baseline)  # a bad baseline or option fails before the engine starts
    regress.check_options(args.alpha, args.realizations, args.require_power)
    if args.junit:
        regress.check_junit_path(args.junit)
    if args.json:
        regress.check_junit_path(args.json, param="json")
    tally = None
    try:
        with _executor(args, args.realizations) as ex, _bar(args) as bar:
            tally = Tally(bar)
            res = regress.check(args.baseline, args.realizations, runs=args.runs or (),
                                cases=args.case or (), alpha=args.alpha,
                                runs_root=args.runs_root, np=args.np, executor=ex,
                                seed_offset=args.seed_offset, statistical=args.statistical,
                                require_power=args.require_power,
                                notify=_notify(lambda s: print(s, file=sys.stderr), bar),
                                progress=tally, **_run_kwargs(args))
    except KeyboardInterrupt:
        return _stopped("check", args, (tally or Tally()).done, None)
    for line in res.notes():
        print(line)
    print("\n".join(res.table_lines(only_moved=args.only_moved)))
    for line in res.power_warnings():
        print(line)
    print(res.summary_line())
    if args.junit:
        print(f"JUnit XML: {res.write_junit(args.junit)}")
    if args.json:
        print(f"JSON summary: {res.write_json(args.json)}")
    return 0 if res.passed else 1


def _common(p, what: str) -> None:
    p.add_argument("--realizations", type=int, default=DEFAULT_REALIZATIONS, metavar="N",
                   help=f"realizations per case ({what})")
    p.add_argument("--runs-root", default="runs", help="where the ensembles run "
                   "(content-addressed, resumable; default runs/)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--cache-dir", help="settled-packing cache (default RUNS_ROOT/.cache)")
    p.add_argument("--no-cache", action="store_true", help="neither reuse nor store packings")
    add_engine_options(p, "realizations")
    add_no_progress(p)


def register(sub) -> None:
    p = sub.add_parser("regress", help="regression baselines of DEM cases: record, check")
    rsub = p.add_subparsers(dest="regress_command", metavar="ACTION")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])

    r = rsub.add_parser("record", help="run each case N times and store its observables' "
                        "ensemble statistics")
    r.add_argument("cases", nargs="+", metavar="CASE_OR_PRESET",
                   help="case TOML files or preset names")
    add_output(r, metavar="BASELINE_DIR", help="the baseline directory")
    r.add_argument("--seed", type=int, default=None,
                   help="base seed of every case instead of its own")
    add_overwrite(r, "another baseline's")
    _common(r, f"default {DEFAULT_REALIZATIONS}, as check")
    r.set_defaults(func=_record, param_flags=PARAM_FLAGS)

    c = rsub.add_parser("check", help="rerun the baseline's cases and compare every "
                        "observable: exactly on the baseline's binary, ranks and machine, else "
                        "statistically; exit 1 on a regression, 2 on bad input")
    c.add_argument("baseline", metavar="BASELINE_DIR")
    c.add_argument("--runs", nargs="+", metavar="DIR",
                   help="existing run or ensemble directories instead of running")
    c.add_argument("--case", action="append", metavar="CASE_OR_PRESET",
                   help="run this case instead of the baseline's source (matched by name; "
                   "repeatable)")
    c.add_argument("--alpha", type=float, default=0.01,
                   help="statistical mode: family-wise false-alarm rate over all observables "
                   "(Holm; default 0.01)")
    c.add_argument("--statistical", action="store_true",
                   help="compare statistically (fresh seeds) even where the exact mode "
                   "applies")
    c.add_argument("--require-power", type=float, default=None, metavar="P",
                   help="statistical mode: fail (exit 1) when a key observable (w_s, the "
                   "drive's force or torque, the sheared bulk packing fraction) has power "
                   "below P for its stated change (10 %%, 10 %%, 1 %%); default: a warning "
                   "below 0.8")
    c.add_argument("--json", metavar="FILE", help="write a JSON summary")
    c.add_argument("--seed-offset", type=int, default=0, metavar="K",
                   help="statistical mode: use the K-th block of fresh seeds (default 0)")
    c.add_argument("--junit", metavar="FILE", help="write JUnit XML")
    c.add_argument("--only-moved", action="store_true",
                   help="print only the observables that moved")
    _common(c, f"default {DEFAULT_REALIZATIONS}, as record; exact mode reruns as many of the "
            f"baseline's seeds")
    c.set_defaults(func=_check, param_flags=PARAM_FLAGS)
