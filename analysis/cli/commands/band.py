"""``splitbottom band run|reproduce``: band-model runs and the paper's model results."""

from __future__ import annotations

import sys
from pathlib import Path

from analysis.cli._args import add_force, add_no_progress, add_output, add_overwrite
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

band_pipeline = load("analysis.pipelines.band")
outputs = load("analysis.outputs")


def _run(args) -> int:
    cfg = band_pipeline.as_config(args.config)  # all validation before any work
    ck = Path(args.output) / band_pipeline.CHECKPOINT
    try:
        with Counter(f"band H={cfg.params.H}", "ev", enabled=not args.no_progress,
                     unit_scale=True) as bar:
            res = band_pipeline.run_band(cfg, args.output, seed=args.seed, progress=bar,
                                         source=args.config, overwrite=args.overwrite,
                                         force=args.force,
                                         arguments=outputs.arguments_of(args),
                                         notify=lambda s: print(s, file=sys.stderr))
    except KeyboardInterrupt:
        if ck.is_file():
            print(f"stopped; the state is saved in {ck}: run the same command again to "
                  f"continue", file=sys.stderr)
        raise
    for line in res.warnings:
        print(f"warning: {line}", file=sys.stderr)
    brun, st = res.run, res.stationary
    g_final = float(brun.gamma([brun.T])[0])
    print(f"ran {brun.R} x {brun.T} events in {res.elapsed_s:.1f} s; stationary w = {st.w:.3f} "
          f"± {st.w_err:.3f} a (events {st.first_event}..{st.last_event}), "
          f"final γ = {g_final:.3g}" + ("" if st.ok else "  [NOT STATIONARY]"))
    for role, path in res.files.items():
        print(f"  {role:12s} {path}")
    return 0


def _reproduce(args) -> int:
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    with Counter("band reproduce", "ev", enabled=not args.no_progress, unit_scale=True) as bar:
        report = band_pipeline.reproduce(out, quick=args.quick, seed=args.seed, progress=bar,
                                         only=args.only, refresh=args.refresh)
    print(report.text())
    return 0


def register(sub) -> None:
    p = sub.add_parser("band", help="fluctuating band model: run a configuration, reproduce "
                       "the paper's model results")
    bsub = p.add_subparsers(dest="band_command", metavar="ACTION", required=True)

    r = bsub.add_parser("run", help="run CONFIG.toml and write w(γ) table, histograms, plot")
    r.add_argument("config", help="TOML configuration ([model], [run], [analysis])")
    add_output(r)
    r.add_argument("--seed", type=int, default=None, help="override [run].seed")
    add_overwrite(r, "another configuration's")
    add_force(r, "run even when the estimated time exceeds the budget "
                 "($SPLITBOTTOM_TIME_BUDGET_H, default 2 h)")
    add_no_progress(r)
    r.set_defaults(func=_run)

    q = bsub.add_parser("reproduce", help="the paper's model figures (PNG + CSV) and exponents")
    add_output(q)
    q.add_argument("--quick", action="store_true", help="small H, R, T (a smoke run)")
    q.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    q.add_argument("--refresh", choices=["both", "path", "path+neighbours"], default="both",
                   help="refresh mode(s) to run (default both; each writes its own subdirectory)")
    q.add_argument("--only", nargs="*", default=None, metavar="PART",
                   help="run only these parts (size, same, ratio, mr, snapshots, mu, bulk)")
    add_no_progress(q)
    q.set_defaults(func=_reproduce)
