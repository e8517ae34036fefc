"""The command-line contract (issue 25, ``docs/cli_contract.rst``), checked on every parser of
the tree: the walk goes through the subparsers recursively, so a new command is checked
without being listed here — unless it writes nothing or shows no bars, which it must say in
:data:`NO_OUTPUT` / :data:`NO_BARS` (with the reason)."""

from __future__ import annotations

import argparse
import importlib
import inspect
import re

import pytest

from analysis.cli import build_parser, main
from analysis.cli._contract import plain
from splitbase import buildinfo

#: commands that write no output directory, and why
NO_OUTPUT = {
    "bench": "the benchmark script has its own options (its arguments are passed on)",
    "doctor": "prints what the machine offers",
    "dem presets": "prints the shipped presets",
    "dem status": "reads run.json / ensemble.json",
    "runs find": "prints a table; the run index is the file at --root",
    "runs list": "prints a table; the run index is the file at --root",
    "runs rebuild": "rewrites the run index, the file at --root",
    "regress check": "reads a baseline; its runs go to --runs-root (content-addressed) and "
                     "its report to --junit FILE",
}
#: commands of a module that draws bars, which draw none themselves, and why
NO_BARS = {
    "dem render": "writes the inputs only",
    "dem presets": "prints a table",
    "dem status": "prints a table",
}
#: RST inline markup: roles, double back-quotes, interpreted text, links
MARKUP = re.compile(r"``|:(func|class|mod|meth|data|attr|exc|obj|ref|doc|term):|`[^`]+`_?")


def leaves(parser: argparse.ArgumentParser, path: tuple = ()):
    """``(command path, parser)`` of every parser of the tree, the subcommands' parents too
    (``leaf`` False for those)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    yield path, parser, not subs
    for action in subs:
        for name, child in action.choices.items():
            yield from leaves(child, (*path, name))


PARSERS = list(leaves(build_parser()))
COMMANDS = [(" ".join(path), p) for path, p, leaf in PARSERS if leaf and path]


def options(parser) -> dict[str, argparse.Action]:
    return parser._option_string_actions


def test_the_walk_finds_every_command():
    names = {name for name, _ in COMMANDS}
    assert {"analyze", "band run", "band reproduce", "dem run", "dem render", "regress record",
            "regress check", "sweep", "report", "export", "fields", "calibrate", "compare",
            "demo", "doctor", "bench"} <= names
    assert set(NO_OUTPUT) <= names and set(NO_BARS) <= names


@pytest.mark.parametrize("name, parser", COMMANDS, ids=[n for n, _ in COMMANDS])
def test_output_is_dash_o_output(name, parser):
    opts = options(parser)
    if name in NO_OUTPUT:
        assert "-o" not in opts and "--output" not in opts, NO_OUTPUT[name]
        return
    assert "-o" in opts and opts["-o"] is opts.get("--output"), f"{name}: -o/--output"
    assert opts["-o"].dest == "output"
    assert not any(o.startswith("--out") and o != "--output" for o in opts)


def _module_draws_bars(parser) -> bool:
    func = parser.get_default("func")
    source = inspect.getsource(importlib.import_module(func.__module__))
    return bool(re.search(r"\b(Counter|StageBars)\(", source))


@pytest.mark.parametrize("name, parser", COMMANDS, ids=[n for n, _ in COMMANDS])
def test_no_progress_where_bars_are_drawn(name, parser):
    draws = _module_draws_bars(parser) and name not in NO_BARS
    if draws or name == "compare":  # compare's bars are calibrate's (calibrate_command)
        assert "--no-progress" in options(parser), f"{name} shows progress bars"
    if name in NO_BARS:
        assert "--no-progress" not in options(parser), NO_BARS[name]


@pytest.mark.parametrize("path, parser", [(p, q) for p, q, _ in PARSERS],
                         ids=[" ".join(p) or "splitbottom" for p, _, _ in PARSERS])
def test_help_has_no_markup_and_takes_v_q(path, parser):
    text = parser.format_help()
    assert not MARKUP.search(text), MARKUP.search(text).group(0)
    opts = options(parser)
    assert {"-v", "--verbose", "-q", "--quiet"} <= set(opts)


def test_flags_have_one_meaning_each():
    """--overwrite replaces another input's results, --fresh discards a run's progress,
    --force proceeds past a refused check: on every command that has them."""
    starts = {"--force": "proceed past a refused check", "--fresh": "discard",
              "--overwrite": "-o holds another"}
    seen = {flag: [] for flag in starts}
    for name, parser in COMMANDS:
        for flag, start in starts.items():
            action = options(parser).get(flag)
            if action is not None:
                seen[flag].append(name)
                assert plain(action.help).startswith(start), (name, flag, action.help)
    assert {"band run", "calibrate", "compare", "demo"} <= set(seen["--force"])
    assert {"analyze", "dem run"} <= set(seen["--fresh"])
    assert len(seen["--overwrite"]) >= 8


def test_verbosity_before_and_after_the_command():
    parser = build_parser()
    after = parser.parse_args(["dem", "run", "--preset", "x", "-v"])
    before = parser.parse_args(["-v", "dem", "run", "--preset", "x"])
    assert after.verbose and before.verbose and not after.quiet
    quiet = parser.parse_args(["band", "run", "c.toml", "-o", "out", "-q"])
    assert quiet.quiet and not quiet.verbose
    assert not parser.parse_args(["-q", "doctor"]).verbose  # a subparser resets nothing
    assert parser.parse_args(["-q", "doctor"]).quiet


@pytest.mark.parametrize("argv", [["-v", "doctor", "-q"], ["doctor", "-v", "-q"]])
def test_verbose_and_quiet_exclude_each_other(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


def test_version_names_the_package_and_the_commit(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    commit = buildinfo.commit()
    assert out.startswith("splitbottom ") and f"commit {commit['commit_short']}" in out
    assert re.fullmatch(r"[0-9a-f]{10}", commit["commit_short"])  # the tests run in a checkout


def test_out_is_a_deprecated_spelling_of_output(capsys, tmp_path):
    args = build_parser().parse_args(["export", "RUN", "--out", "x"])
    assert args.output == "x"
    with pytest.raises(SystemExit):  # doctor has no output: the warning comes first
        main(["doctor", "--out", str(tmp_path / "x")])
    assert "--out is deprecated, use -o/--output" in capsys.readouterr().err


def test_exit_codes_of_input_errors_and_refusals(tmp_path, monkeypatch, capsys):
    """2: a usage or input error (missing file, bad value, unknown command); 1: a refused
    result (a time budget; --force runs it, tests/attacks/test_bounds.py)."""
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    assert main(["band", "run", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "a")]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[model]\nH = -3\n")
    assert main(["band", "run", str(bad), "-o", str(tmp_path / "b")]) == 2
    cfg = tmp_path / "c.toml"
    cfg.write_text("[model]\nH = 6\nR = 4\nT = 20\n[run]\nseed = 1\n")
    monkeypatch.setenv("SPLITBOTTOM_TIME_BUDGET_H", "1e-9")
    capsys.readouterr()
    assert main(["band", "run", str(cfg), "-o", str(tmp_path / "c"), "--no-progress"]) == 1
    assert "--force to run it anyway" in capsys.readouterr().err


def test_plain_strips_rst_markup():
    text = ("``a b`` :func:`analysis.x.y` :func:`~analysis.x.y` `dem presets` "
            "`the docs <https://x>`_ :class:`Case <dem_cases.case.Case>`")
    assert plain(text) == "a b analysis.x.y y dem presets the docs Case"
    assert plain("it's a 'quote' and a `x`.") == "it's a 'quote' and a x."
