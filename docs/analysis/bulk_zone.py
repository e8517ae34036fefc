"""Draw ``bulk_zone.png`` and write ``bulk_zone.csv`` / ``bulk_zone.inc``: the bulk zone
profile w(z) of a DEM run from its coarse-grained velocity, against the quarter circle and
the band model's own bulk profile.

Usage (from the repository root; RUN is a dem_cases run directory with a bulk dump, e.g. of
the preset ``calib_glass_rods_straight``, ``splitbottom dem run calib_glass_rods_straight``)::

    python docs/analysis/bulk_zone.py RUN [--from-displacement 30] [--width 1.0]
        [--spacing 0.5] [--band-R 512] [-o docs/analysis/bulk_zone]

The fields are averaged over the frame pairs after the slider has moved ``--from-displacement``
grain diameters (the stationary state); :func:`analysis.fields.bulk_zone` fits w(z) with the
kernel removed, measures the bed height H from φ and fits ``w_top``.  The band model is run
with the paper's reference distributions (P_p = G(1.5, 0.85), P_r = G(0.8, 0.2)) at
H̃ = round(H/d) rows, and its stationary bulk profile is
:meth:`analysis.band.BandRun.bulk_widths`.  Every number on the docs page is printed by this
script and written to ``bulk_zone.inc``.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import analysis
from analysis.band import quarter_circle, simulate
from analysis.fields import FieldOptions, bulk_zone, compute_fields
from analysis.io.rundir import find_inputs
from analysis.observables.cell import CellParams

BAND = {"m_p": 1.5, "sigma_p": 0.85, "m_r": 0.8, "sigma_r": 0.2, "refresh": "path+neighbours",
        "T": 600, "bulk_every": 5}


def dem_profile(run, from_d, width, spacing, window):
    dumps, meta, _ = find_inputs(run)
    cell = CellParams.from_mapping(meta)
    traj = analysis.read(dumps)
    steps = np.asarray(traj.timesteps, float)
    moved = (steps - steps[0]) * cell.timestep * cell.speed / cell.d
    frames = [int(i) for i in np.flatnonzero(moved >= from_d)]
    opts = FieldOptions(width=width, spacing=spacing)
    f = compute_fields(traj, cell, opts.model_copy(update={"frames": frames}))
    bz = bulk_zone(f, cell.speed, cell.z_bottom)
    # windows of `window` d of slider displacement: the spread of w(z) between them is the
    # statistical error of a window (the fit's own errors treat the correlated grid points as
    # independent and are far smaller); the error of the mean over n windows is std/sqrt(n)
    edges = np.arange(from_d, moved[-1] + 1e-9, window)
    wins = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        fr = [int(i) for i in np.flatnonzero((moved >= lo) & (moved <= hi + 1e-9))]
        if len(fr) >= 2:
            wins.append(bulk_zone(compute_fields(traj, cell, opts.model_copy(
                update={"frames": fr})), cell.speed, cell.z_bottom))
    z_t = bz.table["z [m]"].to_numpy()
    w_wins = np.array([np.interp(z_t, w.table["z [m]"], w.table["w [m]"], left=np.nan,
                                 right=np.nan) for w in wins])
    bz.table["w_window_std [m]"] = np.nanstd(w_wins, axis=0, ddof=1)
    first = traj[frames[0]]
    body = next((c for c in ("mol", "id_multisphere") if c in first.columns), None)
    grains = (f"{np.unique(first[body]).size} multisphere bodies ({first.n} spheres)" if body
              else f"{first.n} spheres")
    info = {"run": str(run), "case": meta.get("case", {}).get("name"), "dumps": dumps,
            "d_m": cell.d, "frames": len(frames), "n_samples": f.n_samples,
            "from_displacement_d": from_d, "total_displacement_d": float(moved[-1]),
            "grains": grains, "kernel_c_d": width, "spacing_d": spacing,
            "H_d": bz.height / cell.d, "w_top_d": bz.w_top / cell.d, "rms_dem": bz.rms,
            "window_d": window, "n_windows": len(wins),
            "window_w_top_d": [w.w_top / cell.d for w in wins],
            "window_rms": [w.rms for w in wins],
            "window_w_std_median_d": float(np.nanmedian(bz.table["w_window_std [m]"]) / cell.d)}
    return bz, cell, info


def band_profile(h_rows, R, seed=0):
    t0 = time.perf_counter()
    br = simulate({**BAND, "H": h_rows, "R": R}, seed=seed)
    bw = br.bulk_widths("stationary")
    ok = bw[bw["fit_ok"]].copy()
    # normalised like the DEM profile: w_top of the least-squares quarter-circle fit
    q, w = ok["quarter_circle"].to_numpy(), ok["w_lattice"].to_numpy()
    w_top = float(np.sum(w * q) / np.sum(q * q))
    ok["w_over_w_top"] = w / w_top
    rms = float(np.sqrt(np.mean((ok["w_over_w_top"] - q) ** 2)))
    return ok, {"band_H": h_rows, "band_R": R, "band_T": BAND["T"], "band_w_top_a": w_top,
                "rms_band": rms, "band_seconds": time.perf_counter() - t0}


def figure(bz, cell, band, info):
    fig = Figure(figsize=(10, 4.2))
    ax, bx = fig.subplots(1, 2)
    t = bz.table
    d = cell.d
    z_d = (t["z [m]"] - cell.z_bottom) / d
    err = t["w_window_std [m]"] / d / np.sqrt(info["n_windows"])
    ax.errorbar(t["w [m]"] / d, z_d, xerr=err, fmt="o", ms=3,
                label=f"DEM, {info['case']} (± std/√{info['n_windows']} of "
                      f"{info['window_d']:g} d windows)")
    zz = np.linspace(0, 1, 200)
    ax.plot(bz.w_top / d * quarter_circle(zz), zz * bz.height / d, "k--",
            label=f"w_top · quarter circle, w_top = {bz.w_top / d:.2f} d")
    ax.axhline(bz.height / d, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("w [d]")
    ax.set_ylabel("height above the split z [d]")
    ax.set_xlim(0, None)
    ax.set_title(f"zone width from the coarse-grained velocity (c = {info['kernel_c_d']} d, "
                 "removed)", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    bx.plot(t["w_over_w_top"], t["z_over_H"], "o", ms=3,
            label=f"DEM (rms dev {bz.rms:.3f})")
    bx.plot(band["w_over_w_top"], band["z_over_H"], "s-", ms=3, lw=0.8,
            label=f"band model, H̃ = {info['band_H']} (rms dev {info['rms_band']:.3f})")
    bx.plot(quarter_circle(zz), zz, "k--", label="quarter circle (Ries et al.; MRI, paper)")
    bx.set_xlabel("w / w_top")
    bx.set_ylabel("z / H")
    bx.set_xlim(0, 1.3)
    bx.set_ylim(0, 1)
    bx.set_title("normalised stationary bulk profile", fontsize=9)
    bx.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a dem_cases run directory with a bulk (shear_grains) dump")
    ap.add_argument("--from-displacement", type=float, default=30.0,
                    help="first frame: slider displacement [d] (default 30)")
    ap.add_argument("--width", type=float, default=1.0, help="kernel width c [d]")
    ap.add_argument("--spacing", type=float, default=0.5, help="grid spacing [d]")
    ap.add_argument("--window", type=float, default=10.0,
                    help="window of slider displacement [d] for the spread of w(z) (default 10)")
    ap.add_argument("--band-R", type=int, default=512, help="band-model realizations")
    ap.add_argument("-o", "--output", dest="out", default="docs/analysis/bulk_zone",
                    help="output folder")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bz, cell, info = dem_profile(args.run, args.from_displacement, args.width, args.spacing,
                                 args.window)
    band, binfo = band_profile(int(round(bz.height / cell.d)), args.band_R)
    info.update(binfo)
    t = bz.table.copy()
    t.insert(0, "z [d]", (t["z [m]"] - cell.z_bottom) / cell.d)
    t["w [d]"] = t["w [m]"] / cell.d
    t["w_err [d]"] = t["w_err [m]"] / cell.d
    t["w_window_std [d]"] = t["w_window_std [m]"] / cell.d
    t["y0 [d]"] = t["y0 [m]"] / cell.d
    t.to_csv(out / "bulk_zone.csv", index=False, float_format="%.5g")
    band.to_csv(out / "bulk_zone_band.csv", index=False, float_format="%.5g")
    figure(bz, cell, band, info).savefig(out / "bulk_zone.png", dpi=110)
    lower = t[t["z_over_H"] < 0.25]
    upper = t[t["z_over_H"].between(0.5, 1.0)]
    at = t.set_index("z [d]")
    info.update({
        "w_bottom_d": float(lower["w [d]"].iloc[0]),
        "z_bottom_row_d": float(lower["z [d]"].iloc[0]),
        "w_max_d": float(t["w [d]"].max()),
        "z_w_max_d": float(at["w [d]"].idxmax()),
        "w_surface_row_d": float(t["w [d]"].iloc[-1]),
        "z_surface_row_d": float(t["z [d]"].iloc[-1]),
        "rms_dem_upper": float(np.sqrt(np.mean((upper["w_over_w_top"]
                                                - upper["quarter_circle"]) ** 2))),
        "y0_bottom_d": float(t["y0 [d]"].iloc[0]), "y0_top_d": float(t["y0 [d]"].iloc[-1]),
    })
    (out / "bulk_zone.json").write_text(json.dumps(info, indent=2) + "\n")
    inc = [".. list-table:: measured by ``docs/analysis/bulk_zone.py`` (numbers in "
           "``bulk_zone.json``)", "   :header-rows: 1", "", "   * - quantity",
           "     - value"]

    def row(name, value):
        inc.extend([f"   * - {name}", f"     - {value}"])

    row("DEM run", f"``{info['case']}``, {info['grains']}, slider moved "
        f"{info['total_displacement_d']:.0f} d; {info['n_samples']} frame pairs after "
        f"{info['from_displacement_d']:g} d")
    row("bed height H (φ at half its bulk value)", f"{info['H_d']:.2f} d")
    wt = np.array(info["window_w_top_d"])
    row("w_top of the quarter-circle fit", f"{info['w_top_d']:.2f} d")
    row(f"w_top in the {info['n_windows']} windows of {info['window_d']:g} d",
        ", ".join(f"{v:.2f}" for v in wt) + f" d (mean {wt.mean():.2f}, std "
        f"{wt.std(ddof=1):.2f} d)")
    row("spread of w(z) between windows (median over heights of the std)",
        f"{info['window_w_std_median_d']:.2f} d")
    row("rms(w/w_top − quarter circle) in each window",
        ", ".join(f"{v:.3f}" for v in info["window_rms"]))
    row("w at the lowest row", f"{info['w_bottom_d']:.2f} d at z = {info['z_bottom_row_d']:.2f} d")
    row("largest w", f"{info['w_max_d']:.2f} d at z = {info['z_w_max_d']:.2f} d")
    row("w at the highest row", f"{info['w_surface_row_d']:.2f} d at z = "
        f"{info['z_surface_row_d']:.2f} d")
    row("zone centre y0, lowest → highest row", f"{info['y0_bottom_d']:+.2f} d → "
        f"{info['y0_top_d']:+.2f} d")
    row("rms(w/w_top − quarter circle), DEM: all rows / z/H ≥ 0.5",
        f"{info['rms_dem']:.3f} / {info['rms_dem_upper']:.3f}")
    row(f"rms(w/w_top − quarter circle), band model H̃ = {info['band_H']}, R = "
        f"{info['band_R']}", f"{info['rms_band']:.3f} (w_top = {info['band_w_top_a']:.2f} a)")
    (out / "bulk_zone.inc").write_text("\n".join(inc) + "\n")
    for k, v in info.items():
        print(f"{k}: {v}")
    print(f"wrote {out}/bulk_zone.png, .csv, _band.csv, .json, .inc")


if __name__ == "__main__":
    main()
