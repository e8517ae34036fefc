"""The ``splitbottom`` command: the argparse tree and the entry point.

Every module of :mod:`analysis.cli.commands` defines ``register(subparsers)``, which adds its
parsers and sets ``func`` (called with the parsed namespace, returning an exit code) on each.
The commands parse and print only; the work is done by library functions they call.

Exit status: 0 done (a check passed), 1 a failed check, a refused result or a failed run, 2 a
usage or input error — argparse's own, and :class:`splitbase.errors.InputError` from the library
(a missing or malformed file, a bad option value).  An input error names a library parameter
(``alpha``); a command shows it as its flag through ``set_defaults(param_flags={"alpha":
"--alpha"})`` on its parser.

Building the tree imports every command module, so each reaches the library's heavy modules
through one mechanism, a ``lazy_loader.load`` proxy bound at its top
(:func:`analysis.cli._lazy.load`: ``analyze_pipeline = load("analysis.pipelines.analyze")``,
imported on the first ``analyze_pipeline.analyze`` in the handler), and light ones (tqdm's
``_progress``, ``dem_cases.errors``, ``splitbase.*``, under ~30 ms) with plain imports.  Measured
on a 2-core machine (minimum of 5): ``build_parser()`` in a fresh interpreter takes 0.13 s (0.14 s
with the proxies), importing the pipelines (analyze, calibrate, demo, products, band) 2.4 s —
what every command, ``--help`` and ``dem run`` too, would pay with plain top-level imports.
``tests/cli/test_startup.py`` checks that the parser imports neither scipy, numba, matplotlib nor
pandas, and that no function imports but the few that say why.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys

from splitbase.errors import InputError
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


def _terminate(signum, frame) -> None:
    """SIGTERM stops a command as the first Ctrl-C does (KeyboardInterrupt): its manifest
    says ``interrupted`` and a DEM run stays resumable."""
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``splitbottom`` console script."""
    if argv is None:  # the command line's own process (a caller passing argv keeps its own)
        signal.signal(signal.SIGTERM, _terminate)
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
    except InputError as exc:  # usage or input error: exit 2, the parameter named as a flag
        if args.traceback:
            raise
        names = getattr(args, "param_flags", None) or {}
        print(f"splitbottom {args.command}: error: {exc.message_for(names)}", file=sys.stderr)
        return 2
    except (ValueError, OSError, RuntimeError, LookupError, MissingExtra) as exc:
        # MissingExtra: an optional dependency is not installed (the message names its extra)
        if args.traceback:
            raise
        print(f"splitbottom {args.command}: error: {exc}", file=sys.stderr)
        return 1
