"""The progress protocol of the band layer: ``progress(done, total)``, cumulative counts."""

import dataclasses

import pytest

import bandmodel
from analysis.band import simulate
from analysis.band.config import AnalysisOptions, parse_config
from analysis.band.reproduce.cases import _Progress


def test_run_reports_cumulative_events_and_their_total():
    p = bandmodel.BandParams(H=6, R=8, T=30)
    calls = []
    simulate(p, seed=1, progress=lambda done, total: calls.append((done, total)))
    assert calls, "no progress reported"
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] == p.R * p.T
    assert {t for _, t in calls} == {p.R * p.T}


def test_run_rejects_a_non_callable_progress():
    with pytest.raises(TypeError, match="progress"):
        simulate(bandmodel.BandParams(H=6, R=2, T=5), progress=True)


def test_reproduce_counter_shifts_each_run_and_closes_at_the_total():
    calls = []
    prog = _Progress(30, lambda d, t: calls.append((d, t)))
    a, b = prog.for_run(10), prog.for_run(20)
    a(4, 10)
    a(10, 10)
    b(5, 20)
    prog.close()
    assert calls == [(4, 30), (10, 30), (15, 30), (30, 30)]
    assert _Progress(5, None).for_run(5) is None


def test_config_is_a_pydantic_dataclass_replace_revalidates():
    cfg = parse_config({"model": {"H": 6, "R": 4, "T": 10}, "run": {"seed": 2}})
    assert dataclasses.replace(cfg, seed=5).seed == 5
    assert AnalysisOptions(stationary_fraction=1).stationary_fraction == 1.0
    with pytest.raises(ValueError):
        AnalysisOptions(block=0)
