"""Synthetic ensembles: per-realization analysis tables made from known grain displacements.

Each realization's grains of pair k sit at uniform random y across the cell; their x
displacement is ``drive · D(y)`` with the erf profile of width ``w(k)`` about a centre that
wanders between realizations (and pairs), plus Gaussian noise of standard deviation
``noise · (0.05 + 2 sqrt(D (1 − D)))``: ``noise`` in the zone centre, a floor of 5 % of it on
the plateaus (the structure measured on DEM dumps, ``splitbottom bench estimator --noise``).
The tables are binned by the real per-run binning
(:func:`analysis.observables.profiles.binned_mean`) and laid out as
:func:`analysis.results.write_run_results` writes them, so :mod:`analysis.ensemble` reads them as it
reads a run's ``analysis/``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.ensemble.pool import RealizationTables
from analysis.erffit import erf_profile
from analysis.observables.profiles import binned_mean

D = 2e-3
DRIVE = 1e-3
HALF_WIDTH = 10 * D
EDGES = np.linspace(-HALF_WIDTH, HALF_WIDTH, 21)


def width(k: int, n_pairs: int) -> float:
    """The true width of pair k: a transient from 1.5 d to 3 d."""
    return D * (3.0 - 1.5 * np.exp(-3.0 * k / n_pairs))


def realization(rng: np.random.Generator, *, n_pairs: int = 12, n_grains: int = 400,
                y0_sd: float = 0.5 * D, pair_sd: float = 0.2 * D, noise: float = 0.15,
                layers=("surface",), y_range=(-HALF_WIDTH, HALF_WIDTH), source="r"):
    """One synthetic realization: (RealizationTables, grains) with
    ``grains[layer][k] = (y, u)`` the raw grains of pair k."""
    y0_r = rng.normal(0.0, y0_sd)
    rows, grains = [], {ly: [] for ly in layers}
    for ly in layers:
        for k in range(n_pairs):
            y = rng.uniform(*y_range, n_grains)
            y0 = y0_r + rng.normal(0.0, pair_sd)
            prof = erf_profile(y, y0, width(k, n_pairs))
            spread = noise * (0.05 + 2.0 * np.sqrt(prof * (1.0 - prof)))
            u = DRIVE * (prof + spread * rng.normal(size=n_grains))
            grains[ly].append((y, u))
            mean, sem, n = binned_mean(y, u, EDGES)
            rows.append(pd.DataFrame({"pair": k, "layer": ly, "gamma [1]": 0.0,
                                      "y [m]": 0.5 * (EDGES[1:] + EDGES[:-1]),
                                      "D [1]": mean / DRIVE, "D_err [1]": sem / DRIVE,
                                      "u [m]": mean, "n [1]": n}))
    widths = pd.DataFrame({"timestep0": np.arange(n_pairs) * 100,
                           "timestep1": np.arange(1, n_pairs + 1) * 100,
                           "drive": np.full(n_pairs, DRIVE)})
    summary = {"params": {"geometry": "straight", "d": D, "timestep": 1e-5,
                          "fixed_speed": 0.0, "bin_width": 1.0, "surface_depth": 1.5,
                          "stationary_fraction": 1 / 3, "stationary_zone": None}}
    return RealizationTables(source, pd.concat(rows, ignore_index=True), widths,
                             summary), grains


def ensemble(seed: int, n: int, **kw):
    """n synthetic realizations from one seed: (list of RealizationTables, list of grains)."""
    rng = np.random.default_rng(seed)
    out = [realization(rng, source=f"r{i}", **kw) for i in range(n)]
    return [t for t, _ in out], [g for _, g in out]
