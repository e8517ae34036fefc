"""``splitbottom fields RUN -o DIR``: the coarse-grained fields of a run as CSV/NPZ and maps
(:func:`analysis.fields.run_fields`, :func:`analysis.fields.write_fields`)."""

from __future__ import annotations


def _fields(args) -> int:
    from analysis.cli._progress import Counter
    from analysis.fields import FieldOptions, run_fields, write_fields

    opts = FieldOptions(kernel=args.kernel, width=args.width, cutoff=args.cutoff,
                        spacing=args.spacing, every=args.every, velocity=args.velocity)
    with Counter("samples", "sample", enabled=not args.no_progress) as bar:
        rf = run_fields(args.run, opts, stress=not args.no_stress, progress=bar)
    paths = write_fields(rf, args.out)
    f, info = rf.fields, rf.summary()
    print(f"{info['n_samples']} samples on a {f.a.size} x {f.z.size} grid ({f.a_name}, z), "
          f"{f.kernel.name} c = {args.width:g} d")
    if rf.stress is None:
        print("no contact stress: " + ("--no-stress" if args.no_stress else
                                       "the run has no contact dump"))
    else:
        print(f"contact stress from {info['contact_frames']} contact frames; bulk μ = τ/p "
              f"median {info['mu_median']:.3f} over {info['n_bulk']} grid points")
    for p in paths:
        print(f"wrote {p}")
    return 0


def register(sub) -> None:
    """Add the ``fields`` command."""
    p = sub.add_parser("fields", help="coarse-grained fields of a run (φ, u, strain rate, μ "
                                      "with a contact dump) as CSV/NPZ and PNG maps")
    p.add_argument("run", help="a run directory (run.json)")
    p.add_argument("-o", "--out", required=True, help="output directory")
    p.add_argument("--kernel", choices=("gaussian", "lucy"), default="gaussian",
                   help="coarse-graining kernel (default gaussian)")
    p.add_argument("--width", type=float, default=1.0, help="kernel width c [d] (default 1)")
    p.add_argument("--cutoff", type=float, default=3.0,
                   help="Gaussian cutoff in units of c (default 3)")
    p.add_argument("--spacing", type=float, default=0.25, help="grid spacing [d] (default 0.25)")
    p.add_argument("--every", type=int, default=1, help="use every k-th frame")
    p.add_argument("--velocity", choices=("positions", "columns"), default="positions",
                   help="velocities from consecutive frames' displacements (default) or the "
                        "dump's vx vy columns")
    p.add_argument("--no-stress", action="store_true", help="skip the contact stress")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_fields)
