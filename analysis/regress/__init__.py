"""Regression testing of DEM cases against recorded baselines, with statistical tolerances.

A *baseline* (:mod:`~analysis.regress.baseline`) holds, per case, the ensemble statistics of
a set of observables (:mod:`~analysis.regress.observables`) over N realizations of the case;
a *check* runs M fresh realizations and compares every observable with a t-test whose
tolerance comes from both ensembles' spreads, Holm-corrected over all observables
(:mod:`~analysis.regress.stats`).  :mod:`~analysis.regress.workflow` has :func:`record` and
:func:`check`; :mod:`~analysis.regress.pytest_plugin` turns a baseline into pytest items.
"""

from analysis.regress.baseline import (
    Baseline,
    CaseBaseline,
    RegressError,
    case_diff,
    case_key,
    load_baseline,
)
from analysis.regress.observables import run_observables
from analysis.regress.stats import Comparison, Summary, compare, holm, summarise
from analysis.regress.workflow import DEFAULT_ALPHA, CheckResult, check, record

__all__ = ["DEFAULT_ALPHA", "Baseline", "CaseBaseline", "CheckResult", "Comparison",
           "RegressError", "Summary", "case_diff", "case_key", "check", "compare", "holm",
           "load_baseline", "record", "run_observables", "summarise"]
