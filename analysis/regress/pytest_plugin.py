"""pytest plugin: a regression baseline directory as test items, one per case.

Registered through the ``pytest11`` entry point ``splitbottom`` (``pyproject.toml``), so it is
active wherever the package is installed::

    pytest --splitbottom-baselines BASELINE_DIR [-m splitbottom_regress]

adds one item ``BASELINE_DIR/regress.toml::<case>`` per case of the baseline (marker
``splitbottom_regress``; ``-m splitbottom_regress`` runs only these).  Each item checks its
case as ``splitbottom regress check`` does (:func:`analysis.regress.check` with ``only`` the
case, so the Holm family of an item is its case's observables) and fails with the table of
the observables that moved.  Options: ``--splitbottom-realizations N`` (default 4,
:data:`analysis.regress.defaults.DEFAULT_REALIZATIONS`, as ``regress record`` and ``check``),
``--splitbottom-alpha`` (default 0.01),
``--splitbottom-statistical`` (no exact mode), ``--splitbottom-require-power P``,
``--splitbottom-runs-root DIR`` (where the realizations run; default ``runs``),
``--splitbottom-runs DIR ...`` (existing run or ensemble directories instead of running),
``--splitbottom-workers W`` (realizations run at once, on a thread pool: each is one LIGGGHTS
process; default 1) and ``--splitbottom-sequential`` (one after another, the same as 1).

A baseline that cannot be read fails at collection, naming the file and the field; a bad
option value fails the item with the option's name (the library's errors name its
parameters, translated here by :data:`OPTION_NAMES`).  This module imports nothing heavy at
import time: it is loaded by every pytest run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.regress.defaults import DEFAULT_REALIZATIONS

MARKER = "splitbottom_regress"
#: the library's parameter names -> this plugin's options
OPTION_NAMES = {"n_realizations": "--splitbottom-realizations", "alpha": "--splitbottom-alpha",
                "runs": "--splitbottom-runs", "require_power": "--splitbottom-require-power",
                "workers": "--splitbottom-workers"}


def pytest_addoption(parser) -> None:
    g = parser.getgroup("splitbottom", "splitbottom regression baselines")
    g.addoption("--splitbottom-baselines", action="append", default=[], metavar="DIR",
                help="a regress baseline directory: one test item per case (repeatable)")
    g.addoption("--splitbottom-realizations", type=int, default=DEFAULT_REALIZATIONS,
                metavar="N", help=f"realizations per case (default {DEFAULT_REALIZATIONS}, as "
                "regress record/check)")
    g.addoption("--splitbottom-alpha", type=float, default=0.01,
                help="family-wise false-alarm rate per case (Holm; default 0.01)")
    g.addoption("--splitbottom-runs-root", default="runs", metavar="DIR",
                help="where the fresh realizations run (default runs/)")
    g.addoption("--splitbottom-runs", nargs="+", default=[], metavar="DIR",
                help="existing run or ensemble directories instead of running")
    g.addoption("--splitbottom-statistical", action="store_true",
                help="compare statistically even where the exact mode applies")
    g.addoption("--splitbottom-require-power", type=float, default=None, metavar="P",
                help="fail when a key observable has power below P for its stated change")
    g.addoption("--splitbottom-workers", type=int, default=1, metavar="W",
                help="realizations run at once (LIGGGHTS processes; default 1)")
    g.addoption("--splitbottom-sequential", action="store_true",
                help="run the realizations one after another (as --splitbottom-workers 1)")


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", f"{MARKER}: a case of a splitbottom regress baseline "
                            "(--splitbottom-baselines)")


def pytest_collection_modifyitems(session, config, items) -> None:
    for d in config.getoption("--splitbottom-baselines"):
        index = Path(d).resolve() / "regress.toml"
        node = BaselineFile.from_parent(session, path=index)
        items.extend(node.collect())


class RegressFailure(Exception):
    """A case whose observables moved, or a check that could not be made (carries the
    message)."""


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
        from concurrent.futures import ThreadPoolExecutor

        from analysis.regress import check
        from splitbase.errors import InputError

        opt = self.config.getoption
        workers = 1 if opt("--splitbottom-sequential") else opt("--splitbottom-workers")
        if workers < 1:
            raise RegressFailure(f"--splitbottom-workers: expected an integer >= 1, got "
                                 f"{workers}")
        pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 else None
        try:
            res = check(self.path.parent, opt("--splitbottom-realizations"),
                        runs=opt("--splitbottom-runs"), alpha=opt("--splitbottom-alpha"),
                        runs_root=opt("--splitbottom-runs-root"), only=[self.name],
                        statistical=opt("--splitbottom-statistical"),
                        require_power=opt("--splitbottom-require-power"), executor=pool)
        except InputError as exc:
            raise RegressFailure(exc.message_for(OPTION_NAMES)) from exc
        finally:
            if pool is not None:
                pool.shutdown()
        self.user_properties.append(("regress", res.summary_line()))
        if not res.passed:
            raise RegressFailure("\n".join([res.summary_line(), *res.notes(),
                                            *res.power_warnings(),
                                            *res.table_lines(only_moved=True)]))

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, RegressFailure):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, None, f"regress {self.name}"
