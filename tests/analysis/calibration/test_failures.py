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
def test_edge_of_the_H_tilde_range_is_an_error():
    df, ws = _curve()
    # H = 2 d with w_s = 1.5 w̃_s: even H̃ = 4 gives H̃·a > H; the condition has no root
    with pytest.raises(CalibrationError, match="edge of the scanned range") as exc:
        calibrate(df, height_d=2.0, w_stationary_d=ws, config=CalibrationConfig(**CHEAP))
    assert len(exc.value.reasons) == 1 and "--force" in str(exc.value)


@pytest.mark.slow
def test_forced_edge_returns_flagged_numbers():
    df, ws = _curve()
    r = calibrate(df, height_d=2.0, w_stationary_d=ws,
                  config=CalibrationConfig(**CHEAP, allow_unreliable=True))
    assert not r.reliable and r.H_tilde == 4
    assert any("edge" in f for f in r.failures)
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
    assert any("differs from the filling height" in f for f in r.failures)
    assert r.height_mismatch == pytest.approx(5 * r.a_d - 30.0)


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


def test_reach_note_names_the_ratio_that_would_give_the_measured_width():
    """At H̃ = 4 with curves evaluated at σ_r/m_r = 0.2, 0.35, 0.5: a measured w_s/H equal to
    the model's at 0.42 (run apart) is placed at ≈ 0.42 by interpolation, with the shape's
    χ²/dof there above the best one (the data are a σ_r/m_r = 0.3 curve)."""
    import re

    from analysis.calibration.fit import reach_note
    from analysis.calibration.model import ModelCache
    from analysis.calibration.objective import _Objective

    df, ws = _curve()
    cfg = CalibrationConfig(**CHEAP)
    obj = _Objective(validate_curve(df), ws, cfg, ModelCache(None), None)
    for r in (0.2, 0.35, 0.5):
        obj.chi2(4, r, 0.0)
    q = model_curve(_band_params(cfg, 4, 0.42, 0.0, obj.cover), cfg.seed, obj.cover).w_s / 4
    text = reach_note(obj, 4, ws / q, 0.2, 0.0, len(df) - 2)
    m = re.fullmatch(r"at H̃ = 4 the model gives w_s/H = ([0-9.]+) at the best-fitting "
                     r"σ_r/m_r = 0.2 and ([0-9.]+) at σ_r/m_r ≈ ([0-9.]+), where the shape fits "
                     r"with χ²/dof ≈ ([0-9.]+) \(against ([0-9.]+) at best\)", text)
    assert m, text
    assert float(m.group(2)) == pytest.approx(q, abs=1e-3)
    assert float(m.group(1)) < q  # a narrower zone at 0.2
    assert abs(float(m.group(3)) - 0.42) < 0.04
    assert float(m.group(4)) >= float(m.group(5))


@pytest.mark.slow
def test_edge_error_says_what_the_model_spans_when_no_ratio_reaches():
    df, ws = _curve()
    with pytest.raises(CalibrationError, match=r"at H̃ = 4 the model gives w_s/H = [0-9.]+ at "
                       r"the best-fitting σ_r/m_r = [0-9.]+; over σ_r/m_r in \[[0-9.]+, "
                       r"[0-9.]+\] it spans [0-9.]+–[0-9.]+"):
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


@pytest.mark.slow
def test_a_root_within_half_a_row_of_the_edge_rounds_to_it_and_one_beyond_fails():
    """The shape fit at H̃ = 4 gives a (``a4``, a calibration at fixed H̃ = 4): H = 3.75 a4
    puts the height condition's root at H̃ = 3.75 (nearest integer 4: accepted, with a note);
    H = 3.2 a4 puts it at 3.2 (the edge rule fails)."""
    import re

    df, ws = _curve(H=4, s=0.5)
    cfg = CalibrationConfig(**CHEAP)
    a4 = calibrate(df, height_d=4 * 1.5, w_stationary_d=ws, H_tilde=4,
                   config=cfg.model_copy(update={"allow_unreliable": True})).a_d
    r = calibrate(df, height_d=3.75 * a4, w_stationary_d=ws,
                  config=cfg.model_copy(update={"allow_unreliable": True}))
    assert r.H_tilde == 4 and not any("edge" in f for f in r.failures), r.failures
    note = [n for n in r.notes if "within half a row of H̃ = 4" in n]
    assert note, r.notes
    assert float(re.search(r"root H̃ = ([0-9.]+)", note[0]).group(1)) == pytest.approx(3.75)
    # every scanned lattice within half a row of the condition is a candidate, and the
    # shape's χ² chooses among them; each candidate's χ² is that of a calibration with H̃
    # fixed there (same grid, seed and data)
    rows = {h["H_tilde"]: h for h in r.history}
    ok = sorted(h for h, v in rows.items() if abs(v["mismatch_lattice"]) <= 0.5)
    assert 4 in ok and max(rows) == max(ok) + 1  # the scan stops one lattice beyond
    assert r.H_tilde == min(ok, key=lambda h: rows[h]["chi2"])
    for h in ok:
        rh = calibrate(df, height_d=3.75 * a4, w_stationary_d=ws, H_tilde=h,
                       config=cfg.model_copy(update={"allow_unreliable": True}))
        assert rows[h]["chi2"] == pytest.approx(rh.chi2, abs=0.051), h
    if len(ok) > 1:
        assert any(n.startswith("lattices that satisfy the height condition") for n in r.notes)
    with pytest.raises(CalibrationError, match="edge of the scanned range"):
        calibrate(df, height_d=3.2 * a4, w_stationary_d=ws, config=cfg)


#: corundum's height scan, 4 realizations, R = 1024 (σ_r/m_r, γ0, χ², mismatch in rows), 2026-12-22
CORUNDUM_SCAN = {4: (0.31, 1.0, 215.7, -0.28), 5: (0.40, 1.0, 217.3, -0.84),
                 6: (0.64, 7.5, 224.1, -0.90), 7: (0.64, 7.5, 219.4, -0.43),
                 8: (0.64, 7.5, 229.8, +0.14)}


def test_the_shape_chooses_among_the_lattices_that_satisfy_the_height_condition():
    from analysis.calibration import choice_note, select_height

    # 4, 7 and 8 lie within half a row; 8 is nearest the root, 4 fits the shape best
    assert select_height(CORUNDUM_SCAN) == 4
    note = choice_note(CORUNDUM_SCAN, 4)
    assert "H̃ = 4 (-0.28, 215.7), 7 (-0.43, 219.4), 8 (+0.14, 229.8)" in note
    assert "the next, H̃ = 7, has Δχ² = +3.7" in note
    # none within half a row: the one nearest the root (the rule-2 check then judges it)
    far = {h: (r, g, c, m * 3) for h, (r, g, c, m) in CORUNDUM_SCAN.items()}
    assert select_height(far) == 8 and choice_note(far, 8) == ""
    # a single candidate gets no note; equal χ² goes to the smaller lattice
    one = {4: (0.3, 0, 10.0, -0.9), 5: (0.3, 0, 12.0, 0.2)}
    assert select_height(one) == 5 and choice_note(one, 5) == ""
    assert select_height({4: (0.3, 0, 10.0, 0.4), 5: (0.3, 0, 10.0, -0.1)}) == 4


def test_a_large_error_of_a_does_not_let_any_depth_pass():
    from analysis.calibration.checks import Verdict
    # corundum's one-scale fit: H̃ = 5, a = 7.7 ± 5.5 d, H = 15.6 d: H̃·a = 38.7 d is within
    # 2σ (55 d) of H only because a is so uncertain
    v = Verdict(True, [])
    v.height(5, 7.73, 5.46, 15.6, 2.0, max_fraction=math.inf)
    assert v.reliable
    v.height(5, 7.73, 5.46, 15.6, 2.0, max_fraction=0.5)
    assert not v.reliable and "148% of H" in v.failures[0] and "a's error is large" in \
        v.failures[0]
    # the committed calibrations (docs/science/calibrations: silica gel beads, corundum with
    # γ0) pass the rule with their own numbers
    import json
    from pathlib import Path
    docs = Path(__file__).resolve().parents[3] / "docs" / "science" / "calibrations"
    files = sorted(docs.glob("*.json"))
    assert len(files) >= 2
    for f in files:
        r = json.loads(f.read_text())
        v = Verdict(True, [])
        v.height(r["H_tilde"], r["a_d"], r["a_err_d"], r["height_d"], 2.0,
                 max_fraction=CalibrationConfig().max_height_mismatch)
        assert v.reliable, (f.name, v.failures)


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


def test_the_error_of_H_tilde_is_the_chi2_weighted_spread_of_the_competing_lattices():
    from analysis.calibration.fit import _height_spread
    from analysis.calibration.model import ModelCurve

    best = ModelCurve.__new__(ModelCurve)  # only its w̃_s and error are read
    best.w_s, best.w_s_err = 1.0, 0.0

    def hist(*rows):  # (H̃, mismatch in rows, χ², w̃_s)
        return [{"H_tilde": h, "mismatch_lattice": m, "chi2": c, "w_s_model": w}
                for h, m, c, w in rows]

    w_s = 4.0  # a = w_s / w̃_s: 4 d at H̃ = 4, 2 d at H̃ = 5
    # H̃ = 5 fits the shape as well: equal weights, RMS distance sqrt(1/2) row, sqrt(2) d
    sh, sa = _height_spread(hist((4, 0.1, 50.0, 1.0), (5, 0.2, 50.0, 2.0)), 4, 16.0, w_s,
                            0.0, best, 1.0)
    assert sh == pytest.approx(math.sqrt(0.5)) and sa == pytest.approx(2 / math.sqrt(2))
    # Δχ² = 4 at χ²/dof = 2: weight exp(-4 / 4) against 1
    wgt = math.exp(-1.0)
    sh, sa = _height_spread(hist((4, 0.1, 50.0, 1.0), (5, 0.2, 54.0, 2.0)), 4, 16.0, w_s,
                            0.0, best, 2.0)
    assert sh == pytest.approx(math.sqrt(wgt / (1 + wgt)))
    assert sa == pytest.approx(2 * math.sqrt(wgt / (1 + wgt)))
    # a lattice beyond half a row (plus the mismatch's error, 0 here) does not compete
    assert _height_spread(hist((4, 0.1, 50.0, 1.0), (5, 0.7, 50.0, 2.0)), 4, 16.0, w_s, 0.0,
                          best, 1.0) == (0.0, 0.0)
    # ... unless the mismatch's error reaches it: 10 % of (5 - 0.7) = 0.43 rows
    assert _height_spread(hist((4, 0.1, 50.0, 1.0), (5, 0.7, 50.0, 2.0)), 4, 16.0, w_s, 0.1,
                          best, 1.0)[0] == pytest.approx(math.sqrt(0.5))
    # one lattice (H̃ fixed, or a scan of one): unknown
    assert all(math.isnan(v) for v in _height_spread(hist((4, 0.1, 50.0, 1.0)), 4, 16.0, w_s,
                                                     0.0, best, 1.0))
