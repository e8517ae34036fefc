"""The paper's model results (section "Model results"), measured with this implementation.

:func:`reproduce` runs the cases below, writes PNG + CSV per part and returns a
:class:`Report` whose numbers are the measured ones (nothing is hard-coded from the paper;
the paper's values only appear as labelled reference lines and in the comparison table).

.. rubric:: Parts

size
    w/w_stationary vs γ for P_p = G(1.5, 0.85), P_r = G(0.8, 0.2) at several H̃, the collapse
    w* = w̃/H̃^α, γ* = γ/H̃^β, and the fitted exponents: α from a log-log fit of the stationary
    width w_s(H̃); β three ways: the β minimising the spread of the w/w_s(γ/H̃^β) curves
    (:func:`collapse_beta`), a log-log fit of the decay strain γ_c (:func:`curve_features`),
    and of the position γ_min of the minimum when there is one.  The exponent ν of the decay
    *event count* n_c ∝ H̃^ν is reported too, because it fixes β for any other strain
    definition (e.g. the nominal strain nδ/H̃ has β = ν − 1).
    Run lengths grow as T ∝ H̃^1.6 so that every height ends at about the same γ/H̃ (the
    paper's β = 1 and α = 0.6 assumed only for choosing T).
same
    The same with P_p = P_r = G(0.8, 0.2): no minimum expected.
ratio
    Fixed σ_r/m_r (0.5 and 0.25) for several m_r (P_p = G(1.5, 0.85)).
mr
    P_p = G(0.8, 0.7), P_r = G(m_r, 0.7) for several m_r.
snapshots, mu, bulk
    One large run (H̃ = 100 in the full mode) with P_p = G(1.5, 0.85), P_r = G(0.8, 0.2):
    μ_eff snapshots at γ ≈ 0, 0.5, 2.5 and the end; the stationary mean and standard deviation of
    μ_eff inside the zone; the bulk zone profile w(z)/w_top against the quarter circle.

.. rubric:: Errors

Every case is run as ``K`` independent sub-ensembles (seeds ``seed + k``); the curves use
their sum (exactly one ensemble of all realizations) and every derived number gets a
delete-one jackknife error over the sub-ensembles.  Exponent errors are jackknife errors
of the whole fit; the table also gives the fit's own standard error (scatter about the power
law).
"""

from analysis.band.reproduce.cases import CaseResult
from analysis.band.reproduce.curves import collapse_beta, curve_features
from analysis.band.reproduce.driver import reproduce, reproduce_one
from analysis.band.reproduce.scales import (
    FULL,
    FULL_NEIGHBOURS,
    G_PREP,
    G_REFR,
    PAPER,
    PARTS,
    QUICK,
    QUICK_NEIGHBOURS,
    REFRESH_DIRS,
    SCALES,
    TRANSIENT_EXCESS,
    Report,
    Scale,
)
from analysis.band.stats import power_law_fit

__all__ = [
    "CaseResult",
    "FULL",
    "FULL_NEIGHBOURS",
    "G_PREP",
    "G_REFR",
    "PAPER",
    "PARTS",
    "QUICK",
    "QUICK_NEIGHBOURS",
    "REFRESH_DIRS",
    "Report",
    "SCALES",
    "Scale",
    "TRANSIENT_EXCESS",
    "collapse_beta",
    "curve_features",
    "power_law_fit",
    "reproduce",
    "reproduce_one",
]
