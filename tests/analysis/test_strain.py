import numpy as np
import pytest

from analysis.strain import local_strain, zone_strain


def test_rigid_translation_has_zero_strain():
    y = np.linspace(-5, 5, 21)
    u = np.full((3, y.size), 4.2)
    g = local_strain(y, u)
    assert np.all(g == 0)
    assert np.all(zone_strain(y, g, 0.0, 2.0) == 0)


def test_linear_shear_gives_its_slope():
    y = np.linspace(-5, 5, 11)
    g = local_strain(y, 0.3 * y + 1.0)
    assert np.allclose(g, 0.3)
    assert zone_strain(y, g, 0.7, 1.9) == pytest.approx(0.3)


def test_partial_cells_weighted_by_overlap():
    y = np.arange(5.0)  # cells [-.5,.5], [.5,1.5], ...
    local = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    # zone [1.0, 3.0] covers half of cell 1, all of cell 2, half of cell 3
    assert zone_strain(y, local, 2.0, 1.0) == pytest.approx(0.5)


def test_step_profile_matches_displacement_difference():
    # strain averaged over the zone = (u(y0+ws) - u(y0-ws)) / (2 ws) for a resolved profile
    y = np.linspace(-20, 20, 801)
    u = 3.0 * 0.5 * (1 + np.tanh(y / 2))
    g = local_strain(y, u)
    expect = (3.0 * 0.5 * (1 + np.tanh(2.5 / 2)) - 3.0 * 0.5 * (1 + np.tanh(-2.5 / 2))) / 5.0
    assert zone_strain(y, g, 0.0, 2.5) == pytest.approx(expect, rel=1e-3)


def test_bad_inputs_name_the_field():
    y = np.arange(4.0)
    with pytest.raises(ValueError, match="w_s"):
        zone_strain(y, np.ones(4), 0.0, 0.0)
    with pytest.raises(ValueError, match="increasing"):
        zone_strain(y[::-1], np.ones(4), 0.0, 1.0)
    with pytest.raises(ValueError, match="does not overlap"):
        zone_strain(y, np.ones(4), 100.0, 1.0)
