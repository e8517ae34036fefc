"""The package layout's rules, read from the source with ``ast``.

- the packages form layers (:data:`LAYERS`): ``splitbase``, the neutral base, imports none of
  the others; ``bandmodel`` and ``dem_cases`` import only the base; ``analysis`` all three;
- no import cycle among the modules (package ``__init__`` modules included);
- nothing runs back up inside ``analysis`` (:data:`TIERS`): the library below the pipelines
  never imports ``analysis.pipelines``, the pipelines never import the sweep engine, the
  regression workflow or the CLI, and nothing outside ``analysis/cli/`` imports ``analysis.cli``;
- no module imports another top-level package's private (``_name``) module;
- no package imports ``benchmarks``: it is installed with them (issue 25: ``splitbottom bench``
  works from a wheel), but as scripts that ``splitbottom bench`` runs by their path, above
  every layer;
- no module outside the kernels is over ~600 lines, no function over ~80 lines, unless a
  ``# length:`` comment just above it or in its first lines says why.

Function-level imports count as much as top-level ones, and so do the command line's lazy
ones (``name = load("a.b")``, :func:`analysis.cli._lazy.load`).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("splitbase", "bandmodel", "dem_cases", "analysis")
#: package -> the project's packages it may import (besides itself)
LAYERS = {"splitbase": set(), "bandmodel": {"splitbase"}, "dem_cases": {"splitbase"},
          "analysis": {"splitbase", "bandmodel", "dem_cases"}}
#: tiers inside ``analysis``: a module imports only modules of its own tier or below (the rest
#: of ``analysis`` is tier 0: readers, observables, fits, ensembles, band, calibration, fields,
#: the report's builder)
TIERS = {"analysis.pipelines": 1, "analysis.sweep": 2, "analysis.regress": 2, "analysis.cli": 3}


def tier(module: str) -> int:
    """The :data:`TIERS` rank of ``module`` (0 for the rest of ``analysis``)."""
    for prefix, rank in TIERS.items():
        if module == prefix or module.startswith(prefix + "."):
            return rank
    return 0
#: The hot kernels may be longer (issue 8); their long functions still need a ``# length:`` note.
KERNEL_MODULES = {"bandmodel/_path.py", "bandmodel/_events.py"}
MAX_MODULE_LINES = 620
MAX_FUNCTION_LINES = 85  # "~80" (issue 8)


#: the modules whose ``load(name)`` imports ``name`` (lazily)
LAZY_LOADERS = {"analysis.cli._lazy", "lazy_loader"}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``, relative ones resolved.

    ``from a.b import c`` yields ``a.b`` and ``a.b.c`` (``c`` may be a module); a lazy
    ``load("a.b")`` (of ``analysis.cli._lazy`` or ``lazy_loader``) yields ``a.b``.
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module_name(path, root).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    loads = {a.asname or a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
             and node.module in LAZY_LOADERS for a in node.names if a.name == "load"}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str) and (
                    getattr(node.func, "id", None) in loads
                    or (getattr(node.func, "attr", None) == "load"
                        and getattr(node.func.value, "id", None) == "lazy_loader")):
            out.append((node.lineno, node.args[0].value))
        elif isinstance(node, ast.Import):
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
                    (top in PACKAGES and top != pkg and top not in LAYERS[pkg],
                     f"{pkg} imports only {sorted(LAYERS[pkg]) or 'none of the others'}"),
                    (parts[:2] == ["analysis", "cli"] and not me.startswith("analysis.cli"),
                     "only analysis/cli/ imports analysis.cli"),
                    (top == pkg == "analysis" and parts[:2] != ["analysis", "cli"]
                     and tier(mod) > tier(me),
                     "an import back up the tiers of analysis"),
                    (top in PACKAGES and top != pkg and any(p.startswith("_") for p in parts[1:]),
                     "private module of another package"),
                    (top == "benchmarks",
                     "nothing imports the benchmarks (splitbottom bench runs them by path)"),
                ]
                for broken, rule in rules:
                    if broken:
                        found.setdefault((str(rel), line, rule), f"{rel}:{line}: imports {mod} "
                                                                 f"({rule})")
    return list(found.values())


def import_graph(root: Path) -> dict[str, set[str]]:
    """``{module: modules of the project it imports}``, every import (function-level too)
    resolved to the module or package that holds the name."""
    modules = {module_name(p, root): p for pkg in PACKAGES for p in sorted((root / pkg).rglob(
        "*.py"))}

    def owner(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for me, path in modules.items():
        targets = {owner(mod) for _, mod in imported_modules(path, root)}
        graph[me] = {t for t in targets if t and t != me and not me.startswith(t + ".")}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm,
    iterative): each is an import cycle."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                scc = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    scc.append(w)
                    if w == v:
                        break
                if len(scc) > 1:
                    out.append(sorted(scc))
    return out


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


def test_no_import_cycle():
    assert cycles(import_graph(ROOT)) == []


def test_a_cycle_is_found(tmp_path):
    root = _tree(tmp_path, {"analysis/a.py": "def f():\n    from analysis import b\n",
                            "analysis/b.py": "from analysis.c import x\n",
                            "analysis/c.py": "from . import a\n",
                            "analysis/d.py": "from analysis import a\n"})
    assert cycles(import_graph(root)) == [["analysis.a", "analysis.b", "analysis.c"]]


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
    ("bandmodel/model.py", "import analysis.erffit\n"),
    ("bandmodel/model.py", "def f():\n    from dem_cases.case import Case\n"),
    ("dem_cases/runner.py", "from analysis import io\n"),
    ("analysis/pipeline.py", "from analysis.cli.commands.dem import run\n"),
    ("analysis/band/observables.py", "from ..cli import main\n"),
    ("analysis/io/text.py", "from bandmodel._path import solve\n"),
    ("analysis/io/text.py", "from bandmodel import _path\n"),
    ("splitbase/files.py", "from dem_cases.case import Case\n"),
    ("splitbase/jit.py", "def f():\n    import analysis\n"),
    ("dem_cases/runner.py", "from bandmodel import run\n"),
    ("analysis/ensemble/pool.py", "from analysis.pipelines import analyze_run\n"),
    ("analysis/pipelines/demo.py", "from analysis.sweep.engine import Engine\n"),
    ("analysis/fields/run.py", "def f():\n    from analysis.regress import check\n"),
    ("analysis/cli/commands/dem.py", "from analysis.cli._lazy import load\n"
                                     "path = load('bandmodel._path')\n"),
    ("dem_cases/runner.py", "import lazy_loader\nio = lazy_loader.load('analysis.io')\n"),
    ("analysis/cli/commands/bench.py", "from benchmarks._results import write_result\n"),
])
def test_a_forbidden_import_is_found(tmp_path, name, source):
    root = _tree(tmp_path, {name: source})
    found = violations(root)
    assert len(found) == 1 and found[0].startswith(name), found


@pytest.mark.parametrize("name, source", [
    ("analysis/cli/commands/dem.py", "from analysis.cli._progress import Bars\n"),
    ("analysis/band/observables.py", "from ._stats import jackknife\nfrom .. import fit\n"),
    ("analysis/erffit.py", "from splitbase.jit import NJIT\nfrom splitbase import files\n"),
    ("bandmodel/model.py", "from splitbase.jit import NJIT\n"),
    ("analysis/sweep/tasks.py", "from analysis.pipelines import analyze_run\n"),
    ("analysis/cli/commands/demo.py", "from analysis.pipelines.demo import run_demo\n"),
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
              "pydantic_core": "pydantic", "distributed": "dask", "lazy_loader": "lazy-loader"}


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


def benchmark_imports_of_tests(root: Path = ROOT) -> list[str]:
    """Imports of the test suite (the ``tests`` package or a module of ``tests/support``) in
    ``benchmarks/``: a benchmark is a script of its own, and the tests' references stay theirs."""
    support = {p.stem for p in (root / "tests" / "support").glob("*.py")}
    return [f"{path.relative_to(root)}:{line}: imports {mod}"
            for path in sorted((root / "benchmarks").rglob("*.py"))
            for line, mod in imported_modules(path, root)
            if mod.split(".")[0] in {"tests"} | support]


def test_benchmarks_import_nothing_from_the_tests(tmp_path):
    assert benchmark_imports_of_tests() == []
    (tmp_path / "tests" / "support").mkdir(parents=True)
    (tmp_path / "tests" / "support" / "naive.py").write_text("")
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "bench_x.py").write_text(
        "import numpy\nfrom tests.support.naive import f\nimport naive\n")
    assert [f.split(": ")[1] for f in benchmark_imports_of_tests(tmp_path)] == [
        "imports tests.support.naive", "imports tests.support.naive.f", "imports naive"]


#: directories of tests/ that mirror no package: helpers, data, the CLI's tests (analysis/cli,
#: by command), the benchmarks' smoke tests (benchmarks/) and the attack tables (attacks/)
TEST_DIRS_OF_THEIR_OWN = {"support", "data", "cli", "benchmarks", "attacks"}


def test_test_directories_mirror_the_packages():
    tests = ROOT / "tests"
    unmatched = sorted(
        str(d.relative_to(tests)) for d in {p.parent for p in tests.rglob("test_*.py")}
        if d != tests and d.relative_to(tests).parts[0] not in TEST_DIRS_OF_THEIR_OWN
        and not (ROOT / d.relative_to(tests)).is_dir())
    assert unmatched == [], "test directories without a package directory of the same path"
