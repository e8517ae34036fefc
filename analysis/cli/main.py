"""The ``splitbottom`` command: the argparse tree and the entry point.

Every module of :mod:`analysis.cli.commands` defines ``register(subparsers)``, which adds its
parsers and sets ``func`` (called with the parsed namespace, returning an exit code) on each.
The commands parse and print only; the work is done by library functions they call.  Every
parser is an :class:`analysis.cli._contract.Parser` (``-v``/``-q`` before or after the command,
help without markup); :func:`main` maps the errors it reports in one line to the exit codes of
the contract (:func:`exit_code`: 2 for an input or usage error, 1 for a refused result).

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

from analysis.cli._contract import EXIT_INPUT, EXIT_REFUSED, Parser, VersionAction
from analysis.cli._engine import remember_command_line
from splitbase.errors import INPUT_ERRORS, InputError, Refused
from splitbase.numbacache import ensure_cache_dir

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules under analysis/cli/commands/, in the order of ``--help``.
COMMANDS = ("analyze", "band", "bench", "calibrate", "claims", "compare", "dem", "demo",
            "doctor", "export", "fields", "regress", "report", "runs", "sweep")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with the subcommands of every command module."""
    parser = Parser(
        prog="splitbottom", top=True,
        description="Granular shear in split-bottom cells: LIGGGHTS DEM, dump analysis and "
        "the fluctuating band model.",
        epilog="Every command: -o/--output for what it writes, --no-progress where it shows "
        "bars, -v/-q before or after the command; exit 0 passed, 1 regression or refused "
        "result, 2 usage or input error (docs: the command-line contract).",
    )
    parser.add_argument("--version", action=VersionAction)
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"analysis.cli.commands.{name}").register(sub)
    return parser


def _terminate(signum, frame) -> None:
    """SIGTERM stops a command as the first Ctrl-C does (KeyboardInterrupt): its manifest
    says ``interrupted`` and a DEM run stays resumable."""
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


#: errors of the work (exit 1): a DEM run that failed, a full disk, ...
WORK_ERRORS = (OSError, RuntimeError)


def _deprecated_out(argv: list[str]) -> None:
    """``--out`` (export, report, fields and analyze before 0.2) still reaches ``--output``
    as argparse's abbreviation of it; say so once."""
    if any(a == "--out" or a.startswith("--out=") for a in argv):
        print("splitbottom: warning: --out is deprecated, use -o/--output", file=sys.stderr)


def exit_code(exc: BaseException) -> int | None:
    """The exit code of an error the command line reports in one line (None: not one of
    them, let it propagate): a refused check or result (:class:`splitbase.errors.Refused`)
    1, an input or usage error 2, another error of the work 1."""
    if isinstance(exc, Refused):
        return EXIT_REFUSED
    if isinstance(exc, INPUT_ERRORS):  # splitbase.errors: the one list of them
        return EXIT_INPUT
    if isinstance(exc, WORK_ERRORS):
        return EXIT_REFUSED
    return None


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``splitbottom`` console script."""
    if argv is None:  # the command line's own process (a caller passing argv keeps its own)
        signal.signal(signal.SIGTERM, _terminate)
    ensure_cache_dir()  # before any numba kernel is imported (the workers copy this cache)
    parser = build_parser()
    _deprecated_out(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    remember_command_line(sys.argv[1:] if argv is None else argv)  # for the stop line
    if args.verbose and args.quiet:  # one before the command, the other after it
        parser.error("-q/--quiet: not allowed with -v/--verbose")
    level = logging.INFO if args.verbose else logging.ERROR if args.quiet else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if args.quiet and hasattr(args, "no_progress"):
        args.no_progress = True
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INPUT
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        code = exit_code(exc)
        if code is None or args.traceback:
            raise
        if isinstance(exc, InputError):  # the library's parameter named as this command's flag
            message = exc.message_for(getattr(args, "param_flags", None) or {})
        else:
            message = str(exc)
        print(f"splitbottom {args.command}: error: {message}", file=sys.stderr)
        return code
