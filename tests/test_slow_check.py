"""The check that slow tests carry the ``slow`` marker (``tests/support/slowcheck.py``), on
sleeping tests in a pytester session with a threshold of a fraction of a second."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SUPPORT = Path(__file__).resolve().parent / "support"
THRESHOLD = 0.25  # [s]: the fail limit is three times that

TESTS = f"""
import time
import pytest

def test_quick():
    pass

def test_unmarked_listed():
    time.sleep({1.3 * THRESHOLD})

def test_unmarked_fails():
    time.sleep({3.6 * THRESHOLD})

@pytest.mark.slow
def test_marked():
    time.sleep({3.6 * THRESHOLD})

@pytest.fixture(scope="module")
def expensive():
    time.sleep({3.6 * THRESHOLD})

def test_fixture_setup_does_not_count(expensive):
    pass
"""


@pytest.fixture
def sleepy(pytester, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(SUPPORT), os.environ.get(
        "PYTHONPATH", "")]))  # for the xdist workers
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")  # a quick start: -p what is needed
    pytester.makeini("[pytest]\nmarkers =\n    slow: slow\n")
    return pytester


def _section(result) -> list[str]:
    lines = result.outlines
    start = next(i for i, ln in enumerate(lines) if "not marked slow" in ln)
    return lines[start + 1:start + 4]


@pytest.mark.parametrize("xdist", [False, True], ids=["serial", "xdist"])
def test_unmarked_slow_tests_are_listed_and_fail_the_session(sleepy, xdist):
    sleepy.makepyfile(test_sleep=TESTS)
    args = ["-p", "slowcheck", "-o", f"slow_test_seconds={THRESHOLD}"]
    if xdist:
        args += ["-p", "xdist", "-n", "2"]
    result = sleepy.runpytest(*args)
    result.assert_outcomes(passed=5)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    section = _section(result)
    assert "test_sleep.py::test_unmarked_fails  FAIL" in section[0]
    assert "test_sleep.py::test_unmarked_listed  warning" in section[1]
    assert section[2].startswith("mark them")
    out = result.stdout.str()
    assert "test_marked" not in out and "test_quick" not in out
    assert "test_fixture_setup_does_not_count" not in out


def test_warnings_alone_keep_the_session_green(sleepy):
    sleepy.makepyfile(test_sleep=TESTS)
    result = sleepy.runpytest("-p", "slowcheck", "-o", f"slow_test_seconds={THRESHOLD}",
                              "-k", "not unmarked_fails")
    result.assert_outcomes(passed=4, deselected=1)
    assert result.ret == pytest.ExitCode.OK
    assert "test_unmarked_listed  warning" in _section(result)[0]


def test_no_section_without_slow_tests(sleepy):
    sleepy.makepyfile(test_sleep=TESTS)
    result = sleepy.runpytest("-p", "slowcheck", "-k", "test_quick or test_marked")
    result.assert_outcomes(passed=2, deselected=3)
    assert result.ret == pytest.ExitCode.OK
    assert "not marked slow" not in result.stdout.str()


def test_the_suite_runs_the_check_at_5_s(request):
    """tests/conftest.py loads the check, with the default threshold."""
    check = request.config.pluginmanager.get_plugin("slowcheck-session")
    assert check is not None and check.seconds == 5.0
