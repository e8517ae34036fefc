"""The fluctuating band model's analysis: observables, configurations, files, figures, reproduction.

This package turns a :class:`bandmodel.BandResult` into the paper's observables with the
definitions shared with DEM and experiment (:func:`analysis.fit_erf`,
:func:`analysis.zone_strain`).  All lengths are in lattice units ``a`` (columns ``y = 0 .. W-1``,
rows ``z = 0 .. H-1`` with row ``z`` centred at height ``z + 1/2`` above the bottom).

.. rubric:: Definitions

Surface profile of event ``n`` (exact, from the histogram of the path's top-row column)
    ``D_n(y)`` is the fraction of realizations in which the top-row site ``y`` moved in event
    ``n``.  In the straight cell the sites right of the path (larger ``y``) move, in the
    cylindrical cell the sites on the disk side (smaller ``y``, i.e. smaller radius).  The site
    *on* the path counts ½: the path is the slip line, the site it runs through is sheared
    across its width, and counting it ½ makes ``D_n`` symmetric about the path, so the erf
    centre ``y0`` carries no ±½ bias.  With ``h_n(y)`` the histogram (``R`` realizations)::

        straight: D_n(y) = (sum_{y' < y} h_n(y') + h_n(y)/2) / R
        cylinder: D_n(y) = (sum_{y' > y} h_n(y') + h_n(y)/2) / R

    The standard error of ``D_n(y)`` (reported in the profile tables) follows from the same
    histogram (a realization contributes 1, ½ or 0); it is floored at the error of half a
    realization, ``sqrt(p(1-p)/R)`` with ``p = 1/(2R)``.
Width ``w_n``
    From :func:`analysis.erffit.fit_width` of ``D_n`` (for the cylinder of ``1 − D_n``), the
    standard deviation of dD/dy, the estimator of DEM profiles too; unit ``a`` (the paper's
    ``w̃``).  Its standard error is propagated with the exact (multinomial) covariance of the
    cumulative profile, see :func:`profile_covariance`.
Local strain
    A top-row column accumulates ``δ/a`` per event whose path ends in it; the ensemble local
    strain after ``n`` events is ``δ · (cumulative count of paths through column y) / R``.
Stationary zone ``(y0_s, w_s)``
    The erf fit of the surface profile averaged over the last :data:`STATIONARY_FRACTION` of the
    events.  The window is declared stationary when the widths fitted to its two halves differ
    by less than :data:`STATIONARY_TOLERANCE` (relative) plus three combined standard errors;
    otherwise :class:`NotStationaryWarning` is issued and ``Stationary.ok`` is False.
Strain ``γ_n``
    :func:`analysis.zone_strain` of the local strain after ``n`` events over
    ``[y0_s − w_s, y0_s + w_s]``.
Bulk profile ``w(z)``
    The same construction per row from ``bulk_hist`` (each counted path site of the row is a
    weight; a row whose path sites are spread over several columns gives the path-density
    profile), averaged over the recorded events of the stationary window.
μ_eff zone statistics
    Over the sites of the final μ_eff field with ``|y − y0(z)| ≤ w(z)``, the stationary bulk
    zone of each row; without bulk data (or when a row's bulk fit fails) the zone of each row
    is the quarter circle
    ``w(z) = w_s·sqrt(1 − (1 − z/H)²)`` centred on the straight line from the split to
    ``y0_s``.

.. rubric:: Modules

:mod:`~analysis.band.profiles`
    Exact profiles from histograms and their erf fits.
:mod:`~analysis.band.stationary`
    The stationary zone.
:mod:`~analysis.band.observables`
    :class:`BandRun` and :func:`simulate` (:func:`bandmodel.run` with the observables).
:mod:`~analysis.band.stats`
    Power-law fits, jackknife errors, region statistics.
:mod:`~analysis.band.config`, :mod:`~analysis.band.output`, :mod:`~analysis.band.plot`
    TOML run configurations, the files and the figure of one run.
:mod:`~analysis.band.reproduce`
    The paper's model results (``splitbottom band reproduce``).
"""

from analysis.band.observables import BandRun, simulate
from analysis.band.profiles import (
    profile_covariance,
    quarter_circle,
    select_events,
    surface_profile,
)
from analysis.band.stationary import (
    STATIONARY_FRACTION,
    STATIONARY_TOLERANCE,
    NotStationaryWarning,
    Stationary,
)

__all__ = [
    "BandRun",
    "NotStationaryWarning",
    "STATIONARY_FRACTION",
    "STATIONARY_TOLERANCE",
    "Stationary",
    "profile_covariance",
    "quarter_circle",
    "select_events",
    "simulate",
    "surface_profile",
]
