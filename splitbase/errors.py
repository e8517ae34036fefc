"""The error classes shared across the packages: :class:`Refused` and :class:`OverBudget`."""

from __future__ import annotations

__all__ = ["OverBudget", "Refused"]


class Refused(Exception):
    """A mixin of the errors that refuse work or a result on purpose — a run estimated to
    exceed its time budget, a calibration that is not meaningful — and that an explicit
    ``force`` (``--force`` on the command line) lets through.

    The command line exits 1 on them (a refused result), not 2 (an input error), even when
    the class is also a ``ValueError``.
    """


class OverBudget(Refused, ValueError):
    """A run whose estimated time or memory is above its budget
    (``$SPLITBOTTOM_TIME_BUDGET_H``, ``$SPLITBOTTOM_MEMORY_LIMIT_GB``): refused before any
    work, a ``ValueError`` that names the estimate, the budget and what to change."""
