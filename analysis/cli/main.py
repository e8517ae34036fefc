"""The ``splitbottom`` command: the argparse tree and the entry point.

Every module of :mod:`analysis.cli.commands` defines ``register(subparsers)``, which adds its
parsers and sets ``func`` (called with the parsed namespace, returning an exit code) on each.
The commands parse and print only; the work is done by library functions they call.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from splitbase.extras import MissingExtra
from splitbase.numbacache import ensure_cache_dir

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules under analysis/cli/commands/, in the order of ``--help``.
COMMANDS = ("analyze", "band", "bench", "calibrate", "compare", "dem", "demo", "doctor",
            "export", "fields", "regress", "report", "sweep")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with the subcommands of every command module."""
    parser = argparse.ArgumentParser(
        prog="splitbottom",
        description="Granular shear in split-bottom cells: LIGGGHTS DEM, dump analysis and "
        "the fluctuating band model.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"analysis.cli.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``splitbottom`` console script."""
    ensure_cache_dir()  # before any numba kernel is imported (the workers copy this cache)
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, RuntimeError, LookupError, MissingExtra) as exc:
        # MissingExtra: an optional dependency is not installed (the message names its extra)
        if args.traceback:
            raise
        print(f"splitbottom {args.command}: error: {exc}", file=sys.stderr)
        return 1
