"""Exponential relaxation fits giving the characteristic strain of an observable.

The paper fits ``x(γ) = x∞ + (x0 − x∞) exp(−γ/γc)`` to w, the packing density, S and Θ_av
against the strain γ; ``γc`` is the characteristic strain.  :func:`fit_relaxation` returns a
:class:`RelaxFit` with one-sigma errors from the covariance of ``scipy.optimize.curve_fit``,
or a flagged result (``ok = False``, NaN and the reason) for degenerate data: too few
points, no strain range, a flat curve, a failed fit, or a γc the data cannot resolve.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

__all__ = ["RelaxFit", "fit_relaxation", "relaxation"]

#: Fewest finite points accepted (three parameters plus one degree of freedom).
MIN_POINTS = 4


def relaxation(gamma, x0, x_inf, gamma_c):
    """``x∞ + (x0 − x∞) exp(−γ/γc)``."""
    return x_inf + (x0 - x_inf) * np.exp(-np.asarray(gamma, float) / gamma_c)


@dataclass(frozen=True)
class RelaxFit:
    """Result of :func:`fit_relaxation`.

    Attributes
    ----------
    x0, x_inf, gamma_c : float
        Initial value, asymptote and characteristic strain (NaN when not ``ok``).
    x0_err, x_inf_err, gamma_c_err : float
        One-sigma standard errors.
    ok : bool
    reason : str
        Why the fit was rejected; empty when ``ok``.
    n_points : int
    """

    x0: float
    x_inf: float
    gamma_c: float
    x0_err: float
    x_inf_err: float
    gamma_c_err: float
    ok: bool
    reason: str
    n_points: int

    @classmethod
    def failed(cls, reason: str, n_points: int = 0) -> RelaxFit:
        """A flagged result with NaN parameters."""
        nan = float("nan")
        return cls(nan, nan, nan, nan, nan, nan, False, reason, n_points)

    def __call__(self, gamma):
        """The fitted curve at ``gamma``."""
        return relaxation(gamma, self.x0, self.x_inf, self.gamma_c)


def _finite_sorted(gamma, x, sigma):
    """(γ, x, σ or None): the finite points (σ > 0 where given), sorted by γ."""
    g = np.asarray(gamma, float)
    x = np.asarray(x, float)
    if g.ndim != 1 or g.shape != x.shape:
        raise ValueError(f"fit_relaxation: gamma and x must be 1-D of equal length, "
                         f"got {g.shape} and {x.shape}")
    s = None if sigma is None else np.asarray(sigma, float)
    if s is not None and s.shape != g.shape:
        raise ValueError(f"fit_relaxation: sigma must have shape {g.shape}, got {s.shape}")
    good = np.isfinite(g) & np.isfinite(x) & (True if s is None else np.isfinite(s) & (s > 0))
    order = np.argsort(g[good])
    return g[good][order], x[good][order], None if s is None else s[good][order]


def fit_relaxation(gamma, x, sigma=None, min_contrast=0.0) -> RelaxFit:
    """Fit an exponential relaxation to x(γ).

    Parameters
    ----------
    gamma : array_like, shape (n,)
        Strain values (>= 0).
    x : array_like, shape (n,)
        The observable (w, density, S, Θ_av, ...).
    sigma : array_like, shape (n,), optional
        Standard errors of ``x`` (absolute weights).
    min_contrast : float
        A curve whose range ``max(x) − min(x)`` is not larger than this is flat.

    Returns
    -------
    RelaxFit
        Flagged (``ok=False``) when γc is not resolved: γc below the smallest strain step
        or above 10× the strain range, its relative error above 1, or the amplitude
        ``|x0 − x∞|`` not larger than twice its error.

    Raises
    ------
    ValueError
        If the arrays do not share one 1-D shape.
    """
    g, x, s = _finite_sorted(gamma, x, sigma)
    n = g.size
    if n < MIN_POINTS:
        return RelaxFit.failed(f"too few finite points ({n} < {MIN_POINTS})", n)
    span = float(np.ptp(g))
    if span <= 0:
        return RelaxFit.failed("no strain range (all gamma equal)", n)
    contrast = float(np.ptp(x))
    if contrast <= min_contrast or contrast <= 1e-9 * float(np.max(np.abs(x))):
        return RelaxFit.failed(f"flat curve (range {contrast:.3g})", n)
    tail = max(2, n // 5)
    x_inf0 = float(np.mean(x[-tail:]))
    x00 = float(x[0])
    target = x_inf0 + (x00 - x_inf0) / np.e
    crossed = np.flatnonzero((x - target) * (x00 - x_inf0) <= 0)
    gc0 = float(g[crossed[0]] - g[0]) if crossed.size else span / 3
    gc0 = min(max(gc0, span / 50), 5 * span)
    step = float(np.min(np.diff(g)[np.diff(g) > 0])) if n > 1 else span
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, pcov = curve_fit(
                relaxation, g, x, p0=[x00, x_inf0, gc0], sigma=s,
                absolute_sigma=s is not None,
                bounds=([-np.inf, -np.inf, 1e-3 * step], [np.inf, np.inf, 100 * span]),
                maxfev=5000,
            )
    except (RuntimeError, ValueError) as exc:
        return RelaxFit.failed(f"fit did not converge: {exc}", n)
    err = np.sqrt(np.diag(pcov)) if np.all(np.isfinite(pcov)) else np.full(3, np.nan)
    if not np.all(np.isfinite(err) & (err > 0)):
        return RelaxFit.failed("parameter errors not available (degenerate covariance)", n)
    gc, gce = float(popt[2]), float(err[2])
    if gc < step:
        return RelaxFit.failed(f"gamma_c = {gc:.3g} below the smallest strain step {step:.3g}",
                               n)
    if gc > 10 * span:
        return RelaxFit.failed(f"gamma_c = {gc:.3g} beyond 10x the strain range {span:.3g}", n)
    if not np.isfinite(gce) or gce > gc:
        return RelaxFit.failed(f"gamma_c = {gc:.3g} not resolved (error {gce:.3g})", n)
    amp = abs(popt[0] - popt[1])
    amp_err = math.hypot(err[0], err[1])
    if not amp > 2 * amp_err:
        return RelaxFit.failed(f"no relaxation: amplitude {amp:.3g} within 2 errors "
                               f"({amp_err:.3g})", n)
    return RelaxFit(float(popt[0]), float(popt[1]), gc, float(err[0]), float(err[1]), gce,
                    True, "", n)
