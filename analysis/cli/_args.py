"""Options several commands share, defined once: the output directory, ``--overwrite``,
``--fresh``, ``--force``, ``--no-progress`` and the coarse-graining grid of the field maps
(parsing only).  The three flags have one meaning each (``docs/cli.rst``, "The command-line
contract"):
``--overwrite`` replaces an output directory's results of another input, ``--fresh`` discards
a run's earlier progress and starts afresh, ``--force`` proceeds past a refused check."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Mapping


def add_output(p, *, required: bool = True, help: str = "output directory", **kw) -> None:
    """``-o/--output``, the one spelling of every command's output (``args.output``; the
    ``--out`` of 0.1 still works as argparse's abbreviation of it, with a deprecation
    warning from :func:`analysis.cli.main.main`)."""
    p.add_argument("-o", "--output", required=required, help=help, **kw)


def add_overwrite(p, other: str = "another input's", note: str = "") -> None:
    """``--overwrite``: replace another command's (or ``other``) results in ``-o``
    (:func:`analysis.outputs.open_output`); ``note`` is added to the default's text."""
    p.add_argument("--overwrite", action="store_true",
                   help=f"-o holds another command's or {other} results: remove them first "
                        f"(default: refuse{'; ' + note if note else ''})")


def add_no_progress(p) -> None:
    """``--no-progress`` (bars are drawn only when stderr is a terminal anyway,
    :func:`analysis.cli._progress.shown`)."""
    p.add_argument("--no-progress", action="store_true",
                   help="hide the progress bars (never drawn when stderr is not a terminal)")


def add_fresh(p, what: str) -> None:
    """``--fresh``: discard ``what`` (the progress or results of an earlier run of the same
    input) and start afresh."""
    p.add_argument("--fresh", action="store_true", help=f"discard {what} and start afresh")


def add_force(p, refused: str) -> None:
    """``--force``: proceed past the check that ``refused`` describes."""
    p.add_argument("--force", action="store_true", help=f"proceed past a refused check: {refused}")


def add_kernel(p, what: str = "the fields") -> None:
    """``--kernel``: the coarse-graining kernel of :class:`analysis.fields.FieldOptions`."""
    p.add_argument("--kernel", choices=("gaussian", "lucy"), default="gaussian",
                   help=f"coarse-graining kernel of {what} (default gaussian)")


def add_field_grid(p, *, width: str, spacing: float) -> None:
    """``--width`` (kernel width c, default 1 d) and ``--spacing`` (grid spacing, default
    ``spacing`` d) of :class:`analysis.fields.FieldOptions`; ``width`` names what the kernel
    smooths."""
    p.add_argument("--width", type=float, default=1.0, help=f"kernel width c of {width} [d]")
    p.add_argument("--spacing", type=float, default=spacing,
                   help=f"grid spacing of {width} [d] (default {spacing:g})")


@contextlib.contextmanager
def flag_errors(flags: Mapping[str, str]):
    """Re-raise a library ``ValueError`` with the command-line flags beside the parameters
    it names: the library speaks in parameters (``height_d``), the CLI in flags
    (``--height-d``); ``flags`` maps the one to the other."""
    try:
        yield
    except ValueError as exc:
        text = str(exc)
        for name, flag in flags.items():
            text = re.sub(rf"\b{re.escape(name)}\b(?! \()", f"{name} ({flag})", text)
        if text == str(exc):
            raise
        raise ValueError(text) from exc
