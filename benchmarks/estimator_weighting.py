"""Weighted or unweighted erf fit of DEM zone profiles: bias and scatter of w on synthetic data.

Each synthetic profile is one frame pair of a straight cell like the demo preset (8 d long,
24 d wide, surface layer 1.5 d deep, bins 1 d: about 14 grains per bin, Poisson): grains at
uniform positions, each with the normalised displacement ``D(y) + noise``, the noise standard
deviation ``s_floor + s_zone · 4 D (1 − D)`` (rigid motion on both sides, non-affine
fluctuations in the zone).  The same binned profile is fitted by ``fit_zone`` weighted by the
per-bin standard errors (the old DEM fit) and unweighted (the band model's); the table gives
the mean relative bias of w, its relative scatter and the rms error, over ``--n`` profiles.

The second table does the same for band-model surface profiles of one event: ``R`` paths with
top-row columns drawn from a Gaussian of width ``w`` (rounded to a column), the exact profile
and its binomial errors of :func:`analysis.band.profiles.surface_profile`, fitted weighted by
those errors and unweighted.  Its reference is the unweighted fit of the *expected* profile
(R → ∞), so the bias is that of the estimator on noisy data.

``--demo-band`` prints instead how much the weighting moves the widths of the demo's band-model
run (``analysis.pipelines.demo.DEMO_CONFIG``): the same event profiles fitted weighted and
unweighted, at a few events and for the stationary zone.

Run: ``python benchmarks/estimator_weighting.py [--n 1000] [--seed 0] [--demo-band]``.
The bin-width correction is off here (both fits see the same bins; it does not change the
comparison).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.special import erf
from scipy.stats import norm

from analysis.band.profiles import surface_profile
from analysis.observables.profiles import binned_mean, fit_zone

LENGTH, WIDTH, DEPTH, BIN = 8.0, 24.0, 1.5, 1.0  # in d
PHI = 0.6
GRAINS = PHI * LENGTH * WIDTH * DEPTH / (np.pi / 6)  # grains in the surface layer


def one_profile(rng, w, s_floor, s_zone, grains=GRAINS):
    """Bin centres, mean D, its standard error and counts of one synthetic frame pair."""
    n = rng.poisson(grains)
    y = rng.uniform(-WIDTH / 2, WIDTH / 2, n)
    d = 0.5 * (1 + erf(y / (np.sqrt(2) * w)))
    noise = s_floor + s_zone * 4 * d * (1 - d)
    val = d + noise * rng.standard_normal(n)
    edges = np.arange(-WIDTH / 2, WIDTH / 2 + BIN / 2, BIN)
    mean, sem, count = binned_mean(y, val, edges)
    return 0.5 * (edges[1:] + edges[:-1]), mean, sem, count


def measure(n, seed, w, s_floor, s_zone, grains=GRAINS):
    """Relative bias, scatter and rms error of w for the weighted and the unweighted fit."""
    rng = np.random.default_rng(seed)
    out = {"weighted": [], "unweighted": []}
    for _ in range(n):
        x, mean, sem, _ = one_profile(rng, w, s_floor, s_zone, grains)
        for key, sigma in (("weighted", sem), ("unweighted", None)):
            fit = fit_zone(x, mean, sigma)
            out[key].append(fit.w if fit.ok else np.nan)
    rows = {}
    for key, ws in out.items():
        rel = np.asarray(ws) / w - 1
        ok = np.isfinite(rel)
        rows[key] = (float(np.mean(rel[ok])), float(np.std(rel[ok], ddof=1)),
                     float(np.sqrt(np.mean(rel[ok] ** 2))), int((~ok).sum()))
    return rows


CASES = (  # (w [d], s_floor, s_zone, grains per layer)
    (2.5, 0.03, 0.3, GRAINS),
    (2.5, 0.10, 0.0, GRAINS),
    (2.5, 0.03, 0.6, GRAINS),
    (1.5, 0.03, 0.3, GRAINS),
    (5.0, 0.03, 0.3, GRAINS),
    (2.5, 0.03, 0.3, 4 * GRAINS),
)


BAND_CASES = ((100, 1.5), (100, 3.0), (400, 3.0))  # (R, w [a])


def measure_band(n, seed, R, w, width=41):
    """Relative bias and scatter of w̃ for the band model's weighted and unweighted fit."""
    rng = np.random.default_rng(seed)
    y = np.arange(width, dtype=float)
    centre = 0.5 * (width - 1) + 0.3
    p = norm.cdf(y + 0.5, centre, w) - norm.cdf(y - 0.5, centre, w)
    expected, _ = surface_profile(p / p.sum() * 1e9, 1e9)
    w_ref = fit_zone(y, expected).w
    out = {"weighted": [], "unweighted": []}
    for _ in range(n):
        col = np.clip(np.floor(rng.normal(centre, w, R) + 0.5).astype(int), 0, width - 1)
        d, d_err = surface_profile(np.bincount(col, minlength=width), R)
        for key, sigma in (("weighted", d_err), ("unweighted", None)):
            fit = fit_zone(y, d, sigma)
            out[key].append(fit.w if fit.ok else np.nan)
    rows = {}
    for key, ws in out.items():
        rel = np.asarray(ws) / w_ref - 1
        ok = np.isfinite(rel)
        rows[key] = (float(np.mean(rel[ok])), float(np.std(rel[ok], ddof=1)),
                     float(np.sqrt(np.mean(rel[ok] ** 2))), int((~ok).sum()))
    return rows


def demo_band() -> None:
    """Weighted against unweighted widths of the demo's band-model run, event by event."""
    from analysis.band import simulate
    from analysis.band.config import parse_config
    from analysis.band.profiles import surface_profile as profile_of
    from analysis.pipelines.demo import DEMO_CONFIG

    cfg = parse_config(DEMO_CONFIG, source="demo")
    brun = simulate(cfg.params, seed=cfg.seed)
    print(f"demo band model H~={brun.H}, R={brun.R}, T={brun.T}")
    print(f"{'event':>6} {'w weighted':>11} {'w unweighted':>13} {'change':>8}")
    for event in (1, 3, 10, 30, 100, 300, brun.T):
        d, d_err = brun.profile(event)
        wt = fit_zone(brun.y, d, d_err).w
        un = fit_zone(brun.y, d).w
        print(f"{event:6d} {wt:11.3f} {un:13.3f} {wt / un - 1:+8.2%}")
    st = brun.stationary
    first = brun.T - int(round(brun.stationary_fraction * brun.T)) + 1
    hist = np.asarray(brun.result.surface_hist)
    d, _ = profile_of(hist[first - 1:].sum(axis=0), brun.R * (brun.T - first + 1))
    un = fit_zone(brun.y, d).w
    print(f"{'w_s':>6} {st.w:11.3f} {un:13.3f} {st.w / un - 1:+8.2%}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="profiles per case")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--demo-band", action="store_true",
                    help="the weighting's effect on the demo's band-model widths")
    args = ap.parse_args(argv)
    if args.demo_band:
        demo_band()
        return 0
    print(f"{'w [d]':>6} {'s_fl':>5} {'s_zn':>5} {'n/bin':>6}  {'fit':<10} {'bias':>8} "
          f"{'scatter':>8} {'rms':>8} {'failed':>6}")
    for w, s_floor, s_zone, grains in CASES:
        rows = measure(args.n, args.seed, w, s_floor, s_zone, grains)
        per_bin = grains * BIN / WIDTH
        for key, (bias, sd, rms, bad) in rows.items():
            print(f"{w:6.2f} {s_floor:5.2f} {s_zone:5.2f} {per_bin:6.1f}  {key:<10} "
                  f"{bias:+8.2%} {sd:8.2%} {rms:8.2%} {bad:6d}")
    print(f"\nband model, one event\n{'R':>6} {'w [a]':>6}  {'fit':<10} {'bias':>8} "
          f"{'scatter':>8} {'rms':>8} {'failed':>6}")
    for R, w in BAND_CASES:
        for key, (bias, sd, rms, bad) in measure_band(args.n, args.seed, R, w).items():
            print(f"{R:6d} {w:6.2f}  {key:<10} {bias:+8.2%} {sd:8.2%} {rms:8.2%} {bad:6d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
