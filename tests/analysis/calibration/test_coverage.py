"""The measured coverage of the calibration's intervals, said in plain words."""


def test_coverage_note_names_the_posterior_intervals_that_are_not_calibrated(monkeypatch):
    """The posterior's output says plainly which of its intervals the measured coverage does
    not support, with the measured values; nothing when all lie in the band."""
    import analysis.calibration.coverage as C

    monkeypatch.setattr(C, "MEASURED_COV68", {"a_d": 0.74, "H_tilde": 0.7, "ratio": 0.89,
                                              "strain_scale": 0.5})
    note = C.coverage_note()
    assert "not calibrated for σ_r/m_r, s" in note
    assert "σ_r/m_r 0.89 (wider than stated)" in note and "s 0.50 (narrower" in note
    assert "a 0.74" in note
    monkeypatch.setattr(C, "MEASURED_COV68", {"a_d": 0.7, "ratio": 0.6})
    assert C.coverage_note() == ""
    monkeypatch.setattr(C, "MEASURED_COV68_PROFILE", {"a_d": 0.61, "ratio": 0.80})
    assert "profile's intervals are not calibrated for σ_r/m_r" in C.coverage_note("profile")
