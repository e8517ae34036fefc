"""The posterior over the cached evaluations, and injection–recovery coverage (the quick
variant of ``splitbottom bench calibration``).

The coverage tests calibrate synthetic targets (:mod:`analysis.calibration.synthetic`) on a
γ grid like the demo ensemble's (59 points, γ = 0.013..2.52, 4 realizations, H = 15.6 d)
with the scatter between realizations measured there (``splitbottom bench calibration``
prints it: RMS 0.207 of w, lag-1 correlation 0.12; constant here so the test needs no DEM
ensemble), and check that the 68 % intervals contain the injected values as often as a
binomial with p = 0.68 allows (the central 99 % band, Bonferroni over the parameters).
"""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import CalibrationConfig, ModelCache, calibrate, model_curve
from analysis.calibration.coverage import baseline_intervals, binomial_band, coverage_table, covers
from analysis.calibration.model import _band_params
from analysis.calibration.objective import POOL_HALF, _Objective
from analysis.calibration.posterior import _chi2_grid_1d, posterior
from analysis.calibration.synthetic import Injection, NoiseModel, synthetic_target
from tests.support import naive

DEMO_NOISE = NoiseModel(gamma=np.linspace(0.0131, 2.52, 59), rel_sd=np.full(59, 0.207),
                        lag1=0.12, source="demo ensemble's measured scatter")


def test_interpolated_chi2_matches_the_naive_reference():
    cfg = CalibrationConfig(R=16, gamma_min=0.0)
    curves = [model_curve({**_band_params(cfg, 4, r, 0.0, 2.0), "R": 16}, 5, 2.0)
              for r in (0.2, 0.4)]
    g = np.linspace(0.05, 2.0, 17)
    rng = np.random.default_rng(1)
    data = pd.DataFrame({"gamma": g, "w": 3.0 * (1 + 0.1 * rng.standard_normal(g.size)),
                         "w_err": np.full(g.size, 0.2), "gamma_err": np.full(g.size, 0.01)})
    obj = _Objective(data, 3.0, cfg, None, None)
    # the χ²'s data error is the pooled one (objective.pooled_variance)
    err = np.sqrt(naive.pooled_variance(list(data["w_err"]), list(data["w"]), POOL_HALF))
    ratios = np.array([0.2, 0.27, 0.31, 0.4])
    scales = np.array([0.5, 0.9, 1.7])
    c2, _, _ = _chi2_grid_1d(obj, [(0.2, 0.0, curves[0]), (0.4, 0.0, curves[1])], ratios,
                             scales)
    for i, r in enumerate(ratios):
        for j, s in enumerate(scales):
            ref = naive.interpolated_chi2(*curves, (r - 0.2) / 0.2, s, g, data["w"],
                                          err, data["gamma_err"], 3.0, g_tail=obj.g_tail)
            assert c2[i, j] == pytest.approx(ref, rel=1e-9)


def test_coverage_statistics_count_by_hand():
    iv = {"best": 1.0, "lo68": 0.9, "hi68": 1.1, "lo95": 0.8, "hi95": 1.2,
          "one_sided": None, "identifiable": True}
    assert covers(iv, 1.1, 68) and not covers(iv, 1.15, 68) and covers(iv, 1.15, 95)
    recs = [{"injection": {"a_d": t, "ratio": t, "H_tilde": t, "strain_scale": t},
             "baseline": {k: iv for k in ("a_d", "ratio", "H_tilde", "strain_scale")}}
            for t in (1.0, 1.05, 1.15, 1.3)]
    row = coverage_table(recs, "baseline")[0]
    assert row["cov68"] == 0.5 and row["cov95"] == 0.75
    assert row["cov68_err"] == pytest.approx(math.sqrt(0.25 / 4))
    assert row["bias"] == pytest.approx(np.mean([0.0, -0.05, -0.15, -0.3]))
    lo, hi = binomial_band(0.68, 50)
    assert 0.45 < lo < 0.6 and 0.78 < hi < 0.9


def _injections(n):
    """H̃ = 4 and 5 (cheap lattices), σ_r/m_r 0.25-0.4, s 0.7-1.2."""
    rng = np.random.default_rng(2027)
    return [Injection(int(rng.choice([4, 5])), float(rng.uniform(0.25, 0.4)),
                      float(rng.uniform(0.7, 1.2)), 15.6) for _ in range(n)]


@pytest.fixture(scope="module")
def injected(tmp_path_factory):
    """Records of 8 calibrations at R = 64 (a quick grid): intervals of the profile,
    the posterior's and the old single-lattice errors."""
    cache = tmp_path_factory.mktemp("cache")
    cfg = CalibrationConfig(R=64, n_grid=7, H_tilde_range=(3, 10), n_seed_boot=2, n_boot=10,
                            gamma_min=0.05, allow_unreliable=True)
    recs = []
    for i, inj in enumerate(_injections(8)):
        tg = synthetic_target(inj, DEMO_NOISE, 4, 500 + i, cfg, R_truth=1024,
                              cache=ModelCache(cache))
        res = calibrate(tg, inj.height_d, config=cfg, cache_dir=cache)
        recs.append({"injection": inj.to_dict(), "intervals": res.intervals,
                     "posterior": posterior(res, tg, cfg, cache).intervals,
                     "baseline": baseline_intervals(res)})
    return recs


def _check(recs, key):
    names = ("ratio", "H_tilde", "strain_scale")
    lo, hi = binomial_band(0.68, len(recs), prob=1 - 0.01 / len(names))
    rows = coverage_table(recs, key)
    got = {r["parameter"]: r["cov68"] for r in rows}
    bad = {k: got[k] for k in names if not lo <= got[k] <= hi}
    table = "; ".join(f"{r['parameter']}: cov68 {r['cov68']:.2f}, cov95 {r['cov95']:.2f}, "
                      f"bias {r['rel_bias']:+.1%}" for r in rows)
    assert not bad, (f"{key}: 68 % coverage {bad} outside the binomial band [{lo}, {hi}] "
                     f"({table})")


@pytest.mark.slow
def test_profile_intervals_cover_injections(injected):
    _check(injected, "intervals")


@pytest.mark.slow
def test_posterior_intervals_cover_injections(injected):
    _check(injected, "posterior")


def test_posterior_H_tilde_is_one_sided_when_a_95_end_lies_in_an_end_cell():
    """H̃ is continuous in the posterior (a lattice stands for its ±½-row cell), so a central
    interval never ends on the range's bound exactly: a 95 % end inside the lowest (highest)
    scanned lattice's cell means the data do not exclude that end, as the profile's rule
    says of an interval reaching a bound."""
    from analysis.calibration.posterior import _one_sided_cells

    def e(lo95, lo68, hi68, hi95):
        return {"best": 0.5 * (lo68 + hi68), "lo68": lo68, "hi68": hi68, "lo95": lo95,
                "hi95": hi95, "one_sided": None, "identifiable": True}

    low = _one_sided_cells(e(3.03, 3.2, 4.4, 5.4), (3, 9))
    assert low["one_sided"] == "lower" and not low["identifiable"]
    assert low["lo95"] == 3.0 and low["lo68"] == 3.0 and low["hi95"] == 5.4
    mid = e(3.6, 4.2, 5.1, 6.0)
    assert _one_sided_cells(mid, (3, 9)) == mid
    assert _one_sided_cells(e(5.0, 6.5, 8.0, 8.7), (3, 9))["one_sided"] == "upper"
    assert _one_sided_cells(e(3.1, 4.0, 8.0, 13.8), (3, 14))["one_sided"] == "both"
