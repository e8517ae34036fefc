"""The stationary surface zone of a band-model run (the last part of the run, tested for drift)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.band.profiles import fit_profile, surface_profile
from analysis.erffit import ErfFit

__all__ = [
    "NotStationaryWarning",
    "STATIONARY_FRACTION",
    "STATIONARY_TOLERANCE",
    "Stationary",
    "fit_stationary",
]

#: Fraction of the run (last events) whose averaged surface profile defines the stationary zone.
STATIONARY_FRACTION = 0.25
#: Largest relative change of w between the two halves of the stationary window.
STATIONARY_TOLERANCE = 0.05


class NotStationaryWarning(UserWarning):
    """The last part of a run is too short or still drifting to define a stationary zone."""


@dataclass(frozen=True)
class Stationary:
    """The stationary surface zone of a run.

    Attributes
    ----------
    y0, w : float
        Centre and width of the zone (lattice units).
    y0_err, w_err : float
        Standard errors: the fit's, for ``w`` at least half the difference of the widths of
        the window's two halves (consecutive events are correlated).
    first_event, last_event : int
        The averaging window (1-based, inclusive).
    drift : float
        Relative difference of the widths fitted to the two halves of the window.
    ok : bool
        True when the window passes the stationarity test.
    reason : str
        Why it does not (empty when ``ok``).
    """

    y0: float
    w: float
    y0_err: float
    w_err: float
    first_event: int
    last_event: int
    drift: float
    ok: bool
    reason: str


def window_fit(hist, R: int, y, geometry: str, first: int, last: int) -> ErfFit:
    """Zone width of the surface profile summed over events ``first .. last`` (1-based,
    inclusive; :func:`analysis.erffit.fit_width`, the one estimator).

    The errors, propagated from the binomial errors of the summed profile, are scaled by the
    residuals: consecutive events are correlated, the multinomial covariance of independent
    paths would understate them.

    Parameters
    ----------
    hist : numpy.ndarray, shape (T, W)
        Surface histograms of the run.
    R : int
        Realizations per event.
    y : numpy.ndarray, shape (W,)
        Column positions.
    geometry : {"straight", "cylinder"}
    first, last : int
        The window.

    Returns
    -------
    analysis.erffit.ErfFit
    """
    counts = hist[first - 1:last].sum(axis=0)
    d, d_err = surface_profile(counts, R * (last - first + 1), geometry)
    return fit_profile(y, d, geometry, d_err=d_err, absolute_sigma=False)


def fit_stationary(hist, R: int, y, geometry: str,
                   fraction: float = STATIONARY_FRACTION) -> Stationary:
    """The stationary zone of a run: the erf fit over its last ``fraction`` of events.

    Parameters
    ----------
    hist : numpy.ndarray, shape (T, W)
        Surface histograms of the run.
    R : int
        Realizations per event.
    y : numpy.ndarray, shape (W,)
        Column positions.
    geometry : {"straight", "cylinder"}
    fraction : float
        Fraction of the last events averaged (0 < f <= 1).

    Returns
    -------
    Stationary
        With ``ok`` False (and the ``reason``) when the window is too short or drifts.

    Raises
    ------
    RuntimeError
        When the window's profile has no zone.
    """
    T = hist.shape[0]

    def _fit(a, b):
        return window_fit(hist, R, y, geometry, a, b)

    n_win = max(1, int(round(fraction * T)))
    first, last = T - n_win + 1, T
    fit = _fit(first, last)
    if not fit.ok:
        raise RuntimeError(
            f"the stationary surface profile (events {first}..{last}) has no zone: "
            f"{fit.reason}"
        )
    reasons = []
    drift = float("nan")
    if n_win < 4:
        reasons.append(f"only {n_win} events in the stationary window")
    else:
        mid = first + n_win // 2
        a, b = _fit(first, mid - 1), _fit(mid, last)
        if a.ok and b.ok:
            drift = abs(a.w - b.w) / fit.w
            noise = 3 * math.hypot(a.w_err, b.w_err) / fit.w
            if not drift <= STATIONARY_TOLERANCE + noise:
                reasons.append(
                    f"w drifts by {100 * drift:.1f} % between the halves of the stationary "
                    f"window (events {first}..{last}); run longer (more events T)"
                )
        else:
            reasons.append("a half of the stationary window has no zone")
    ok = not reasons
    # the fit's own error ignores that consecutive events are correlated; the half
    # difference of the two half-window widths is an honest floor for it
    w_err = fit.w_err if not np.isfinite(drift) else max(fit.w_err, 0.5 * drift * fit.w)
    return Stationary(
        fit.y0, fit.w, fit.y0_err, w_err, first, last, drift, ok,
        "; ".join(reasons),
    )
