"""``splitbottom dem run``: a DEM run or ensemble (:mod:`dem_cases`), then recorded in the run
index (:func:`analysis.runs.record_quietly`).

The run index is kept here, not in :mod:`dem_cases` (which never imports :mod:`analysis`): a
run started from :func:`dem_cases.runner.run_case` directly is recorded the next time the
index is queried (:func:`analysis.runs.refresh`).  The index's root is the nearest ancestor of
the run directory holding one, else the run directory's parent (for a default run directory,
``--runs-root``).  A run is recorded however it ends (completed, failed, interrupted): its
``status`` says which.
"""

from __future__ import annotations

from pathlib import Path

from analysis.runs import record_quietly, runs_root_of
from dem_cases import ensemble as _ensemble
from dem_cases import runner as _runner
from dem_cases.ensemble import EnsembleResult
from dem_cases.runner import RunResult

__all__ = ["run", "run_many"]


def run(case, run_dir, **kwargs) -> RunResult:
    """:func:`dem_cases.runner.run_case` ``(case, run_dir, **kwargs)``, then the run
    directory recorded in the run index."""
    run_dir = Path(run_dir)
    try:
        return _runner.run_case(case, run_dir, **kwargs)  # looked up at call time
    finally:
        record_quietly(run_dir, runs_root_of(run_dir))


def run_many(case, ensemble_dir, **kwargs) -> EnsembleResult:
    """:func:`dem_cases.ensemble.run_ensemble` ``(case, ensemble_dir, **kwargs)``, then the
    ensemble directory and its realizations recorded in the run index."""
    ensemble_dir = Path(ensemble_dir)
    try:
        return _ensemble.run_ensemble(case, ensemble_dir, **kwargs)
    finally:
        record_quietly(ensemble_dir, runs_root_of(ensemble_dir))
