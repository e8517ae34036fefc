"""The χ²/dof rule at few realizations: false refusals of a correct model, and power.

Synthetic targets as the DEM gives them (:mod:`analysis.calibration.synthetic`): N
realizations of a band-model truth, each times ``1 + ε`` with ε Gaussian AR(1) along γ
(lag-1 correlation 0.14 as measured between the demo's realizations, relative scatter falling
from 20 % to 10 % over the curve), pooled by :func:`~analysis.calibration.target.mean_pool`
(``w_err`` the standard error over realizations: the jackknife of a mean).  The χ² is the
objective's (:class:`~analysis.calibration.objective._Objective`) at the truth itself, with
``dof = n − 4`` as in a fit of H̃, σ_r/m_r, s and the stationary width.

Printed by ``python -m tests.analysis.calibration.test_chi2_null`` (from the repository root
with ``PYTHONPATH=.``): median χ²/dof and the fraction above the rule's 3, per-point errors
(``half = 0``, the old χ²) against pooled ones, at N = 4 and 8, and the power against a model
whose transient has half the true amplitude.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.calibration import CalibrationConfig
from analysis.calibration.model import ModelCurve
from analysis.calibration.objective import POOL_HALF, _Objective, pooled_variance
from analysis.calibration.synthetic import NoiseModel
from analysis.calibration.target import mean_pool
from tests.support import naive
from tests.support.injected_curve import injected_curve

GAMMA = np.linspace(0.05, 1.5, 58)  # model strain: the transient fills the first half
N_PAR = 4
MAX_RED = CalibrationConfig().max_chi2_red
N_TARGETS = 400


def _truth() -> np.ndarray:
    return injected_curve(5, 0.33, 3.0, GAMMA, 0.0, seed=0)["w"].to_numpy(float)


def _noise() -> NoiseModel:
    return NoiseModel(gamma=GAMMA, rel_sd=np.linspace(0.20, 0.10, GAMMA.size), lag1=0.14)


def _curve(w: np.ndarray) -> ModelCurve:
    """A model curve equal to ``w`` (in d, w̃_s = 1) with no model error."""
    z = np.zeros_like(w)
    return ModelCurve(params={}, seed=0, gamma=GAMMA.copy(), w=w.copy(), w_err=z, w_s=1.0,
                      w_s_err=0.0, stationary_ok=True, gamma_end=float(GAMMA[-1]))


def _targets(n_real: int, n: int = N_TARGETS, seed: int = 7):
    w_true, noise = _truth(), _noise()
    rng = np.random.default_rng([seed, n_real])
    for _ in range(n):
        eps = noise.draw(rng, n_real)
        yield mean_pool([pd.DataFrame({"gamma": GAMMA, "w": w_true * (1 + e)}) for e in eps])


def _red_null(n_real: int, half: int, n: int = N_TARGETS) -> np.ndarray:
    """χ²/dof at the truth over ``n`` targets, variance pooled over ``half``."""
    w_true = _truth()
    dof = GAMMA.size - N_PAR
    return np.array([np.sum((t["w"].to_numpy() - w_true) ** 2
                            / pooled_variance(t["w_err"].to_numpy(), t["w"].to_numpy(), half)) / dof
                     for t in _targets(n_real, n)])


def _tail(g: np.ndarray) -> np.ndarray:
    """The last third of the γ range, where the calibration measures w_s."""
    return g >= g.min() + (2.0 / 3.0) * (g.max() - g.min())


def _objective(data) -> _Objective:
    """The calibration's objective on ``data``, w_s measured as the calibration measures it
    (the mean w over the tail) and the model normalised there."""
    cfg = CalibrationConfig.quick()
    g = data["gamma"].to_numpy(float)
    return _Objective(data, float(data["w"][_tail(g)].mean()), cfg, None, None)


def _red_wrong(n_real: int, keep: float, n: int = 200) -> np.ndarray:
    """χ²/dof (profiled over the strain scale) of a model whose transient has ``keep`` times
    the true amplitude, through the objective with its pooled errors."""
    w_true = _truth()
    ws = float(w_true[-1])
    wrong = _curve(ws - keep * (ws - w_true))
    dof = GAMMA.size - N_PAR
    return np.array([_objective(t).profile(wrong)[0] / dof for t in _targets(n_real, n)])


def _binom_max(n: int, p: float, alpha: float = 1e-3) -> int:
    """The largest count of ``Binomial(n, p)`` not exceeded with probability 1 − alpha."""
    return int(stats.binom.ppf(1 - alpha, n, p))


def test_objective_uses_the_pooled_variance():
    t = next(_targets(4, 1))
    w_true = _truth()
    obj = _objective(t)
    w = t["w"].to_numpy()
    tail = _tail(GAMMA)
    model = w[tail].mean() * w_true / w_true[tail].mean()  # normalised where w_s is measured
    want = np.sum((w - model) ** 2 / pooled_variance(t["w_err"].to_numpy(), w))
    assert obj.chi2_at(_curve(w_true), 1.0) == pytest.approx(want, rel=1e-12)
    per_point = np.sum((t["w"].to_numpy() - w_true) ** 2 / t["w_err"].to_numpy() ** 2)
    assert not math.isclose(want, per_point, rel_tol=1e-3)


def test_pooled_variance_is_the_running_mean():
    """Relative variance averaged over the window, times the window's mean w, squared."""
    w = np.array([1.0, 2.0, 4.0, 4.0, 2.0])
    e = 0.1 * w * np.array([1.0, 2.0, 1.0, 3.0, 1.0])
    v = pooled_variance(e, w, 1)
    assert v[0] == pytest.approx(0.01 * (1 + 4) / 2 * 1.5 ** 2)
    assert v[3] == pytest.approx(0.01 * (1 + 9 + 1) / 3 * (10 / 3) ** 2)
    assert np.array_equal(pooled_variance(e, w, 0), e ** 2)
    rng = np.random.default_rng(3)
    w, e = 1 + rng.random(23), 0.1 * rng.random(23)
    for half in (1, 5):
        np.testing.assert_allclose(pooled_variance(e, w, half), naive.pooled_variance(e, w, half),
                                   rtol=1e-12)
    with pytest.raises(ValueError, match="half"):
        pooled_variance(e, w, -1)


@pytest.mark.parametrize("n_real", [4, 8])
def test_false_refusal_rate_of_a_correct_model(n_real):
    """A correct model is refused (χ²/dof > 3) in at most 1 % of targets: the count among
    400 stays below Binomial(400, 0.01)'s 99.9th percentile (11); the per-point errors (the
    old χ²) are refused far more often at N = 4 (measured 37 %), which the test also
    checks so that it cannot pass by a χ² that ignores the errors."""
    red = _red_null(n_real, POOL_HALF)
    assert np.sum(red > MAX_RED) <= _binom_max(N_TARGETS, 0.01)
    # pooled variance ≈ (2·POOL_HALF + 1)(N − 1) dof: E[χ²/dof] ≈ n/dof · k/(k − 2)
    k = (2 * POOL_HALF + 1) * (n_real - 1)
    expect = GAMMA.size / (GAMMA.size - N_PAR) * k / (k - 2)
    assert abs(np.median(red) - expect) < 0.15
    if n_real == 4:
        # 100 targets: P(≤ 20 refusals | p = 0.37) ≈ 1e-4
        old = _red_null(n_real, 0, 100)
        assert np.mean(old > MAX_RED) > 0.2


@pytest.mark.parametrize(("n_real", "power"), [(4, 0.6), (8, 0.95)])
def test_a_wrong_shape_is_still_refused(n_real, power):
    """A model without the transient (its stationary width throughout; the true transient is
    +40 % of w at the start) is refused with a power of at least 60 % at N = 4 and 95 % at
    N = 8 (measured 72 % and 100 %): the refusals among 200 targets stay above Binomial(200,
    power)'s 0.1th percentile.  A model with half the true transient is *not* refused by
    χ²/dof > 3 (measured 1 % at N = 4, 4 % at N = 8: ``_report``): at this noise the rule
    catches gross misfits only."""
    red = _red_wrong(n_real, 0.0)
    assert np.sum(red > MAX_RED) >= int(stats.binom.ppf(1e-3, 200, power))


def _report() -> None:
    for n_real in (4, 8):
        for half, name in ((0, "per-point"), (POOL_HALF, f"pooled (half = {POOL_HALF})")):
            red = _red_null(n_real, half)
            print(f"N = {n_real}, {name:>18}: median χ²/dof = {np.median(red):.2f}, "
                  f"99th percentile {np.percentile(red, 99):.2f}, "
                  f"fraction > {MAX_RED:g}: {np.mean(red > MAX_RED):.3f} ({N_TARGETS} targets)")
        for keep in (0.5, 0.0):
            w = _red_wrong(n_real, keep)
            print(f"N = {n_real}, wrong shape ({keep:g} × the transient): median χ²/dof = "
                  f"{np.median(w):.2f}, refused {np.mean(w > MAX_RED):.3f} (200 targets)")


if __name__ == "__main__":
    _report()
