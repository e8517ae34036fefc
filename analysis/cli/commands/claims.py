"""``splitbottom claims -o DIR``: the paper's experimental observations (random start and
reversal), claim by claim, on DEM ensembles: ours ± error and a verdict each
(:func:`analysis.pipelines.claims.run_claims`).

``--ensemble beads=DIR`` (also ``corundum=``, ``rods=``) uses an existing ensemble directory
(never written); otherwise a material's reversal preset ensemble under ``--runs-root`` is used
when it is there, and run or resumed first with ``--run MATERIAL``.  Claims whose ensembles
are missing are listed with the command that runs them.
"""

from __future__ import annotations

import sys

from analysis.cli._args import add_no_progress, add_output, add_overwrite
from analysis.cli._engine import add_engine_options
from analysis.cli._engine import engine as _engine
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

claims_pipeline = load("analysis.pipelines.claims")
outputs = load("analysis.outputs")

MATERIALS = ("beads", "corundum", "rods")


def _pairs(items, flag: str) -> dict:
    out = {}
    for item in items or []:
        name, sep, path = item.partition("=")
        if not sep or name not in MATERIALS or not path:
            raise ValueError(f"{flag} {item!r}: expected MATERIAL=VALUE with MATERIAL among "
                             f"{', '.join(MATERIALS)}")
        out[name] = path
    return out


def _claims(args) -> int:
    given = _pairs(args.ensemble, "--ensemble")
    presets = _pairs(args.preset, "--preset")
    run = list(MATERIALS) if args.run == [] else (args.run or [])
    bad = [m for m in run if m not in MATERIALS]
    if bad:  # before a dask cluster starts
        raise ValueError(f"--run {' '.join(bad)}: expected materials among "
                         f"{', '.join(MATERIALS)}")
    with _engine(args, n_tasks=args.realizations or 4) if run and not args.sequential \
            else _null() as eng, \
            Counter("realizations", "run", enabled=not args.no_progress) as count:
        res = claims_pipeline.run_claims(
            args.output, ensembles=given, run=run, presets=presets, runs_root=args.runs_root,
            n=args.realizations, executor=None if eng is None else eng.executor(cores=1),
            progress=count, notify=lambda s: print(s, file=sys.stderr),
            overwrite=args.overwrite, arguments=outputs.arguments_of(args))
    print(res.materials.to_string(index=False))
    print(claims_pipeline.markdown(claims_pipeline.display_table(res.table)))
    for line in claims_pipeline.missing_commands(res.table):
        print(f"missing {line}")
    for path in res.files:
        print(f"  {path}")
    return 0


class _null:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def register(sub) -> None:
    p = sub.add_parser("claims", help="the paper's experimental claims on DEM ensembles "
                       "(table with errors and verdicts)", description=__doc__)
    add_output(p)
    p.add_argument("--ensemble", action="append", metavar="MATERIAL=DIR",
                   help="use this ensemble directory for MATERIAL (beads, corundum, rods); "
                        "repeatable")
    p.add_argument("--run", nargs="*", default=None, metavar="MATERIAL",
                   help="run or resume the reversal preset ensembles of these materials "
                        "(no name: all) under --runs-root first")
    p.add_argument("--preset", action="append", metavar="MATERIAL=PRESET",
                   help="the preset run for MATERIAL (default calib_*_straight_reversal)")
    p.add_argument("--runs-root", default="runs",
                   help="where the presets' ensembles live (default ./runs)")
    p.add_argument("--realizations", type=int, default=None,
                   help="realizations of a run ensemble (default the preset's, 4)")
    add_no_progress(p)
    add_overwrite(p)
    add_engine_options(p, "realizations")
    p.set_defaults(func=_claims)
