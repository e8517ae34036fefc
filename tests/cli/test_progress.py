"""The CLI's tqdm adapters follow the library's progress protocols; bars are drawn only on a
terminal."""

import subprocess
import sys
from types import SimpleNamespace

import pytest

from analysis.cli import _progress
from analysis.cli._progress import Counter, StageBars


@pytest.fixture(autouse=True)
def terminal(monkeypatch):
    """stderr counts as a terminal (pytest's capture is none): the bars are drawn."""
    monkeypatch.setattr(_progress, "stderr_is_terminal", lambda: True)


def test_counter_takes_done_and_total_or_done_alone(capsys):
    with Counter("events", "ev") as bar:
        bar(10, 40)
        assert (bar.bar.n, bar.bar.total) == (10, 40)
        bar(40, 40)
        assert bar.bar.n == 40
    assert bar.bar is None  # closed by the with block
    with Counter("evaluations", "eval") as bar:
        bar(3)
        bar(7)
        assert (bar.bar.n, bar.bar.total) == (7, None)
    assert "events" in capsys.readouterr().err  # bars go to stderr


def test_counter_wraps_a_frame_loop():
    bar = Counter("frames", "frame")
    assert list(bar.wrap(range(5))) == [0, 1, 2, 3, 4]


def test_disabled_bars_draw_nothing(capsys):
    with Counter("events", "ev", enabled=False) as bar:
        bar(5, 10)
    report = SimpleNamespace(stage="shear", step=50, first_step=0, last_step=100, atoms=10,
                             values={}, done=False)
    StageBars(enabled=False)(report)
    assert capsys.readouterr().err == ""


def test_stage_bars_one_bar_per_stage():
    bars = StageBars()

    def report(stage, step, last, done=False):
        return SimpleNamespace(stage=stage, step=step, first_step=0, last_step=last, atoms=7,
                               values={"kegrain": 1e-3}, done=done)

    bars(report("settle", 100, None))
    assert bars.bar.total is None and bars.bar.n == 100
    bars(report("shear", 30, 60))
    assert (bars.stage, bars.bar.n, bars.bar.total) == ("shear", 30, 60)
    bars(report("shear", 55, 60, done=True))
    assert bars.bar.n == 60  # a finished stage fills its bar
    bars.close()
    assert bars.bar is None


def test_no_bars_when_stderr_is_not_a_terminal(monkeypatch, capsys):
    monkeypatch.setattr(_progress, "stderr_is_terminal", lambda: False)
    with Counter("events", "ev") as bar:
        bar(5, 10)
    assert list(Counter("frames", "frame").wrap(range(3))) == [0, 1, 2]
    StageBars()(SimpleNamespace(stage="shear", step=50, first_step=0, last_step=100, atoms=10,
                                values={}, done=False))
    assert capsys.readouterr().err == ""


def test_stderr_of_a_pipe_is_no_terminal_unless_asked(monkeypatch):
    """The real test, in a process whose stderr is a pipe (a log file behaves the same)."""
    code = ("from analysis.cli._progress import Counter, stderr_is_terminal\n"
            "print(stderr_is_terminal())\n"
            "with Counter('events', 'ev') as bar:\n    bar(5, 10)\n")
    monkeypatch.delenv("SPLITBOTTOM_PROGRESS", raising=False)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False" and out.stderr == ""
    monkeypatch.setenv("SPLITBOTTOM_PROGRESS", "always")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "True" and "5/10" in out.stderr
