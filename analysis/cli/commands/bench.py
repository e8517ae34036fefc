"""``splitbottom bench NAME``: run a benchmark script of the ``benchmarks`` package.

The benchmarks are plain scripts (``benchmarks/bench_<name>.py``) so that they can also be run
directly; the package is installed beside ``analysis`` (pyproject.toml), so this subcommand
finds them next to it — in the source tree or in an installed wheel's site-packages — runs the
script by its path and passes the remaining arguments.
"""

from __future__ import annotations

import argparse
import logging
import runpy
import sys
from pathlib import Path

#: the ``benchmarks`` package beside ``analysis`` (found by path: nothing imports it)
BENCH_DIR = Path(__file__).resolve().parents[3] / "benchmarks"


def available() -> list[str]:
    """Names of the benchmark scripts."""
    return sorted(p.stem.removeprefix("bench_") for p in BENCH_DIR.glob("bench_*.py"))


def _bench(args) -> int:
    names = available()
    if args.name not in names:
        raise LookupError(
            f"unknown benchmark {args.name!r}; known: {', '.join(names) or 'none'} "
            f"(looked in {BENCH_DIR})"
        )
    script = BENCH_DIR / f"bench_{args.name}.py"
    if not args.verbose:  # benchmarks on the dask engine: its start-up is logged at INFO
        try:  # distributed sets its loggers' levels when imported: import it first (here: the
            import distributed  # noqa: F401  # import is for that effect, and optional)
        except ImportError:  # pragma: no cover - the sweep extra is not installed
            pass
        logging.getLogger("distributed").setLevel(logging.WARNING)
    old = sys.argv
    sys.argv = [str(script), *args.rest]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        if isinstance(exc.code, str):  # sys.exit("message"): print it and fail, as Python does
            print(exc.code, file=sys.stderr)
            return 1
        return int(exc.code or 0)
    finally:
        sys.argv = old
    return 0


def register(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark script (band, read, dem, ...)")
    p.add_argument("name", help=f"benchmark name ({', '.join(available())})")
    p.add_argument(
        "rest", nargs=argparse.REMAINDER, help="arguments passed to the benchmark script"
    )
    p.set_defaults(func=_bench)
