"""``splitbottom export``: a run or an ensemble as ParaView files
(:func:`analysis.pipelines.products.export`)."""

from __future__ import annotations

from pathlib import Path

from analysis.cli._args import (
    add_field_grid,
    add_kernel,
    add_no_progress,
    add_output,
    add_overwrite,
)
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

analysis_fields = load("analysis.fields")
outputs = load("analysis.outputs")
status_pipeline = load("analysis.pipelines.status")
products_pipeline = load("analysis.pipelines.products")


def _export(args) -> int:
    note = status_pipeline.partial_run_note(args.target)  # first and last
    if note:
        print(f"warning: {note}")
    opts = analysis_fields.FieldOptions(kernel=args.kernel, width=args.width, spacing=args.spacing)
    with Counter("frames", "frame", enabled=not args.no_progress) as bar:
        written = products_pipeline.export(
            args.target, args.output, args.format, every=args.every, with_fields=not args.no_fields,
            options=opts, overwrite=args.overwrite, arguments=outputs.arguments_of(args),
            progress=bar)
    for pvd in written:
        print(f"wrote {pvd.parent / 'run.pvd'} (the run's parts in one dataset: {pvd.parent})")
    ensemble = Path(args.output) / "ensemble.pvd"
    if ensemble.exists():
        pooled = (ensemble.parent / "fields.vtr").exists()
        print(f"wrote {ensemble} (every realization" + (" and the pooled fields.vtr" if pooled
                                                         else "") + ")")
    if note:
        print(f"warning: {note}")
    return 0


def register(sub) -> None:
    """Add the ``export`` command."""
    p = sub.add_parser("export", help="write a run or ensemble as ParaView files (grains "
                                      ".vtp/.vtu, force chains, walls, .vtr fields, .pvd)")
    p.add_argument("target", help="a run directory or an ensemble directory")
    add_output(p)
    add_overwrite(p, "another run's")
    p.add_argument("--format", choices=("vtp", "vtu"), default="vtp",
                   help="frames as PolyData (vtp, default) or UnstructuredGrid (vtu)")
    p.add_argument("--every", type=int, default=1, help="export every k-th frame")
    p.add_argument("--no-fields", action="store_true", help="skip the coarse-grained fields")
    add_kernel(p)
    add_field_grid(p, width="the fields", spacing=0.25)
    add_no_progress(p)
    p.set_defaults(func=_export)
