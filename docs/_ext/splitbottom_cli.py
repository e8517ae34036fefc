"""The command-line reference (``docs/cli.rst``): ``sphinx-argparse`` with option tables.

``sphinx-argparse`` documents every command (usage, description, epilog, a section per command)
but lists the options as definition-like option lists; the ``argparse-table`` directive is its
``argparse`` directive with each group of options as a table instead: option, argument (as
``--help`` prints it: the metavar, the choices, the number of values), default and help, all
read from the argparse actions themselves (:func:`option_rows`), so no text is written twice.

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

from _rstgen import escape, list_table, literal
from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.nodes import make_id
from sphinxarg.ext import ArgParseDirective
from sphinxarg.utils import command_pos_args

#: the column headers and relative widths of an option table
HEADER = ["option", "argument", "default", "help"]
WIDTHS = [23, 20, 10, 47]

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


def _argument(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """The option's argument as ``--help`` prints it (``""`` for a flag)."""
    if action.option_strings and action.nargs == 0:
        return ""
    fmt = parser._get_formatter()
    metavar = (fmt._get_default_metavar_for_optional(action) if action.option_strings
               else fmt._get_default_metavar_for_positional(action))
    return fmt._format_args(action, metavar)


def _default(action: argparse.Action) -> str:
    """The default as ``repr`` (strings) or ``str``; ``""`` when there is none to show."""
    d = action.default
    if d is None or d == argparse.SUPPRESS or action.required or action.nargs == 0:
        return ""
    return repr(d) if isinstance(d, str) else str(d)


def option_rows(parser: argparse.ArgumentParser) -> list[tuple[str, list[list[str]]]]:
    """``(group title, rows)`` of ``parser``'s own options (not its subcommands'), each row
    ``[option, argument, default, help]`` as plain text; ``-h/--help``, the subcommand
    choice and suppressed options are left out, as are groups left empty."""
    fmt = parser._get_formatter()
    out = []
    for group in parser._action_groups:
        rows = []
        for a in group._group_actions:
            if (isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
                    or a.help == argparse.SUPPRESS):
                continue
            name = ", ".join(a.option_strings) or (a.metavar or a.dest)
            text = fmt._expand_help(a) if a.help else ""
            rows.append([name, _argument(parser, a), _default(a), text])
        if rows:
            out.append((group.title, rows))
    return out


def _parsers(parser: argparse.ArgumentParser, prog: str, out: dict) -> dict:
    """``{full command: parser}`` of ``parser`` and all its subcommands."""
    out[prog] = parser
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                _parsers(sub, f"{prog} {name}", out)
    return out


class ArgParseTable(ArgParseDirective):
    """``.. argparse-table::``: sphinx-argparse's ``argparse`` directive (same options) with
    each command's options as tables (:data:`HEADER`) instead of option lists."""

    def run(self):
        self._tree = _parsers(parser(), self.options.get("prog", "splitbottom"), {})
        return super().run()

    def _print_action_groups(self, data, nested_content, markdown_help=False, settings=None,
                             id_prefix=""):
        command = " ".join(command_pos_args(data).split())
        if command not in self._tree:
            raise self.error(f"argparse-table: no parser for the command {command!r}")
        sections = []
        for title, rows in option_rows(self._tree[command]):
            title = {"options": "Options", "positional arguments": "Positional arguments"}.get(
                title, title)
            slug = title.replace(" ", "-").lower()
            node_id = make_id(self.env, self.state.document, "", f"{command}-{slug}")
            section = nodes.section(ids=[node_id, f"{id_prefix}-{slug}"])
            section += nodes.title(title, title)
            cells = [[", ".join(literal(o) for o in r[0].split(", ")), literal(r[1]),
                      literal(r[2]), r[3]] for r in rows]
            lines = list_table(HEADER, cells, WIDTHS)
            holder = nodes.container()
            self.state.nested_parse(StringList(lines, source=f"<{command} --help>"),
                                    self.content_offset, holder)
            for table in holder.findall(nodes.table):
                table["classes"].append("cli-options")
            section += holder.children
            sections.append(section)
        return sections


def setup(app):
    app.add_directive("argparse-table", ArgParseTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
