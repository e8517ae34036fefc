"""The command-line contract every ``splitbottom`` parser follows, in one place (parsing only;
the docs page ``docs/cli.rst`` states it for users):

- :class:`Parser`: every parser and subparser accepts ``-v/--verbose`` and ``-q/--quiet``, before
  or after the subcommand (a subparser's copies default to ``SUPPRESS``, so that they never
  reset a value given before the subcommand);
- :class:`HelpFormatter`: help and descriptions (often module docstrings) are shown without
  their reStructuredText markup (:func:`plain`), descriptions keep their paragraphs;
- :class:`VersionAction`: ``--version`` prints the version and commit
  (:func:`splitbase.buildinfo.describe`, computed only when asked);
- :data:`EXIT_INPUT` / :data:`EXIT_REFUSED`: the exit codes of errors (``main`` maps the
  exceptions).
"""

from __future__ import annotations

import argparse
import re
import sys

from splitbase.buildinfo import describe

__all__ = ["EXIT_INPUT", "EXIT_OK", "EXIT_REFUSED", "HelpFormatter", "Parser", "VersionAction",
           "plain"]

#: passed; a regression or a refused result (a failed check, a budget, an unreliable fit);
#: a usage or input error (argparse's own errors exit 2 as well)
EXIT_OK, EXIT_REFUSED, EXIT_INPUT = 0, 1, 2

_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`~?([^`<]*?)(?:\s*<[^>]*>)?`")
_LITERAL = re.compile(r"``(.+?)``", re.S)
_LINK = re.compile(r"`([^`<]+?)\s*<[^>]*>`_{1,2}")
_INTERPRETED = re.compile(r"(?<![\w`])`([^`]+?)`(?![\w`])")


def plain(text: str) -> str:
    """``text`` without reStructuredText inline markup: ````x```` -> ``x``, ``:func:`a.b```
    -> ``a.b`` (``~a.b`` -> ``b``), ```text <url>`_`` -> ``text``, ```x``` -> ``x``."""
    def role(m: re.Match) -> str:
        target = m.group(1).strip()
        return target.rsplit(".", 1)[-1] if m.group(0).split("`", 1)[1].startswith("~") \
            else target

    text = _ROLE.sub(role, text)
    text = _LINK.sub(r"\1", text)
    text = _LITERAL.sub(r"\1", text)
    return _INTERPRETED.sub(r"\1", text)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions keep their line breaks (docstring paragraphs); every text is
    :func:`plain`."""

    def _format_text(self, text: str) -> str:
        return super()._format_text(plain(text))

    def _expand_help(self, action) -> str:
        return plain(super()._expand_help(action))


class VersionAction(argparse.Action):
    """``--version``: print :func:`splitbase.buildinfo.describe` and exit 0 (git runs only
    when the option is given)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print the version and the commit, and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(describe(), file=sys.stdout)
        parser.exit()


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` with ``-v``/``-q`` and :class:`HelpFormatter`; its subparsers are
    of the same class (``add_subparsers`` uses the parent's class), so every command gets
    them."""

    def __init__(self, *args, top: bool = False, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        default = False if top else argparse.SUPPRESS
        g = self.add_mutually_exclusive_group()
        g.add_argument("-v", "--verbose", action="store_true", default=default,
                       help="log at INFO level")
        g.add_argument("-q", "--quiet", action="store_true", default=default,
                       help="log errors only and hide the progress bars")
