"""The jackknife errors of the zone-centre values (analysis.fields.windows.zone_estimate) on
synthetic ensembles with realistic noise: grains placed uniformly at random (Poisson noise of
the coarse-grained packing fraction, as in a real bed's fluctuations) in realizations of
one window, their samples pooled as the γ-resolved fields pool them.

The zone-centre φ is linear in the samples, so for realizations of equal weight its jackknife
error is exactly the standard error of the realizations' own values; over many independent
ensembles it must be unbiased, match the spread of the pooled values, and ±1 error must
cover the true φ = N V / (A L) as often as Student's t with R − 1 degrees of freedom says."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis.fields import Grid, Kernel, RunFields
from analysis.fields.compute import _Accumulator
from analysis.fields.windows import _merged, zone_estimate

WIDTH, HEIGHT, PAD = 12.0, 8.0, 3.0  # [d]; PAD = the kernel radius (c = 1 d, cut at 3 c)
GRID = Grid.spanning((0.0, WIDTH), (0.0, HEIGHT), 0.5)
KERNEL = Kernel("gaussian", 1.0, 3.0)
#: the zone centre: interior points, a full kernel support of grains around each
MASK = ((np.abs(GRID.a - WIDTH / 2) <= 2.0)[:, None]
        & ((GRID.z > 2.0) & (GRID.z < HEIGHT - 2.0))[None, :])
N_GRAINS, VOLUME = 200, math.pi / 6
#: the expected packing fraction inside (L = 1: ∫ψ = 1 over the plane)
PHI_TRUE = N_GRAINS * VOLUME / ((WIDTH + 2 * PAD) * (HEIGHT + 2 * PAD))


def _realization(rng, samples: int) -> _Accumulator:
    acc = _Accumulator(GRID, KERNEL)
    for _ in range(samples):
        a = rng.uniform(-PAD, WIDTH + PAD, N_GRAINS)
        z = rng.uniform(-PAD, HEIGHT + PAD, N_GRAINS)
        acc.add(a, z, np.full(N_GRAINS, VOLUME), rng.normal(size=N_GRAINS))
    return acc


def _estimate(accs):
    def pooled(members):
        f = _merged([accs[m] for m in members], GRID, KERNEL).fields(
            "straight", lambda a: np.ones(a.shape))
        return RunFields(f, None, None, {})

    return zone_estimate(pooled, len(accs), MASK)


def test_the_jackknife_of_a_linear_zone_value_is_the_standard_error_of_the_realizations():
    accs = [_realization(np.random.default_rng(k), 2) for k in range(5)]
    (phi, _, mu), (err, _, mu_err) = _estimate(accs)
    own = [_estimate([a])[0][0] for a in accs]  # each realization's own zone φ
    assert phi == pytest.approx(np.mean(own), rel=1e-12)
    assert err == pytest.approx(np.std(own, ddof=1) / math.sqrt(5), rel=1e-9)
    assert math.isnan(mu) and math.isnan(mu_err)  # no stress: no μ
    assert all(math.isnan(e) for e in _estimate(accs[:1])[1])  # one realization: no error


def test_zone_errors_are_unbiased_and_cover_as_students_t():
    # M ensembles of R realizations of 2 samples each.  Tolerances (3 σ): the mean of φ̂ − φ
    # within 3 sd/√M; the ratio of the mean jackknife variance to the variance of φ̂ across
    # ensembles within 3 sqrt(2/(M − 1) + 2/((R − 1) M)) of 1 (the scatter of a sample
    # variance of M values, and of the mean of M jackknife variances of R − 1 degrees of
    # freedom); the coverage of ±1 error within 3 sqrt(p (1 − p)/M) of p = P(|t_{R−1}| ≤ 1).
    # What the data cannot tell: a bias below about 3 sd/√M (here ~1 % of the error), and
    # the errors of the shear rate and μ, ratios of the sums, whose jackknife is only
    # asymptotically unbiased (not tested here).
    m, r = 600, 5
    rng = np.random.default_rng(2026)
    phi, err = np.empty(m), np.empty(m)
    for i in range(m):
        (phi[i], _, _), (err[i], _, _) = _estimate([_realization(rng, 2) for _ in range(r)])
    sd = phi.std(ddof=1)
    ratio = np.mean(err**2) / sd**2
    p = 2 * stats.t.cdf(1.0, r - 1) - 1
    cover = np.mean(np.abs(phi - PHI_TRUE) <= err)
    print(f"bias {(phi.mean() - PHI_TRUE) / sd:.3f} sd, jackknife/spread variance "
          f"{ratio:.3f}, coverage {cover:.4f} (Student t: {p:.4f})")  # the docs' figures
    assert abs(phi.mean() - PHI_TRUE) < 3 * sd / math.sqrt(m)
    assert abs(ratio - 1) < 3 * math.sqrt(2 / (m - 1) + 2 / ((r - 1) * m)), ratio
    assert abs(cover - p) < 3 * math.sqrt(p * (1 - p) / m), (cover, p)
    # the same test fails for errors that are √2 too small or too large
    assert abs(np.mean(np.abs(phi - PHI_TRUE) <= err / math.sqrt(2)) - p) > 0.1
    assert abs(np.mean(np.abs(phi - PHI_TRUE) <= err * math.sqrt(2)) - p) > 0.1
