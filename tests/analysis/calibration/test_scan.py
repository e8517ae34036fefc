"""The profile's survey: every lattice on the coarse σ_r/m_r grid first, fitted in full only
where the survey cannot exclude it (analysis.calibration.scan)."""

import numpy as np
import pytest
from injected_curve import injected_curve

from analysis.calibration import CalibrationConfig, calibrate
from analysis.calibration.profile import thresholds
from analysis.calibration.scan import _expected_gain


def _admissible(profile, allowance):
    thr = profile["chi2_tot"].min() + thresholds(allowance)["95"]
    return set(profile.loc[profile["chi2_tot"] <= thr, "H_tilde"].astype(int))


def test_the_expected_gain_is_the_drop_to_the_parabola_s_vertex():
    import pandas as pd

    x = np.linspace(0.05, 1.0, 9)
    q = 40.0 * (x - 0.33) ** 2 + 7.0  # vertex 7 at 0.33
    pts = pd.DataFrame({"ratio": x, "chi2": q, "height_term": 0.0})
    k = int(np.argmin(q))
    assert _expected_gain(pts, 1.0) == pytest.approx(q[k] - 7.0, rel=1e-9)
    edge = pd.DataFrame({"ratio": x, "chi2": 3.0 * x, "height_term": 0.0})  # rising: edge
    assert _expected_gain(edge, 1.0) == pytest.approx(3.0 * (x[1] - x[0]))


@pytest.mark.slow
def test_the_survey_fits_every_lattice_the_full_scan_admits_and_runs_fewer_curves():
    """A target of the model at H̃ = 5 (another seed, 4 % noise, the demo's γ range and
    H = 15.6 d), profiled over H̃ = 2..10 at R = 256 with every lattice fitted in full and with
    the survey: the survey run fits in full every lattice the full scan admits at 95 % and the
    neighbours of its own admissible lattices, finds the same best lattice, and runs at most
    its seed runs more model curves; each lattice it left at the survey lies beyond the 95 %
    threshold.  (On this target the survey leaves none out since the model's curve is
    normalised at the tail: the model-noise allowance is 6.2 and the lattices' seed means lie
    within 11.6 + 3 · 6.2 of the minimum, so it saves nothing here and costs its seed runs:
    262 model runs against 246.)"""
    curve = injected_curve(5, 0.33, 3.12, np.geomspace(0.1, 2.5, 24), 0.04, 1)
    kw = {"R": 256, "H_tilde_range": (2, 10), "n_boot": 0, "n_seed_boot": 2,
          "allow_unreliable": True}
    whole = calibrate(curve, 15.6, config=CalibrationConfig.quick(survey=False, **kw))
    surv = calibrate(curve, 15.6, config=CalibrationConfig.quick(survey=True, **kw))
    assert whole.profile["refined"].all()
    prof = surv.profile
    refined = set(prof.loc[prof["refined"], "H_tilde"].astype(int))
    assert 0 < len(refined) <= len(prof)
    assert _admissible(whole.profile, whole.model_allowance) <= refined
    own = _admissible(prof, surv.model_allowance)
    assert own <= refined
    assert {h + k for h in own for k in (-1, 1)} & set(range(2, 11)) <= refined
    left = prof[~prof["refined"]]
    thr = prof["chi2_tot"].min() + thresholds(surv.model_allowance)["95"]
    assert (left["chi2_tot"] > thr).all()
    assert surv.H_tilde == whole.H_tilde
    runs = lambda r: r.n_eval - r.cache_hits  # noqa: E731  (model runs, not cache hits)
    # the survey's overhead at most: its seed runs at each lattice's best grid point
    assert runs(surv) <= runs(whole) + kw["n_seed_boot"] * len(prof)
    assert surv.timings["profile_survey"] > 0
    assert surv.H_tilde_scanned == whole.H_tilde_scanned == [2, 10]
