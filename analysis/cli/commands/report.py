"""``splitbottom report``: one self-contained ``index.html`` (:mod:`analysis.report`)."""

from __future__ import annotations

from analysis.cli._args import add_field_grid, add_no_progress, add_output, add_overwrite
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

products_pipeline = load("analysis.pipelines.products")
analysis_fields = load("analysis.fields")
outputs = load("analysis.outputs")


def _report(args) -> int:
    options = analysis_fields.FieldOptions(width=args.width, spacing=args.spacing)
    with Counter("frames (analysis)", "frame", enabled=not args.no_progress) as frames:
        path = products_pipeline.report(args.target, args.output, options,
                                        overwrite=args.overwrite,
                                        arguments=outputs.arguments_of(args),
                                        progress=frames.wrap)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    """Add the ``report`` command."""
    p = sub.add_parser("report", help="write one self-contained index.html for a run, an "
                                      "ensemble, a calibration or a claims directory")
    p.add_argument("target", help="a run, ensemble, calibration (calibrate -o) or claims "
                                  "(claims -o) directory")
    add_output(p)
    add_overwrite(p, "another target's")
    # analysis.report.MAP_SPACING (not imported: the CLI starts without matplotlib)
    add_field_grid(p, width="the maps", spacing=0.5)
    add_no_progress(p)
    p.set_defaults(func=_report)
