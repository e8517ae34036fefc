"""Curves of an ensemble, the jackknife of any estimator over its realizations, and the
propagation of errors across independent ensembles.

An ensemble analysis (:class:`analysis.ensemble.results.EnsembleAnalysis`) holds the pooled
estimate and the pooled estimates with each realization left out (``loo``, the ones its
jackknife errors of w(γ) come from).  A claim's quantity θ is computed on the pooled curve
and on each leave-one-out curve; its error is the delete-one jackknife
``sqrt((N − 1)/N · Σ_i (θ_(i) − mean θ_(.))²)`` (:func:`splitbase.stats.jackknife`), the rule
of every other ensemble error.  Two branches of one ensemble (forward and reversed) come from
the same runs, so their leave-one-out curves are paired by realization and a quantity of both
(the reversal jump) is jackknifed jointly.  Quantities of independent ensembles (a ratio of
two materials) combine by first-order propagation (:func:`combine`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from splitbase.stats import jackknife

__all__ = ["Curve", "CurveSet", "Measured", "combine", "jackknife_measure"]


@dataclass(frozen=True)
class Curve:
    """One w(γ): strains, widths and the stationary width (widths in grain diameters);
    ``w_err`` the pointwise errors when known (the pooled curve's jackknife errors, for the
    figures only: the claims' errors come from the leave-one-out curves)."""

    gamma: np.ndarray
    w: np.ndarray
    w_s: float
    w_err: np.ndarray | None = None

    @classmethod
    def from_estimate(cls, est, d: float, layer: str = "surface", w_err=None) -> Curve:
        """The curve of a :class:`~analysis.ensemble.pool.PoolEstimate` (failed fits left
        out), widths (and ``w_err``, per pair) divided by ``d``."""
        ok = np.asarray(est.ok[layer], bool) & np.isfinite(est.w[layer]) \
            & np.isfinite(est.gamma)
        err = None if w_err is None else np.asarray(w_err, float)[ok] / d
        return cls(np.asarray(est.gamma, float)[ok], np.asarray(est.w[layer], float)[ok] / d,
                   float(est.w_s) / d, err)


@dataclass(frozen=True)
class CurveSet:
    """The pooled curve of an ensemble and its leave-one-out curves (one per realization, in
    the order of the realizations)."""

    full: Curve
    loo: list = field(default_factory=list)
    sources: tuple = ()

    @property
    def n(self) -> int:
        """Realizations."""
        return max(len(self.loo), 1)

    @classmethod
    def from_analysis(cls, result) -> CurveSet:
        """From an :class:`~analysis.ensemble.results.EnsembleAnalysis`."""
        d = result.profiles.d
        return cls(Curve.from_estimate(result.pooled, d, w_err=result.errors.w["surface"]),
                   [Curve.from_estimate(e, d) for e in result.loo],
                   tuple(result.profiles.sources))


@dataclass(frozen=True)
class Measured:
    """A claim's quantity: value ± standard error, over N realizations."""

    value: float
    err: float
    n: int = 0
    method: str = "jackknife over realizations"

    @property
    def finite(self) -> bool:
        return math.isfinite(self.value) and math.isfinite(self.err)


def jackknife_measure(fn: Callable[..., float], *sets: CurveSet) -> Measured:
    """``fn`` of the pooled curves and its jackknife error over the realizations.

    Parameters
    ----------
    fn : callable
        ``fn(curve, ...) -> float``, one :class:`Curve` per set.
    *sets : CurveSet
        Branches of one ensemble: their leave-one-out curves are paired by realization.

    Returns
    -------
    Measured
        NaN error with fewer than two realizations or a non-finite leave-one-out value.
    """
    n = {len(s.loo) for s in sets}
    if len(n) != 1:
        raise ValueError(f"the curve sets have {sorted(n)} leave-one-out curves: branches of "
                         f"one ensemble pair their realizations one to one")
    value = float(fn(*[s.full for s in sets]))
    k = n.pop()
    loo = [float(fn(*[s.loo[i] for s in sets])) for i in range(k)]
    return Measured(value, jackknife(value, loo) if k > 1 else math.nan, k)


def combine(fn: Callable[..., float], *parts: Measured, rel_step: float = 1e-6) -> Measured:
    """``fn`` of quantities of independent ensembles, its error by first-order propagation
    (central differences)."""
    x = np.array([p.value for p in parts], float)
    s = np.array([p.err for p in parts], float)
    value = float(fn(*x))
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(s)) and math.isfinite(value)):
        return Measured(value, math.nan, min(p.n for p in parts), "propagated")
    var = 0.0
    for i in range(x.size):
        h = rel_step * max(abs(x[i]), 1e-12)
        up, dn = x.copy(), x.copy()
        up[i] += h
        dn[i] -= h
        var += ((fn(*up) - fn(*dn)) / (2 * h) * s[i]) ** 2
    return Measured(value, math.sqrt(var), min(p.n for p in parts),
                    "jackknife per ensemble, propagated")
