"""The parser that ``sphinx-argparse`` documents on the command-line reference (``docs/cli.rst``).

:func:`parser` is :func:`analysis.cli.main.build_parser` with every help text, description and
epilog as ``--help`` prints them: without their reStructuredText roles
(:func:`analysis.cli._contract.plain`), because ``sphinx-argparse`` parses help texts outside
Sphinx, where roles such as ``:func:`` fail, and with the characters of inline markup escaped,
so that a text like ``r00*`` stays text.  The ``False`` default of an on/off flag is not shown,
and the usage lines are wrapped at :data:`WIDTH` whatever the terminal that builds the docs.
"""

from __future__ import annotations

import argparse
import functools

from _rstgen import escape

#: the usage lines' width: argparse takes it from the terminal, the page's code blocks hold ~80
WIDTH = 80


def _text(text: str | None) -> str | None:
    from analysis.cli._contract import plain

    return None if text is None or text == argparse.SUPPRESS else escape(plain(text))


def _clean(parser: argparse.ArgumentParser, seen: set[int]) -> None:
    if id(parser) in seen:  # an alias of a command already cleaned
        return
    seen.add(id(parser))
    parser.formatter_class = functools.partial(parser.formatter_class, width=WIDTH)
    parser.description = _text(parser.description)
    parser.epilog = _text(parser.epilog)
    for action in parser._actions:
        if action.help is not None and action.help != argparse.SUPPRESS:
            action.help = _text(action.help)
        if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
            action.default = argparse.SUPPRESS
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _text(choice.help)
            for sub in action.choices.values():
                _clean(sub, seen)


def parser() -> argparse.ArgumentParser:
    """The ``splitbottom`` parser with the help texts of ``--help``, escaped for RST."""
    from analysis.cli.main import build_parser

    p = build_parser()
    _clean(p, set())
    return p
