"""Base class of the analysis' configuration objects (pydantic v2 models).

Every configuration object of ``analysis`` (:class:`~analysis.calibration.CalibrationConfig`,
:class:`~analysis.observables.series.CellParams`, :class:`~analysis.fields.FieldOptions`,
:class:`~analysis.sweep.spec.SweepOptions`) is a :class:`ConfigModel`: pydantic checks the
types and the ranges declared on the fields, and a failure is raised as one
:class:`ValueError` that names the field, the value and what is allowed (the text of each
field's ``allowed`` entry), not as pydantic's multi-line report.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, ValidationError
from pydantic_core import PydanticCustomError

from dem_cases.validation_errors import error_field, first_error

__all__ = ["ConfigModel", "invalid"]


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
