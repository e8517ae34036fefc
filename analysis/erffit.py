"""Fits shared by DEM, experiment and band model: the erf zone profile.

The zone profile of the paper (Eq. 1) is

.. math:: D(y) = \\tfrac12\\left(1 + \\operatorname{erf}\\frac{y - y_0}{\\sqrt 2\\, w}\\right),

with ``y`` the coordinate along the shear gradient, ``y0`` the zone centre and ``w`` the zone
width.  :func:`fit_erf` never raises from inside scipy for a profile that carries no zone; it
returns an :class:`ErfFit` with ``ok = False``, NaN parameters and the reason.

Weighting: every width of this package (DEM pairs, DEM ensembles, band model) is the
least-squares fit weighted by the standard error of each point of the profile.  Bin width: a profile
binned in bins of width ``b`` is the true profile averaged over a box of width ``b``, whose
fitted width obeys ``w_fit² ≈ w² + b²/12``; ``bin_width=b`` returns the corrected
``w = sqrt(w_fit² − b²/12)``.  Both choices are measured in the docs (:doc:`/science/definitions`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit
from scipy.special import erf

__all__ = ["ErfFit", "erf_profile", "fit_erf"]

#: Smallest number of finite points an erf fit accepts (two parameters plus two dof).
MIN_POINTS = 4
#: A profile whose values span less than this (max - min) carries no zone.
MIN_CONTRAST = 0.2


def erf_profile(y, y0, w):
    """Evaluate D(y) = ½(1 + erf((y − y0)/(√2 w))).

    Parameters
    ----------
    y : array_like
        Positions along the shear gradient (any length unit).
    y0 : float
        Zone centre, same unit as ``y``.
    w : float
        Zone width (> 0), same unit as ``y``.

    Returns
    -------
    numpy.ndarray
        D(y), between 0 and 1.
    """
    return 0.5 * (1.0 + erf((np.asarray(y, dtype=float) - y0) / (np.sqrt(2.0) * w)))


@dataclass(frozen=True)
class ErfFit:
    """Result of an erf zone-profile fit.

    Attributes
    ----------
    w, y0 : float
        Zone width and centre (unit of the ``y`` passed in); NaN when ``ok`` is False.
    w_err, y0_err : float
        One-sigma standard errors from the fit covariance; NaN when not available.
    ok : bool
        True when the profile carried a zone and the fit converged.
    reason : str
        Empty when ``ok``; otherwise why the profile was rejected.
    n_points : int
        Number of finite points used.
    """

    w: float
    y0: float
    w_err: float
    y0_err: float
    ok: bool
    reason: str
    n_points: int

    @classmethod
    def failed(cls, reason: str, n_points: int = 0) -> ErfFit:
        """A flagged result with NaN parameters and the given reason."""
        nan = float("nan")
        return cls(nan, nan, nan, nan, False, reason, n_points)


def _initial_guess(y: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """Robust start values: y0 from the centre of mass of |dD/dy|, w from its spread."""
    order = np.argsort(y)
    y, d = y[order], d[order]
    slope = np.abs(np.diff(d))
    mid = 0.5 * (y[1:] + y[:-1])
    total = slope.sum()
    if total <= 0:
        return float(np.median(y)), float(np.ptp(y) / 4 or 1.0)
    y0 = float(np.sum(slope * mid) / total)
    var = float(np.sum(slope * (mid - y0) ** 2) / total)
    spacing = float(np.median(np.diff(y))) if len(y) > 1 else 1.0
    w = max(np.sqrt(var), 0.5 * spacing, 1e-12)
    return y0, float(w)


def fit_erf(y, d, sigma=None, *, bin_width=None, absolute_sigma=True) -> ErfFit:
    """Fit the erf zone profile D(y) to a normalised displacement profile.

    Parameters
    ----------
    y : array_like, shape (n,)
        Bin centres along the shear gradient.
    d : array_like, shape (n,)
        Normalised displacement (0 on the fixed side, 1 on the moving side).
    sigma : array_like, shape (n,), optional
        Standard errors of ``d``; used as absolute weights when given (zeros are replaced by
        the smallest positive error).  The package's own widths are all fitted weighted.
    bin_width : float, optional
        Width ``b`` of the bins the profile was averaged over; the fitted width is corrected
        for the box average, ``w = sqrt(w_fit² − b²/12)`` (its error scaled by
        ``w_fit / w``).  A zone narrower than that (``w_fit² <= b²/12``) is flagged.
    absolute_sigma : bool
        True: the parameter errors follow from ``sigma`` as given; False: ``sigma`` only
        weights the points and the errors are scaled by the residuals (for correlated points
        whose ``sigma`` would understate the errors).

    Returns
    -------
    ErfFit
        Width, centre and their standard errors, or a flagged result (``ok = False``, NaN and
        a reason) for a profile that is too short, flat, non-finite, does not converge, or
        whose fitted zone lies outside the data (centre off the range, or wider than it).

    Raises
    ------
    ValueError
        If ``y``, ``d`` (and ``sigma``) do not have the same one-dimensional shape.
    """
    y, d, s = _finite_inputs(y, d, sigma)
    n = y.size
    if n < MIN_POINTS:
        return ErfFit.failed(f"too few finite points ({n} < {MIN_POINTS})", n)
    if np.ptp(d) < MIN_CONTRAST:
        return ErfFit.failed(f"flat profile (range {np.ptp(d):.3g} < {MIN_CONTRAST})", n)
    if np.ptp(y) <= 0:
        return ErfFit.failed("all points at the same y", n)
    y0, w = _initial_guess(y, d)
    span = float(np.ptp(y))
    lo = [y.min() - span, 1e-6 * span]
    hi = [y.max() + span, 10.0 * span]
    p0 = [min(max(y0, lo[0]), hi[0]), min(max(w, lo[1] * 2), hi[1] / 2)]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, pcov = curve_fit(
                erf_profile, y, d, p0=p0, sigma=s, absolute_sigma=absolute_sigma and s is not None,
                bounds=(lo, hi), maxfev=2000,
            )
    except (RuntimeError, ValueError) as exc:
        return ErfFit.failed(f"fit did not converge: {exc}", n)
    y0_fit, w_fit = float(popt[0]), float(popt[1])
    if not (y.min() <= y0_fit <= y.max() and w_fit <= span):
        # the optimum sits at a bound or off the data: the profile does not contain its zone
        return ErfFit.failed(
            f"zone outside the profile (y0 = {y0_fit:.3g}, w = {w_fit:.3g}, "
            f"range [{y.min():.3g}, {y.max():.3g}])", n,
        )
    err = np.sqrt(np.diag(pcov)) if np.all(np.isfinite(pcov)) else np.array([np.nan, np.nan])
    w_err = float(err[1])
    if bin_width is not None:
        w_fit, w_err = _bin_corrected(w_fit, w_err, float(bin_width))
        if not np.isfinite(w_fit):
            return ErfFit.failed(f"zone narrower than the bin correction (w_fit² <= b²/12, "
                                 f"b = {bin_width:.3g})", n)
    return ErfFit(w_fit, y0_fit, w_err, float(err[0]), True, "", n)


def _finite_inputs(y, d, sigma):
    """The finite points of ``y, d`` (and ``sigma``, zeros replaced by its smallest positive
    value; None when no error is positive)."""
    y = np.asarray(y, dtype=float)
    d = np.asarray(d, dtype=float)
    if y.ndim != 1 or y.shape != d.shape:
        raise ValueError(
            f"fit_erf: y and d must be 1-D of equal length, got {y.shape} and {d.shape}"
        )
    s = None
    if sigma is not None:
        s = np.asarray(sigma, dtype=float)
        if s.shape != y.shape:
            raise ValueError(f"fit_erf: sigma must have the shape of y {y.shape}, got {s.shape}")
    good = np.isfinite(y) & np.isfinite(d)
    if s is not None:
        good &= np.isfinite(s)
        s = s[good]
        pos = s[s > 0]
        s = None if pos.size == 0 else np.where(s > 0, s, pos.min())
    return y[good], d[good], s


def _bin_corrected(w_fit: float, w_err: float, b: float) -> tuple[float, float]:
    """``sqrt(w_fit² − b²/12)`` and its error; NaN when the zone is narrower than that."""
    if not (np.isfinite(b) and b >= 0):
        raise ValueError(f"fit_erf: bin_width must be a finite width >= 0, got {b}")
    w2 = w_fit * w_fit - b * b / 12.0
    if w2 <= 0:
        return float("nan"), float("nan")
    w = float(np.sqrt(w2))
    return w, w_err * w_fit / w
