"""Ensemble statistics of observables and the tests a regression check applies.

Each observable of a case is summarised over the realizations of an ensemble by its mean,
sample standard deviation (``ddof = 1``) and the number ``n`` of realizations where it was
measured (finite).  A check compares a baseline summary with the check's summary:

Student's two-sample t-test (pooled variance; ``n_b + n_c >= 3``, one of them ``>= 2``)
    ``t = (m_c - m_b) / (s_p sqrt(1/n_b + 1/n_c))`` with the pooled variance
    ``s_p² = ((n_b - 1) s_b² + (n_c - 1) s_c²) / (n_b + n_c - 2)`` and ``n_b + n_c - 2``
    degrees of freedom (:func:`scipy.stats.ttest_ind_from_stats`).  The tolerance comes from
    both ensembles' spreads.  Under the null hypothesis of a check — the same case, other
    seeds — both ensembles have the same variance, and this test is exact for normal scatter,
    whereas Welch's test with 2 check realizations flags 2.5 times the stated family-wise rate
    (measured in ``tests/analysis/regress/test_regress_stats.py``).  With one check realization
    it is the prediction interval of one more realization of the baseline.
Exact (observables fixed by the case, :data:`EXACT`: the grain count, the lost grains)
    equal means pass (p = 1), different means fail (p = 0) (when one varies between
    realizations, it is tested as the others are).
Fisher (another observable without spread on either side)
    e.g. the settle time when every realization stops at the same check: the realizations
    equal to the baseline's constant value against those that are not,
    Fisher's exact test on the 2×2 table (:func:`scipy.stats.fisher_exact`): a constant that
    changed is flagged only when enough realizations say so (``1 / C(n_b + n_c, n_c)``).

Power
    For an observable with spread, :func:`detectable_change` is the smallest shift of its mean
    that the Student test flags with probability :data:`POWER_LEVEL` at the level ``alpha / m``
    (``m`` tested observables: the first step of Holm, so a conservative bound for one changed
    observable among unchanged ones), when both ensembles scatter with the baseline's standard
    deviation: ``delta = lambda * s_b * sqrt(1/n_b + 1/n_c)``, where the noncentral t
    distribution with ``n_b + n_c - 2`` degrees of freedom and noncentrality ``lambda`` exceeds
    the two-sided critical value with that probability (:func:`power`).  An exactly compared
    observable detects any change; a constant one (Fisher) only a change in every check
    realization, and only when ``1 / C(n_b + n_c, n_c) <= alpha / m``.

The two-sided p-values of all observables of a check (every case of the baseline) are then
Holm-corrected (:func:`holm`, written out below: scipy has no Holm step-down and statsmodels is
not a dependency), so that the probability of flagging at least one observable when nothing
changed (the family-wise false-alarm rate) is at most ``alpha``.  The t-tests assume roughly
normal realization-to-realization scatter; ``splitbottom bench regress`` and ``splitbottom
bench regress_power`` measure the actual false-alarm rate (per observable, on DEM).

Spread
    For every Student row with spread on both sides, :func:`spread_p` is the one-sided F-test
    p-value of "the check's variance exceeds the baseline's" (``F = s_c² / s_b²`` with
    ``(n_c - 1, n_b - 1)`` degrees of freedom).  Below :data:`SPREAD_P` the check notes that
    the baseline's spread is implausibly small against the check's: the t-test, its α and its
    stated power assume one normal scatter, which a bimodal observable breaks (w_s of
    ``tiny_spheres_straight`` looked bimodal over 9 seeds, but not over 19: Shapiro-Wilk
    p = 0.0096 -> 0.165, see :doc:`/dem/regress`).  Under normal scatter a note appears for a
    fraction :data:`SPREAD_P` of the observables (tested).  It cannot see two ensembles that
    each fall into one mode with a small spread: that looks like a shift of the mean.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize, stats

from splitbase.errors import InputError

__all__ = ["EXACT", "KEY_EFFECTS", "POWER_LEVEL", "SPREAD_P", "Comparison", "Summary",
           "compare", "detectable_change", "holm", "power", "spread_p", "state_power",
           "summarise"]

#: relative tolerance under which two zero-spread means count as equal
EXACT_RTOL = 1e-9
#: observables the case determines exactly: any change is a regression
EXACT = frozenset({"n_grains", "lost_grains"})
#: the power a check states its detectable changes at
POWER_LEVEL = 0.8
#: key observables of a case and the relative change of each that a check should detect with
#: :data:`POWER_LEVEL` (a warning otherwise; ``require_power`` makes it a failure): the
#: stationary zone width and the drive's load by 10 %, the sheared bulk packing fraction by 1 %
#: (its realization-to-realization spread is ~0.3 %, a 1 % change is a large one)
KEY_EFFECTS = {"w_s": 0.10, "drive_force": 0.10, "drive_torque": 0.10,
               "phi_bulk_sheared": 0.01}
#: one-sided F-test p-value under which a check notes that the baseline's spread is
#: implausibly small against the check's (:func:`spread_p`)
SPREAD_P = 0.01


@dataclass(frozen=True)
class Summary:
    """Mean, sample standard deviation (ddof 1; 0 for n = 1) and count of the finite values."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Summary:
        v = np.asarray([x for x in values if x is not None], dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return cls(math.nan, math.nan, 0)
        return cls(float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0, int(v.size))

    def to_dict(self) -> dict:
        return asdict(self)


def summarise(rows: Sequence[Mapping[str, float]]) -> dict[str, Summary]:
    """``{observable: Summary}`` over realizations (``rows``: one mapping per realization)."""
    names = sorted({k for r in rows for k in r})
    return {k: Summary.of(r.get(k, math.nan) for r in rows) for k in names}


@dataclass
class Comparison:
    """One observable of one case compared: the row of the check's table.

    ``z`` is the difference in units of its error (``(now - baseline) / se``; ±inf for a
    different zero-spread value), ``p`` the two-sided p-value, ``p_holm`` the Holm-adjusted
    p-value, ``verdict`` ``ok``, ``REGRESSION`` or ``untested`` (with ``note``).
    """

    case: str
    observable: str
    unit: str
    baseline: Summary
    now: Summary
    test: str
    z: float
    p: float
    p_holm: float = math.nan
    verdict: str = "untested"
    note: str = ""
    #: the smallest change flagged with :data:`POWER_LEVEL` (unit of the observable; 0: any
    #: change, NaN: none) at this check's sizes and alpha
    detectable: float = math.nan
    #: key observables (:data:`KEY_EFFECTS`): the power for the stated relative change
    key_effect: float = math.nan
    key_power: float = math.nan
    #: one-sided F-test p-value of a check's spread above the baseline's (:func:`spread_p`)
    spread_p: float = math.nan

    @property
    def spread_suspect(self) -> bool:
        """The baseline's spread is implausibly small against the check's (``spread_p <
        SPREAD_P``): the stated α and power are not to be trusted for this row."""
        return self.spread_p < SPREAD_P

    @property
    def difference(self) -> float:
        return self.now.mean - self.baseline.mean

    @property
    def detectable_relative(self) -> float:
        """:attr:`detectable` over the baseline's mean (NaN for a zero mean)."""
        m = abs(self.baseline.mean)
        return self.detectable / m if m > 0 and math.isfinite(m) else math.nan

    def to_dict(self) -> dict:
        d = asdict(self)
        d["difference"] = self.difference
        d["detectable_relative"] = self.detectable_relative
        return d


def _test(b: Summary, c: Summary, exact: bool = False) -> tuple[str, float, float, str]:
    """(test, z, p, note) for a baseline and a check summary."""
    if b.n == 0 or c.n == 0:
        return "none", math.nan, math.nan, "not measured in the " + (
            "baseline" if b.n == 0 else "check")
    same = math.isclose(b.mean, c.mean, rel_tol=EXACT_RTOL, abs_tol=0.0)
    z_exact = 0.0 if same else math.copysign(math.inf, c.mean - b.mean)
    if exact and b.std == 0 and c.std == 0:  # (one that varies is tested as any other)
        return "exact", z_exact, (1.0 if same else 0.0), ""
    if b.std == 0 and c.std == 0 and (b.n >= 2 or c.n >= 2):
        if same:
            return "fisher", 0.0, 1.0, ""
        p = stats.fisher_exact([[b.n, 0], [0, c.n]]).pvalue
        return "fisher", z_exact, float(p), ""
    if b.n >= 2 or c.n >= 2:
        res = stats.ttest_ind_from_stats(c.mean, c.std, c.n, b.mean, b.std, b.n,
                                         equal_var=True)
        return "student", float(res.statistic), float(res.pvalue), ""
    return "none", math.nan, math.nan, "one realization on each side: no spread to test with"


def spread_p(b: Summary, c: Summary) -> float:
    """One-sided F-test p-value of the check's variance exceeding the baseline's:
    ``P(F >= s_c² / s_b²)`` for F with ``(n_c - 1, n_b - 1)`` degrees of freedom (NaN without
    spread on both sides or with fewer than 2 realizations on one)."""
    if b.n < 2 or c.n < 2 or not (b.std > 0 and c.std > 0):
        return math.nan
    return float(stats.f.sf((c.std / b.std) ** 2, c.n - 1, b.n - 1))


def power(delta: float, sigma: float, n_b: int, n_c: int, alpha: float, m: int = 1) -> float:
    """Probability that the two-sided pooled Student test at level ``alpha / m`` flags a shift
    ``delta`` of the mean, both ensembles normal with standard deviation ``sigma``.

    Parameters
    ----------
    delta : float
        The true change of the mean.
    sigma : float
        The realization-to-realization standard deviation (``> 0``).
    n_b, n_c : int
        Baseline and check realizations (``n_b + n_c >= 3``).
    alpha : float
        Family-wise rate; ``m`` the number of tests it is shared by (Bonferroni, Holm's first
        step).

    Returns
    -------
    float
        The power (NaN when it is not defined: no spread, too few realizations).
    """
    df = n_b + n_c - 2
    if df < 1 or not sigma > 0 or not math.isfinite(sigma):
        return math.nan
    lam = abs(delta) / (sigma * math.sqrt(1 / n_b + 1 / n_c))
    return _two_sided(stats.t.isf(alpha / (2 * m), df), df, lam)


def _two_sided(tc: float, df: int, lam: float) -> float:
    """P(|T| > tc) for T noncentral t (df, lam >= 0).  scipy's ``nct.cdf`` of the far tail
    returns NaN for large ``lam`` (scipy 1.x); that tail is below 1e-12 there: taken as 0."""
    lower = stats.nct.cdf(-tc, df, lam)
    return float(stats.nct.sf(tc, df, lam) + (0.0 if math.isnan(lower) else lower))


def detectable_change(sigma: float, n_b: int, n_c: int, alpha: float, m: int = 1,
                      level: float = POWER_LEVEL) -> float:
    """The smallest shift of the mean that :func:`power` flags with probability ``level``.

    Returns
    -------
    float
        ``delta > 0`` in the observable's unit (NaN when the power is not defined).
    """
    if not 0.0 < level < 1.0:
        raise InputError(f"expected a probability in (0, 1), got {level!r}", "power")
    df = n_b + n_c - 2
    if df < 1 or not sigma > 0 or not math.isfinite(sigma):
        return math.nan
    se = sigma * math.sqrt(1 / n_b + 1 / n_c)
    tc = stats.t.isf(alpha / (2 * m), df)

    def gap(lam: float) -> float:
        return _two_sided(tc, df, lam) - level

    hi = max(2 * tc, 1.0)
    while gap(hi) < 0:  # the power grows with the noncentrality: widen until it brackets
        hi *= 2
    return float(optimize.brentq(gap, 0.0, hi, xtol=1e-10, rtol=1e-10)) * se


def _detectable(test: str, b: Summary, n_c: int, alpha: float, m: int) -> float:
    """The detectable change of a row by its test (0: any change; NaN: none, or untested)."""
    if test == "exact":
        return 0.0
    if test == "fisher":
        return 0.0 if 1 / math.comb(b.n + n_c, n_c) <= alpha / m else math.nan
    if test == "student":
        return detectable_change(b.std, b.n, n_c, alpha, m)
    return math.nan


def holm(p: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaN entries are left out and stay NaN).

    ``p_(i) -> max_{j <= i} min(1, (m - j + 1) p_(j))`` over the sorted p-values; rejecting
    where the adjusted value is ``<= alpha`` controls the family-wise error rate at ``alpha``
    for any dependence between the tests (Holm 1979).
    """
    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    adj = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adj)
    return out


def compare(baseline: Mapping[str, Mapping[str, Summary]],
            now: Mapping[str, Mapping[str, Summary]], alpha: float = 0.01,
            units: Mapping[str, str] | None = None,
            exact: Iterable[str] = EXACT) -> list[Comparison]:
    """Compare every observable of every case; Holm-correct across all of them.

    Parameters
    ----------
    baseline, now : mapping
        ``{case: {observable: Summary}}``.  Observables of the baseline missing from the
        check are untested (and reported), extra ones of the check are ignored.
    alpha : float
        Family-wise false-alarm rate over all the tested observables, in (0, 1).
    units : mapping, optional
        ``{observable: unit}`` for the table.
    exact : iterable of str
        Observables compared exactly (default :data:`EXACT`).

    Returns
    -------
    list of Comparison
        In case, then baseline order.
    """
    if not 0.0 < alpha < 1.0:
        raise InputError(f"expected a family-wise false-alarm rate in (0, 1), got {alpha!r}",
                         "alpha")
    units = units or {}
    exact = frozenset(exact)
    rows: list[Comparison] = []
    for case, obs in baseline.items():
        cur = now.get(case, {})
        for name, b in obs.items():
            c = cur.get(name, Summary(math.nan, math.nan, 0))
            test, z, p, note = _test(b, c, name in exact)
            rows.append(Comparison(case, name, units.get(name, "?"), b, c, test, z, p,
                                   note=note,
                                   spread_p=spread_p(b, c) if test == "student" else math.nan))
    adj = holm([r.p for r in rows])
    for r, pa in zip(rows, adj, strict=True):
        r.p_holm = float(pa)
        if math.isfinite(pa):
            r.verdict = "REGRESSION" if pa <= alpha else "ok"
    return rows


def state_power(rows: Sequence[Comparison], alpha: float) -> list[Comparison]:
    """Fill every row's :attr:`~Comparison.detectable` (and the key observables' power) for
    the family of its tested rows at ``alpha``, from the baseline's spread and the check's
    count (apart from :func:`compare`: the noncentral t costs ~10 ms a row)."""
    m = max(1, sum(math.isfinite(r.p) for r in rows))
    for r in rows:
        if r.test == "none" or r.now.n == 0:
            continue
        r.detectable = _detectable(r.test, r.baseline, r.now.n, alpha, m)
        rel = KEY_EFFECTS.get(r.observable)
        if rel is not None and r.test == "student" and math.isfinite(r.baseline.mean):
            r.key_effect = rel
            r.key_power = power(rel * abs(r.baseline.mean), r.baseline.std, r.baseline.n,
                                r.now.n, alpha, m)
    return list(rows)
