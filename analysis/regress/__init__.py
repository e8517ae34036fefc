"""Regression testing of DEM cases against recorded baselines, with statistical tolerances.

A *baseline* (:mod:`~analysis.regress.baseline`) holds, per case, the ensemble statistics of
a set of observables (:mod:`~analysis.regress.observables`) over N realizations of the case;
a *check* runs M fresh realizations and compares every observable with a t-test whose
tolerance comes from both ensembles' spreads, Holm-corrected over all observables
(:mod:`~analysis.regress.stats`).  :mod:`~analysis.regress.workflow` has :func:`record` and
:func:`check`; :mod:`~analysis.regress.pytest_plugin` turns a baseline into pytest items.

The public names are imported on first use (PEP 562): the pytest plugin, loaded by every
pytest run in an environment where the package is installed, must not pay for scipy and
pandas unless a baseline is checked.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "Baseline": "analysis.regress.baseline",
    "CaseBaseline": "analysis.regress.baseline",
    "RegressError": "analysis.regress.baseline",
    "case_diff": "analysis.regress.baseline",
    "case_key": "analysis.regress.baseline",
    "load_baseline": "analysis.regress.baseline",
    "run_observables": "analysis.regress.observables",
    "Comparison": "analysis.regress.stats",
    "Summary": "analysis.regress.stats",
    "compare": "analysis.regress.stats",
    "holm": "analysis.regress.stats",
    "summarise": "analysis.regress.stats",
    "DEFAULT_ALPHA": "analysis.regress.workflow",
    "CheckResult": "analysis.regress.workflow",
    "check": "analysis.regress.workflow",
    "record": "analysis.regress.workflow",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'analysis.regress' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
