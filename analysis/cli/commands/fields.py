"""``splitbottom fields RUN|ENSEMBLE -o DIR``: the coarse-grained fields of a run (or pooled
over an ensemble's realizations) as CSV/NPZ and maps (:func:`analysis.fields.run_fields`,
:func:`analysis.fields.write_fields`)."""

from __future__ import annotations

import argparse

from analysis.cli._args import (
    add_field_grid,
    add_kernel,
    add_no_progress,
    add_output,
    add_overwrite,
)
from analysis.cli._lazy import load
from analysis.cli._progress import Counter

products_pipeline = load("analysis.pipelines.products")
analysis_fields = load("analysis.fields")
outputs = load("analysis.outputs")
status_pipeline = load("analysis.pipelines.status")


def _windows(text: str):
    """``--gamma-windows``: ``pairs``, a count ``N`` or comma-separated edges."""
    text = text.strip()
    if text == "pairs":
        return "pairs"
    try:
        if "," not in text:
            return int(text)
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected 'pairs', a count N (an integer) or comma-separated γ edges "
            "(e.g. 0,0.5,1,2.5)") from None


def _fields(args) -> int:
    note = status_pipeline.partial_run_note(args.run)  # first and last
    if note:
        print(f"warning: {note}")
    opts = analysis_fields.FieldOptions(kernel=args.kernel, width=args.width,
                                        cutoff=args.cutoff, spacing=args.spacing,
                                        every=args.every, velocity=args.velocity)
    with Counter("samples", "sample", enabled=not args.no_progress) as bar:
        rf, paths = products_pipeline.fields(args.run, args.output, opts, stress=not args.no_stress,
                                             overwrite=args.overwrite,
                                             arguments=outputs.arguments_of(args), progress=bar,
                                             windows=args.gamma_windows)
    f, info = rf.fields, rf.summary()
    pooled = (f" pooled over {len(rf.source['realizations'])} realizations"
              if "realizations" in rf.source else "")
    print(f"{info['n_samples']} samples{pooled} on a {f.a.size} x {f.z.size} grid "
          f"({f.a_name}, z), {f.kernel.name} c = {args.width:g} d")
    if rf.stress is None:
        print("no contact stress: " + ("--no-stress" if args.no_stress else
                                       "the run has no contact dump"))
    else:
        print(f"contact stress from {info['contact_frames']} contact frames; bulk μ = τ/p "
              f"median {info['mu_median']:.3f} over {info['n_bulk']} grid points")
    if args.gamma_windows is not None:
        n_win = sum(1 for p in paths if p.suffix == ".vtr")
        print(f"{n_win} γ windows (--gamma-windows {args.gamma_windows}): "
              "fields_series.npz/.csv/.pvd, zone_series.csv")
    for p in paths:
        print(f"wrote {p}")
    if note:
        print(f"warning: {note}")
    return 0


def register(sub) -> None:
    """Add the ``fields`` command."""
    p = sub.add_parser("fields", help="coarse-grained fields of a run (φ, u, strain rate, μ "
                                      "with a contact dump) as CSV/NPZ and PNG maps")
    p.add_argument("run", help="a run directory (run.json), or an ensemble directory "
                               "(ensemble.json): its completed realizations pooled")
    add_output(p)
    add_overwrite(p, "another run's")
    add_kernel(p)
    p.add_argument("--cutoff", type=float, default=3.0,
                   help="Gaussian cutoff in units of c (default 3)")
    add_field_grid(p, width="the fields", spacing=0.25)
    p.add_argument("--every", type=int, default=1, help="use every k-th frame")
    p.add_argument("--velocity", choices=("positions", "columns"), default="positions",
                   help="velocities from consecutive frames' displacements (default) or the "
                        "dump's vx vy columns")
    p.add_argument("--no-stress", action="store_true", help="skip the contact stress")
    p.add_argument("--gamma-windows", type=_windows, default=None, metavar="SPEC",
                   help="also the fields resolved in γ, one average per window: 'pairs' (the "
                        "w(γ) frame pairs), a count N of equal windows, or comma-separated γ "
                        "edges; needs the target's analysis (`splitbottom analyze`)")
    add_no_progress(p)
    p.set_defaults(func=_fields)
