"""Exponential relaxation fits: recovery of γc and flagged degenerate data."""

import re

import numpy as np
import pytest

from analysis.observables import RelaxFit, fit_relaxation, relaxation


@pytest.mark.parametrize("x0, x_inf, gamma_c", [(5.0, 3.0, 0.15), (0.05, 0.4, 0.6),
                                                (30.0, 12.0, 2.0)])
def test_relaxation_fit_recovers_gamma_c_within_its_error(x0, x_inf, gamma_c):
    pulls = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        g = np.linspace(0, 8 * gamma_c, 60)
        noise = 0.02 * abs(x0 - x_inf)
        x = relaxation(g, x0, x_inf, gamma_c) + rng.normal(0, noise, g.size)
        fit = fit_relaxation(g, x, sigma=np.full(g.size, noise))
        assert fit.ok, fit.reason
        pulls.append((fit.gamma_c - gamma_c) / fit.gamma_c_err)
        assert fit(g).shape == g.shape
    pulls = np.abs(pulls)
    assert np.all(pulls < 4) and 0.45 <= np.mean(pulls < 1) <= 0.95


def test_unweighted_fit_and_unsorted_input():
    rng = np.random.default_rng(1)
    g = rng.permutation(np.linspace(0, 3, 40))
    x = relaxation(g, 1.0, 0.0, 0.5) + rng.normal(0, 0.01, g.size)
    fit = fit_relaxation(g, x)
    assert fit.ok and abs(fit.gamma_c - 0.5) < 4 * fit.gamma_c_err


@pytest.mark.parametrize("g, x, reason", [
    (np.linspace(0, 1, 3), np.array([1.0, 0.5, 0.2]), "too few"),
    (np.zeros(10), np.linspace(0, 1, 10), "no strain range"),
    (np.linspace(0, 1, 10), np.full(10, 2.0), "flat"),
    (np.linspace(0, 1, 10), np.full(10, np.nan), "too few"),
    (np.linspace(0, 1, 30), np.linspace(1, 0, 30), "gamma_c"),  # a line: γc not resolved
    (np.linspace(0, 1, 30), np.full(30, 0.531) + 1e-17 * np.arange(30), "flat"),
    (np.linspace(0, 3, 40), 1 + np.random.default_rng(0).normal(0, 0.01, 40), "gamma_c|relax"),
])
def test_degenerate_data_give_flagged_results(g, x, reason):
    fit = fit_relaxation(g, x)
    assert isinstance(fit, RelaxFit) and not fit.ok and re.search(reason, fit.reason)
    assert np.isnan(fit.gamma_c) and np.isnan(fit.gamma_c_err)


def test_shape_mismatch_is_a_value_error():
    with pytest.raises(ValueError, match="equal length"):
        fit_relaxation([0, 1, 2], [1, 2])
