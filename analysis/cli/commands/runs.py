"""``splitbottom runs find|list|rebuild``: the run index (:mod:`analysis.runs`), one SQLite
file at a root recording every run, ensemble, band-model run and calibration below it.

``find KEY=VALUE ...`` prints the directories whose every filter matches (``=``, ``!=``,
``<=``, ``>=``, ``<``, ``>``; numbers compared as numbers), ``list`` every one, ``rebuild``
records them all afresh (the index deleted, or changed by hand).  ``find`` and ``list`` bring
the index up to date with the directories first.  Without ``--root``: the nearest directory
above here holding an index, else ``./runs`` when it exists, else here.
"""

from __future__ import annotations

import sys

from analysis.cli._lazy import load

runs_index = load("analysis.runs")

#: the columns ``list`` shows (those present)
LIST_COLUMNS = ("path", "kind", "status", "preset", "I", "seed", "w_s", "gamma_final")


def _root(args):
    return args.root if args.root is not None else runs_index.default_root()


def _columns(args) -> list[str] | None:
    """The columns asked for (None: every key; :func:`_print` then picks the front ones)."""
    if args.columns and args.columns != "all":
        return [c.strip() for c in args.columns.split(",") if c.strip()]
    return None


def _print(df, args, keys) -> None:
    if args.columns is None and len(df):  # the front columns present, then the filters' keys
        front = [c for c in (LIST_COLUMNS if keys is None else runs_index.FRONT)
                 if c in df.columns]
        df = df[front + [k for k in keys or () if k in df.columns and k not in front]]
    if args.format == "csv":
        sys.stdout.write(df.to_csv(index=False))
    elif args.format == "json":
        print(df.to_json(orient="records", indent=1))
    elif len(df):
        print(df.to_string(index=False))
    else:
        print("no run matches", file=sys.stderr)


def _find(args) -> int:
    root = _root(args)
    keys = [runs_index.parse_filter(f).key for f in args.filters]
    df = runs_index.find(root, *args.filters, columns=_columns(args))
    _print(df, args, keys)
    if args.format == "table":
        print(f"{len(df)} matching (run index {runs_index.index_path(root)})", file=sys.stderr)
    return 0


def _list(args) -> int:
    root = _root(args)
    df = runs_index.find(root, columns=_columns(args))
    _print(df, args, None)
    return 0


def _rebuild(args) -> int:
    root = _root(args)
    counts = runs_index.rebuild(root)
    print(f"recorded {counts['recorded']} directories in {runs_index.index_path(root)} "
          f"(dropped {counts['dropped']} rows of directories gone)")
    return 0


def _common(p, table: bool = True) -> None:
    p.add_argument("--root", default=None, metavar="DIR",
                   help="the index's root (default: the nearest directory above here holding "
                        "an index, else ./runs when it exists, else here)")
    if table:
        p.add_argument("--columns", default=None, metavar="A,B,...",
                       help="the columns shown, comma-separated, or 'all' (default: path, "
                            "kind, the case's main parameters, w_s, gamma_final and the "
                            "filters' keys)")
        p.add_argument("--format", choices=("table", "csv", "json"), default="table",
                       help="a table (default), CSV or JSON records on stdout")


def register(sub) -> None:
    """Add the ``runs`` command."""
    p = sub.add_parser("runs", help="the run index: find runs by their parameters and "
                                    "results, list them, rebuild the index",
                       description=__doc__)
    rsub = p.add_subparsers(dest="runs_command", metavar="ACTION")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])
    f = rsub.add_parser("find", help="the runs whose every KEY=VALUE filter matches")
    f.add_argument("filters", nargs="*", metavar="KEY=VALUE",
                   help="KEY=VALUE, KEY!=VALUE, KEY<=VALUE, KEY>=VALUE, KEY<VALUE, KEY>VALUE "
                        "(e.g. 'I<=0.02' material=corundum; quote < and >)")
    _common(f)
    f.set_defaults(func=_find)
    ls = rsub.add_parser("list", help="every run, ensemble, band run and calibration recorded")
    _common(ls)
    ls.set_defaults(func=_list)
    rb = rsub.add_parser("rebuild", help="record every directory under the root afresh")
    _common(rb, table=False)
    rb.set_defaults(func=_rebuild)
