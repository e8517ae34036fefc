"""Options several commands share, defined once: the output directory, ``--overwrite``,
``--no-progress`` and the coarse-graining grid of the field maps (parsing only)."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Mapping


def add_output(p, *, dest: str = "output", required: bool = True,
               help: str = "output directory", **kw) -> None:
    """``-o``: ``-o/--output`` (``dest="output"``) or ``-o/--out`` (``dest="out"``)."""
    p.add_argument("-o", f"--{dest}", required=required, help=help, **kw)


def add_overwrite(p, other: str = "another input's", note: str = "") -> None:
    """``--overwrite``: replace another command's (or ``other``) results in ``-o``
    (:func:`analysis.outputs.open_output`); ``note`` is added to the default's text."""
    p.add_argument("--overwrite", action="store_true",
                   help=f"-o holds another command's or {other} results: remove them first "
                        f"(default: refuse{'; ' + note if note else ''})")


def add_no_progress(p) -> None:
    """``--no-progress``."""
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")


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
