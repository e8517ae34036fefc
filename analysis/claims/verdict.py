"""The verdict of a claim from its value ± error.

A claim is a range [lo, hi] the paper's quantity lies in (an inequality is a half-open
range, "about X" a stated band around X).  With the interval I = [θ − kσ, θ + kσ]
(k = :data:`K_SIGMA` = 2):

* ``reproduced`` when I lies inside [lo, hi];
* ``not reproduced`` when I lies outside it (no overlap);
* ``not resolved`` otherwise: I contains values of the claim and of its negation, so N
  realizations cannot tell; also when θ or σ is not finite (no error: N < 2, or a
  leave-one-out curve without the feature).

For a Gaussian estimate whose true value sits on the boundary of a one-sided claim the rule
says ``reproduced`` with probability Φ(−k) = 2.3 %: its false-alarm rate (tested).  With a
jackknife error of N − 1 degrees of freedom it is P(t_{N−1} > k): 4.3 % at N = 8.
"""

from __future__ import annotations

import math

__all__ = ["K_SIGMA", "NOT_REPRODUCED", "NOT_RESOLVED", "REPRODUCED", "verdict"]

#: half-width of the interval in standard errors
K_SIGMA = 2.0
REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
NOT_RESOLVED = "not resolved"


def verdict(value: float, err: float, lo: float = -math.inf, hi: float = math.inf,
            k: float = K_SIGMA) -> str:
    """The verdict of ``value ± err`` against the claimed range [``lo``, ``hi``].

    Parameters
    ----------
    value, err : float
        The measured quantity and its standard error.
    lo, hi : float
        The claim's range (``-inf``/``inf`` for one side).
    k : float
        Interval half-width in standard errors.

    Returns
    -------
    str
        :data:`REPRODUCED`, :data:`NOT_REPRODUCED` or :data:`NOT_RESOLVED`.
    """
    if not lo <= hi:
        raise ValueError(f"lo, hi: expected lo <= hi, got {lo}, {hi}")
    if not (math.isfinite(value) and math.isfinite(err)) or err < 0:
        return NOT_RESOLVED
    a, b = value - k * err, value + k * err
    if lo <= a and b <= hi:
        return REPRODUCED
    if b < lo or a > hi:
        return NOT_REPRODUCED
    return NOT_RESOLVED
