"""Fits shared by DEM, experiment and band model: the erf zone profile.

The zone profile of the paper (Eq. 1) is

.. math:: D(y) = \\tfrac12\\left(1 + \\operatorname{erf}\\frac{y - y_0}{\\sqrt 2\\, w}\\right),

with ``y`` the coordinate along the shear gradient, ``y0`` the zone centre and ``w`` the zone
width.  :func:`fit_erf` never raises from inside scipy for a profile that carries no zone; it
returns an :class:`ErfFit` with ``ok = False``, NaN parameters and the reason.

The one width: every width of this package (DEM pairs, DEM ensembles, band model) is
:func:`fit_width`, the standard deviation of dD/dy (the erf's ``w`` for an erf profile),
chosen over weighted and unweighted erf fits by ``splitbottom bench estimator``.  Bin width:
a profile binned in bins of width ``b`` is the true profile averaged over a box of width
``b``, whose width obeys ``w_fit² ≈ w² + b²/12``; ``bin_width=b`` returns the corrected
``w = sqrt(w_fit² − b²/12)``.  Both are measured in the docs (:doc:`/science/definitions`).

Noisy ends (the cylinder's): the moments of :func:`fit_width` take a point inside the window
with the lever ``2 |y − y0| Δ`` and a point at an end of it with ``(y − y0)²`` (it sets the
level the rise is counted from), so that one noisy end point can outweigh the whole zone.
With ``edge_noise`` (:func:`edge_noise_for`: the cylinder's callers) and the errors of ``d``
(``sigma``, or the diagonal of ``cov``), the window therefore stops short of noisy ends
(:func:`_quiet_span`): on the erf fit of the profile taken noise-free (weights from the
errors floored at their median), an end point of the window that is noisier than the median
point and whose error alone moves ``w`` by more than :data:`EDGE_NOISE` = 10 % of it
(propagated as ``w_err`` is, tail completion included) is cut with all the points beyond it,
the noisier end first, until neither end is such a point or a cut would leave less than
:data:`MIN_REACH` widths on a side; the window of the data is then iterated from the profile
less its cut ends.  It cuts where the noise grows towards an end, as on a cylinder's axis
side (few grains per bin, angular noise growing as 1/r; ``bench estimator --cylinder``
compares the two on cylinder profiles).  The straight cell keeps its whole window: its end
bins touch the side walls, whose drag pulls D off the plateau, and there the rule would cut
some leave-one-out pools of an early transient and not others (``bench estimator
--straight-cut ENSEMBLE``), making the jackknife error jump.  A screen (:func:`_may_cut`)
runs the erf fit only where an end could be cut.  A cut window leans more on the tail
completion (exact for an erf; a heavier-tailed zone comes out narrower), and the reach rule
:data:`MIN_REACH` applies to the cut window.  Without errors nothing is cut.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit, isotonic_regression
from scipy.special import erf, ndtr

__all__ = ["ErfFit", "edge_noise_for", "erf_profile", "fit_erf", "fit_width"]

#: Half-width of the moment window of :func:`fit_width`, in standard deviations of dD/dy.
MOMENT_WINDOW = 6.0
#: Smallest rise of D inside the moment window (a profile that does not contain its zone).
MIN_RISE = 0.5
#: The moments must span this many widths on both sides of the zone centre; the part of
#: dD/dy beyond the span is completed with Gaussian tails (:func:`_complete_tails`).  A
#: narrower cell does not determine the width without a shape: there the erf's tails decide.
MIN_REACH = 1.5
#: A point at an end of the moment window whose standard error alone moves the width by
#: more than this fraction of it is left out of the window (:func:`_quiet_span`).
EDGE_NOISE = 0.1

SQRT_2PI = math.sqrt(2.0 * math.pi)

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
    if unfit := _unfittable(y, d):
        return ErfFit.failed(unfit, n)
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


def _unfittable(y: np.ndarray, d: np.ndarray) -> str | None:
    """Why the finite points ``y, d`` of a profile have no zone to fit (too few of them, a
    flat profile, all at one y), or None."""
    n = y.size
    if n < MIN_POINTS:
        return f"too few finite points ({n} < {MIN_POINTS})"
    if np.ptp(d) < MIN_CONTRAST:
        return f"flat profile (range {np.ptp(d):.3g} < {MIN_CONTRAST})"
    if np.ptp(y) <= 0:
        return "all points at the same y"
    return None


def _bin_corrected(w_fit: float, w_err: float, b: float) -> tuple[float, float]:
    """``sqrt(w_fit² − b²/12)`` and its error; NaN when the zone is narrower than that."""
    if not (np.isfinite(b) and b >= 0):
        raise ValueError(f"fit_erf: bin_width must be a finite width >= 0, got {b}")
    w2 = w_fit * w_fit - b * b / 12.0
    if w2 <= 0:
        return float("nan"), float("nan")
    w = float(np.sqrt(w2))
    return w, w_err * w_fit / w


def fit_width(y, d, sigma=None, *, bin_width=None, window=MOMENT_WINDOW, cov=None,
              edge_noise=np.inf) -> ErfFit:
    """The zone width: the standard deviation of dD/dy, the package's one width estimator.

    ``w`` is the second moment of the strain-rate profile ``dD/dy`` (for the erf profile of
    :func:`erf_profile` exactly its ``w``; for any other shape the shape-free width the
    benchmark ``splitbottom bench estimator`` calls the estimand), ``y0`` its mean.  The
    differences ``D[i+1] − D[i]`` are masses at the midpoints; the moments are taken within
    ``|y − y0| <= window · w`` (iterated from the whole profile, less its noisy ends with
    ``edge_noise``, at most four passes), the sampling's ``Δ²/12`` is removed (the
    difference of samples ``Δ`` apart is the derivative averaged over ``Δ``), the part of
    dD/dy beyond the span of the differences used is completed with Gaussian tails
    (:func:`_complete_tails`: 1.4 % of w for a profile that ends 3 w from its centre), and
    with ``bin_width=b`` the binning's ``b²/12`` is removed as well.  Chosen over weighted
    and unweighted erf fits by measurement (:doc:`/science/definitions`): it needs no
    weights and no shape, and is linear in the profile.

    Parameters
    ----------
    y : array_like, shape (n,)
        Bin centres along the shear gradient (any order).
    d : array_like, shape (n,)
        Normalised displacement rising from 0 to 1.
    sigma : array_like, shape (n,), optional
        Standard errors of ``d`` (independent points): the errors of ``w`` and ``y0`` are
        propagated from them (NaN without).
    bin_width : float, optional
        Remove the bin average, ``w² − b²/12``.
    window : float
        Half-width of the moment window in units of ``w``.
    cov : array_like, shape (n, n), optional
        Full covariance of ``d`` (correlated points, e.g. a cumulative band-model profile);
        replaces ``sigma`` for the errors (its diagonal for the noisy ends).  Needs every
        ``y`` and ``d`` finite.
    edge_noise : float
        The cut of noisy ends: ``numpy.inf`` (the default, the straight cell's) cuts
        nothing; the cylinder's is :data:`EDGE_NOISE` (:func:`edge_noise_for`): with the
        errors of ``d``, an end point noisier than the median point whose error alone moves
        ``w`` by more than this fraction is cut (the module's introduction, :func:`_quiet_span`).

    Returns
    -------
    ErfFit
        ``w``, ``y0`` and their errors, or a flagged result (``ok = False``, a reason) for a
        profile that is too short, flat, does not rise by :data:`MIN_RISE` inside the window,
        does not reach :data:`MIN_REACH` widths on both sides of the centre, or whose zone is
        narrower than the corrections; the reason names a cut of noisy ends.
    """
    y, d, s, cov = _sorted_inputs(y, d, sigma, cov)
    n = y.size
    if unfit := _unfittable(y, d):
        return ErfFit.failed(unfit, n)
    b2 = 0.0 if bin_width is None else _check_bin(bin_width) ** 2 / 12.0
    allowed = np.ones(n - 1, bool)
    if cov is not None or s is not None:
        sd = s if cov is None else np.sqrt(np.clip(np.diag(cov), 0.0, None))
        allowed = _quiet_span(y, d, sd, window, b2, edge_noise)
    cut = "" if allowed.all() else _cut_note(y, allowed, edge_noise)
    mom = _moments(y, d, window, allowed)
    if isinstance(mom, str):
        return ErfFit.failed(mom + cut, n)
    y0_t, var_t, keep, total = mom
    used = np.flatnonzero(keep)
    lo, hi = y[used[0]], y[used[-1] + 1]  # the differences used cover [lo, hi]
    y0, var = _complete_tails(y0_t, var_t, lo, hi)
    if not (np.isfinite(var) and min(y0 - lo, hi - y0) >= MIN_REACH * np.sqrt(var)):
        return ErfFit.failed(
            f"zone outside the profile: the moments span {y0_t - lo:.3g} and {hi - y0_t:.3g} "
            f"from the centre y0 = {y0_t:.3g}, less than {MIN_REACH:g} w on a side" + cut, n)
    if var - b2 <= 0:
        return ErfFit.failed(f"zone narrower than the bin correction (w_fit² <= b²/12, "
                             f"b = {bin_width:.3g})", n)
    w = float(np.sqrt(var - b2))
    w_err = y0_err = float("nan")
    if cov is not None or s is not None:
        g_y0, g_var = _completed_gradients(y, keep, y0_t, var_t, total, lo, hi)
        if cov is None:
            cov = np.diag(s * s)
        w_err = float(np.sqrt(max(g_var @ cov @ g_var, 0.0)) / (2.0 * w))
        y0_err = float(np.sqrt(max(g_y0 @ cov @ g_y0, 0.0)))
    return ErfFit(w, float(y0), w_err, y0_err, True, "", n)


def edge_noise_for(geometry: str) -> float:
    """The ``edge_noise`` of :func:`fit_width` for a cell's geometry: :data:`EDGE_NOISE` for
    the cylinder (its axis side's few grains per bin), ``inf`` (no cut) for the straight cell.

    The straight cell's end bins touch the side walls, whose drag pulls D off its plateau (the
    demo's wall bin reads 0.98 with errors 0.02): there the rule cuts the wall bin from some
    leave-one-out pools of the early transient and not from others, and moves their widths by
    up to 40 % (the demo ensemble, γ = 0.12–0.2), which would make the jackknife error jump
    with it; the straight cell keeps the whole window.
    """
    if geometry not in ("straight", "cylinder"):
        raise ValueError(f"geometry must be 'straight' or 'cylinder', got {geometry!r}")
    return EDGE_NOISE if geometry == "cylinder" else np.inf


def _sorted_inputs(y, d, sigma, cov):
    """The finite points of :func:`fit_width`'s ``y, d, sigma`` and its ``cov`` checked,
    sorted by ``y``."""
    y, d, s = _finite_inputs(y, d, sigma)
    n = y.size
    if cov is not None:
        cov = np.asarray(cov, dtype=float)
        if cov.shape != (n, n):
            raise ValueError(f"fit_width: cov must be ({n}, {n}) for the {n} finite points, "
                             f"got {cov.shape}")
    order = np.argsort(y, kind="stable")
    cov = None if cov is None else cov[np.ix_(order, order)]
    return y[order], d[order], None if s is None else s[order], cov


def _moments(y, d, window, allowed=None):
    """Mean and variance of dD/dy (sampling-corrected) in the iterated window, the mask of
    the differences used and their sum; a reason string when there is no zone.  ``allowed``:
    the differences the window may use (all when None)."""
    dd = np.diff(d)
    mid = 0.5 * (y[1:] + y[:-1])
    box = np.diff(y) ** 2 / 12.0
    allowed = np.ones(dd.size, bool) if allowed is None else allowed
    keep = allowed.copy()
    span = float(np.ptp(y))
    for rep in range(4):
        total = float(dd[keep].sum())
        if total < MIN_RISE:
            return (f"zone outside the profile: D rises by {total:.3g} < {MIN_RISE} "
                    f"inside the window (no zone, or not from 0 to 1)")
        y0 = float(np.sum(dd[keep] * mid[keep]) / total)
        var = float(np.sum(dd[keep] * ((mid[keep] - y0) ** 2 - box[keep])) / total)
        if not (y.min() <= y0 <= y.max() and 0 < var and np.sqrt(var) <= span):
            return (f"zone outside the profile (y0 = {y0:.3g}, w² = {var:.3g}, "
                    f"range [{y.min():.3g}, {y.max():.3g}])")
        new = allowed & (np.abs(mid - y0) <= window * np.sqrt(var))
        if rep == 3 or np.array_equal(new, keep):
            break
        keep = new
    return y0, var, keep, total


def _quiet_span(y, d, sd, window, b2, edge_noise=EDGE_NOISE):
    """The differences the moment window may use (mask, shape (n − 1,)): all but the noisy
    ends of the sorted profile ``y, d`` with standard errors ``sd``.

    Measured on the erf fit of the profile (:func:`fit_erf`, weights from ``sd`` floored at
    its median) taken noise-free, so that the noise of ``d`` decides nothing but through
    ``sd``: its moments are taken as :func:`fit_width` takes them (``window``, tail
    completion, ``b2 = b²/12`` removed).  An end point of the window that is noisier than
    the median point and whose error alone moves the width by more than ``edge_noise`` of
    it (``|∂w/∂D_i| sd_i / w``) is cut with all the points beyond it, the noisier end
    first, until neither end is such a point or a cut would leave the window reaching less
    than :data:`MIN_REACH` widths on a side (a cut never runs into the zone).  Nothing is
    cut when the erf fit fails or its moments do not make a width.
    """
    allowed = np.ones(y.size - 1, bool)
    if not edge_noise < np.inf or not _may_cut(y, d, sd, edge_noise):
        return allowed
    f = fit_erf(y, d, np.maximum(sd, np.median(sd)))
    if not f.ok:
        return allowed
    model = erf_profile(y, f.y0, f.w)
    typical = float(np.median(sd))
    here = _end_noise(y, model, sd, window, b2, allowed)
    while here is not None:
        rel, used = here
        rel = np.where(sd[[used[0], used[-1] + 1]] > typical, rel, 0.0)  # noisier than most
        if not rel.max() > edge_noise:
            break
        trial = allowed.copy()
        if rel[0] >= rel[1]:
            trial[: used[0] + 1] = False
        else:
            trial[used[-1]:] = False
        here = _end_noise(y, model, sd, window, b2, trial)
        if here is not None:
            allowed = trial
    return allowed


def _may_cut(y, d, sd, edge_noise):
    """False when :func:`_quiet_span` can cut nothing, decided without the erf fit (the fit
    costs 10-20 times the moments; most profiles, a straight cell's and the band model's,
    have quiet ends and need no fit).

    A cut needs a point noisier than the median point, at least :data:`MIN_REACH` widths
    from the centre (a cut never runs closer), whose error moves the width by more than
    ``edge_noise``; to first order that move is ``|(y − y0)² − w²| sd / (2 w²)`` for the
    noise-free unit rise the rule measures on.  The screen locates the zone on the
    isotonic (monotone, weighted by ``1/sd²``) fit of the profile, which noisy points barely
    move (``scipy.optimize.isotonic_regression``; the moments of noisy data do not locate
    it): ``y0`` and ``w`` from its crossings of 0.5 and of 0.16/0.84.  It passes a point
    from 0.75 of the reach with twice the bound ``((y − y0)² + w²) sd / w²``, so that every
    profile the rule could cut is fitted (``splitbottom bench estimator`` and ``--cylinder``
    give the same rows with and without the screen).  True when the crossings are not
    found.
    """

    noisy = sd > np.median(sd)
    if not noisy.any():
        return False
    wgt = 1.0 / np.maximum(sd, max(float(np.min(sd[sd > 0], initial=1.0)), 1e-12)) ** 2
    iso = isotonic_regression(d, weights=wgt).x
    if not (iso[0] < 0.16 and iso[-1] > 0.84):
        return True
    lo, mid, hi = (float(np.interp(q, iso, y)) for q in (0.16, 0.5, 0.84))
    w = 0.5 * (hi - lo)
    if not w > 0:
        return True
    far = np.abs(y - mid) >= 0.75 * MIN_REACH * w
    lever = ((y - mid) ** 2 / w**2 + 1.0) * sd
    return bool(np.any(far & noisy & (lever > edge_noise)))


def _end_noise(y, model, sd, window, b2, allowed):
    """For the moments of the noise-free ``model`` within ``allowed``: the relative change
    of the width by the errors ``sd`` of the two end points of the window (shape (2,)) and
    the differences used; None when the moments make no width or do not reach
    :data:`MIN_REACH` widths on a side."""
    mom = _moments(y, model, window, allowed)
    if isinstance(mom, str):
        return None
    y0_t, var_t, keep, total = mom
    used = np.flatnonzero(keep)
    lo, hi = y[used[0]], y[used[-1] + 1]
    y0, var = _complete_tails(y0_t, var_t, lo, hi)
    if not (var - b2 > 0 and min(y0 - lo, hi - y0) >= MIN_REACH * np.sqrt(var)):
        return None
    var -= b2
    g_var = _completed_gradients(y, keep, y0_t, var_t, total, lo, hi)[1]
    ends = [used[0], used[-1] + 1]
    return np.abs(g_var[ends]) * sd[ends] / (2.0 * var), used  # |dw| / w, w = sqrt(var)


def _complete_tails(mean_t, var_t, lo, hi):
    """Mean and variance of a Gaussian whose part on ``[lo, hi]`` has the moments given.

    The moments of dD/dy measured on ``[lo, hi]`` miss its tails; a Gaussian (the erf
    profile) truncated to ``[lo, hi]`` has mean ``μ + σ (φ(a) − φ(b))/Z`` and variance
    ``σ² (1 + (a φ(a) − b φ(b))/Z − ((φ(a) − φ(b))/Z)²)``, ``a, b = (lo − μ)/σ, (hi − μ)/σ``,
    ``Z = Φ(b) − Φ(a)``; this inverts them by fixed-point iteration.  The correction is
    1.4 % of w at a span of 3 w on both sides and 10⁻⁸ beyond 6 w; NaN when it does not
    converge.
    """
    mu, sd = float(mean_t), float(np.sqrt(var_t))
    for _ in range(50):
        a, b = (lo - mu) / sd, (hi - mu) / sd
        z = float(ndtr(b) - ndtr(a))
        if not z > 0.5:
            return mu, float("nan")
        pa, pb = math.exp(-0.5 * a * a) / SQRT_2PI, math.exp(-0.5 * b * b) / SQRT_2PI
        shift = (pa - pb) / z
        factor = 1.0 + (a * pa - b * pb) / z - shift * shift
        new_sd = np.sqrt(var_t / factor)
        new_mu = mean_t - new_sd * shift
        done = abs(new_sd - sd) < 1e-12 * sd and abs(new_mu - mu) < 1e-12 * sd
        mu, sd = new_mu, new_sd
        if done:
            return float(mu), float(sd * sd)
    return float(mu), float("nan")


def _completion_jacobian(mean_t, var_t, lo, hi):
    """Derivatives of :func:`_complete_tails` (central differences), rows (mean, var)."""
    jac = np.eye(2)
    steps = (1e-6 * np.sqrt(var_t), 1e-6 * var_t)
    for j, h in enumerate(steps):
        up = np.array(_complete_tails(mean_t + (h if j == 0 else 0.0),
                                      var_t + (h if j == 1 else 0.0), lo, hi))
        dn = np.array(_complete_tails(mean_t - (h if j == 0 else 0.0),
                                      var_t - (h if j == 1 else 0.0), lo, hi))
        if np.all(np.isfinite(up)) and np.all(np.isfinite(dn)):
            jac[:, j] = (up - dn) / (2.0 * h)
    return jac


def _moment_gradients(y, keep, y0, var, total):
    """Derivatives of the variance and the mean of dD/dy with respect to each point of D."""
    mid = 0.5 * (y[1:] + y[:-1])
    box = np.diff(y) ** 2 / 12.0
    g_dd = np.where(keep, ((mid - y0) ** 2 - box - var) / total, 0.0)
    m_dd = np.where(keep, (mid - y0) / total, 0.0)
    g_var = np.zeros(y.size)
    g_y0 = np.zeros(y.size)
    g_var[1:] += g_dd
    g_var[:-1] -= g_dd
    g_y0[1:] += m_dd
    g_y0[:-1] -= m_dd
    return g_var, g_y0


def _cut_note(y, allowed, edge_noise):
    """The end of a failure's reason that names the window's cut at noisy ends."""
    idx = np.flatnonzero(allowed)
    if idx.size == 0:
        return "; every point was cut as a noisy end"
    return (f"; the window was cut at noisy ends to [{y[idx[0]]:.3g}, {y[idx[-1] + 1]:.3g}] "
            f"(edge_noise = {edge_noise:g})")


def _completed_gradients(y, keep, y0_t, var_t, total, lo, hi):
    """Derivatives of the mean and the variance of dD/dy, tails completed on ``[lo, hi]``
    (:func:`_complete_tails`), with respect to each point of D."""
    g_var_t, g_y0_t = _moment_gradients(y, keep, y0_t, var_t, total)
    jac = _completion_jacobian(y0_t, var_t, lo, hi)  # d(y0, var)/d(y0_t, var_t)
    return (jac[0, 0] * g_y0_t + jac[0, 1] * g_var_t,
            jac[1, 0] * g_y0_t + jac[1, 1] * g_var_t)


def _check_bin(b) -> float:
    b = float(b)
    if not (np.isfinite(b) and b >= 0):
        raise ValueError(f"fit_width: bin_width must be a finite width >= 0, got {b}")
    return b
