"""``splitbottom dem run|render|presets|status``: LIGGGHTS split-bottom cases.

``run`` renders a case into its run directory, runs every stage with a progress bar and ends
with a summary; run again on an interrupted directory to resume.  A case with
``realizations = N > 1`` (or ``--realizations N``) runs an ensemble
(:func:`dem_cases.ensemble.run_ensemble`) into an ensemble directory; Ctrl-C stops it with
the one line of ``analysis/cli/_engine.py`` (exit 130), the same command resumes.  ``render``
only writes the inputs.  ``presets`` lists the shipped cases.  ``status`` reads run.json or
ensemble.json.
A run or an ensemble is recorded in the run index when it ends
(:mod:`analysis.pipelines.dem`).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from analysis.cli._args import add_fresh, add_no_progress
from analysis.cli._engine import EXIT_STOPPED, add_engine_options, stop_line
from analysis.cli._engine import engine as _engine
from analysis.cli._lazy import load
from analysis.cli._progress import Counter, StageBars
from dem_cases.errors import DEMRunError, DumpWriteError

dem_case = load("dem_cases.case")
dem_ensemble = load("dem_cases.ensemble")
dem_rundir = load("dem_cases.rundir")
dem_runner = load("dem_cases.runner")
dem_pipeline = load("analysis.pipelines.dem")


def _warn_regime(case) -> None:
    for line in case.regime_warnings():
        print(f"warning: case {case.name}: {line}", file=sys.stderr)


def _case_file(path: Path):
    """The case of a TOML file, its derived quantities checked (the timestep against the
    Rayleigh time, ...): every error names the file."""
    case = dem_case.Case.from_toml(path)
    try:
        case.summary()
    except dem_case.CaseError as exc:
        raise dem_case.CaseError(f"{path}: {exc}") from None
    return case


def _load_case(args):
    if getattr(args, "preset", None):
        if args.case:
            raise ValueError("give either CASE or --preset, not both")
        return dem_case.Case.from_preset(args.preset), None
    if not args.case:
        raise ValueError("give a case file (CASE.toml), a run directory, or --preset NAME")
    path = Path(args.case)
    if path.is_dir():
        toml = path / "case.toml"
        if not toml.is_file():
            raise ValueError(f"{path} is a directory without case.toml: not a run or "
                             "ensemble directory")
        return _case_file(toml), path
    if not path.is_file():
        raise ValueError(f"case file {path} does not exist")
    return _case_file(path), None


def _n_realizations(args, case, run_dir) -> int | None:
    """The ensemble size asked for (``--realizations`` over the case's field), or None for a
    plain run; an ensemble directory given as CASE is resumed with its own N."""
    if run_dir is not None and dem_ensemble.is_ensemble_dir(run_dir):
        n = dem_ensemble.EnsembleDir(run_dir).load()["n_realizations"]
        if args.realizations is not None and args.realizations != n:
            raise ValueError(f"--realizations {args.realizations}: {run_dir} is an ensemble of "
                             f"{n} realizations")
        return n
    n = args.realizations if args.realizations is not None else case.realizations
    if n < 1:
        raise ValueError(f"--realizations: expected an integer >= 1, got {n}")
    return n if n > 1 else None


@contextlib.contextmanager
def _ensemble_executor(args, n: int):
    """Where the realizations of an ensemble run: the one place an executor is chosen.

    Yields None with ``--sequential`` (one realization after another in this process, with
    the per-run bars), else the executor of a dask engine (an embedded ``LocalCluster`` of
    ``min(N, cores // np)`` workers, or ``--scheduler``/``--scheduler-file``) whose tasks each
    hold ``--np`` cores.
    """
    with _engine(args, threads_per_worker=args.np, n_tasks=n) as eng:
        yield None if eng is None else eng.executor(cores=args.np)


def _ensemble_stopped(case, ens_dir: Path, n: int) -> str:
    """The one line of an ensemble stopped by Ctrl-C: its complete realizations, the command
    that resumes it."""
    try:
        done = sum(r["status"] == "completed"
                   for r in dem_ensemble.EnsembleDir(ens_dir).records())
    except (OSError, ValueError, KeyError):  # stopped before ensemble.json was written
        done = 0
    return stop_line(f"dem run {case.name}", done, n, "realizations", str(ens_dir),
                     drop=("--fresh",))


def _run_ensemble(args, case, ens_dir, n: int) -> int:
    ens_dir = Path(args.output) if args.output else ens_dir
    if ens_dir is None:
        ens_dir = dem_ensemble.default_ensemble_dir(case, args.runs_root, n)
    print(f"case {case.name} (hash {case.hash()}): ensemble of {n} realizations, "
          f"{case.n_grains} grains each, dt {case.timestep:.3g} s")
    print(f"ensemble directory {ens_dir}", flush=True)
    bars = StageBars(enabled=not args.no_progress)
    try:
        with _ensemble_executor(args, n) as executor, \
                Counter("realizations", "run", enabled=not args.no_progress) as count:
            try:
                res = dem_pipeline.run_many(
                    case, ens_dir, n=n, np=args.np, executor=executor, progress=count,
                    run_progress=bars if executor is None else None,
                    wall_limit=args.wall_limit, resume=not args.fresh,
                    cache_dir=args.cache_dir, use_cache=not args.no_cache)
            finally:
                bars.close()
    except KeyboardInterrupt:
        print(_ensemble_stopped(case, ens_dir, n), file=sys.stderr)
        return EXIT_STOPPED
    print("\n".join(res.summary_lines()))
    if res.failed:
        interrupted = all(r["status"] == "interrupted" for r in res.manifest["realizations"]
                          if r["status"] != "completed")
        print(f"{len(res.failed)} of {n} realizations did not complete; run again to retry: "
              f"splitbottom dem run {ens_dir}", file=sys.stderr)
        return 3 if interrupted else 1
    return 0


def _run_json_line(run_dir: Path) -> str:
    """What run.json says now (never what it was expected to say)."""
    rd = dem_rundir.RunDir(run_dir)
    if not rd.exists():
        return f"{rd.run_json}: none (nothing was run)"
    try:
        st = rd.load()
    except ValueError as exc:
        return str(exc)
    return f"run.json: {rd.run_json} (status {st.get('status')}, reason {st.get('reason')})"


def _run(args) -> int:
    case, run_dir = _load_case(args)
    _warn_regime(case)
    n = _n_realizations(args, case, run_dir)
    if n is not None:
        return _run_ensemble(args, case, run_dir, n)
    if args.output:
        run_dir = Path(args.output)
    if run_dir is None:
        run_dir = dem_rundir.default_run_dir(case, args.runs_root)
    print(f"case {case.name} (hash {case.hash()}, packing {case.packing_hash()}): "
          f"{case.n_grains} grains, dt {case.timestep:.3g} s, inertial number "
          f"{case.inertial_number:.3g}")
    print(f"run directory {run_dir}")
    bars = StageBars(enabled=not args.no_progress)
    try:
        res = dem_pipeline.run(case, run_dir, np=args.np, progress=bars,
                               wall_limit=args.wall_limit, resume=not args.fresh,
                               cache_dir=args.cache_dir, use_cache=not args.no_cache)
    except DEMRunError as exc:
        bars.close()
        print(f"splitbottom dem run: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(_run_json_line(run_dir), file=sys.stderr)
        if exc.status == "interrupted":
            print(f"resume with: splitbottom dem run {run_dir}", file=sys.stderr)
        elif isinstance(exc, DumpWriteError):
            print(f"free space, then resume with: splitbottom dem run {run_dir}",
                  file=sys.stderr)
        return 3 if exc.status == "interrupted" else 1
    except OSError as exc:  # a full disk, a lost mount, permissions: the run stays resumable
        bars.close()
        print(f"splitbottom dem run: error: {exc}", file=sys.stderr)
        print(_run_json_line(run_dir), file=sys.stderr)
        if dem_rundir.RunDir(run_dir).exists():
            print(f"fix that, then resume with: splitbottom dem run {run_dir}", file=sys.stderr)
        return 1
    finally:
        bars.close()
    print("\n".join(res.summary_lines()))
    return 0


def _render(args) -> int:
    case, run_dir = _load_case(args)
    _warn_regime(case)
    written = dem_runner.render_case(
        case, args.output or run_dir or dem_rundir.default_run_dir(case, args.runs_root))
    for p in written:
        print(p)
    return 0


def _presets(args) -> int:
    rows = [(p.name, str(p.n_grains),
             "?" if p.expected_runtime_s is None else f"{p.expected_runtime_s:.0f}",
             p.description)
            for p in dem_case.list_presets()]
    head = ("name", "grains", "expected s (1 rank, idle core)", "description")
    w = [max(len(r[i]) for r in [head, *rows]) for i in range(3)]
    for r in [head, *rows]:
        print(f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:>{w[2]}}  {r[3]}")
    return 0


def _ensemble_status(d: Path) -> int:
    ed = dem_ensemble.EnsembleDir(d)
    m = ed.load()
    recs = ed.records()
    status = dem_ensemble.overall_status(recs)
    done = sum(r["status"] == "completed" for r in recs)
    print(f"{d}: ensemble {m['case']['name']} [{m['case']['ensemble_hash']}] {status} "
          f"({done}/{len(recs)} realizations completed)")
    print("\n".join(dem_ensemble.status_lines(recs)))
    return 0 if status == "completed" else 1


def _status(args) -> int:
    code = 0
    for d in args.run_dirs:
        if dem_ensemble.is_ensemble_dir(d):
            code = max(code, _ensemble_status(d))
            continue
        try:
            st = dem_rundir.read_run_json(d)
        except FileNotFoundError:
            print(f"{d}: no run.json")
            code = 1
            continue
        case = st.get("case", {})
        line = f"{d}: {case.get('name')} [{case.get('hash')}] {st.get('status')}"
        if st.get("reason"):
            line += f" ({st['reason']})"
        if st.get("status") == "running" and not dem_runner.runner_alive(d):
            line += (" -- but no runner holds its lock: the runner was killed or its machine "
                     f"stopped; resume with: splitbottom dem run {d}")
        print(line)
        for name, s in st.get("stages", {}).items():
            print(f"  {name:<8} {s.get('status'):<11} {s.get('wall_s', 0):8.1f} s  "
                  f"attempts {len(s.get('attempts', []))}")
        for kind, f in st.get("frames", {}).items():
            print(f"  frames {kind}: {f['count']} (steps {f['first_step']}..{f['last_step']})")
        err = st.get("error")
        if err:
            print(f"  error: {err.get('type')}: {err.get('message')}")
        if st.get("status") != "completed":
            code = 1
    return code


def _case_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", nargs="?", help="case TOML file, or a run directory (resume)")
    p.add_argument("--preset", metavar="NAME", help="a shipped preset (see `dem presets`)")
    p.add_argument("-o", "--output", metavar="RUN_DIR", help="run directory "
                   "(default RUNS_ROOT/<name>-<hash>)")
    p.add_argument("--runs-root", default="runs", help="parent of default run directories")


def register(sub) -> None:
    p = sub.add_parser("dem", help="LIGGGHTS split-bottom cases: run, render, presets, status")
    dsub = p.add_subparsers(dest="dem_command", metavar="ACTION")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])

    r = dsub.add_parser("run", help="render and run a case (resumes an interrupted run)")
    _case_args(r)
    r.add_argument("--np", type=int, default=1, help="MPI ranks (mpirun), default 1")
    r.add_argument("--realizations", type=int, metavar="N",
                   help="run an ensemble of N realizations (overrides the case's "
                   "`realizations`; N > 1 writes an ensemble directory)")
    r.add_argument("--wall-limit", type=float, metavar="S",
                   help="stop after S seconds of wall time (resumable; for an ensemble, per "
                   "realization)")
    add_fresh(r, "the run's earlier progress and outputs (only files a run wrote)")
    r.add_argument("--cache-dir", help="settled-packing cache (default RUNS_ROOT/.cache or "
                   "$SPLITBOTTOM_CACHE)")
    r.add_argument("--no-cache", action="store_true", help="neither reuse nor store packings")
    add_no_progress(r)
    add_engine_options(r, "realizations of an ensemble")
    r.set_defaults(func=_run)

    rr = dsub.add_parser("render", help="write the LIGGGHTS inputs of a case, run nothing")
    _case_args(rr)
    rr.set_defaults(func=_render)

    pr = dsub.add_parser("presets", help="list shipped presets with size and run time")
    pr.set_defaults(func=_presets)

    s = dsub.add_parser("status", help="status of run or ensemble directories (run.json, "
                        "ensemble.json)")
    s.add_argument("run_dirs", nargs="+", type=Path)
    s.set_defaults(func=_status)
