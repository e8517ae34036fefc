"""Validated configuration, one mechanism for the whole suite: :class:`ConfigModel` (a pydantic
v2 model whose failures are one-line :class:`ValueError` messages naming the field, the value
and what is allowed) and the one reading of :class:`pydantic.ValidationError` that the
configuration loaders share (cases, :mod:`dem_cases.case.schema`; band configurations,
:mod:`analysis.band.config`; the analysis' configuration objects): the errors grouped by the
top-level field they concern, unknown fields apart, the first error, a location as text.

Every configuration object of ``analysis`` (:class:`~analysis.calibration.CalibrationConfig`,
:class:`~analysis.observables.cell.CellParams`, :class:`~analysis.fields.FieldOptions`,
:class:`~analysis.pipelines.calibrate.FitOptions`, the ``[sweep]`` table of a sweep file) is a
:class:`ConfigModel`.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, ValidationError
from pydantic_core import PydanticCustomError

__all__ = ["EXTRA_TYPES", "ConfigModel", "error_field", "error_location", "errors_by_field",
           "first_error", "invalid"]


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


def invalid() -> PydanticCustomError:
    """The error a field validator raises for a value outside the field's ``allowed`` text.

    :class:`ConfigModel` reports it as ``<field> = <value as given> is invalid: allowed ...``.
    """
    return PydanticCustomError("invalid", "outside the allowed values")


class ConfigModel(BaseModel):
    """A pydantic model that raises :class:`ValueError` with a one-line message.

    Fields may be given positionally, in declaration order, up to :attr:`positional` of them.
    A field declares its allowed values for the message as
    ``Field(..., json_schema_extra={"allowed": "a finite number > 0"})``; a validator that
    raises ``ValueError(text)`` has ``text`` reported as it is; one that raises :func:`invalid`
    gets the ``allowed`` message.  Unknown keywords raise
    :class:`TypeError`, as they do for a dataclass.
    """

    model_config = ConfigDict(extra="forbid")

    #: How many leading fields may be given positionally.
    positional: ClassVar[int] = 0

    def __init__(self, *args: Any, **data: Any) -> None:
        cls = type(self)
        names = list(cls.model_fields)[: cls.positional]
        if len(args) > len(names):
            raise TypeError(f"{cls.__name__}() takes at most {len(names)} positional "
                            f"argument(s) ({len(args)} given)")
        for name, value in zip(names, args, strict=False):
            if name in data:
                raise TypeError(f"{cls.__name__}() got multiple values for argument {name!r}")
            data[name] = value
        try:
            super().__init__(**data)
        except ValidationError as exc:
            err = first_error(exc)
            name = error_field(err)
            if err["type"] == "extra_forbidden":
                raise TypeError(f"{cls.__name__}() got an unexpected keyword argument "
                                f"{name!r}") from None
            if err["type"] == "value_error":
                raise ValueError(str(err["ctx"]["error"])) from None
            raise ValueError(cls.invalid_message(name, data.get(name, err["input"]))) from None

    @classmethod
    def allowed(cls, name: str) -> str:
        """The ``allowed`` text of field ``name`` (empty when it declares none)."""
        extra = cls.model_fields[name].json_schema_extra
        return str(extra.get("allowed", "")) if isinstance(extra, dict) else ""

    @classmethod
    def invalid_message(cls, name: str, value: Any) -> str:
        """The message for ``value`` rejected for field ``name``."""
        return f"{cls.__name__}.{name} = {value!r} is invalid: allowed {cls.allowed(name)}"
