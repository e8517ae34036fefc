"""A calibration that is not meaningful fails with its reason (or, forced, is flagged)."""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import (
    CalibrationConfig,
    CalibrationError,
    calibrate,
    curve_from_widths,
    mean_pool,
    model_curve,
    validate_curve,
)
from analysis.calibration.model import _band_params

#: cheap settings: 3-point grid, R = 32, no seed refits
CHEAP = {"n_grid": 3, "R": 32, "n_seed_boot": 0, "H_tilde_range": (4, 8)}


def _curve(H=5, ratio=0.3, g=None, rel_err=0.05, s=0.5):
    p = _band_params(CalibrationConfig.quick(), H, ratio, 0.0, 6.0)
    p["R"] = 64
    m = model_curve(p, 42, 6.0)
    g = np.geomspace(0.05, 5.0, 16) if g is None else g
    f, _ = m.shape_at(g, s)
    w = 1.5 * m.w_s * f
    return pd.DataFrame({"gamma": g, "w": w, "w_err": rel_err * w}), 1.5 * m.w_s


@pytest.mark.slow
def test_a_height_no_lattice_meets_is_an_error_not_the_bound():
    df, ws = _curve()
    # H = 2 d with w_s = 1.5 w̃_s: even the lowest lattice gives H̃·a > H; the calibration
    # fails on the height condition (the bound alone would only make it one-sided)
    with pytest.raises(CalibrationError, match="height condition fails") as exc:
        calibrate(df, height_d=2.0, w_stationary_d=ws, config=CalibrationConfig(**CHEAP))
    assert "--force" in str(exc.value)
    assert not any("edge" in x or "bound" in x for x in exc.value.reasons)


@pytest.mark.slow
def test_forced_height_failure_returns_flagged_numbers():
    df, ws = _curve()
    r = calibrate(df, height_d=2.0, w_stationary_d=ws,
                  config=CalibrationConfig(**CHEAP, allow_unreliable=True))
    assert not r.reliable and r.H_tilde == CHEAP["H_tilde_range"][0]
    assert r.intervals["H_tilde"]["one_sided"] == "lower"
    assert any("height condition" in f for f in r.failures)
    assert any(n.startswith("UNRELIABLE (forced)") for n in r.notes)
    assert r.to_dict()["reliable"] is False
    assert r.summary_lines()[0].startswith("UNRELIABLE")


@pytest.mark.slow
def test_transient_below_the_first_event_is_an_error():
    """With s fixed at 1 the model's first event (γ ≈ 0.3 at H̃ = 5) lies above most of a
    curve that ends at γ = 0.4."""
    df, ws = _curve(g=np.geomspace(0.01, 0.4, 12), s=0.5)
    cfg = CalibrationConfig(**CHEAP, fit_strain_scale=False, strain_scale=1.0,
                            allow_unreliable=True)
    r = calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5, config=cfg)
    assert r.n_below_first_event > 12 / 3
    assert any("below the model's strain resolution" in f for f in r.failures)
    with pytest.raises(CalibrationError, match="first event"):
        calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                  config=cfg.model_copy(update={"allow_unreliable": False}))


@pytest.mark.slow
def test_chi2_far_above_one_is_an_error_and_unweighted_is_a_note():
    df, ws = _curve(rel_err=0.01)
    rng = np.random.default_rng(0)
    noisy = df.assign(w=df["w"] * (1 + 0.3 * rng.standard_normal(len(df))))
    cfg = CalibrationConfig(**CHEAP, allow_unreliable=True)
    r = calibrate(noisy, height_d=7.5, w_stationary_d=ws, H_tilde=5, config=cfg)
    assert r.chi2_red > 3 and any("χ²/dof" in f for f in r.failures)
    r = calibrate(noisy.drop(columns="w_err"), height_d=7.5, w_stationary_d=ws, H_tilde=5,
                  config=cfg)
    assert not any("χ²/dof" in f for f in r.failures)
    assert any("no w_err" in n for n in r.notes)


@pytest.mark.slow
def test_height_mismatch_is_an_error_with_a_fixed_H_tilde():
    df, ws = _curve()
    cfg = CalibrationConfig(**CHEAP, allow_unreliable=True)
    # H̃ = 5 fits the shape, but H = 30 d is far from H̃·a ≈ 7.5 d
    r = calibrate(df, height_d=30.0, w_stationary_d=ws, H_tilde=5, config=cfg)
    assert any("height condition fails" in f for f in r.failures)
    assert r.height_mismatch == pytest.approx(5 * r.a_d - 30.0)
    # a fixed H̃: its interval is the value, not identifiable; a = w_s/w̃_s with its error
    assert r.intervals["H_tilde"]["lo95"] == r.intervals["H_tilde"]["hi95"] == 5
    assert not r.identifiable["H_tilde"]
    assert r.a_interval[0] < r.a_d < r.a_interval[1]


# ---------------------------------------------------------------------- the target's tables
def test_curve_from_widths_reads_both_table_formats():
    single = pd.DataFrame({"pair": [0, 1, 2], "gamma [1]": [0.1, 0.2, 0.3],
                           "surface: w": [4e-3, 3e-3, np.nan],
                           "surface: w_err": [4e-4, 3e-4, 1e-4],
                           "surface: ok": [True, True, False]})
    c = curve_from_widths(single, d=2e-3)
    assert list(c["w"]) == pytest.approx([2.0, 1.5]) and list(c["pair"]) == [0, 1]
    assert list(c["w_err"]) == pytest.approx([0.2, 0.15])
    pooled = pd.DataFrame({"pair": [0, 1], "gamma [1]": [0.1, 0.2], "gamma_err": [0.01, 0.02],
                           "w [m]": [4e-3, 3e-3], "w_err": [2e-4, 1e-4]})
    c = curve_from_widths(pooled, d=2e-3)
    assert list(c["w_err"]) == pytest.approx([0.1, 0.05])
    assert list(c["gamma_err"]) == pytest.approx([0.01, 0.02])
    with pytest.raises(ValueError, match="no width column"):
        curve_from_widths(pooled.drop(columns="w [m]"), d=2e-3)


def test_mean_pool_against_a_naive_average():
    rng = np.random.default_rng(3)
    curves = [pd.DataFrame({"pair": np.arange(5), "gamma": np.linspace(0.1, 1, 5) + 0.01 * k,
                            "w": rng.uniform(1, 3, 5)}) for k in range(4)]
    pooled = mean_pool(curves)
    for i in range(5):
        ws = [c["w"][i] for c in curves]
        assert pooled["w"][i] == pytest.approx(sum(ws) / 4)
        mean = sum(ws) / 4
        se = (sum((x - mean) ** 2 for x in ws) / 3) ** 0.5 / 2
        assert pooled["w_err"][i] == pytest.approx(se)
    # rows are matched by pair, whatever their order
    shuffled = [c.sample(frac=1, random_state=k) for k, c in enumerate(curves)]
    pd.testing.assert_frame_equal(mean_pool(shuffled), pooled)
    assert validate_curve(pooled)["gamma_err"].gt(0).all()


def test_gamma_err_is_validated():
    df = pd.DataFrame({"gamma": [0.1, 0.2, 0.3, 0.4], "w": [3, 2, 2, 2],
                       "gamma_err": [0.01, -0.01, 0.0, 0.0]})
    with pytest.raises(ValueError, match="gamma_err"):
        validate_curve(df)


def test_paper_table_puts_ours_next_to_the_papers():
    from analysis.calibration.paper import PAPER, paper_table, paper_table_rst

    empty = paper_table()
    assert list(empty["material"]) == list(PAPER)
    assert (empty["ours: σ_r/m_r"] == "not calibrated yet").all()
    assert list(empty["paper: σ_r/m_r"]) == ["0.38", "0.33"]
    ours = {"ratio": 0.35, "ratio_err_total": 0.04, "a_d": 2.5, "a_err_d": 0.3, "H_tilde": 6,
            "strain_scale": 0.4, "strain_scale_err": 0.05, "chi2_red": 1.1, "gamma0": 2.0,
            "gamma0_err": 0.5, "fit_gamma0": True, "n_realizations": 8, "reliable": True}
    t = paper_table({"corundum": ours})
    row = t[t["material"] == "corundum"].iloc[0]
    assert row["ours: σ_r/m_r"] == "0.35 ± 0.04" and row["ours: H̃"] == "6"
    assert row["ours: γ0 (measured strain)"] == "0.8 ± 0.2"  # s · γ0 of the model
    assert "not calibrated yet" in t[t["material"] == "silica gel beads"].iloc[0].to_list()
    # a fitted γ0 at the top of its range is a lower bound (corundum's DEM ensemble)
    at_top = ours | {"gamma0": 10.0, "config": {"gamma0_bounds": [0.1, 10.0]}}
    row = paper_table({"corundum": at_top}).iloc[1]
    assert row["ours: γ0 (measured strain)"] == "≥ 4 (at its bound)"
    inside = ours | {"config": {"gamma0_bounds": [0.1, 10.0]}}
    assert paper_table({"corundum": inside}).iloc[1]["ours: γ0 (measured strain)"] == "0.8 ± 0.2"
    with pytest.raises(ValueError, match="unknown material"):
        paper_table({"sand": ours})
    assert ".. list-table::" in paper_table_rst() and "generated" in paper_table_rst()


def test_paper_table_shows_the_profile_intervals_and_one_sided_bounds():
    """A result with profile intervals is shown by them (best and 68 % interval, or the 95 %
    bound of a one-sided interval), not by a ±."""
    from analysis.calibration.paper import paper_table

    def e(best, lo68, hi68, lo95, hi95, side=None):
        return {"best": best, "lo68": lo68, "hi68": hi68, "lo95": lo95, "hi95": hi95,
                "one_sided": side, "identifiable": side is None}

    cal = {"ratio": 0.363, "ratio_err_total": 0.02, "a_d": 5.2, "a_err_d": math.nan,
           "H_tilde": 3, "strain_scale": 0.686, "chi2_red": 2.52, "gamma0": 0.0,
           "fit_gamma0": False, "n_realizations": 4, "reliable": True,
           "intervals": {"ratio": e(0.363, 0.339, 0.383, 0.328, 0.399),
                         "H_tilde": e(3.0, 3.0, 3.33, 3.0, 3.83, "lower"),
                         "a_d": e(5.2, 4.68, 5.2, 4.08, 5.2, "upper"),
                         "strain_scale": e(0.686, 0.563, 0.721, 0.541, 0.758)}}
    row = paper_table({"silica gel beads": cal}).iloc[0]
    assert row["ours: σ_r/m_r"] == "0.363 [0.339, 0.383]"
    assert row["ours: H̃"] == "3, ≤ 3.83 (95 %, one-sided)"
    assert row["ours: a [d]"] == "5.2, ≥ 4.08 (95 %, one-sided)"
    assert row["ours: strain scale s"] == "0.686 [0.563, 0.721]"
    assert row["ours: γ0 (measured strain)"] == "off"
    assert "±" not in "".join(row.astype(str))
    both = cal | {"intervals": cal["intervals"] | {"H_tilde": e(3.0, 3, 14, 3, 14, "both")}}
    assert paper_table({"silica gel beads": both}).iloc[0]["ours: H̃"] == (
        "3, unconstrained in the searched range")


@pytest.mark.slow
def test_height_error_says_what_the_model_spans():
    df, ws = _curve()
    with pytest.raises(CalibrationError, match=r"measured w_s/H = [0-9.]+; over the scanned "
                       r"H̃ = 4\.\.\d+ the model gives w_s/H = w̃_s f_tail/H̃ = "
                       r"[0-9.]+–[0-9.]+"):
        calibrate(df, height_d=2.0, w_stationary_d=ws, config=CalibrationConfig(**CHEAP))


def test_onset_strain_defaults_follow_the_paper():
    from analysis.pipelines.calibrate import FitOptions, onset_strain

    assert onset_strain("sphere") == 0.05 and onset_strain("multisphere") == 0.1
    assert onset_strain(None) == 0.0  # a CSV from elsewhere: fitted whole
    assert FitOptions().config({"grain_shape": "sphere"}).gamma_min == 0.05
    fixed = FitOptions(settings={"gamma_min": 0.0})
    assert fixed.config({"grain_shape": "sphere"}).gamma_min == 0.0


def _wild_onset(df):
    """The curve with three 'loading' points before γ = 0.05, far wider than any model
    event (as a DEM increment spanning the cell)."""
    head = pd.DataFrame({"gamma": [0.01, 0.02, 0.04], "w": [20.0, 15.0, 11.0],
                         "w_err": [0.5, 0.5, 0.5]})
    return pd.concat([head, df[df["gamma"] >= 0.05]], ignore_index=True)


@pytest.mark.slow
def test_gamma_min_fits_only_the_points_past_the_onset_and_shows_the_others():
    df, ws = _curve(H=5, s=0.5)
    cfg = dict(CHEAP, n_grid=3)
    ref = calibrate(df, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                    config=CalibrationConfig(**cfg, allow_unreliable=True))
    wild = _wild_onset(df)
    r = calibrate(wild, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                  config=CalibrationConfig(**cfg, gamma_min=0.05, allow_unreliable=True))
    # the same fit as without the loading points, which are in the table but not used
    assert r.ratio == pytest.approx(ref.ratio) and r.chi2 == pytest.approx(ref.chi2)
    assert r.dof == ref.dof and len(r.curve) == len(wild)
    assert list(r.curve["used"][:3]) == [False] * 3 and r.curve["used"][3:].all()
    bad = calibrate(wild, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                    config=CalibrationConfig(**cfg, allow_unreliable=True))
    assert bad.chi2 > 2 * ref.chi2  # fitted, the loading points ruin the fit
    with pytest.raises(ValueError, match="gamma_min = 10 leaves 0 of"):
        calibrate(wild, height_d=7.5, w_stationary_d=ws, H_tilde=5,
                  config=CalibrationConfig(**cfg, gamma_min=10.0))


def test_a_large_error_does_not_let_any_depth_pass():
    from analysis.calibration.checks import Verdict
    # a mismatch of 3 rows at H̃ = 5 with σ = 2 rows passes half a row + 2σ, but is 60 % of H̃
    v = Verdict(True, [])
    v.height(5, 3.0, 2.0, 2.0, max_fraction=math.inf)
    assert v.reliable
    v.height(5, 3.0, 2.0, 2.0, max_fraction=0.5)
    assert not v.reliable and "more than 50% of H̃" in v.failures[0]
    # within half a row + 2σ: passes; beyond: fails, naming the rows
    v = Verdict(True, [])
    v.height(4, 0.6, 0.1, 2.0)
    assert v.reliable
    v.height(4, 0.8, 0.1, 2.0)
    assert not v.reliable and "+0.80 rows" in v.failures[0] and "0.70 rows" in v.failures[0]
    # no height (a fixed H̃ without H): nothing to check
    v = Verdict(True, [])
    v.height(4, math.nan, math.nan, 2.0)
    assert v.reliable


def test_bootstrap_refits_at_a_bound_are_noted():
    from analysis.calibration.bootstrap import bound_note
    assert bound_note([0.40, 0.29, 0.41], (0.05, 0.5)) == ""
    note = bound_note([0.40, 0.05, 0.41, 0.0500001, 0.5], (0.05, 0.5))
    assert note.startswith("bootstrap: 3 of 5 refits put σ_r/m_r at a bound")


def test_a_bootstrap_resample_is_weighted_with_the_full_ensembles_errors():
    from analysis.calibration.bootstrap import resample_curve
    full = pd.DataFrame({"pair": [0, 1, 2, 3], "gamma": [0.1, 0.2, 0.3, 0.4],
                         "w": [4.0, 3.0, 2.5, 2.4], "w_err": [0.4, 0.3, 0.2, 0.1],
                         "gamma_err": [0.01, 0.02, 0.03, 0.04]})
    # the resample lost pair 0 (a failed fit) and has its own, noisier errors
    res = pd.DataFrame({"pair": [1, 2, 3], "gamma": [0.21, 0.31, 0.41], "w": [3.1, 2.6, 2.3],
                        "w_err": [0.003, 0.9, 0.05], "gamma_err": [0.0, 0.1, 0.2]})
    out = resample_curve(res, full)
    assert list(out["w"]) == [3.1, 2.6, 2.3] and list(out["gamma"]) == [0.21, 0.31, 0.41]
    assert list(out["w_err"]) == [0.3, 0.2, 0.1]
    assert list(out["gamma_err"]) == [0.02, 0.03, 0.04]
    # a pair the full pool does not have is dropped; without pairs, matched by position
    extra = pd.concat([res, pd.DataFrame({"pair": [7], "gamma": [0.9], "w": [2.0],
                                          "w_err": [0.1], "gamma_err": [0.0]})])
    assert list(resample_curve(extra, full)["pair"]) == [1, 2, 3]
    nopair = resample_curve(res.drop(columns="pair"), full.drop(columns="pair").iloc[1:])
    assert list(nopair["w_err"]) == [0.3, 0.2, 0.1]


def test_a_ratio_pairs_the_interval_ends_and_names_the_model_floor():
    from analysis.calibration.paper import a_ratio
    from analysis.calibration.profile import interval_entry

    def cal(best_h, h68, h95, H=15.6):
        h = interval_entry(best_h, h68, h95, (2, 40))
        a = interval_entry(H / best_h, (H / h68[1], H / h68[0]), (H / h95[1], H / h95[0]),
                           (H / 40, H / 2))
        return {"intervals": {"H_tilde": h, "a_d": a}}

    # two two-sided intervals: the box pairs lo with hi; the paper's 1.59 inside it
    r = a_ratio(cal(5, (4, 6), (3, 7)), cal(8, (7, 9), (6, 10)))
    assert r["best"] == pytest.approx(8 / 5)
    assert r["lo95"] == pytest.approx((15.6 / 7) / (15.6 / 6))
    assert r["hi95"] == pytest.approx(10 / 3)
    assert r["determined"] and not r["floor_ends"] and "inside" in r["text"]
    # both at the band model's smallest lattice: both ends are the model's, not the data's
    r = a_ratio(cal(2, (2, 2.8), (2, 3.2)), cal(2, (2, 2.4), (2, 3.0)))
    assert r["best"] == pytest.approx(1.0) and not r["determined"]
    assert len(r["floor_ends"]) == 2 and "Not determined" in r["text"]
    assert r["hi95"] == pytest.approx(3.0 / 2) and r["lo95"] == pytest.approx(2 / 3.2)
