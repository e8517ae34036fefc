"""`splitbottom analyze` end to end on synthetic dumps written by the test.

The synthetic straight cell is a LIGGGHTS `dump custom` text file (written here, in the
format of the shipped real dumps) whose grains move between frames with an erf profile of
known width; the width relaxes exponentially with the paper's strain γ (computed here with
the same definition, analytically), the zone centre dilates (its grains shrink), and rods
align.  The analysis must
recover the characteristic strains.
"""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.special import erf

import analysis
from analysis.cli import main
from analysis.observables.series import CellParams, ShearSeries

D = 1e-3  # m
DT = 1e-5  # s
V = 0.01  # m/s
STEPS = 3000  # timesteps between frames: the slider moves 0.3 d per pair
W0, W_INF, GC_W = 4.0 * D, 2.0 * D, 0.4
PHI_DROP, GC_PHI = 0.06, 0.2
W_S = W_INF  # the stationary zone the analysis should find


def _write_frame(fh, ts, box, bounds, cols, data, rng):
    order = rng.permutation(len(data[cols[0]]))  # unsorted ids, as LIGGGHTS writes them
    fh.write(f"ITEM: TIMESTEP\n{ts}\nITEM: NUMBER OF ATOMS\n{len(order)}\n")
    fh.write(f"ITEM: BOX BOUNDS {bounds}\n")
    for lo, hi in box:
        fh.write(f"{lo:.10g} {hi:.10g}\n")
    fh.write("ITEM: ATOMS " + " ".join(cols) + " \n")
    table = np.column_stack([data[c] for c in cols])[order]
    fmt = ["%d" if c in ("id", "type", "mol", "ix", "iy", "iz") else "%.9g" for c in cols]
    np.savetxt(fh, table, fmt=fmt)


def synthetic_straight_cell(path, n_pairs=50, n=3600, rods=False, seed=0):
    """Write a synthetic straight-cell dump; returns the zone width of every pair."""
    rng = np.random.default_rng(seed)
    box = np.array([[0, 8 * D], [-15 * D, 15 * D], [0, 14 * D]])
    lx = box[0, 1]
    if rods:
        nb, k, spacing = n // 3, 3, 0.5 * D
        centre = np.column_stack([rng.uniform(0, lx, nb), rng.uniform(-15 * D, 15 * D, nb),
                                  rng.uniform(D, 10 * D, nb)])
        iso = rng.normal(size=(nb, 3))
        iso /= np.linalg.norm(iso, axis=1, keepdims=True)
        tilt = np.radians(10.0)
        target = np.array([np.cos(tilt), np.sin(tilt), 0.0])
        sign = np.where(rng.random(nb) < 0.5, -1.0, 1.0)[:, None]
    else:
        centre = np.column_stack([rng.uniform(0, lx, n), rng.uniform(-15 * D, 15 * D, n),
                                  rng.uniform(D / 2, 10 * D, n)])
    unwrapped_x = centre[:, 0].copy()
    gamma = 0.0
    widths = []
    ds = V * STEPS * DT
    with open(path, "w") as fh:
        for step in range(n_pairs + 1):
            # dilation of the zone centre, mimicked by shrinking the grains there: the
            # packing fraction falls as 1/(1 + eps) smoothly
            eps = PHI_DROP * (1 - np.exp(-gamma / GC_PHI))
            weight = np.exp(-0.5 * (centre[:, 1] / (3 * D)) ** 2)
            radius = 0.5 * D * (1 + eps * weight) ** (-1 / 3)
            if rods:
                f = 1 - np.exp(-gamma / 0.5)
                axes = (1 - f) * iso + f * sign * target
                axes /= np.linalg.norm(axes, axis=1, keepdims=True)
                t = (np.arange(k) - (k - 1) / 2) * spacing
                pos = (np.column_stack([unwrapped_x, centre[:, 1:]])[:, None]
                       + t[None, :, None] * axes[:, None]).reshape(-1, 3)
                mol = np.repeat(np.arange(1, nb + 1), k)
                radius = np.repeat(radius, k)
            else:
                pos = np.column_stack([unwrapped_x, centre[:, 1:]])
                mol = None
            image = np.floor(pos[:, 0] / lx).astype(int)
            data = {"id": np.arange(1, len(pos) + 1), "type": np.ones(len(pos), int),
                    "x": pos[:, 0] - image * lx, "y": pos[:, 1], "z": pos[:, 2],
                    "ix": image, "iy": np.zeros(len(pos), int), "iz": np.zeros(len(pos), int),
                    "radius": radius}
            cols = ["id", "type", "x", "y", "z", "ix", "iy", "iz", "radius"]
            if mol is not None:
                data["mol"] = mol
                cols.insert(2, "mol")
            _write_frame(fh, step * STEPS, box, "pp ff fm", cols, data, rng)
            if step == n_pairs:
                break
            # displacement of the next pair: erf profile with the width at the current γ
            w = W_INF + (W0 - W_INF) * np.exp(-gamma / GC_W)
            prof = 0.5 * (1 + erf(centre[:, 1] / (np.sqrt(2) * w)))
            # grain noise concentrated in the zone, as measured in DEM (bench estimator
            # --noise): 0.07 ds in the centre, 0.004 ds on the plateaus
            spread = ds * (0.004 + 0.14 * np.sqrt(prof * (1 - prof)))
            unwrapped_x += ds * prof + spread * rng.standard_normal(len(prof))
            # the paper's strain: mean of d(Δx)/dy over [−w_s, w_s] of the erf profile
            gamma += ds * erf(W_S / (np.sqrt(2) * w)) / (2 * W_S)
            widths.append(w)
    return np.array(widths)


@pytest.fixture(scope="module")
def spheres_dump(tmp_path_factory):
    path = tmp_path_factory.mktemp("cell") / "dump.synthetic"
    return path, synthetic_straight_cell(path)


def test_series_recovers_strain_width_and_their_relaxation(spheres_dump):
    path, true_w = spheres_dump
    params = CellParams("straight", d=D, timestep=DT, speed=V, slices=[(1.0, 4.0)])
    series = ShearSeries(params).compute(analysis.read(str(path)))
    y0_s, w_s = series.stationary_zone
    assert abs(y0_s) < 0.1 * D and w_s == pytest.approx(W_S, rel=0.1)
    # γ from the binned, noisy cumulative displacement against the analytic zone strain of
    # the generator's erf profiles over the fitted stationary zone [y0_s - w_s, y0_s + w_s]
    # (finite differences on 1-d bins read a few per cent low; seeds 0-4 stay within 8 %)
    ds = V * STEPS * DT
    jump = erf((y0_s + w_s) / (np.sqrt(2) * true_w)) - erf((y0_s - w_s) / (np.sqrt(2) * true_w))
    expect = np.cumsum(ds * 0.5 * jump / (2 * w_s))
    np.testing.assert_allclose(series.gamma[1:], expect, rtol=0.08, atol=0.005)
    wt = series.widths
    assert wt["surface: ok"].all()
    first = wt["surface: w"].iloc[0]
    assert first == pytest.approx(W0, rel=0.1)
    fit = series.relaxation["w [m]"]
    assert fit.ok, fit.reason
    # γc in the analysis' own strain: the generator's γc rescaled by its zone width
    assert fit.gamma_c == pytest.approx(GC_W * W_S / w_s, rel=0.15)
    assert fit.x_inf == pytest.approx(W_INF, rel=0.1)
    # the slice below the surface moves like the surface in this synthetic field
    assert np.nanmedian(np.abs(wt["slice 1-4 d: w"] - wt["surface: w"])) < 0.2 * D
    phi = series.density["phi_zone [1]"].to_numpy()
    assert phi[-1] < phi[0] * (1 - 0.5 * PHI_DROP)
    pf = series.relaxation["phi_zone [1]"]
    assert pf.ok and pf.gamma_c == pytest.approx(GC_PHI * W_S / w_s, rel=0.3)
    assert series.order is None


def test_cli_writes_tables_and_plots_from_a_run_directory(spheres_dump, tmp_path, capsys):
    path, _ = spheres_dump
    run = tmp_path / "run"
    run.mkdir()
    (run / "dump.synthetic").write_bytes(path.read_bytes())
    (run / "run.json").write_text(json.dumps({
        "geometry": "straight", "d": D, "timestep": DT, "speed": V,
        "dumps": "dump.synthetic"}))
    out = tmp_path / "out"
    assert main(["analyze", str(run), "-o", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "γc[w [m]]" in text and "stationary zone" in text
    for name in ("widths.csv", "profiles.csv", "density.csv", "density_profiles.csv",
                 "relaxation.csv", "summary.json", "profiles.png", "w_vs_gamma.png",
                 "density_vs_gamma.png"):
        assert (out / name).stat().st_size > 0, name
    widths = pd.read_csv(out / "widths.csv")
    assert {"gamma [1]", "surface: w", "surface: w_err"} <= set(widths.columns)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["relaxation"]["w [m]"]["ok"]


def test_cli_needs_the_drive_for_a_bare_dump(spheres_dump, tmp_path, capsys):
    path, _ = spheres_dump
    code = main(["analyze", str(path), "-o", str(tmp_path), "--geometry", "straight",
                 "--d", str(D), "--timestep", str(DT)])
    assert code == 2
    assert "speed [m/s] must be given" in capsys.readouterr().err
    with pytest.raises(ValueError, match="stationary_fraction"):
        CellParams("straight", d=D, timestep=DT, speed=V, stationary_fraction=2)


@pytest.mark.slow
def test_rods_align_and_order_is_reported(tmp_path):
    path = tmp_path / "dump.rods_synthetic"
    synthetic_straight_cell(path, n_pairs=30, n=4500, rods=True, seed=1)
    out = tmp_path / "out"
    code = main(["analyze", str(path), "-o", str(out), "--geometry", "straight", "--d", str(D),
                 "--timestep", str(DT), "--speed", str(V), "--no-progress"])
    assert code == 0
    order = pd.read_csv(out / "order.csv")
    assert order["S [1]"].iloc[0] < 0.3 < 0.8 < order["S [1]"].iloc[-1]
    assert order["theta_av [deg]"].iloc[-1] == pytest.approx(10.0, abs=2.0)
    assert (out / "order_vs_gamma.png").stat().st_size > 0


def synthetic_cylinder_cell(path, n_pairs=40, n=6000, seed=2, r_zone=12 * D):
    """A synthetic cylindrical cell: grains rotate about the z axis by Δθ_disk D(r) with
    D(r) = 1 − Φ((r − R)/w) and w relaxing with γ; returns the width of every pair."""
    rng = np.random.default_rng(seed)
    box = np.array([[-21 * D, 21 * D], [-21 * D, 21 * D], [0, 8 * D]])
    r = 20 * D * np.sqrt(rng.uniform(0, 1, n))
    theta = rng.uniform(-np.pi, np.pi, n)
    z = rng.uniform(D / 2, 5 * D, n)
    dtheta = OMEGA * STEPS * DT
    gamma, widths = 0.0, []
    with open(path, "w") as fh:
        for step in range(n_pairs + 1):
            data = {"id": np.arange(1, n + 1), "type": np.ones(n, int),
                    "x": r * np.cos(theta), "y": r * np.sin(theta), "z": z,
                    "radius": np.full(n, D / 2)}
            _write_frame(fh, step * STEPS, box, "ff ff fm", list(data), data, rng)
            if step == n_pairs:
                break
            w = W_INF + (W0 - W_INF) * np.exp(-gamma / GC_W)
            theta = theta + dtheta * 0.5 * (1 - erf((r - r_zone) / (np.sqrt(2) * w)))
            theta += rng.normal(0, 0.02 * D, n) / r
            # zone strain of r ∂(Δθ)/∂r over [R − w_s, R + w_s], by quadrature
            rr = np.linspace(r_zone - W_S, r_zone + W_S, 2001)
            slope = rr * dtheta * np.exp(-0.5 * ((rr - r_zone) / w) ** 2) / (np.sqrt(2 * np.pi) * w)
            gamma += np.trapezoid(slope, rr) / (2 * W_S)
            widths.append(w)
    return np.array(widths)


OMEGA = 0.3 * D / (12 * D) / (STEPS * DT)  # the disk edge moves 0.3 d per pair


@pytest.mark.slow
def test_cylinder_series_recovers_zone_and_width_relaxation(tmp_path):
    path = tmp_path / "dump.cylinder"
    true_w = synthetic_cylinder_cell(path)
    params = CellParams("cylinder", d=D, timestep=DT, angular_velocity=OMEGA)
    series = ShearSeries(params).compute(analysis.read(str(path)))
    r0, w_s = series.stationary_zone
    assert r0 == pytest.approx(12 * D, abs=0.2 * D) and w_s == pytest.approx(W_S, rel=0.1)
    wt = series.widths
    # the widest first pairs may be refused by the estimator's reach rule (the data must reach
    # 1.5 w on both sides of the zone); the first resolved one has the width put in
    ok = np.flatnonzero(wt["surface: ok"].to_numpy(bool))
    assert ok.size and ok[0] <= 2
    # the noisy axis side (a few grains per bin, angular noise / r) is cut from the moments
    # (analysis.erffit.EDGE_NOISE): 39 of the 40 pairs are resolved (9 without the cut), each
    # to about 9 % (its propagated error w_fit_err), and that error is honest: the rms of
    # (w − w_true) / w_fit_err over the pairs is 1.00 (sampling sd ≈ 0.11)
    w, err = wt["surface: w"].to_numpy(), wt["surface: w_fit_err"].to_numpy()
    assert ok.size >= 35
    assert abs(w[ok[0]] - true_w[ok[0]]) < 3 * err[ok[0]] and err[ok[0]] < 0.15 * true_w[ok[0]]
    z = (w[ok] - true_w[ok]) / err[ok]
    assert 0.7 < np.sqrt(np.mean(z**2)) < 1.4
    # the first ten resolved pairs together (se ≈ 3 %): measured 0.935
    assert np.mean(w[ok[:10]] / true_w[ok[:10]]) == pytest.approx(1.0, abs=0.1)
    fit = series.relaxation["w [m]"]
    assert fit.ok and fit.gamma_c == pytest.approx(GC_W * W_S / w_s, rel=0.2)
    prof = series.profiles
    assert "r [m]" in prof.columns and "u [rad]" in prof.columns
    first = prof[(prof["pair"] == 0) & (prof["layer"] == "surface") & (prof["r [m]"] > 2 * D)
                 & (prof["r [m]"] < 20 * D)]
    # the disk side co-rotates, the outside stands still: D(r) = 1 − Φ((r − R)/w0)
    # (bin averages of the curved profile add up to 0.02)
    expect = 0.5 * (1 - erf((first["r [m]"] - 12 * D) / (np.sqrt(2) * W0)))
    assert np.all(np.abs(first["D [1]"] - expect) < 4 * first["D_err [1]"] + 0.02)
    phi = series.density["phi_zone [1]"]
    assert np.all((phi > 0.3) & (phi < 0.7))
    # height profile over the disk r < r_max: 6000 spheres spread over 0.5 d < z < 5 d
    hp = series.height_profiles
    bulk = hp[(hp["z [m]"] > 1.5 * D) & (hp["z [m]"] < 4 * D)].iloc[:, 1:].to_numpy()
    r_max = series.edges[-1]
    expect = 6000 * np.pi / 6 * D**3 / (np.pi * r_max**2 * 4.5 * D)
    assert np.mean(bulk) == pytest.approx(expect, rel=0.03)


def test_dem_cases_run_json_layout_is_understood(spheres_dump, tmp_path, capsys):
    from analysis.io.rundir import flatten_run_json

    path, _ = spheres_dump
    meta = {"timestep_s": DT,
            "geometry": {"kind": "straight", "d_m": D, "speed": V,
                         "split": "y = 0, the y > 0 half-bottom moves along +x"},
            "dumps": {"shear_surface": "dumps/none.*.txt", "shear_grains": "dumps/g.*.txt"}}
    flat = flatten_run_json(meta)
    assert flat == {"geometry": "straight", "d": D, "speed": V, "timestep": DT,
                    "dumps": "dumps/g.*.txt"}
    cyl = flatten_run_json({"geometry": {"kind": "cylinder", "d_m": D,
                                         "angular_velocity": 2.0}})
    assert cyl["angular_velocity"] == 2.0 and cyl["axis"] == (0.0, 0.0)
    cyl = flatten_run_json({"geometry": {"kind": "cylinder", "axis_m": [0.1, 0.2],
                                         "z_bottom_m": 0.003}, "z_bottom": 0.004})
    assert cyl["axis"] == (0.1, 0.2) and cyl["z_bottom"] == 0.004  # flat keys win
    run = tmp_path / "run"
    (run / "dumps").mkdir(parents=True)
    (run / "dumps" / "g.0.txt").write_bytes(path.read_bytes())
    (run / "run.json").write_text(json.dumps(meta))
    assert main(["analyze", str(run), "--no-progress"]) == 0
    assert (run / "analysis" / "w_vs_gamma.png").stat().st_size > 0
    # the analysis ran with the parameters read from run.json, and fitted a stationary zone
    summary = json.loads((run / "analysis" / "summary.json").read_text())
    for key in ("geometry", "d", "speed", "timestep"):
        assert summary["params"][key] == flat[key], key
    y0, w = summary["stationary_zone"]["y0 [m]"], summary["stationary_zone"]["w [m]"]
    assert np.isfinite(y0) and w > 0


def test_multisphere_frames_ignore_stale_image_flags():
    # fix multisphere re-wraps a body's spheres without updating their ix: a sphere that
    # crosses x = L keeps ix = 0.  The frame wrapper must use the minimum image then.
    box = np.array([[0, 8 * D], [-4 * D, 4 * D], [0, 4 * D]])
    ids = np.arange(1, 5)
    y = np.array([-3, -1, 1, 3]) * D
    x0 = np.array([7.9, 7.9, 7.9, 7.9]) * D
    x1 = np.mod(x0 + 0.3 * D, 8 * D)
    frames = []
    for x in (x0, x1):
        data = {"id": ids, "mol": np.array([1, 1, 2, 2]), "x": x, "y": y,
                "z": np.full(4, D), "ix": np.zeros(4, int), "iy": np.zeros(4, int),
                "iz": np.zeros(4, int), "radius": np.full(4, D / 2)}
        frames.append(analysis.Frame(0, box, (True, False, False), data))
    from analysis.observables import StraightProfile

    prof = StraightProfile(np.linspace(-4 * D, 4 * D, 5), layer="all").compute_frames(
        *frames, 0.3 * D)
    np.testing.assert_allclose(prof.normalised, 1.0)
