"""``splitbottom dem run|render|presets|status``: LIGGGHTS split-bottom cases.

``run`` renders a case into its run directory, runs every stage with a progress bar and ends
with a summary; run again on an interrupted directory to resume.  ``render`` only writes the
inputs.  ``presets`` lists the shipped cases.  ``status`` reads run.json.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _load_case(args):
    from dem_cases.case import Case

    if getattr(args, "preset", None):
        if args.case:
            raise ValueError("give either CASE or --preset, not both")
        return Case.from_preset(args.preset), None
    if not args.case:
        raise ValueError("give a case file (CASE.toml), a run directory, or --preset NAME")
    path = Path(args.case)
    if path.is_dir():
        toml = path / "case.toml"
        if not toml.is_file():
            raise ValueError(f"{path} is a directory without case.toml: not a run directory")
        return Case.from_toml(toml), path
    if not path.is_file():
        raise ValueError(f"case file {path} does not exist")
    return Case.from_toml(path), None


def _run(args) -> int:
    from analysis.cli._progress import StageBars
    from dem_cases.errors import DEMRunError
    from dem_cases.rundir import default_run_dir
    from dem_cases.runner import run_case

    case, run_dir = _load_case(args)
    if args.output:
        run_dir = Path(args.output)
    if run_dir is None:
        run_dir = default_run_dir(case, args.runs_root)
    print(f"case {case.name} (hash {case.hash()}, packing {case.packing_hash()}): "
          f"{case.n_grains} grains, dt {case.timestep:.3g} s, inertial number "
          f"{case.inertial_number:.3g}")
    print(f"run directory {run_dir}")
    bars = StageBars(enabled=not args.no_progress)
    try:
        res = run_case(case, run_dir, np=args.np, progress=bars, wall_limit=args.wall_limit,
                       resume=not args.fresh, cache_dir=args.cache_dir,
                       use_cache=not args.no_cache)
    except DEMRunError as exc:
        bars.close()
        print(f"splitbottom dem run: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(f"run.json: {run_dir / 'run.json'} (status {exc.status}, reason {exc.reason})",
              file=sys.stderr)
        if exc.status == "interrupted":
            print(f"resume with: splitbottom dem run {run_dir}", file=sys.stderr)
        return 3 if exc.status == "interrupted" else 1
    finally:
        bars.close()
    print("\n".join(res.summary_lines()))
    return 0


def _render(args) -> int:
    from dem_cases.render import render_all
    from dem_cases.rundir import RunDir, default_run_dir

    case, run_dir = _load_case(args)
    rd = RunDir(args.output or run_dir or default_run_dir(case, args.runs_root)).create()
    case.to_toml(rd.case_toml)
    written = [rd.case_toml, *render_all(case, rd.path)]
    for p in written:
        print(p)
    return 0


def _presets(args) -> int:
    from dem_cases.presets import list_presets

    rows = [(p.name, str(p.n_grains),
             "?" if p.expected_runtime_s is None else f"{p.expected_runtime_s:.0f}",
             p.description)
            for p in list_presets()]
    head = ("name", "grains", "expected s (1 rank, idle core)", "description")
    w = [max(len(r[i]) for r in [head, *rows]) for i in range(3)]
    for r in [head, *rows]:
        print(f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:>{w[2]}}  {r[3]}")
    return 0


def _status(args) -> int:
    from dem_cases.rundir import read_run_json

    code = 0
    for d in args.run_dirs:
        try:
            st = read_run_json(d)
        except FileNotFoundError:
            print(f"{d}: no run.json")
            code = 1
            continue
        case = st.get("case", {})
        line = f"{d}: {case.get('name')} [{case.get('hash')}] {st.get('status')}"
        if st.get("reason"):
            line += f" ({st['reason']})"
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
    r.add_argument("--wall-limit", type=float, metavar="S",
                   help="stop after S seconds of wall time (resumable)")
    r.add_argument("--fresh", action="store_true", help="delete earlier outputs, start afresh")
    r.add_argument("--cache-dir", help="settled-packing cache (default RUNS_ROOT/.cache or "
                   "$SPLITBOTTOM_CACHE)")
    r.add_argument("--no-cache", action="store_true", help="neither reuse nor store packings")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_run)

    rr = dsub.add_parser("render", help="write the LIGGGHTS inputs of a case, run nothing")
    _case_args(rr)
    rr.set_defaults(func=_render)

    pr = dsub.add_parser("presets", help="list shipped presets with size and run time")
    pr.set_defaults(func=_presets)

    s = dsub.add_parser("status", help="status of run directories (from run.json)")
    s.add_argument("run_dirs", nargs="+", type=Path)
    s.set_defaults(func=_status)
