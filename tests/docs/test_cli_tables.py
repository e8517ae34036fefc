"""The command-line reference's option tables (``docs/_ext/splitbottom_cli.py``): one row for
every option of every command, each cell read from the argparse action itself, so the tables
say what ``--help`` says and nothing is written twice."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

import splitbottom_cli  # noqa: E402  (docs/_ext is not a package)


def _commands(parser, prog="splitbottom"):
    yield prog, parser
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield from _commands(sub, f"{prog} {name}")


def test_every_option_of_every_command_has_one_row():
    n = 0
    for prog, p in _commands(splitbottom_cli.parser()):
        rows = [r for _, group in splitbottom_cli.option_rows(p) for r in group]
        names = [r[0] for r in rows]
        expected = [", ".join(a.option_strings) or (a.metavar or a.dest) for a in p._actions
                    if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
                    and a.help != argparse.SUPPRESS]
        assert sorted(names) == sorted(expected), prog
        n += len(rows)
    assert n > 200  # the tree has some 30 commands


def test_a_row_holds_the_argument_default_and_help_of_help():
    tree = dict(_commands(splitbottom_cli.parser()))
    rows = {r[0]: r for _, g in splitbottom_cli.option_rows(tree["splitbottom calibrate"])
            for r in g}
    assert rows["--fit"][1:3] == ["{ratio,gamma0}", "'ratio'"]
    assert rows["-o, --output"][1] == "OUTPUT" and rows["--overwrite"][1:3] == ["", ""]
    positional = rows["CURVE_OR_DIR"]
    assert positional[1] == "CURVE_OR_DIR [CURVE_OR_DIR ...]"
    # the help column is --help's text (roles removed, as the terminal shows it; the page's
    # parser escapes RST markup characters, hence the backslashes removed on both sides)
    help_text = " ".join(tree["splitbottom calibrate"].format_help().replace("\\", "").split())
    for r in rows.values():
        assert " ".join(r[3].replace("\\", "").split())[:60] in help_text, r[0]


def test_the_reference_page_uses_the_table_directive():
    text = (ROOT / "docs" / "cli.rst").read_text()
    assert re.search(r"^\.\. argparse-table::\n   :module: splitbottom_cli$", text, re.M)
    assert ".. argparse::" not in text
    conf = (ROOT / "docs" / "conf.py").read_text()
    assert '"splitbottom_cli"' in conf
