"""pytest plugin: a regression baseline directory as test items, one per case.

Registered through the ``pytest11`` entry point ``splitbottom`` (``pyproject.toml``), so it is
active wherever the package is installed::

    pytest --splitbottom-baselines BASELINE_DIR [-m splitbottom_regress]

adds one item ``BASELINE_DIR/regress.toml::<case>`` per case of the baseline (marker
``splitbottom_regress``; ``-m splitbottom_regress`` runs only these).  Each item checks its
case as ``splitbottom regress check`` does (:func:`analysis.regress.check` with ``only`` the
case, so the Holm family of an item is its case's observables) and fails with the table of
the observables that moved.  Options: ``--splitbottom-realizations M`` (default 5,
:data:`analysis.regress.defaults.DEFAULT_REALIZATIONS`),
``--splitbottom-alpha`` (default 0.01), ``--splitbottom-runs-root DIR`` (where the fresh
realizations run; default ``runs``: content-addressed, so a rerun reuses them) and
``--splitbottom-runs DIR ...`` (existing run or ensemble directories instead of running).

A baseline that cannot be read fails at collection, naming the file and the field.  This
module imports nothing heavy at import time: it is loaded by every pytest run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.regress.defaults import DEFAULT_REALIZATIONS

MARKER = "splitbottom_regress"


def pytest_addoption(parser) -> None:
    g = parser.getgroup("splitbottom", "splitbottom regression baselines")
    g.addoption("--splitbottom-baselines", action="append", default=[], metavar="DIR",
                help="a regress baseline directory: one test item per case (repeatable)")
    g.addoption("--splitbottom-realizations", type=int, default=DEFAULT_REALIZATIONS,
                metavar="M", help=f"fresh realizations per case (default {DEFAULT_REALIZATIONS})")
    g.addoption("--splitbottom-alpha", type=float, default=0.01,
                help="family-wise false-alarm rate per case (Holm; default 0.01)")
    g.addoption("--splitbottom-runs-root", default="runs", metavar="DIR",
                help="where the fresh realizations run (default runs/)")
    g.addoption("--splitbottom-runs", nargs="+", default=[], metavar="DIR",
                help="existing run or ensemble directories instead of running")


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", f"{MARKER}: a case of a splitbottom regress baseline "
                            "(--splitbottom-baselines)")


def pytest_collection_modifyitems(session, config, items) -> None:
    for d in config.getoption("--splitbottom-baselines"):
        index = Path(d).resolve() / "regress.toml"
        node = BaselineFile.from_parent(session, path=index)
        items.extend(node.collect())


class RegressFailure(Exception):
    """A case whose observables moved (carries the printed table)."""


class BaselineFile(pytest.File):
    """``BASELINE_DIR/regress.toml``: collects one :class:`CaseItem` per case."""

    def collect(self):
        from analysis.regress.baseline import load_baseline

        base = load_baseline(self.path.parent)
        for name in base.cases:
            item = CaseItem.from_parent(self, name=name)
            item.add_marker(MARKER)
            yield item


class CaseItem(pytest.Item):
    """One case of a baseline, checked against fresh realizations (or given runs)."""

    def runtest(self) -> None:
        from analysis.regress import check

        opt = self.config.getoption
        res = check(self.path.parent, opt("--splitbottom-realizations"),
                    runs=opt("--splitbottom-runs"), alpha=opt("--splitbottom-alpha"),
                    runs_root=opt("--splitbottom-runs-root"), only=[self.name])
        self.user_properties.append(("regress", res.summary_line()))
        if not res.passed:
            raise RegressFailure("\n".join([res.summary_line(), *res.notes(),
                                            *res.table_lines(only_moved=True)]))

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, RegressFailure):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, None, f"regress {self.name}"
