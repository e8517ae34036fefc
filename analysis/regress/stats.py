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

The two-sided p-values of all observables of a check (every case of the baseline) are then
Holm-corrected (:func:`holm`, written out below: scipy has no Holm step-down and statsmodels is
not a dependency), so that the probability of flagging at least one observable when nothing
changed (the family-wise false-alarm rate) is at most ``alpha``.  The t-tests assume roughly
normal realization-to-realization scatter; ``splitbottom bench regress`` measures the actual
false-alarm rate.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

__all__ = ["EXACT", "Comparison", "Summary", "compare", "holm", "summarise"]

#: relative tolerance under which two zero-spread means count as equal
EXACT_RTOL = 1e-9
#: observables the case determines exactly: any change is a regression
EXACT = frozenset({"n_grains", "lost_grains"})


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

    @property
    def difference(self) -> float:
        return self.now.mean - self.baseline.mean

    def to_dict(self) -> dict:
        d = asdict(self)
        d["difference"] = self.difference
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
        raise ValueError(f"alpha: expected a family-wise false-alarm rate in (0, 1), got "
                         f"{alpha!r}")
    units = units or {}
    exact = frozenset(exact)
    rows: list[Comparison] = []
    for case, obs in baseline.items():
        cur = now.get(case, {})
        for name, b in obs.items():
            c = cur.get(name, Summary(math.nan, math.nan, 0))
            test, z, p, note = _test(b, c, name in exact)
            rows.append(Comparison(case, name, units.get(name, "?"), b, c, test, z, p,
                                   note=note))
    adj = holm([r.p for r in rows])
    for r, pa in zip(rows, adj, strict=True):
        r.p_holm = float(pa)
        if math.isfinite(pa):
            r.verdict = "REGRESSION" if pa <= alpha else "ok"
    return rows
