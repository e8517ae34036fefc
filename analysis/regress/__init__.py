"""Regression testing of DEM cases against recorded baselines, with statistical tolerances.

A *baseline* (:mod:`~analysis.regress.baseline`) holds, per case, the ensemble statistics of
a set of observables (:mod:`~analysis.regress.observables`) over N realizations of the case,
and what an exact rerun of them must give (:mod:`~analysis.regress.exact`).  A *check* reruns
the baseline's seeds and compares every dump and observable bit for bit when it runs on the
baseline's LIGGGHTS binary, rank count and machine (exact mode), and otherwise runs fresh
realizations and compares every observable with a t-test whose tolerance comes from both
ensembles' spreads, Holm-corrected over all observables, stating the change it can detect
(:mod:`~analysis.regress.stats`); :mod:`~analysis.regress.result` holds what it found.
:mod:`~analysis.regress.workflow` has :func:`record` and :func:`check`;
:mod:`~analysis.regress.pytest_plugin` turns a baseline into pytest items.

The public names are imported on first use (PEP 562, through ``lazy_loader.attach``): the pytest
plugin, loaded by every pytest run in an environment where the package is installed, must not
pay for scipy and pandas unless a baseline is checked.
"""

from __future__ import annotations

import lazy_loader

__getattr__, _, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "baseline": ["Baseline", "CaseBaseline", "RegressError", "RegressRunError", "case_diff",
                 "case_key", "load_baseline"],
    "exact": ["ExactRow", "provenance_now"],
    "observables": ["run_observables"],
    "result": ["CaseCheck", "CheckResult"],
    "stats": ["KEY_EFFECTS", "POWER_LEVEL", "Comparison", "Summary", "compare",
              "detectable_change", "holm", "power", "state_power", "summarise"],
    "workflow": ["DEFAULT_ALPHA", "DEFAULT_REALIZATIONS", "check", "check_junit_path",
                 "check_options",
                 "completed_realizations", "record"],
})


def __dir__():  # lazy_loader's lists the lazy names only; the module's own names stay in dir()
    return sorted(set(globals()) | set(__all__))
