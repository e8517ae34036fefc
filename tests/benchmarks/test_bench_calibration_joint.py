"""The joint injection–recovery's summary (``splitbottom bench calibration --joint``): coverage
of the shared a and σ_r/m_r once per target, H̃ and s per depth, and the one-a test's false
alarms (one a is true in every injection)."""

from __future__ import annotations

import pytest

from benchmarks import bench_calibration as bc


def _iv(best, half68, half95):
    return {"best": best, "lo68": best - half68, "hi68": best + half68,
            "lo95": best - half95, "hi95": best + half95, "one_sided": None,
            "identifiable": True}


def _record(i, a_hit68, deep_hit68, p):
    """A record whose a 68 % interval holds the truth (3.9 d) iff ``a_hit68`` and whose
    deep H̃ 68 % interval holds its truth (6) iff ``deep_hit68``."""
    a = _iv(3.9 if a_hit68 else 4.5, 0.3, 1.0)
    shallow = {"a_d": a, "ratio": _iv(0.25, 0.02, 0.05), "H_tilde": _iv(4.0, 0.5, 1.0),
               "strain_scale": _iv(0.6, 0.05, 0.1)}
    deep = {"a_d": a, "ratio": _iv(0.25, 0.02, 0.05),
            "H_tilde": _iv(6.0 if deep_hit68 else 8.0, 0.5, 3.0),
            "strain_scale": _iv(0.6, 0.05, 0.1)}
    return {"index": i, "injection": {"a_d": 3.9, "ratio": 0.25, "H_tilde": 4,
                                      "strain_scale": 0.6, "height_d": 15.6},
            "injection_deep": {"a_d": 3.9, "ratio": 0.25, "H_tilde": 6,
                               "strain_scale": 0.6, "height_d": 23.4},
            "intervals": shallow, "intervals_deep": deep, "p_value": p,
            "delta_chi2": 10.0 - 0.25 * i, "one_a_fits": p >= 0.05, "cpu_calibrate_s": 1.0,
            "cpu_target_s": 0.5}


def test_the_joint_summary_counts_coverage_per_depth_and_the_false_alarms():
    recs = [_record(i, a_hit68=i % 4 != 0, deep_hit68=i % 2 == 0,
                    p=0.01 if i % 5 == 0 else 0.5) for i in range(20)]
    fig = bc.summarise_joint(recs)
    rows = {r["parameter"]: r for r in fig["coverage_joint"]}
    assert rows["a_d"]["n"] == 20 and rows["a_d"]["cov68"] == pytest.approx(0.75)
    assert rows["a_d"]["cov95"] == 1.0 and rows["ratio"]["cov68"] == 1.0
    deep = {r["parameter"]: r for r in fig["coverage_joint_deep"]}
    assert set(deep) == {"H_tilde", "strain_scale"}  # a and σ_r/m_r are counted once
    assert deep["H_tilde"]["cov68"] == pytest.approx(0.5) and deep["H_tilde"]["cov95"] == 1.0
    s = fig["summary"]
    assert s["n_targets"] == 20 and s["one_a_false_alarm"] == pytest.approx(0.2)
    assert s["one_a_false_alarm_err"] == pytest.approx((0.2 * 0.8 / 20) ** 0.5)
    assert s["cpu_total_s"] == pytest.approx(30.0)
    # the one-a test's null Δχ², sorted (coverage.MEASURED_JOINT takes them from here)
    assert s["null_delta_chi2"] == sorted(10.0 - 0.25 * i for i in range(20))
    assert s["null_delta_chi2_mean"] == pytest.approx(10.0 - 0.25 * 9.5)
    assert {r["H_tilde_true"] for r in fig["by_H_tilde"]} == {4}
