"""CSV tables and PNG plots of a :class:`~analysis.observables.series.ShearSeries`.

Files written by :func:`write_run_results` into the output directory:

``widths.csv``  per frame pair: γ, w, y0 (m) with errors and fit flags, per layer (``w_err``:
the pairs' scatter with ``w_fit_err``, the propagated error, in quadrature)
``profiles.csv``  every normalised profile D(y) or D(r) (long format)
``density.csv``  per frame: γ and the packing fraction in the zone centre
``density_profiles.csv``  packing fraction across the cell, one column per frame
``density_height.csv``  packing fraction against height, one column per frame
``order.csv``  per frame: γ, S, Θ_av, Θ_mean, rods used (multisphere runs only)
``relaxation.csv``  exponential relaxation fits (x0, x∞, γc with errors, ok, reason)
``summary.json``  parameters, stationary zone and the γc values
``profiles.png``, ``w_vs_gamma.png``, ``density_vs_gamma.png``, ``order_vs_gamma.png``
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from analysis.erffit import erf_profile
from analysis.figures import save_figure
from splitbase.files import write_json
from splitbase.provenance import provenance

__all__ = ["plot_profiles", "plot_relaxation", "write_run_results"]


def write_run_results(series, out_dir, run: dict | None = None) -> list[Path]:
    """Write the CSV tables, ``summary.json`` and the PNG plots of a computed series.

    Parameters
    ----------
    series : ShearSeries
        A computed series.
    out_dir : str or pathlib.Path
        Created if missing.
    run : dict, optional
        How complete the analysed run is (:func:`analysis.pipelines.status.run_status`), recorded as
        ``summary.json`` key ``run``: a partial run's summary says so.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save_csv(df, name):
        if df is not None:
            df.to_csv(out / name, index=False)
            written.append(out / name)

    save_csv(series.widths, "widths.csv")
    save_csv(series.profiles, "profiles.csv")
    save_csv(series.density, "density.csv")
    save_csv(series.density_profiles, "density_profiles.csv")
    save_csv(series.height_profiles, "density_height.csv")
    save_csv(series.order, "order.csv")
    save_csv(series.relaxation_table, "relaxation.csv")
    y0_s, w_s = series.stationary_zone
    summary = {
        "params": series.params.as_dict(),
        "stationary_zone": {"y0 [m]": y0_s, "w [m]": w_s},
        "n_frames": int(series.gamma.size),
        "skipped_frames": list(series.skipped_frames),
        "run": run,
        "provenance": provenance(),
        "gamma_final": float(series.gamma[-1]),
        "gamma0": float(series.gamma0),
        "relaxation": {k: {"gamma_c": v.gamma_c, "gamma_c_err": v.gamma_c_err,
                           "ok": v.ok, "reason": v.reason}
                       for k, v in series.relaxation.items()},
    }
    write_json(out / "summary.json", summary)
    written.append(out / "summary.json")
    for plot in (_plot_profiles, _plot_widths, _plot_density, _plot_order):
        path = plot(series, out)
        if path is not None:
            written.append(path)
    return written


def _coord(series):
    return "y" if series.params.geometry == "straight" else "r"


def _plot_profiles(series, out):
    return plot_profiles(series.profiles, series.widths, series.params.d, _coord(series),
                         series.stationary_zone, out / "profiles.png")


def plot_profiles(prof, widths, d: float, coord: str, stationary_zone, path,
                  note: str = "") -> Path:
    """Up to five profiles of each layer, spread over the strain, with their erf fits.

    Parameters
    ----------
    prof : pandas.DataFrame
        Long-format profiles (``profiles.csv``): ``pair``, ``layer``, ``gamma [1]``,
        ``{coord} [m]``, ``D [1]``, ``D_err [1]``.
    widths : pandas.DataFrame
        One row per pair (row k = pair k) with ``{layer}: w`` and ``{layer}: y0`` (m).
    d : float
        Grain diameter (m): the plot's unit.
    coord : str
        ``"y"`` (straight) or ``"r"`` (cylinder).
    stationary_zone : (float, float)
        ``(y0_s, w_s)`` (m), drawn as dotted lines at y0_s ± w_s.
    path : path-like
        The PNG written.
    note : str
        Appended to each panel's title (e.g. "pooled over 4 realizations").

    Returns
    -------
    pathlib.Path
    """
    layers = list(dict.fromkeys(prof["layer"]))
    fig = Figure(figsize=(5.5 * len(layers), 4.2))
    axes = fig.subplots(1, len(layers), squeeze=False)
    y0_s, w_s = stationary_zone
    for ax, layer in zip(axes[0], layers, strict=True):
        sub = prof[prof["layer"] == layer]
        pairs = np.unique(sub["pair"])
        pick = np.unique(np.linspace(0, pairs.size - 1, min(5, pairs.size)).round().astype(int))
        cmap = mpl.colormaps["viridis"]
        for j, k in enumerate(pairs[pick]):
            rows = sub[sub["pair"] == k]
            color = cmap(j / max(1, pick.size - 1))
            g = rows["gamma [1]"].iloc[0]
            x = rows[f"{coord} [m]"].to_numpy() / d
            ax.errorbar(x, rows["D [1]"], yerr=rows["D_err [1]"], fmt="o", ms=3, color=color,
                        label=f"γ = {g:.3g}")
            w = widths[f"{layer}: w"].iloc[k]
            y0 = widths[f"{layer}: y0"].iloc[k]
            if np.isfinite(w):
                xf = np.linspace(x.min(), x.max(), 300)
                fit = erf_profile(xf, y0 / d, w / d)
                dn = rows["D [1]"].to_numpy()
                if np.nanmean(dn[-len(dn) // 3:]) < np.nanmean(dn[: len(dn) // 3]):
                    fit = 1 - fit
                ax.plot(xf, fit, "-", color=color, lw=1, label=f"  erf fit w = {w / d:.2f} d")
            elif f"{layer}: reason" in widths:
                why = widths[f"{layer}: reason"].iloc[k]
                ax.plot([], [], " ", label=f"  no fit: {why}" if isinstance(why, str) else
                        "  no fit")
        for edge in (y0_s - w_s, y0_s + w_s):
            ax.axvline(edge / d, ls=":", color="grey")
        ax.set_xlabel(f"{coord} / d")
        ax.set_ylabel("normalised displacement D")
        ax.set_title(f"{layer}, {note}" if note else layer)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def plot_relaxation(ax, fit, gmax, scale=1.0, color="k", label=""):
    """Draw a :class:`analysis.observables.relax.RelaxFit` on ``ax`` from γ = 0 to ``gmax``
    (values divided by ``scale``), or its failure reason in the legend."""
    if not fit.ok:
        ax.plot([], [], " ", label=f"{label}relaxation fit: {fit.reason}")
        return
    g = np.linspace(0, gmax, 300)
    ax.plot(g, fit(g) / scale, "-", color=color,
            label=f"{label}fit γc = {fit.gamma_c:.3g} ± {fit.gamma_c_err:.2g}")


def _plot_widths(series, out):
    d = series.params.d
    wt = series.widths
    layers = [c[: -len(": w")] for c in wt.columns if c.endswith(": w")]
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.subplots()
    g = wt["gamma [1]"].to_numpy()
    for layer in layers:
        ax.errorbar(g, wt[f"{layer}: w"] / d, yerr=wt[f"{layer}: w_err"] / d, fmt="o", ms=3,
                    label=layer)
    plot_relaxation(ax, series.relaxation["w [m]"], np.nanmax(g), d, label="surface ")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("zone width w / d")
    ax.legend(fontsize=8)
    return save_figure(fig, out / "w_vs_gamma.png")


def _plot_density(series, out):
    d = series.params.d
    den = series.density
    prof = series.density_profiles
    c = _coord(series)
    fig = Figure(figsize=(15, 4.2))
    a1, a2, a3 = fig.subplots(1, 3)
    g = den["gamma [1]"].to_numpy()
    a1.plot(g, den["phi_zone [1]"], "o", ms=3, label="zone centre")
    plot_relaxation(a1, series.relaxation["phi_zone [1]"], np.nanmax(g))
    a1.set_xlabel("strain γ")
    a1.set_ylabel("packing fraction φ")
    a1.legend(fontsize=8)
    cols = list(prof.columns[1:])
    pick = np.unique(np.linspace(0, len(cols) - 1, min(4, len(cols))).round().astype(int))
    for k in pick:
        a2.plot(prof[f"{c} [m]"] / d, prof[cols[k]], "-", lw=1, label=cols[k].split("@ ")[1])
    y0_s, _ = series.stationary_zone
    hw = series.params.zone_halfwidth
    for edge in (y0_s / d - hw, y0_s / d + hw):
        a2.axvline(edge, ls="--", color="grey")
    a2.set_xlabel(f"{c} / d")
    a2.set_ylabel("packing fraction φ")
    a2.legend(fontsize=8)
    hp = series.height_profiles
    z0 = hp["z [m]"].iloc[0]
    for k in pick:
        col = hp.columns[1 + k]
        a3.plot(hp[col], (hp["z [m]"] - z0) / d, "-", lw=1, label=col.split("@ ")[1])
    a3.set_xlabel("packing fraction φ (whole cell)")
    a3.set_ylabel("height above the bottom / d")
    a3.legend(fontsize=8)
    return save_figure(fig, out / "density_vs_gamma.png")


def _plot_order(series, out):
    order = series.order
    if order is None:
        return None
    fig = Figure(figsize=(11, 4.2))
    a1, a2 = fig.subplots(1, 2)
    g = order["gamma [1]"].to_numpy()
    a1.plot(g, order["S [1]"], "o", ms=3, label="S")
    plot_relaxation(a1, series.relaxation["S [1]"], np.nanmax(g))
    a1.set_xlabel("strain γ")
    a1.set_ylabel("order parameter S")
    a1.legend(fontsize=8)
    a2.plot(g, order["theta_av [deg]"], "o", ms=3, label="Θ_av (director)")
    a2.plot(g, order["theta_mean [deg]"], "s", ms=3, mfc="none", label="mean rod angle")
    plot_relaxation(a2, series.relaxation["theta_av [deg]"], np.nanmax(g))
    a2.set_xlabel("strain γ")
    a2.set_ylabel("angle to streamlines (deg)")
    a2.legend(fontsize=8)
    return save_figure(fig, out / "order_vs_gamma.png")
