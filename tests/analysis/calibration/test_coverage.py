"""The measured coverage of the calibration's intervals, said in plain words."""

import math

import numpy as np
import pytest


def test_coverage_note_names_the_posterior_intervals_that_are_not_calibrated(monkeypatch):
    """The posterior's output says plainly which of its intervals the measured coverage does
    not support, with the measured values; nothing when all lie in the band."""
    import analysis.calibration.coverage as C

    monkeypatch.setattr(C, "MEASURED_COV68", {256: {"a_d": 0.74, "H_tilde": 0.7,
                                                    "ratio": 0.89, "strain_scale": 0.5}})
    note = C.coverage_note("posterior", 256)
    assert "not calibrated for σ_r/m_r, s" in note
    assert "σ_r/m_r 0.89 (wider than stated)" in note and "s 0.50 (narrower" in note
    assert "a 0.74" in note and "at R = 256" in note
    monkeypatch.setattr(C, "MEASURED_COV68", {128: {"a_d": 0.7, "ratio": 0.6}})
    assert C.coverage_note("posterior", 128) == ""
    monkeypatch.setattr(C, "MEASURED_COV68_PROFILE", {128: {"a_d": 0.61, "ratio": 0.80}})
    assert "profile's intervals are not calibrated for σ_r/m_r" in C.coverage_note("profile",
                                                                                     128)


def test_coverage_note_says_when_the_R_has_no_measurement(monkeypatch):
    """At an R without an injection–recovery measurement the note says so, with a's
    measured coverage at the R's that have one (coverage depends on R: the model's noise is
    in the thresholds)."""
    import analysis.calibration.coverage as C

    monkeypatch.setattr(C, "MEASURED_COV68_PROFILE", {128: {"a_d": 0.74}, 256: {"a_d": 0.61}})
    monkeypatch.setattr(C, "MEASURED_N", {128: 54, 256: 40})
    note = C.coverage_note("profile", 1024)
    assert note.startswith("the profile's intervals' coverage is not measured at R = 1024")
    assert "0.74 at R = 128 (54 injections)" in note and "0.61 at R = 256 (40" in note
    assert C.coverage_note("profile", 128) == ""  # measured and within the band


def test_joint_note_states_the_measured_coverage_and_the_uncalibrated_one_a_test(monkeypatch):
    """A joint fit says what its injection–recovery measured at its R — the intervals'
    coverage and the one-a test's false-alarm rate — or that nothing is measured there."""
    import analysis.calibration.coverage as C

    monkeypatch.setattr(C, "MEASURED_JOINT", {256: {
        "n": 36, "cov68": {"a_d": 0.64, "ratio": 0.61}, "false_alarm": 0.11,
        "null_delta_chi2_mean": 8.1, "n_depths": 2, "null_delta_chi2": (1.0,) * 36}})
    note = C.joint_note(256)
    assert "(36 injections)" in note and "a 0.64, σ_r/m_r 0.61" in note
    assert "not calibrated" in note and "11 % of them" in note and "mean of 8.1" in note
    assert "for 2 depths the verdict takes p_null" in note and "resolution 1/37" in note
    assert C.joint_note(1024).startswith("the joint fit's coverage and its one-a test are not "
                                         "measured at R = 1024 (measured at R = 256: 36")


def test_joint_null_p_is_the_rank_among_the_measured_null():
    """The one-a test's p-value against its measured null: (1 + #null >= Δχ²)/(n + 1); NaN
    where no null is measured (another R, another number of depths)."""
    import analysis.calibration.coverage as C

    null = C.MEASURED_JOINT[256]["null_delta_chi2"]
    n = len(null)
    assert n == C.MEASURED_JOINT[256]["n"] and list(null) == sorted(null)
    assert C.joint_null_p(0.0, 256, 2) == 1.0
    assert C.joint_null_p(max(null) + 1, 256, 2) == pytest.approx(1 / (n + 1))
    # the beads' Δχ² = 10.1 (docs/science/calibration.rst): 7 of the 36 nulls reach it
    assert C.joint_null_p(10.1, 256, 2) == pytest.approx(8 / 37)
    assert math.isnan(C.joint_null_p(5.0, 1024, 2)) and math.isnan(C.joint_null_p(5.0, 256, 3))
    # calibrated by construction on its own null: rejections at 0.05 are at most 1/37
    assert np.mean([C.joint_null_p(v, 256, 2) < 0.05 for v in null]) <= 1 / n
