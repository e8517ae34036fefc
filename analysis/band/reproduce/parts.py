"""The parts size, same, ratio and mr of :func:`analysis.band.reproduce.reproduce`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.band.plot import new_figure, plot_wgamma
from analysis.band.reproduce.cases import (
    _case_row,
    _colors,
    _curves,
    _params,
    _run_case,
    _save,
    _write,
)
from analysis.band.reproduce.curves import collapse_beta
from analysis.band.reproduce.scales import PAPER, Report, Scale
from analysis.band.stats import power_law_fit
from splitbase.stats import jackknife

_DEFINITIONS = {
    "alpha": "w_s ∝ H̃^α (log-log fit)",
    "beta_c": "decay strain γ_c ∝ H̃^β (log-log fit)",
    "beta_collapse": "β minimising the spread of w/w_s vs γ/H̃^β",
    "beta_min": "position of the minimum γ_min ∝ H̃^β (NaN: fewer than 3 heights with a "
                "significant minimum)",
    "nu_c": "decay event count n_c ∝ H̃^ν (nominal strain nδ/H̃ has β = ν − 1)",
}


def _exponents(sizes, per_case_feats, binned, sig_min) -> dict[str, float]:
    """The exponents of one set of per-height features (the full ensemble or a jackknife one)."""
    H = np.array(sizes, float)
    col = {k: [f[k] for f in per_case_feats] for k in ("w_s", "gamma_c", "gamma_min",
                                                       "event_c")}
    col["gamma_min"] = [g if ok else float("nan")
                        for g, ok in zip(col["gamma_min"], sig_min, strict=True)]
    if sum(sig_min) < 3:
        col["gamma_min"] = [float("nan")] * len(sig_min)
    return {
        "alpha": power_law_fit(H, col["w_s"])[0],
        "beta_c": power_law_fit(H, col["gamma_c"])[0],
        "beta_collapse": collapse_beta(list(zip(sizes, binned, strict=True)))[0],
        "beta_min": power_law_fit(H, col["gamma_min"])[0],
        "nu_c": power_law_fit(H, col["event_c"])[0],
    }


def _size_exponents(sc: Scale, cases, table: pd.DataFrame) -> pd.DataFrame:
    """The exponent table: values, jackknife and fit errors (index ``exponent``)."""
    H = np.array(sc.sizes, float)
    # γ_min only where the full ensemble shows a significant minimum, and only from 3 heights
    sig_min = table["has_minimum"].to_numpy()
    full = _exponents(sc.sizes, [c.features for c in cases], [c.binned for c in cases], sig_min)
    loo = [_exponents(sc.sizes, [c.loo_features[k] for c in cases],
                      [c.loo_binned[k] for c in cases], sig_min)
           for k in range(len(cases[0].loo))]
    fit_err = {
        "alpha": power_law_fit(H, table["w_stationary_lattice"],
                               table["w_stationary_err_lattice"])[1],
        "beta_c": power_law_fit(H, table["gamma_c"], table["gamma_c_err"])[1],
        "beta_collapse": float("nan"),
        "beta_min": power_law_fit(H, table["gamma_min"].where(sig_min),
                                  table["gamma_min_err"])[1] if sum(sig_min) >= 3
        else float("nan"),
        "nu_c": power_law_fit(H, table["event_c"], table["event_c_err"])[1],
    }
    return pd.DataFrame([
        {"exponent": k, "value": v, "err_jackknife": jackknife(v, [d[k] for d in loo]),
         "err_fit": fit_err[k], "n_sizes": len(sc.sizes), "definition": _DEFINITIONS[k]}
        for k, v in full.items()
    ]).set_index("exponent")


def _part_size(sc: Scale, seed, prog, out: Path, rep: Report):
    cases = [
        _run_case(f"size_H{H}", _params(sc, H, sc.T(H), sc.R, bulk_every=max(1, sc.T(H) // 200)),
                  seed + 100 * i, sc.K, sc.n_bins, prog)
        for i, H in enumerate(sc.sizes)
    ]
    table = pd.DataFrame([_case_row(c) for c in cases])
    ex = _size_exponents(sc, cases, table)
    curves = _curves(cases)
    a, b = ex.loc["alpha", "value"], ex.loc["beta_collapse", "value"]
    curves["w_star"] = curves["w_lattice"] / curves["H"] ** a
    curves["gamma_star"] = curves["gamma"] / curves["H"] ** b
    curves["w_star_paper"] = curves["w_lattice"] / curves["H"] ** PAPER["alpha"]
    curves["gamma_star_paper"] = curves["gamma"] / curves["H"] ** PAPER["beta"]
    _write(rep, out, "size_runs", table)
    _write(rep, out, "size_exponents", ex.reset_index())
    _write(rep, out, "size_curves", curves)
    for k in ex.index:
        rep.numbers[k] = float(ex.loc[k, "value"])
        rep.numbers[k + "_err"] = float(ex.loc[k, "err_jackknife"])
    _plot_size(sc, cases, table, curves, a, b, out, rep)
    return cases


def _plot_size(sc: Scale, cases, table, curves, a, b, out: Path, rep: Report) -> None:
    """The four panels of ``size_collapse.png``."""
    H = np.array(sc.sizes, float)
    fig, axes = new_figure(2, 2, width=5.2, height=4.0)
    cm = _colors(len(cases))
    for c, col in zip(cases, cm, strict=True):
        lab = f"H̃={c.run.H}"
        plot_wgamma(axes[0, 0], c.binned, label=lab, color=col)
        cd = curves[curves["case"] == c.name]
        cd = cd[cd["fit_ok"]]
        axes[0, 1].plot(cd["gamma_star"], cd["w_star"], "o-", ms=3, lw=1, color=col, label=lab)
        axes[1, 0].plot(cd["gamma_star_paper"], cd["w_star_paper"], "o-", ms=3, lw=1,
                        color=col, label=lab)
    axes[0, 0].set_title("P_p=G(1.5,0.85), P_r=G(0.8,0.2)", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    for ax, (aa, bb, what) in zip(
        (axes[0, 1], axes[1, 0]),
        ((a, b, "measured"), (PAPER["alpha"], PAPER["beta"], "paper's")), strict=True,
    ):
        ax.set_xscale("log")
        ax.set_xlabel(f"γ* = γ / H̃^{bb:.2f}")
        ax.set_ylabel(f"w* = w̃ / H̃^{aa:.2f}")
        ax.set_title(f"collapse with the {what} exponents α={aa:.2f}, β={bb:.2f}", fontsize=9)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=8)
    ax = axes[1, 1]
    for col, ycol, lab in (("C0", "w_stationary_lattice", "w_s (lattice units)"),
                           ("C1", "gamma_c", "γ_c"), ("C2", "gamma_min", "γ_min")):
        yerr = table[ycol.replace("_lattice", "") + "_err" if ycol != "w_stationary_lattice"
                     else "w_stationary_err_lattice"]
        ax.errorbar(H, table[ycol], yerr=yerr, fmt="o", color=col, label=lab, capsize=2)
        p, _, c0 = power_law_fit(H, table[ycol])
        if np.isfinite(p):
            hh = np.geomspace(H.min(), H.max(), 20)
            ax.plot(hh, c0 * hh**p, "-", color=col, lw=1, label=f"∝ H̃^{p:.2f}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("H̃ (lattice units)")
    ax.set_title("exponents (log-log fits)", fontsize=9)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7)
    _save(rep, fig, out / "size_collapse.png")


def _part_same(sc: Scale, seed, prog, out: Path, rep: Report, size_cases):
    cases = [
        _run_case(f"same_H{H}", _params(sc, H, sc.T(H), sc.R, prep={"m_p": 0.8, "sigma_p": 0.2}),
                  seed + 1000 + 100 * i, sc.K, sc.n_bins, prog)
        for i, H in enumerate(sc.same_sizes)
    ]
    table = pd.DataFrame([_case_row(c) for c in cases])
    _write(rep, out, "same_runs", table)
    _write(rep, out, "same_curves", _curves(cases))
    fig, axes = new_figure(1, 2, width=5.6, height=4.2)
    by_h = {c.run.H: c for c in size_cases or []}
    cm = _colors(len(cases))
    for ax, norm in zip(axes[0], (True, False), strict=True):
        for c, col in zip(cases, cm, strict=True):
            plot_wgamma(ax, c.binned, label=f"P_p = P_r = G(0.8,0.2), H̃={c.run.H}", color=col,
                        marker="^", normalized=norm)
            if c.run.H in by_h:
                plot_wgamma(ax, by_h[c.run.H].binned, color=col, marker=".", normalized=norm,
                            label=f"P_p = G(1.5,0.85), H̃={c.run.H}", errorbars=False)
        ax.legend(fontsize=7)
    axes[0, 0].set_title("P_p = P_r: no minimum expected", fontsize=9)
    axes[0, 1].set_title("absolute widths (paper: same stationary width)", fontsize=9)
    _save(rep, fig, out / "same_distribution.png")
    for c in cases:
        if c.run.H in by_h:
            rep.numbers[f"same: w_s(P_p=P_r)/w_s(P_p=G(1.5,0.85)), H={c.run.H}"] = float(
                c.run.stationary.w / by_h[c.run.H].run.stationary.w)
    rep.numbers["same: r_min (deepest, P_p=P_r)"] = float(table["r_min"].min())
    rep.numbers["same: any minimum"] = bool(table["has_minimum"].any())
    if size_cases:
        common = [c for c in size_cases if c.run.H in set(sc.same_sizes)]
        if common:
            rep.numbers["size: r_min (P_p≠P_r, same H)"] = float(
                min(c.features["r_min"] for c in common)
            )


def _part_ratio(sc: Scale, seed, prog, out: Path, rep: Report):
    cases = []
    i = 0
    for ratio in (0.5, 0.25):
        for m in sc.ratio_mr:
            p = _params(sc, sc.H_cases, sc.T(sc.H_cases), sc.R,
                        refr={"m_r": m, "sigma_r": round(ratio * m, 6)})
            c = _run_case(f"ratio{ratio}_mr{m}", p, seed + 2000 + 100 * i, sc.K, sc.n_bins, prog)
            c.params["ratio"] = ratio
            cases.append(c)
            i += 1
    table = pd.DataFrame([_case_row(c, ratio=c.params["ratio"]) for c in cases])
    # collapse measure: spread of w/w_s at common strains within and between ratio groups
    grid = np.geomspace(max(c.binned["gamma"].min() for c in cases),
                        min(c.binned["gamma"].max() for c in cases), 30)

    def on_grid(c):
        d = c.binned[c.binned["fit_ok"]]
        return np.interp(np.log(grid), np.log(d["gamma"]), d["w_over_w_stationary"])

    curves = {c.name: on_grid(c) for c in cases}
    spread = []
    group_mean = {}
    for ratio in (0.5, 0.25):
        vals = np.array([curves[c.name] for c in cases if c.params["ratio"] == ratio])
        group_mean[ratio] = vals.mean(axis=0)
        spread.append({"group": f"sigma_r/m_r={ratio}",
                       "rms_spread_w_over_ws": float(np.sqrt(np.mean(vals.std(axis=0) ** 2)))})
    spread.append({"group": "between the two ratios (group means)",
                   "rms_spread_w_over_ws": float(np.sqrt(np.mean(
                       (0.5 * (group_mean[0.5] - group_mean[0.25])) ** 2)))})
    _write(rep, out, "ratio_runs", table)
    _write(rep, out, "ratio_curves", _curves(cases, m_r=lambda c: c.params["m_r"],
                                             ratio=lambda c: c.params["ratio"]))
    _write(rep, out, "ratio_collapse", pd.DataFrame(spread))
    for s in spread:
        rep.numbers[f"ratio: rms spread, {s['group']}"] = s["rms_spread_w_over_ws"]
    fig, axes = new_figure(1, 1, width=6.2, height=4.4)
    ax = axes[0, 0]
    cm = _colors(len(sc.ratio_mr))
    for c in cases:
        j = sc.ratio_mr.index(c.params["m_r"])
        filled = c.params["ratio"] == 0.5
        line = plot_wgamma(ax, c.binned, color=cm[j], marker="o" if filled else "s",
                           label=f"m_r={c.params['m_r']}, σ_r/m_r={c.params['ratio']}",
                           errorbars=False)
        if not filled:
            line.set_markerfacecolor("none")
    ax.set_title(f"fixed σ_r/m_r (filled 0.5, open 0.25), H̃={sc.H_cases}, P_p=G(1.5,0.85)",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    _save(rep, fig, out / "ratio_collapse.png")


def _part_mr(sc: Scale, seed, prog, out: Path, rep: Report):
    cases = [
        _run_case(f"mr{m}", _params(sc, sc.H_cases, sc.T(sc.H_cases), sc.R,
                                    prep={"m_p": 0.8, "sigma_p": 0.7},
                                    refr={"m_r": m, "sigma_r": 0.7}),
                  seed + 3000 + 100 * i, sc.K, sc.n_bins, prog)
        for i, m in enumerate(sc.mr_series)
    ]
    table = pd.DataFrame([_case_row(c) for c in cases])
    _write(rep, out, "mr_runs", table)
    _write(rep, out, "mr_curves", _curves(cases, m_r=lambda c: c.params["m_r"]))
    fig, axes = new_figure(1, 1, width=6.0, height=4.2)
    ax = axes[0, 0]
    for c, col in zip(cases, _colors(len(cases)), strict=True):
        plot_wgamma(ax, c.binned, color=col, label=f"P_r=G({c.params['m_r']},0.7)")
    ax.set_title(f"P_p=G(0.8,0.7), series in m_r, H̃={sc.H_cases}", fontsize=9)
    ax.legend(fontsize=8)
    _save(rep, fig, out / "mr_series.png")
    for _, r in table.iterrows():
        rep.numbers[f"mr: depth of minimum, m_r={r['m_r']}"] = float(r["depth"])
