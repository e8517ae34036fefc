"""The report's rounding: a value to its error's two significant digits."""

import math

import pytest

from analysis.report.numbers import fmt_number, fmt_value


@pytest.mark.parametrize("v, err, text", [
    (0.33484457668020295, 0.014710315466196092, "0.335 ± 0.015"),
    (0.33484457668020295, 0.019659695728674702, "0.335 ± 0.020"),  # a trailing zero kept
    (5.900053623245051, 0.21423341285044928, "5.90 ± 0.21"),
    (0.5812792793290655, 0.00018112914733498414, "0.58128 ± 0.00018"),
    (1234.7, 56.0, "1235 ± 56"),
    (123456.0, 7890.0, "123500 ± 7900"),  # error above 100: v to its hundreds too
    (-2.345, 0.5, "-2.35 ± 0.50"),
])
def test_value_rounded_to_its_error(v, err, text):
    assert fmt_value(v, err) == text


def test_without_an_error_four_significant_digits_and_integers_as_they_are():
    assert fmt_value(3.14159265, math.nan) == "3.142"
    assert fmt_value(3.14159265, 0.0) == "3.142"
    assert fmt_value(3.14159265, None, "d") == "3.142 d"
    assert fmt_number(55) == "55" and fmt_number(None) == "–" and fmt_number(math.nan) == "–"
    assert fmt_number(1.669e-16) == "1.669e-16"
