"""The one estimator (issue 9): bin-width correction, one weighting for DEM and band model,
γ origin at the shear start, the cumulative profile, and the flowing grains by atom type."""

import importlib.util
from pathlib import Path

import naive
import numpy as np
import pandas as pd
import pytest

import analysis
from analysis.band.profiles import fit_profile, surface_profile
from analysis.erffit import erf_profile
from analysis.io.rundir import flatten_run_json
from analysis.observables import StraightProfile, fit_zone
from analysis.observables.profiles import binned_mean
from analysis.observables.series import CellParams, ShearSeries, width_scatter

# ---------------------------------------------------------------- bin width


@pytest.mark.parametrize("b, w", [(2.0, 1.5), (1.0, 1.0), (1.0, 2.4)])
def test_exact_erf_at_coarse_bins_adds_b2_over_12_and_is_corrected(b, w):
    # the exact bin averages of an erf profile (fine quadrature), as binning grains gives them
    centres, box = naive.bin_averaged_erf(12, b, 0.3, w)
    raw = fit_zone(centres, box)
    fixed = fit_zone(centres, box, bin_width=b)
    assert raw.ok and fixed.ok
    # the box average adds b²/12 to w² (to 3 % of that excess while b <= 2 w) ...
    assert raw.w**2 - w**2 == pytest.approx(b * b / 12, rel=0.03)
    # ... and the correction removes it: from 0.7-7 % of w to below 0.2 %
    assert abs(raw.w / w - 1) > 0.007
    assert abs(fixed.w / w - 1) < 2e-3


def test_bin_correction_through_the_dem_path_with_noisy_grains():
    # grains with a per-grain noise that dominates the spread inside a bin, concentrated in
    # the zone as measured in DEM (``bench estimator --noise``)
    rng = np.random.default_rng(0)
    n, b, w = 400_000, 2.0, 1.5
    pos0 = np.column_stack([rng.uniform(0, 10, n), rng.uniform(-12, 12, n), np.zeros(n)])
    pos1 = pos0.copy()
    prof = erf_profile(pos0[:, 1], 0.3, w)
    spread = 0.01 + 0.5 * np.sqrt(prof * (1 - prof))
    pos1[:, 0] += 0.1 * (prof + spread * rng.standard_normal(n))
    ids = np.arange(n)
    edges = np.arange(-12, 12 + b / 2, b)
    raw = StraightProfile(edges, layer="all").compute(ids, pos0, ids, pos1, 0.1).fit
    fixed = StraightProfile(edges, layer="all", bin_correction=True).compute(
        ids, pos0, ids, pos1, 0.1).fit
    assert raw.w**2 - w**2 == pytest.approx(b * b / 12, rel=0.15)
    assert abs(fixed.w / w - 1) < 0.3 * abs(raw.w / w - 1)


def test_default_bins_bias_is_measured_not_negligible_for_narrow_zones():
    # at the default bin (1 d) the uncorrected bias on w is b²/(24 w²): 0.7 % at w = 2.4 d,
    # 2 % at w = 1.5 d; CellParams corrects it by default
    assert CellParams("straight", 1e-3, 1e-5, speed=0.01).bin_correction
    for w, expect in ((2.4, 0.0072), (1.5, 0.0185)):
        assert np.sqrt(w * w + 1 / 12) / w - 1 == pytest.approx(expect, rel=0.03)


def test_zone_narrower_than_the_correction_is_flagged():
    y = np.arange(-10.0, 11.0, 4.0)
    d = (y > 0).astype(float)
    fit = analysis.fit_erf(y, d, bin_width=4.0)
    assert not fit.ok


# ---------------------------------------------------------------- DEM path == band path


def _slip_ensemble(R=2000, width=15, centre=7.3, w=3.0, seed=1):
    rng = np.random.default_rng(seed)
    return np.clip(np.floor(rng.normal(centre, w, R) + 0.5).astype(int), 0, width - 1)


@pytest.mark.parametrize("correct", [False, True])
def test_same_synthetic_field_gives_the_same_width_through_dem_and_band_paths(correct):
    width = 15
    paths = _slip_ensemble(width=width)
    R = paths.size
    # band path: the histogram of the path columns
    d_band, err_band = surface_profile(np.bincount(paths, minlength=width), R)
    assert np.all((d_band > 0) & (d_band < 1))  # every column carries a spread
    band = fit_profile(np.arange(width, dtype=float), d_band, "straight", d_err=err_band,
                       bin_width=1.0 if correct else None)
    # DEM path: the same field as grains, one grain per column and realization, at a random
    # place in its column; it moves with the block right of the slip line (½ on the line)
    rng = np.random.default_rng(2)
    col = np.tile(np.arange(width), R)
    real = np.repeat(np.arange(R), width)
    x_move = np.where(col > paths[real], 1.0, np.where(col == paths[real], 0.5, 0.0))
    dx = 0.2
    pos0 = np.column_stack([rng.uniform(0, 5, col.size), col + rng.uniform(-0.5, 0.5, col.size),
                            np.zeros(col.size)])
    pos1 = pos0.copy()
    pos1[:, 0] += dx * x_move
    ids = np.arange(col.size)
    prof = StraightProfile(np.arange(-0.5, width, 1.0), layer="all",
                           bin_correction=correct).compute(ids, pos0, ids, pos1, dx)
    np.testing.assert_allclose(prof.normalised, d_band, atol=1e-12)
    dem = prof.fit
    assert dem.ok and band.ok
    assert dem.w == pytest.approx(band.w, rel=1e-6)
    assert dem.y0 == pytest.approx(band.y0, abs=1e-6)
    # and the weighting matters: the unweighted fit of the same profile differs
    unweighted = analysis.fit_erf(np.arange(width, dtype=float), d_band)
    assert abs(unweighted.w - band.w) > 1e-4


# ---------------------------------------------------------------- synthetic frames

D = 1.0
DT = 1e-3
V = 0.3  # the slider moves 0.3 d per 1000 steps
STEPS = 1000
BOX = np.array([[0, 6.0], [-12.0, 12.0], [-1.0, 6.0]])


def _frames(widths, n=3000, t0=0, base=False, base_only_first=False, seed=0, noise=0.0):
    """Frames of a straight cell whose pair k moves the grains by ds·erf(y; w_k); x periodic
    without image flags.  ``base`` adds rough-base grains (type 2) below z = 0 that move
    rigidly with their side."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.uniform(0, 6, n), rng.uniform(-12, 12, n),
                           rng.uniform(0.5, 5.0, n)])
    types = np.ones(n, int)
    if base:
        nb = 600
        bpos = np.column_stack([rng.uniform(0, 6, nb), rng.uniform(-12, 12, nb),
                                np.full(nb, -0.5)])
        pos = np.vstack([pos, bpos])
        types = np.concatenate([types, np.full(nb, 2)])
    ids = np.arange(1, len(pos) + 1)
    ds = V * STEPS * DT
    frames = []
    for k in range(len(widths) + 1):
        x = np.mod(pos[:, 0], 6.0)
        keep = slice(None) if not (base_only_first and k == 0) else types == 2
        data = {"id": ids[keep], "type": types[keep], "x": x[keep], "y": pos[keep, 1],
                "z": pos[keep, 2], "radius": np.full(len(pos), 0.5)[keep]}
        frames.append(analysis.Frame(t0 + k * STEPS, BOX, (True, False, False), data))
        if k == len(widths):
            break
        move = erf_profile(pos[:, 1], 0.0, widths[k])
        if base:
            move[types == 2] = (pos[types == 2, 1] > 0).astype(float)
        pos[:, 0] += ds * move + noise * rng.standard_normal(len(pos))
    return frames


def _params(**kw):
    return CellParams("straight", D, DT, speed=V, **kw)


WIDTHS = np.linspace(4.0, 2.0, 12)


def test_gamma_counts_from_the_shear_start_when_the_first_frames_are_missing():
    frames = _frames(WIDTHS)
    zone = (0.0, 2.0)
    full = ShearSeries(_params(shear_start=0, stationary_zone=zone)).compute(frames)
    late = ShearSeries(_params(shear_start=0, stationary_zone=zone)).compute(frames[2:])
    assert full.gamma0 == 0.0 and late.gamma0 > 0
    # γ of the frames both runs share: the late run extrapolates the strain before its first
    # frame at the zone strain per drive of its first increment
    g_full, g_late = full.gamma[2:], late.gamma
    np.testing.assert_allclose(g_late - g_late[0], g_full - g_full[0], rtol=1e-9)
    # the zone narrows, so the strain per drive of pair 3 exceeds that of pairs 1-2: the
    # extrapolated origin is right to a few per cent of the strain before the first frame
    assert g_late[0] == pytest.approx(g_full[0], rel=0.08)
    # without the shear start the strain before the first frame is lost
    lost = ShearSeries(_params(stationary_zone=zone)).compute(frames[2:])
    assert lost.gamma[0] == 0.0 and g_full[0] > 0.05


def test_constant_zone_gives_the_exact_origin_and_frames_before_the_start_are_dropped():
    frames = _frames(np.full(8, 3.0), t0=5000)
    zone = (0.0, 3.0)
    full = ShearSeries(_params(shear_start=5000, stationary_zone=zone)).compute(frames)
    late = ShearSeries(_params(shear_start=5000, stationary_zone=zone)).compute(frames[3:])
    np.testing.assert_allclose(late.gamma, full.gamma[3:], rtol=1e-9)
    # a shear start after the first frames: the earlier frames are not analysed
    after = ShearSeries(_params(shear_start=7000, stationary_zone=zone)).compute(frames)
    assert after.density["timestep"].iloc[0] == 7000 and after.gamma[0] == 0.0


def test_run_json_records_of_the_shear_start_are_read():
    assert flatten_run_json({"shear_start_step": 1200})["shear_start"] == 1200
    old = {"stages": {"settle": {"first_step": 0}, "shear": {"first_step": 40}}}
    assert flatten_run_json(old)["shear_start"] == 40
    params = CellParams.from_mapping({"geometry": "straight", "d": 1, "timestep": 1,
                                      "speed": 1, "shear_start_step": 7})
    assert params.shear_start == 7


def test_cumulative_profile_is_the_drive_weighted_mean_of_the_increments():
    frames = _frames(WIDTHS)
    inc = ShearSeries(_params(stationary_zone=(0.0, 2.0))).compute(frames)
    cum = ShearSeries(_params(profile="cumulative", stationary_zone=(0.0, 2.0))).compute(frames)
    # the same strain, placed at the end of each cumulative interval
    np.testing.assert_allclose(cum.gamma, inc.gamma)
    np.testing.assert_allclose(cum.widths["gamma [1]"], inc.gamma[1:])
    assert (cum.widths["timestep0"] == 0).all()
    # the cumulative profile after k pairs is the mean of the k increment profiles (equal
    # drives, grains moving along x only: the same grains in the same bins)
    def table(series, k):
        t = series.profiles
        return t[(t["pair"] == k) & (t["layer"] == "surface")]["D [1]"].to_numpy()

    for k in (1, 5, 12):
        mean = np.mean([table(inc, j) for j in range(k)], axis=0)
        np.testing.assert_allclose(table(cum, k - 1), mean, atol=1e-9)
    w_cum = cum.widths["surface: w"]
    assert np.all((w_cum > WIDTHS.min()) & (w_cum < WIDTHS.max() * 1.01))
    assert w_cum.iloc[-1] > inc.widths["surface: w"].iloc[-1] * 1.1  # it keeps the history
    # beyond one x period (6 d) of the moving side, without image flags: still exact
    long = ShearSeries(_params(profile="cumulative", stationary_zone=(0.0, 3.0))).compute(
        _frames(np.full(24, 3.0), n=1500))
    assert table(long, 23)[-1] == pytest.approx(1.0, abs=1e-3)  # the erf tail: 1 - 8e-5
    assert long.widths["surface: w"].iloc[-1] == pytest.approx(3.0, rel=0.03)


def test_base_grains_below_zero_are_not_profiled_with_the_default_types():
    frames = _frames(np.full(8, 3.0), base=True, base_only_first=True)
    zone = (0.0, 3.0)
    series = ShearSeries(_params(stationary_zone=zone, slices=[(0.5, 2.0)])).compute(frames)
    # the base-only first frame is skipped, every profile is the grains' erf of width 3 d
    assert len(series.widths) == 7
    np.testing.assert_allclose(series.widths["surface: w"], 3.0, rtol=0.03)
    np.testing.assert_allclose(series.widths["slice 0.5-2 d: w"], 3.0, rtol=0.03)
    assert series.z_bottom == pytest.approx(0.0, abs=0.05)  # the grains' bottom, not the base
    # keeping every type (the old behaviour) profiles the base alone in the first pair
    every = ShearSeries(_params(stationary_zone=zone, types=None)).compute(frames)
    assert every.widths["surface: n"].iloc[0] == 600
    assert not np.isclose(every.widths["surface: w"].iloc[0], 3.0, rtol=0.3)


def _write_dump(path, frames):
    cols = ["id", "type", "x", "y", "z", "radius"]
    with open(path, "w") as fh:
        for f in frames:
            fh.write(f"ITEM: TIMESTEP\n{f.timestep}\nITEM: NUMBER OF ATOMS\n{f.n}\n"
                     "ITEM: BOX BOUNDS pp ff ff\n")
            for lo, hi in f.box:
                fh.write(f"{lo:.10g} {hi:.10g}\n")
            fh.write("ITEM: ATOMS " + " ".join(cols) + "\n")
            np.savetxt(fh, np.column_stack([f[c] for c in cols]),
                       fmt=["%d", "%d", "%.10g", "%.10g", "%.10g", "%.10g"])


def test_cli_options_of_the_estimator(tmp_path, capsys):
    from analysis.cli import main

    frames = _frames(np.full(8, 3.0), base=True, base_only_first=True, t0=2000)
    dump = tmp_path / "dump.foreign"
    _write_dump(dump, frames[:1] + frames[2:])  # the base alone, then from the 2nd pair on
    common = ["analyze", str(dump), "--no-progress", "--geometry", "straight", "--d", "1",
              "--timestep", str(DT), "--speed", str(V), "--stationary-zone", "0", "3"]
    out = tmp_path / "out"
    assert main(common + ["-o", str(out), "--types", "1", "--shear-start", "2000",
                          "--profile", "cumulative", "--no-bin-correction"]) == 0
    text = capsys.readouterr().out
    assert "before the first frame" in text
    widths = pd.read_csv(out / "widths.csv")
    assert len(widths) == 6 and (widths["timestep0"] == 4000).all()
    np.testing.assert_allclose(widths["surface: w"], 3.0, rtol=0.03)
    # γ at the first pair's end: 3 pairs of the constant zone, 1 of them before the first frame
    ds = V * STEPS * DT
    assert widths["gamma [1]"].iloc[0] == pytest.approx(
        3 * ds * erf_one_sigma() / 6.0, rel=0.05)
    assert main(common + ["-o", str(tmp_path / "bad"), "--types", "one"]) == 2
    assert "--types" in capsys.readouterr().err


def erf_one_sigma():
    """erf(w_s / (√2 w)) at w = w_s: the zone strain of an erf profile is ds·that/(2 w_s)."""
    from scipy.special import erf

    return erf(1 / np.sqrt(2))


def test_cylinder_cumulative_profile_beyond_half_a_turn():
    # the disk side turns 0.3 rad per pair, 12 pairs: 3.6 rad > π since the first frame
    rng = np.random.default_rng(4)
    n, dtheta, omega = 6000, 0.3, 0.3 / (STEPS * DT)
    r = np.sqrt(rng.uniform(0, 18**2, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    z = rng.uniform(0.5, 4.0, n)
    frac = 1 - erf_profile(r, 10.0, 2.0)
    box = np.array([[-20.0, 20.0], [-20.0, 20.0], [0.0, 6.0]])
    frames = []
    for k in range(13):
        a = phi + k * dtheta * frac
        data = {"id": np.arange(n), "type": np.ones(n, int), "x": r * np.cos(a),
                "y": r * np.sin(a), "z": z, "radius": np.full(n, 0.5)}
        frames.append(analysis.Frame(k * STEPS, box, (False, False, False), data))
    params = CellParams("cylinder", D, DT, angular_velocity=omega, axis=(0.0, 0.0),
                        profile="cumulative", stationary_zone=(10.0, 2.0))
    series = ShearSeries(params).compute(frames)
    t = series.profiles
    last = t[(t["pair"] == 11) & (t["layer"] == "surface")]
    assert last["D [1]"].iloc[0] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(series.widths["surface: w"], 2.0, rtol=0.03)


# ---------------------------------------------------------------- the error of a pair's width
BENCH = Path(__file__).resolve().parents[3] / "benchmarks" / "bench_estimator.py"


def test_width_scatter_matches_the_naive_neighbour_lists():
    rng = np.random.default_rng(4)
    for half in (1, 3, 5):
        w = rng.normal(3, 0.5, 40)
        w[rng.random(40) < 0.15] = np.nan
        np.testing.assert_allclose(width_scatter(w, half), naive.width_scatter(list(w), half),
                                   rtol=1e-12, equal_nan=True)
    assert np.all(np.isnan(width_scatter([1.0, np.nan, 2.0])))
    with pytest.raises(ValueError, match="half"):
        width_scatter([1.0, 2.0, 3.0], 0)


@pytest.mark.slow
def test_single_run_width_error_covers_the_ensemble_value():
    # synthetic realizations with the measured noise (bench estimator): every pair's zone
    # fluctuates (width ±20 %, centre ±0.5 d) about a transient w(γ); the ensemble's value at
    # pair k is the width of the expected pooled profile, sqrt(w_k² (1 + 0.2²) + 0.5²)
    spec = importlib.util.spec_from_file_location("bench_estimator", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rng = np.random.default_rng(8)
    n_pairs, n_real = 60, 6
    true = 3.5 - 1.5 * np.exp(-np.arange(n_pairs) / 15.0)
    ref = np.sqrt(true**2 * (1 + 0.2**2) + 0.5**2)
    hits_run, hits_fit = [], []
    for _ in range(n_real):
        w, fit_err = np.empty(n_pairs), np.empty(n_pairs)
        for k in range(n_pairs):
            y, d, edges, _ = bench.synthetic_pairs(rng, 1, true[k], 1.8, wander=(0.2, 0.5))
            mean, sem, _ = binned_mean(y, d, edges)
            f = fit_zone(0.5 * (edges[1:] + edges[:-1]), mean, sem, bin_width=1.0)
            w[k], fit_err[k] = f.w, f.w_err
        err = np.hypot(width_scatter(w), fit_err)
        ok = np.isfinite(w)
        hits_run.append(np.abs(w - ref)[ok] < err[ok])
        hits_fit.append(np.abs(w - ref)[ok] < fit_err[ok])
    cover, cover_fit = np.concatenate(hits_run).mean(), np.concatenate(hits_fit).mean()
    # 360 pairs: binomial 3 se = 0.074 about 0.68 (the errors are estimated from ~10
    # residuals each, which lowers the expected coverage to ~0.66); the fit's own error
    # (the estimate before this change) covers far less
    assert 0.58 < cover < 0.78, cover
    assert cover_fit < 0.5, cover_fit
