"""Errors of bad input that every front end reports the same way.

:class:`InputError` is raised by library code for an input that cannot be used: a missing or
malformed file, a parameter out of its range, options that do not fit together.  The library
names its *parameters* (``alpha``, ``n_realizations``), never a front end's option names; a
front end translates them (:meth:`InputError.message_for`): the ``splitbottom`` command maps
an input error to exit status 2 (usage or input error; 1 is a failed check or a refused
result) and names its flags (``--alpha``), the pytest plugin its options
(``--splitbottom-alpha``).
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["InputError"]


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
