"""``splitbottom demo -o DIR``: the main job of ``make demo``.

The whole pipeline on a small real DEM ensemble: run the preset's realizations (4 for the
default ``demo_glass_beads_straight``, H/d = 15.6) in parallel on the dask engine
(``DIR/dem/<preset>``, an ensemble directory, resumable: rerunning continues or reuses it),
analyze and pool them (``DIR/dem/<preset>/analysis``), calibrate the band model against the
pooled surface w(γ) with the ensemble's errors and a bootstrap over realizations, and write the
comparison (``DIR/calibration``), plus the band-model reference run (``DIR/band``) and
``DIR/summary.json``.  A calibration that is not meaningful is reported with its reasons and
flagged UNRELIABLE (``calibration.reliable`` in the summary); ``--strict`` exits 1 instead.
``--band-only`` runs only the band-model part below.

The band-model part: a run of the paper's reference case (P_p = G(1.5, 0.85), P_r = G(0.8, 0.2),
straight cell) writing the w(γ) table and plot; well under two minutes on two cores.  It
refreshes the path and its neighbours (``refresh = "path+neighbours"``, the model default),
the mode in which the model shows the paper's transient (wide initial zone, a minimum near
γ ≈ 2, stationary by γ ≈ 10); see the documentation's band-model page for ``"path"``.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from analysis.cli._engine import add_engine_options, engine
from analysis.cli._lazy import load
from analysis.cli._progress import Counter, StageBars
from analysis.cli.commands.calibrate import add_fit_args, fit_options
from dem_cases.errors import DEMRunError
from dem_cases.presets import DEMO_PRESET

#: the demo calibration's default R (analysis.pipelines.demo.DEMO_R, which the tests check;
#: not imported here: the CLI's start stays light)
DEMO_R = 256

demo_pipeline = load("analysis.pipelines.demo")
calibration = load("analysis.calibration")
outputs = load("analysis.outputs")


@contextlib.contextmanager
def _none():
    yield None


def _band_bar(enabled: bool):
    H = demo_pipeline.DEMO_CONFIG["model"]["H"]
    return Counter(f"band H={H}", "ev", enabled=enabled, unit_scale=True)


def _failed(exc: BaseException, out: Path, preset: str) -> int | None:
    """Print why the demo failed and return its exit status; None for an error the CLI's
    handler reports."""
    if isinstance(exc, calibration.CalibrationError):
        print(f"splitbottom demo: the calibration is not meaningful: {exc}", file=sys.stderr)
        print("the DEM runs and their analysis are kept; without --strict the demo "
              "reports the numbers anyway, flagged UNRELIABLE", file=sys.stderr)
        return 1
    if not isinstance(exc, DEMRunError):
        return None
    print(f"splitbottom demo: DEM run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    print(f"resume with: splitbottom demo -o {out}  (or splitbottom dem run "
          f"{demo_pipeline.demo_run_dir(out, preset)})", file=sys.stderr)
    return 1


def _demo(args) -> int:
    out = Path(args.output)
    shown = not args.no_progress
    options = fit_options(args)  # bad options fail now, not after the DEM
    if not args.strict:  # the demo shows the whole pipeline: an unreliable fit is flagged
        options = options.model_copy(update={"settings": {**options.settings,
                                                          "allow_unreliable": True}})
    n = demo_pipeline.demo_case(args.preset, args.realizations).realizations
    manifest = demo_pipeline.claim_demo(out, args.preset, args.band_only,
                                        overwrite=args.overwrite,
                                        arguments=outputs.arguments_of(args))
    if args.band_only:
        with manifest, _band_bar(shown) as bar:
            demo_pipeline.band_reference(out, notify=print, progress=bar)
        return 0
    bars = [StageBars(enabled=shown), _band_bar(shown),
            Counter("band-model evaluations", "eval", enabled=shown)]

    def notify(line: str) -> None:
        for bar in bars:  # a line is printed between stages: close the finished stage's bar
            bar.close()
        print(line)

    runs = Counter("realizations", "run", enabled=shown)
    bars.append(runs)
    progress = demo_pipeline.DemoProgress(
        dem=bars[0], events=bars[1], evaluations=bars[2], runs=runs,
        frames=Counter("frames", "frame", enabled=shown).wrap)
    try:
        with engine(args, threads_per_worker=args.np, n_tasks=n) if n > 1 else _none() as eng:
            demo_pipeline.run_demo(
                out, preset=args.preset, np=args.np, options=options, notify=notify,
                progress=progress, executor=None if eng is None else eng.executor(cores=args.np),
                realizations=args.realizations)
        manifest.finish("completed")
    except BaseException as exc:
        manifest.finish("failed", exc)
        status = _failed(exc, out, args.preset)
        if status is None:
            raise
        return status
    finally:
        for bar in bars:
            bar.close()
    print("writing the report (fields and contact stress of every realization, snapshot) ...",
          flush=True)
    print(f"report: {demo_pipeline.demo_report(out, args.preset)}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("demo", help="the main job of `make demo`: DEM run, analysis, band-model "
                                    "calibration and comparison", description=__doc__)
    p.add_argument("-o", "--output", default="demo_out", help="output directory")
    p.add_argument("--band-only", action="store_true",
                   help="only the band-model reference run (DIR/band), ~15 s")
    p.add_argument("--preset", default=DEMO_PRESET,
                   help=f"DEM preset (default {DEMO_PRESET}; `splitbottom dem presets`)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks of the DEM run (default 1)")
    p.add_argument("--realizations", type=int, default=None, metavar="N",
                   help="size of the DEM ensemble (default: the preset's)")
    add_fit_args(p, R_default=DEMO_R)
    p.add_argument("--strict", action="store_true",
                   help="fail (exit 1) when the calibration is not meaningful; by default the "
                        "demo completes and flags it UNRELIABLE with its reasons")
    add_engine_options(p, "realizations of the DEM ensemble")
    p.set_defaults(func=_demo)
