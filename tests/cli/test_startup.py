"""The command line starts light: building the parser imports none of the heavy libraries,
because the command modules reach the library through ``analysis.cli._lazy.load`` proxies
(imported in the handler that first uses them), never through imports inside functions."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import analysis.cli
from analysis.cli._lazy import load
from analysis.cli.main import COMMANDS

CLI = Path(analysis.cli.__file__).parent
ROOT = CLI.parents[1]

#: the imports that stay inside a function, each with its reason in a comment beside it
FUNCTION_IMPORTS = {
    ("analysis/cli/_engine.py", "analysis.sweep.engine"),  # optional extra (distributed)
    ("analysis/cli/commands/bench.py", "distributed"),  # optional, imported for its effect
    ("analysis/cli/commands/doctor.py", "numba"),  # a proxy would fake "numba is imported"
}


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stderr == "", out.stderr  # no warning either (lazy_loader's on submodules)
    return out.stdout.strip()


def test_building_the_parser_imports_no_heavy_library():
    out = _run("import sys\n"
               "from analysis.cli.main import build_parser\n"
               "build_parser()\n"
               "print(sorted(k for k in ('scipy', 'numba', 'matplotlib', 'pandas')"
               " if k in sys.modules))")
    assert out == "[]"


def test_a_proxy_is_bound_in_its_parent_and_loads_on_first_use():
    """``import dem_cases.runner; dem_cases.runner.run_case`` (and monkeypatch's
    ``"dem_cases.runner.run_case"``) work after the parser made a proxy of the module, and
    an ``except proxy.Error`` clause catches once the exception reaches it."""
    out = _run("import sys\n"
               "from analysis.cli.main import build_parser\n"
               "build_parser()\n"
               "print(type(sys.modules['dem_cases.runner']).__name__)\n"
               "import dem_cases.runner\n"  # the import statement loads it
               "print(type(sys.modules['dem_cases.runner']).__name__)\n"
               "print(callable(dem_cases.runner.run_case))\n"
               "from analysis.cli.commands import dem\n"
               "try:\n"
               "    raise dem.dem_case.CaseError('bad case')\n"
               "except dem.dem_case.CaseError as exc:\n"
               "    print(exc)\n")
    assert out.splitlines() == ["_LazyModule", "module", "True", "bad case"]


def _function_imports(path: Path):
    for func in ast.walk(ast.parse(path.read_text())):
        if isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(func):
                if isinstance(node, ast.Import):
                    yield from (alias.name for alias in node.names)
                elif isinstance(node, ast.ImportFrom):
                    yield node.module


def test_no_function_of_the_cli_imports_but_the_listed_ones():
    found = {(path.relative_to(ROOT).as_posix(), name)
             for path in sorted(CLI.rglob("*.py")) for name in _function_imports(path)}
    assert found == FUNCTION_IMPORTS


def _proxies(name: str):
    """``(variable, module name)`` of each ``variable = load("module")`` of a CLI module."""
    tree = ast.parse(Path(importlib.import_module(name).__file__).read_text())
    for node in tree.body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                and getattr(node.value.func, "id", None) == "load"):
            yield node.targets[0].id, node.value.args[0].value


@pytest.mark.parametrize("name", ["analysis.cli._args"] + [
    f"analysis.cli.commands.{command}" for command in COMMANDS])
def test_every_name_a_command_takes_from_a_proxy_exists(name):
    """The attributes are looked up only when a handler runs: a misspelt one would fail
    there, not at import; every ``proxy.attribute`` of the module's source exists."""
    proxies = dict(_proxies(name))
    used = {(node.value.id, node.attr)
            for node in ast.walk(ast.parse(Path(importlib.import_module(name).__file__)
                                           .read_text()))
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
            and node.value.id in proxies}
    missing = [f"{var}.{attr}" for var, attr in sorted(used)
               if not hasattr(importlib.import_module(proxies[var]), attr)]
    assert missing == []
    assert set(proxies) <= {var for var, _ in used}  # and every proxy is used


def test_load_returns_a_module_already_imported():
    import analysis.outputs

    assert load("analysis.outputs") is analysis.outputs
