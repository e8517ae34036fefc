"""``.. splitbottom-cli::``: the command-line reference, generated from the argparse parser.

The parser is :func:`analysis.cli.main.build_parser`.  Every command and subcommand gets a
section with its help text and its ``--help`` output, walking the subparsers recursively.
"""

from __future__ import annotations

import argparse
import os

from _rstgen import GeneratedRST, escape

WIDTH = 92
LEVELS = "-~^\""


def build_parser() -> argparse.ArgumentParser:
    """The ``splitbottom`` parser."""
    from analysis.cli.main import build_parser as build

    return build()


def subcommands(parser: argparse.ArgumentParser):
    """``(name, help, subparser)`` of every subcommand of ``parser``, in definition order."""
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {a.dest: a.help for a in action._choices_actions}
        seen = set()
        for name, sub in action.choices.items():
            if id(sub) in seen:  # an alias
                continue
            seen.add(id(sub))
            yield name, helps.get(name) or "", sub


def _help(parser: argparse.ArgumentParser) -> str:
    """``parser.format_help()`` at a fixed width (argparse reads it from ``$COLUMNS``)."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH + 2)
    try:
        return parser.format_help().rstrip()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def _section(parser, title, doc, depth, out):
    out += [escape(title), LEVELS[min(depth, len(LEVELS) - 1)] * len(escape(title)), ""]
    if doc:
        out += [escape(doc[0].upper() + doc[1:]) + ("" if doc.endswith(".") else "."), ""]
    out += [".. code-block:: text", ""]
    out += ["   " + line if line else "" for line in _help(parser).splitlines()]
    out.append("")
    for name, helptext, sub in subcommands(parser):
        _section(sub, f"{title} {name}", helptext, depth + 1, out)


class CLIReference(GeneratedRST):
    """The whole command tree of ``splitbottom``."""

    def lines(self) -> list[str]:
        parser = build_parser()
        out: list[str] = []
        prog = parser.prog
        out += [".. code-block:: text", ""]
        out += ["   " + line if line else "" for line in _help(parser).splitlines()]
        out.append("")
        for name, helptext, sub in subcommands(parser):
            _section(sub, f"{prog} {name}", helptext, 0, out)
        return out


def setup(app):
    app.add_directive("splitbottom-cli", CLIReference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
