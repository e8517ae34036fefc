"""The error classes shared across the packages.

:class:`InputError` is raised by library code for an input that cannot be used: a missing or
malformed file, a parameter out of its range, options that do not fit together.  The library
names its *parameters* (``alpha``, ``n_realizations``), never a front end's option names; a
front end translates them (:meth:`InputError.message_for`): the ``splitbottom`` command maps
an input error to exit status 2 (usage or input error) and names its flags (``--alpha``), the
pytest plugin its options (``--splitbottom-alpha``).

:class:`Refused` marks errors that refuse work or a result on purpose (exit status 1, a
refused result); :class:`OverBudget` is the refusal of a run above its time or memory budget.

:data:`INPUT_ERRORS` is the one list of what counts as an input error (exit status 2 of the
command line): :class:`InputError` and the other library errors of the input (every one is a
``ValueError``: ``CaseError``, ``ConfigError``, ``DumpFormatError``, ``OutputConflict``, ...),
a missing key or column, a missing or misplaced file, an optional dependency not installed
(:class:`splitbase.extras.MissingExtra`, whose message names its extra).
"""

from __future__ import annotations

from collections.abc import Mapping

from splitbase.extras import MissingExtra

__all__ = ["INPUT_ERRORS", "InputError", "OverBudget", "Refused"]


class InputError(ValueError):
    """Bad input: the message says what was given and what was expected.

    Parameters
    ----------
    detail : str
        What is wrong (without the parameter's name).
    param : str, optional
        The library parameter at fault; the message then reads ``"{param}: {detail}"``.
    """

    def __init__(self, detail: str, param: str | None = None) -> None:
        self.detail = detail
        self.param = param
        super().__init__(f"{param}: {detail}" if param else detail)

    def message_for(self, names: Mapping[str, str]) -> str:
        """The message with the parameter named as a front end calls it (``names``:
        parameter -> option); unchanged when the parameter is not in ``names``."""
        if self.param and self.param in names:
            return f"{names[self.param]}: {self.detail}"
        return str(self)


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


#: the errors of the input or the usage (exit status 2; see the module docstring): a
#: :class:`Refused` error is not one of them even when it is a ``ValueError``
INPUT_ERRORS: tuple[type[BaseException], ...] = (
    InputError, ValueError, LookupError, FileNotFoundError, NotADirectoryError,
    IsADirectoryError, MissingExtra)
