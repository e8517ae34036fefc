"""The one reading of :class:`pydantic.ValidationError` that the configuration loaders share.

Cases (:mod:`dem_cases.case.schema`), band configurations (:mod:`analysis.band.config`)
and the analysis' configuration objects (:class:`analysis.validation.ConfigModel`, the
``[sweep]`` table of a sweep file among them) turn pydantic's report into messages of their own;
each needs the same few facts of it — the errors grouped by the top-level field they concern,
unknown fields apart, the first error, a location as text.  They take them from here.

``dem_cases`` is the lowest layer (``analysis`` imports it, never the reverse), so the helper
lives here.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

__all__ = ["EXTRA_TYPES", "error_field", "error_location", "errors_by_field", "first_error"]

#: pydantic's error types of an unknown field: a model's and a dataclass's
EXTRA_TYPES = frozenset({"extra_forbidden", "unexpected_keyword_argument"})


def error_field(err: dict[str, Any]) -> str:
    """The top-level field an error of ``ValidationError.errors()`` concerns (``""`` for the
    whole object)."""
    return str(err["loc"][0]) if err["loc"] else ""


def error_location(err: dict[str, Any]) -> str:
    """An error's location as dotted text (``"grid.friction"``)."""
    return ".".join(str(x) for x in err["loc"])


def first_error(exc: ValidationError) -> dict[str, Any]:
    """The first error of ``exc`` (the one a one-line message reports)."""
    return exc.errors()[0]


def errors_by_field(exc: ValidationError, extra: str | None = None) -> dict[str, list[dict]]:
    """The errors of ``exc`` grouped by :func:`error_field`, in pydantic's order.

    Parameters
    ----------
    exc : pydantic.ValidationError
    extra : str, optional
        Group the errors of unknown fields (:data:`EXTRA_TYPES`) under this key instead of
        under their own names.

    Returns
    -------
    dict of str to list of dict
        Field name (or ``extra``) → its errors, each a dict of ``ValidationError.errors()``.
    """
    groups: dict[str, list[dict]] = {}
    for err in exc.errors():
        key = extra if extra is not None and err["type"] in EXTRA_TYPES else error_field(err)
        groups.setdefault(key, []).append(err)
    return groups
