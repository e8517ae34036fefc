"""The ``slow`` marker's check: a test not marked ``slow`` whose call phase takes longer than
``slow_test_seconds`` (ini option, default 5 s) is listed in a terminal summary section, and one
over three times that makes the session fail.

A loaded machine (CI, or cores shared with other work) and a cold numba cache (a fresh clone
compiles what the warm-up did not: a benchmark's smoke test took 2 s warm and 21 s in a fresh
clone here) make the zone between one and three times the threshold noisy, so there a test is
only listed, as a warning; beyond it the test is slow on any machine and has to be marked. Only
the call phase counts (a module fixture's set-up is not a test's own time). With pytest-xdist
the workers' reports reach the controller, which keeps the list, prints the section and sets the
exit status; whether a test carries the marker travels with its report (``slow_marked``).

Loaded by ``tests/conftest.py``; ``pytest -p slowcheck`` loads it anywhere ``tests/support`` is
importable (its own tests, ``tests/test_slow_check.py``, do that).
"""

from __future__ import annotations

import pytest

#: ini option: seconds of a test's call phase beyond which it must carry the ``slow`` marker
OPTION = "slow_test_seconds"
DEFAULT_SECONDS = 5.0
#: an unmarked test over ``FAIL_FACTOR`` times the threshold fails the session
FAIL_FACTOR = 3.0


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addini(OPTION, f"a test whose call phase takes longer than this [s] must be marked "
                  f"slow: listed in the summary, and the session fails beyond {FAIL_FACTOR:g} "
                  f"times it", default=str(DEFAULT_SECONDS))


def pytest_configure(config: pytest.Config) -> None:
    config.pluginmanager.register(SlowCheck(float(config.getini(OPTION))), "slowcheck-session")


class SlowCheck:
    """Collects the unmarked tests over the threshold (per session: pytester runs nest)."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.found: dict[str, float] = {}  # nodeid -> call duration [s]

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_makereport(self, item: pytest.Item, call):
        report = yield
        report.slow_marked = item.get_closest_marker("slow") is not None
        return report

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        if (report.when == "call" and not getattr(report, "slow_marked", False)
                and report.duration > self.seconds):
            self.found[report.nodeid] = report.duration

    def failing(self) -> dict[str, float]:
        """The unmarked tests over ``FAIL_FACTOR`` times the threshold."""
        return {k: v for k, v in self.found.items() if v > FAIL_FACTOR * self.seconds}

    def pytest_terminal_summary(self, terminalreporter, config: pytest.Config) -> None:
        if not self.found or hasattr(config, "workerinput"):
            return
        limit = FAIL_FACTOR * self.seconds
        terminalreporter.section(f"tests over {self.seconds:g} s not marked slow")
        for nodeid, t in sorted(self.found.items(), key=lambda kv: -kv[1]):
            verdict = (f"FAIL (over {limit:g} s)" if t > limit
                       else f"warning (up to {limit:g} s: a loaded machine?)")
            terminalreporter.line(f"{t:7.2f} s  {nodeid}  {verdict}")
        terminalreporter.line("mark them @pytest.mark.slow (or make them faster)")

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session: pytest.Session) -> None:
        if self.failing() and not hasattr(session.config, "workerinput") \
                and session.exitstatus == pytest.ExitCode.OK:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED
