"""A lattice length from the widths uses the model's width where w_s was measured.

The data's w_s is their mean w over the last third of the γ range; on the demo's γ grid (up
to 2.5) the model at H̃ = 10 still relaxes there (f_tail, its mean w̃/w̃_s over those strains,
≈ 0.94), so ``a = w_s/w̃_s`` would be ≈ 6 % too small.  The fixed-H̃ result's a, the profile's
``a_amplitude_d`` and every bootstrap refit's ``a_d`` are ``w_s/(w̃_s f_tail)``
(:meth:`~analysis.calibration.objective._Objective.amplitude`; reference:
:func:`tests.support.naive.tail_amplitude`).
"""

import numpy as np
import pandas as pd
import pytest

from analysis.calibration import (
    CalibrationConfig,
    CalibrationTarget,
    ModelCache,
    calibrate,
    model_curve,
)
from analysis.calibration.model import _band_params
from analysis.calibration.objective import _Objective, tail_mask
from tests.support import naive

H, RATIO, A_D = 10, 0.33, 2.0
GAMMA = np.geomspace(0.1, 2.5, 24)


def test_tail_mask_is_the_last_third_of_the_gamma_range():
    g = np.array([3.0, 0.0, 2.0, 1.0, 2.5])
    np.testing.assert_array_equal(tail_mask(g), [True, False, True, False, True])
    assert tail_mask([]).size == 0


def _curve(seed=99):
    p = _band_params(CalibrationConfig.quick(), H, RATIO, 0.0, float(GAMMA.max()))
    p["R"] = 256
    m = model_curve(p, seed, float(GAMMA.max()))
    f, fe = m.shape_at(GAMMA)
    return pd.DataFrame({"gamma": GAMMA, "gamma_err": 0.0, "w": A_D * m.w_s * f,
                         "w_err": A_D * m.w_s * np.maximum(fe, 0.02)})


@pytest.mark.slow
def test_the_amplitudes_lattice_length_is_w_s_over_the_models_tail_width(tmp_path):
    """Fixed H̃ without a height: the result's a and the profile's a_amplitude_d are
    w_s/(w̃_s f_tail) of the best curve, which differs from w_s/w̃_s by more than 3 %; each
    bootstrap refit's a_d (every resample the data themselves: a pool that ignores its draw)
    is its w_s over w̃_s f_tail at its own σ_r/m_r."""
    data = _curve()
    target = CalibrationTarget(curve=data, realizations=[0, 1, 2, 3], pool=lambda _: data)
    cfg = CalibrationConfig.quick(R=128, n_boot=3, fit_strain_scale=False, strain_scale=1.0)
    r = calibrate(target, None, H_tilde=H, config=cfg, cache_dir=tmp_path)
    m = model_curve(_band_params(cfg, H, r.ratio, r.gamma0, float(GAMMA.max())), cfg.seed,
                    float(GAMMA.max()), ModelCache(tmp_path))
    amp = naive.tail_amplitude(m, GAMMA[tail_mask(GAMMA)], r.strain_scale)
    assert amp / m.w_s < 0.97  # the model still relaxes at the data's tail strains
    w_s = float(data["w"][tail_mask(GAMMA)].mean())
    assert r.w_stationary_d == pytest.approx(w_s, rel=1e-12)
    assert r.a_d == pytest.approx(w_s / amp, rel=1e-9)
    row = r.profile.set_index("H_tilde").loc[H]
    assert row["a_amplitude_d"] == pytest.approx(w_s / amp, rel=1e-9)
    obj = _Objective(data, w_s, cfg, None, None)
    assert obj.amplitude(m, r.strain_scale) == pytest.approx(amp, rel=1e-12)
    assert obj.tail_norm(m, r.strain_scale) == pytest.approx(m.w_s / amp, rel=1e-12)
    # each refit's a: its w_s over the amplitude interpolated to its σ_r/m_r between the
    # evaluated curves (s fixed here, so each curve's amplitude is at s = 1)
    land = r.landscape[(r.landscape["H_tilde"] == H) & (r.landscape["seed"] == cfg.seed)]
    rr = np.unique(land["ratio"].to_numpy(float))
    amps = [naive.tail_amplitude(model_curve(
        _band_params(cfg, H, x, 0.0, float(GAMMA.max())), cfg.seed, float(GAMMA.max()),
        ModelCache(tmp_path)), GAMMA[tail_mask(GAMMA)], 1.0) for x in rr]
    boot = pd.DataFrame(r.bootstrap)
    assert len(boot) == 3
    for b in boot.itertuples():
        assert b.a_d == pytest.approx(b.w_stationary_d / np.interp(b.ratio, rr, amps),
                                      rel=1e-9)
