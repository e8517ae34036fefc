"""Ensemble pooling and its errors on synthetic ensembles (no LIGGGHTS).

- pooling any subset of realizations equals binning all their grains from scratch
  (``naive.pooled_profile``), also through the CSV files a run's analysis writes;
- one realization pooled alone gives the single-run estimator's fit;
- realizations that disagree (bins, drives, frames) are refused with a clear message;
- the jackknife error of w falls like N^-1/2 and matches the spread of independent ensembles.
"""

from __future__ import annotations

import math

import naive
import numpy as np
import pytest
import synthetic_ensemble as syn
from synthetic_ensemble import EDGES

from analysis.ensemble import (
    EnsembleAnalysis,
    EnsembleProfiles,
    estimate,
    jackknife_errors,
    read_realization,
    write_ensemble_results,
)
from analysis.ensemble.pool import RealizationTables
from analysis.observables.profiles import fit_zone

LAYERS = ("surface", "slice 0-2 d")


def _assert_equal_naive(pooled, grains, members, layer, k):
    mean, dn, de, n = naive.pooled_profile([grains[r][layer][k] for r in members], EDGES,
                                           syn.DRIVE)
    p = pooled[layer]
    np.testing.assert_array_equal(p["n"][k], n)
    np.testing.assert_allclose(p["u"][k], mean, rtol=1e-9, atol=0)
    np.testing.assert_allclose(p["D"][k], dn, rtol=1e-9, atol=0)
    np.testing.assert_allclose(p["D_err"][k], de, rtol=1e-6, atol=0)


def test_pooling_equals_the_naive_reference():
    tables, grains = syn.ensemble(1, 3, n_pairs=3, n_grains=150, layers=LAYERS)
    # a realization with fewer grains, whose grains leave the outer bins empty
    t, g = syn.realization(np.random.default_rng(7), n_pairs=3, n_grains=25, layers=LAYERS,
                           y_range=(-0.5 * syn.HALF_WIDTH, 0.6 * syn.HALF_WIDTH), source="few")
    tables.append(t)
    grains.append(g)
    ens = EnsembleProfiles.from_tables(tables)
    assert ens.n_realizations == 4 and ens.layers == LAYERS and ens.n_pairs == 3
    for members in ([0, 1, 2, 3], [1, 3], [3], [0, 2]):
        pooled = ens.pool(members)
        for layer in LAYERS:
            for k in range(3):
                _assert_equal_naive(pooled, grains, members, layer, k)
    # realization 3 alone has empty bins (NaN) and bins with one grain (no error)
    alone = ens.pool([3])["surface"]
    assert np.isnan(alone["u"][0]).any() and (alone["n"][0] == 0).any()


def test_pooling_through_the_csv_files(tmp_path):
    tables, grains = syn.ensemble(2, 2, n_pairs=2, n_grains=120)
    read = []
    for t in tables:
        an = tmp_path / t.source
        an.mkdir()
        t.profiles.to_csv(an / "profiles.csv", index=False)
        t.widths.to_csv(an / "widths.csv", index=False)
        (an / "summary.json").write_text(__import__("json").dumps(t.summary))
        read.append(read_realization(an))
    pooled = EnsembleProfiles.from_tables(read).pool()
    for k in range(2):
        _assert_equal_naive(pooled, grains, [0, 1], "surface", k)


def test_one_realization_alone_is_the_single_run_fit():
    tables, _ = syn.ensemble(3, 2)
    ens = EnsembleProfiles.from_tables(tables)
    est = estimate(ens, [1])
    prof = tables[1].profiles
    for k in (0, 5, 11):
        rows = prof[(prof["pair"] == k) & (prof["layer"] == "surface")]
        # the single run's fit corrects for its bins (ShearSeries: fit_zone(..., bin_width=b))
        b = float(np.mean(np.diff(rows["y [m]"])))
        fit = fit_zone(rows["y [m]"], rows["D [1]"], rows["D_err [1]"], bin_width=b)
        assert est.w["surface"][k] == pytest.approx(fit.w, rel=1e-9)
        assert est.y0["surface"][k] == pytest.approx(fit.y0, rel=1e-9, abs=1e-12)
    assert est.stationary_ok and est.gamma[0] > 0 and np.all(np.diff(est.gamma) > 0)


def _altered(t: RealizationTables, **kw) -> RealizationTables:
    return RealizationTables(t.source + "-altered", kw.get("profiles", t.profiles),
                             kw.get("widths", t.widths), kw.get("summary", t.summary))


def test_disagreeing_realizations_are_refused():
    tables, _ = syn.ensemble(4, 2, n_pairs=4, n_grains=100)
    ref = tables[0]
    w = ref.widths.copy()
    w["drive"] *= 1.01
    with pytest.raises(ValueError, match="drives of the frame pairs differ"):
        EnsembleProfiles.from_tables([ref, _altered(ref, widths=w)])
    p = ref.profiles.copy()
    p["y [m]"] += 1e-4
    with pytest.raises(ValueError, match="profile bins of layer 'surface' differ"):
        EnsembleProfiles.from_tables([ref, _altered(ref, profiles=p)])
    with pytest.raises(ValueError, match="3 frame pairs"):
        EnsembleProfiles.from_tables([ref, _altered(ref, widths=ref.widths.iloc[:3])])
    s = {"params": dict(ref.summary["params"], bin_width=0.5)}
    with pytest.raises(ValueError, match="bin_width"):
        EnsembleProfiles.from_tables([ref, _altered(ref, summary=s)])
    with pytest.raises(ValueError, match="at least one"):
        EnsembleProfiles.from_tables([])


def _mean_jackknife_error(seed: int, n: int, **kw) -> tuple[float, np.ndarray]:
    ens = EnsembleProfiles.from_tables(syn.ensemble(seed, n, **kw)[0])
    full = estimate(ens, layers=["surface"])
    jk = jackknife_errors(ens, full=full)
    assert np.all(np.isfinite(jk.w["surface"]))
    return float(np.mean(jk.w["surface"])), full.w["surface"]


@pytest.mark.slow
def test_jackknife_error_falls_as_n_to_the_minus_half():
    """Independent synthetic ensembles of N = 4, 16, 64 realizations (seeded), grain noise only.

    The N^-1/2 law is a claim about the grains' noise: the width is linear in the pooled
    profile, whose noise variance is 1/N of one realization's.  The centres' wander is left
    out (``y0_sd = pair_sd = 0``) for two measured reasons.  (1) With it the pooled width holds
    the sample variance of the N realization centres, a statistic whose spread falls as
    sqrt(2(N − 1))/N, not N^-1/2.  (2) One realization's centre is common to its 12 pairs, so
    their jackknife errors are correlated and averaging over the pairs does not reduce the
    scatter: with the default wander a single ensemble's exponent ranged −0.30 to −0.54 over
    five seed triples (N^1/2·error at N = 16 from 0.22 to 0.41 mm), which is what made this an
    expected failure (−0.34).  The jackknife with the wander is tested against independent
    ensembles below.

    The jackknife estimate of one pair's variance from N realizations scatters by about
    sqrt(2/(N - 1)) relatively, so its standard error by about 1/sqrt(2(N - 1)); averaged over
    the 12 independent pairs, the mean error at N = 4 is known to about 1/sqrt(2·3·12) = 12 %,
    at N = 64 to 3 %.  The exponent through the three points (a lever arm of ln 16 = 2.8) then
    has a standard deviation of about sqrt(0.12² + 0.03²)/2.8 = 0.045: a tolerance of ±0.15 is
    three of them.  A standard error from N values reads low by c4(N) (0.92 at N = 4, 0.98 at
    16), which shifts the expected exponent to −0.47, inside the tolerance.  Each N^1/2·error
    is within 25 % (2 σ at N = 4) of their mean.  Measured over five seed triples: exponents
    −0.40 to −0.50 (mean −0.46), N^1/2·error 0.18 ± 0.03, 0.20 ± 0.01, 0.20 ± 0.01 mm; with
    these seeds 0.0906, 0.0495, 0.0249 mm, exponent −0.465.
    """
    ns = np.array([4, 16, 64])
    errs = np.array([_mean_jackknife_error(100 + i, n, y0_sd=0.0, pair_sd=0.0)[0]
                     for i, n in enumerate(ns)])
    slope = np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.15), (errs, slope)
    scaled = errs * np.sqrt(ns)
    np.testing.assert_allclose(scaled, scaled.mean(), rtol=0.25)


@pytest.mark.slow
def test_jackknife_error_matches_the_spread_of_independent_ensembles():
    """10 independent ensembles of 6 realizations: the standard deviation of their pooled w
    against the mean jackknife error, both averaged over the 12 pairs.  Per pair the sample
    standard deviation of 10 values is known to 1/sqrt(2·9) = 24 %, over 12 pairs to 7 %; the
    mean of the 120 jackknife errors (each to about 1/sqrt(2·5) = 32 %) to 3 %: they must
    agree within 25 % (3 σ)."""
    res = [_mean_jackknife_error(1000 + s, 6) for s in range(10)]
    jk = np.mean([e for e, _ in res])
    spread = np.mean(np.std(np.array([w for _, w in res]), axis=0, ddof=1))
    assert jk == pytest.approx(spread, rel=0.25), (jk, spread)


@pytest.mark.slow
def test_report_files_and_centre_wander(tmp_path):
    tables, _ = syn.ensemble(5, 4, n_pairs=6, y0_sd=3.0 * syn.D, pair_sd=0.0)
    result = EnsembleAnalysis.compute(EnsembleProfiles.from_tables(tables), n_subsets=2)
    files = write_ensemble_results(result, tmp_path)
    names = {f.name for f in files}
    assert {"widths.csv", "profiles.csv", "summary.json", "error_vs_n.csv", "w_vs_gamma.png",
            "error_vs_n.png", "realizations.csv", "profiles.png"} <= names
    wt = result.widths
    assert wt["surface: ok"].all() and (wt["n_realizations"] == 4).all()
    assert np.all(wt["surface: w_err"] > 0) and np.all(wt["gamma_err [1]"] > 0)
    s = result.summary()
    assert s["n_realizations"] == 4 and math.isfinite(s["stationary_zone"]["w_err [m]"])
    wander = s["centre_wander"]
    # a centre wander of 3 d between realizations (these 4 draws spread by 1.6 d; the true
    # stationary w is 2.8-2.9 d, so the wander adds about 0.4 d): the centred profile is
    # narrower than the uncentred one
    assert 1.0 * syn.D < wander["y0_s_spread [m]"] < 4.0 * syn.D
    assert wander["w_centred [m]"] < wander["w_uncentred [m]"] - 0.1 * syn.D
    assert wander["added_in_quadrature [m]"] > 0.5 * syn.D
    assert 0.2 * syn.D < wander["added_by_wander [m]"] < s["stationary_zone"]["w [m]"]
    assert wander["w_s_without_wander [m]"] == pytest.approx(math.sqrt(
        s["stationary_zone"]["w [m]"] ** 2 - wander["wander_rms [m]"] ** 2))
    t = result.error_table
    assert list(t["n_realizations"]) == [1, 2, 3, 4]
    assert list(t["method"]) == ["spread"] + ["jackknife"] * 3
    assert t["w_err_mean [m]"].gt(0).all() and t["reference [m]"].gt(0).all()


def test_an_ensemble_without_completed_realizations_is_a_clear_error(tmp_path):
    from analysis.pipelines.analyze import load_target
    from analysis.pipelines.status import needs_analysis
    from dem_cases.case import Case
    from dem_cases.ensemble import run_ensemble

    case = Case.from_preset("tiny_spheres_straight")
    run_ensemble(case, tmp_path / "e", n=2, binary=str(tmp_path / "no-liggghts"))
    assert needs_analysis(tmp_path / "e")
    with pytest.raises(ValueError, match="no completed realization"):
        load_target(tmp_path / "e")
