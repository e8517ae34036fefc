"""The package layout's rules, read from the source with ``ast``.

- ``bandmodel`` imports neither ``dem_cases`` nor ``analysis``;
- ``dem_cases`` never imports ``analysis``;
- nothing outside ``analysis/cli/`` imports ``analysis.cli``;
- no module imports another top-level package's private (``_name``) module;
- no module outside the kernels is over ~600 lines, no function over ~80 lines, unless a
  ``# length:`` comment just above it or in its first lines says why.

Function-level imports count as much as top-level ones.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("bandmodel", "dem_cases", "analysis")
#: The hot kernels may be longer (issue 8); their long functions still need a ``# length:`` note.
KERNEL_MODULES = {"bandmodel/_path.py", "bandmodel/_events.py"}
MAX_MODULE_LINES = 620
MAX_FUNCTION_LINES = 85  # "~80" (issue 8)


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``, relative ones resolved.

    ``from a.b import c`` yields ``a.b`` and ``a.b.c`` (``c`` may be a module).
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module_name(path, root).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names if a.name != "*"]
    return out


def violations(root: Path) -> list[str]:
    """Every broken dependency rule under ``root`` as ``file:line: message``."""
    found: dict[tuple, str] = {}  # one message per import statement and rule
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            me = module_name(path, root)
            rel = path.relative_to(root)
            for line, mod in imported_modules(path, root):
                parts = mod.split(".")
                top = parts[0]
                rules = [
                    (pkg == "bandmodel" and top in ("dem_cases", "analysis"),
                     "bandmodel imports neither dem_cases nor analysis"),
                    (pkg == "dem_cases" and top == "analysis", "dem_cases never imports analysis"),
                    (parts[:2] == ["analysis", "cli"] and not me.startswith("analysis.cli"),
                     "only analysis/cli/ imports analysis.cli"),
                    (top in PACKAGES and top != pkg and any(p.startswith("_") for p in parts[1:]),
                     "private module of another package"),
                ]
                for broken, rule in rules:
                    if broken:
                        found.setdefault((str(rel), line, rule), f"{rel}:{line}: imports {mod} "
                                                                 f"({rule})")
    return list(found.values())


def size_violations(root: Path) -> list[str]:
    found = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            text = path.read_text()
            lines = text.splitlines()
            if len(lines) > MAX_MODULE_LINES and rel not in KERNEL_MODULES:
                found.append(f"{rel}: {len(lines)} lines (limit ~600)")
            for node in ast.walk(ast.parse(text)):
                if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                n = node.end_lineno - node.lineno + 1
                first = min([d.lineno for d in node.decorator_list] + [node.lineno])
                head = "\n".join(lines[max(first - 4, 0): node.lineno + 6])
                if n > MAX_FUNCTION_LINES and "# length:" not in head:
                    found.append(f"{rel}:{node.lineno}: {node.name} is {n} lines "
                                 f"(limit ~80 lines, or a '# length:' comment saying why)")
    return found


def test_dependency_rules_hold():
    assert violations(ROOT) == []


def test_module_and_function_sizes():
    assert size_violations(ROOT) == []


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "analysis" / "cli").mkdir(exist_ok=True)
    (tmp_path / "analysis" / "cli" / "__init__.py").write_text("")
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


@pytest.mark.parametrize("name, source", [
    ("bandmodel/model.py", "import analysis.fit\n"),
    ("bandmodel/model.py", "def f():\n    from dem_cases.case import Case\n"),
    ("dem_cases/runner.py", "from analysis import io\n"),
    ("analysis/pipeline.py", "from analysis.cli.commands.dem import run\n"),
    ("analysis/band/observables.py", "from ..cli import main\n"),
    ("analysis/io/text.py", "from bandmodel._config import NJIT\n"),
    ("analysis/io/text.py", "from bandmodel import _config\n"),
])
def test_a_forbidden_import_is_found(tmp_path, name, source):
    root = _tree(tmp_path, {name: source})
    found = violations(root)
    assert len(found) == 1 and found[0].startswith(name), found


@pytest.mark.parametrize("name, source", [
    ("analysis/cli/commands/dem.py", "from analysis.cli._progress import Bars\n"),
    ("analysis/band/observables.py", "from ._stats import jackknife\nfrom .. import fit\n"),
    ("analysis/fit.py", "from bandmodel import NJIT\nfrom dem_cases.files import write_json\n"),
    ("dem_cases/runner.py", "from dem_cases.liggghts._x import y\n"),
])
def test_allowed_imports_pass(tmp_path, name, source):
    assert violations(_tree(tmp_path, {name: source})) == []


def test_sizes_are_checked(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(90))
    root = _tree(tmp_path, {"analysis/long.py": f"def f():\n{body}\n",
                            "analysis/ok.py": f"def g():\n    # length: a kernel\n{body}\n"})
    found = size_violations(root)
    assert len(found) == 1 and "analysis/long.py:1: f is 91 lines" in found[0]


#: Import names of the distributions the README's layout table names (import name -> name).
DIST_NAMES = {"jinja2": "jinja2", "tomli_w": "tomli-w", "annotated_types": "pydantic",
              "pydantic_core": "pydantic", "distributed": "dask"}


def third_party_imports(pkg: str, root: Path = ROOT) -> set[str]:
    """Distributions imported by ``pkg`` (stdlib and the suite's own packages left out)."""
    import sys

    names = set()
    for path in (root / pkg).rglob("*.py"):
        for _, mod in imported_modules(path, root):
            top = mod.split(".")[0]
            if top and top not in sys.stdlib_module_names and top not in PACKAGES:
                names.add(DIST_NAMES.get(top, top))
    return names


def readme_imports() -> dict[str, set[str]]:
    """``{package: names}`` from the import column of the README's layout table."""
    import re

    table = {}
    for line in (ROOT / "README.md").read_text().splitlines():
        m = re.match(r"\| `(\w+)/` \|[^|]*\| ([^|]*) \|$", line)
        if m and m.group(1) in PACKAGES:
            text = re.sub(r"\(.*?\)|the other two", "", m.group(2))
            table[m.group(1)] = {w.strip() for w in re.split(r"[,;]", text) if w.strip()}
    return table


def test_readme_import_table_is_true():
    table = readme_imports()
    assert set(table) == set(PACKAGES)
    for pkg in PACKAGES:
        assert table[pkg] == third_party_imports(pkg), pkg
