"""Numbers as the report prints them: a value rounded to its error (the error to two
significant digits), or, without an error, to four significant digits."""

from __future__ import annotations

import math

__all__ = ["fmt_number", "fmt_value", "is_number"]

#: Significant digits of a number printed without an error (the report's tables never print
#: more; the headless-browser test checks it).
DIGITS = 4


def is_number(v) -> bool:
    """A real number (not a bool), finite or not."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def fmt_number(v, digits: int = DIGITS) -> str:
    """``v`` to ``digits`` significant digits; integers as they are, NaN/None as "–".

    Examples
    --------
    >>> fmt_number(0.33484457668020295)
    '0.3348'
    >>> fmt_number(55)
    '55'
    """
    if v is None:
        return "–"
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    v = float(v)
    if not math.isfinite(v):
        return "–" if math.isnan(v) else str(v)
    return f"{v:.{digits}g}"


def _decimals(err: float) -> int:
    """Decimal places that keep two significant digits of ``err`` (negative: tens, ...)."""
    return 1 - math.floor(math.log10(abs(err)))


def fmt_value(v, err, unit: str = "") -> str:
    """``v ± err`` with the error rounded to two significant digits and ``v`` to the same
    decimal place; without a usable error (None, NaN, 0) ``v`` to :data:`DIGITS` digits.

    Examples
    --------
    >>> fmt_value(0.33484457668020295, 0.014710315466196092)
    '0.335 ± 0.015'
    >>> fmt_value(1234.7, 56.0, "d")
    '1235 ± 56 d'
    >>> fmt_value(3.2, float("nan"))
    '3.2'
    """
    tail = f" {unit}" if unit else ""
    if v is None or not math.isfinite(float(v)):
        return fmt_number(v)
    if err is None or not math.isfinite(float(err)) or float(err) == 0:
        return fmt_number(v) + tail
    n = _decimals(float(err))
    if n > 0:
        return f"{float(v):.{n}f} ± {float(err):.{n}f}{tail}"
    q = 10 ** (-n)
    return f"{round(float(v) / q) * q:.0f} ± {round(float(err) / q) * q:.0f}{tail}"
