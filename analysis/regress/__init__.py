"""Regression testing of DEM cases against recorded baselines, with statistical tolerances.

A *baseline* (:mod:`~analysis.regress.baseline`) holds, per case, the ensemble statistics of
a set of observables (:mod:`~analysis.regress.observables`) over N realizations of the case;
a *check* runs M fresh realizations and compares every observable with a t-test whose
tolerance comes from both ensembles' spreads, Holm-corrected over all observables
(:mod:`~analysis.regress.stats`).  :mod:`~analysis.regress.workflow` has :func:`record` and
:func:`check`; :mod:`~analysis.regress.pytest_plugin` turns a baseline into pytest items.

The public names are imported on first use (PEP 562, through ``lazy_loader.attach``): the pytest
plugin, loaded by every pytest run in an environment where the package is installed, must not
pay for scipy and pandas unless a baseline is checked.
"""

from __future__ import annotations

import lazy_loader

__getattr__, _, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "baseline": ["Baseline", "CaseBaseline", "RegressError", "case_diff", "case_key",
                 "load_baseline"],
    "observables": ["run_observables"],
    "stats": ["Comparison", "Summary", "compare", "holm", "summarise"],
    "workflow": ["DEFAULT_ALPHA", "CheckResult", "check", "check_junit_path", "record"],
})


def __dir__():  # lazy_loader's lists the lazy names only; the module's own names stay in dir()
    return sorted(set(globals()) | set(__all__))
