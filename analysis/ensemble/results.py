"""The ensemble analysis: the realizations pooled, fitted, their errors, the files.

:class:`EnsembleAnalysis` pools the realizations' analyses (each a single run's tables,
``<run>/analysis/``; :mod:`analysis.ensemble.pool`), computes the jackknife errors, the error
against N and the centre wander (:mod:`analysis.ensemble.stats`); :func:`write_ensemble_results`
writes into ``ENSEMBLE/analysis/`` (the pipeline that runs it all:
:func:`analysis.pipelines.analyze.analyze_ensemble`):

``widths.csv``
    Per pair: ``pair``, ``gamma [1]``, ``gamma_err [1]`` and per layer ``<layer>: w``,
    ``: w_err``, ``: y0``, ``: y0_err`` (m; errors by the jackknife over realizations, or the
    single-run error with one realization: the pairs' scatter and ``: w_fit_err`` in
    quadrature), ``: ok``, ``: reason``, ``: w_fit_err`` (propagated per-bin errors), plus
    ``n_realizations``: the single-run columns, so the readers of a run's ``widths.csv``
    (:func:`analysis.calibration.load_curve`) read it as they are.
``profiles.csv``
    The pooled profiles (the single-run columns plus ``n_realizations``).
``realizations.csv``
    Per realization: index, analysis directory (relative to the ensemble directory), y0_s,
    w_s, first and last w.
``error_vs_n.csv``
    The error of w(γ) against the number of realizations pooled.
``summary.json``
    Parameters, N, the stationary zone ± errors, the centre wander, the per-realization w_s,
    the fitted exponent of the error against N.
``w_vs_gamma.png``, ``error_vs_n.png``, ``profiles.png``
    The pooled w(γ) with its error bars over the single realizations' curves; the error
    against N with the N^-1/2 reference; up to five pooled profiles per layer with the erf
    fits that gave their widths.
``relaxation.csv``
    Exponential relaxation fits (x0, x∞, γc with errors) of the pooled w(γ) and of the
    averaged packing fraction and rod order, weighted by their ensemble errors.
``density.csv``, ``order.csv``, ``density_vs_gamma.png``, ``order_vs_gamma.png``
    The zone-centre packing fraction (and, for rods, S, Θ_av) per frame, averaged over the
    realizations with their standard errors, at the pooled γ
    (:func:`analysis.ensemble.frames.frame_means`); written when every realization's
    analysis has the table.

:func:`ensemble_curves` returns the pooled w(γ) and the per-realization ones (what a
bootstrap over realizations in the calibration needs).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from analysis.calibration.data import load_curve
from analysis.ensemble.frames import err_column, frame_means
from analysis.ensemble.pool import (
    EnsembleProfiles,
    PoolEstimate,
    estimate,
)
from analysis.ensemble.stats import (
    JackknifeErrors,
    centre_wander,
    error_vs_n,
    jackknife_errors,
    leave_one_out,
)
from analysis.figures import save_figure
from analysis.io.tables import read_table
from analysis.observables.relax import fit_relaxation
from analysis.observables.series import width_scatter
from analysis.results import plot_profiles, plot_relaxation
from dem_cases.ensemble import EnsembleDir
from splitbase.files import write_json
from splitbase.provenance import provenance

__all__ = ["EnsembleAnalysis", "ensemble_curves", "write_ensemble_results"]


@dataclass
class EnsembleAnalysis:
    """The pooled analysis of an ensemble (see :func:`analysis.pipelines.analyze.analyze_ensemble`).

    Attributes
    ----------
    profiles : EnsembleProfiles
    pooled : PoolEstimate
        The estimate of all realizations pooled.
    errors : JackknifeErrors
    singles : list of PoolEstimate
        Each realization alone (the same estimator).
    wander : dict
        :func:`analysis.ensemble.stats.centre_wander`.
    error_table : pandas.DataFrame
        :func:`analysis.ensemble.stats.error_vs_n`.
    excluded : list of dict
        Realizations not analysed (not completed): index, status, reason.
    """

    profiles: EnsembleProfiles
    pooled: PoolEstimate
    errors: JackknifeErrors
    singles: list
    wander: dict
    error_table: pd.DataFrame
    excluded: list
    #: the ensemble directory: realizations.csv gives the analysis directories relative to it
    base: Path | None = None
    #: the pooled estimates with each realization left out (the jackknife's; [] for N = 1)
    loo: list = field(default_factory=list)

    @classmethod
    def compute(cls, ens: EnsembleProfiles, excluded: list | None = None, n_subsets: int = 4,
                seed: int = 0) -> EnsembleAnalysis:
        """Pool, fit and compute the errors of stacked realizations."""
        pooled = estimate(ens)
        if not pooled.stationary_ok:
            raise ValueError(f"no stationary zone in the pooled surface profile of "
                             f"{ens.n_realizations} realizations ({pooled.stationary_reason})")
        loo = leave_one_out(ens)
        errors = jackknife_errors(ens, full=pooled, loo=loo)
        singles = [estimate(ens, [r], ["surface"]) for r in range(ens.n_realizations)]
        return cls(ens, pooled, errors, singles, centre_wander(ens, pooled, singles),
                   error_vs_n(ens, n_subsets=n_subsets, seed=seed), list(excluded or []),
                   loo=loo)

    @property
    def n_realizations(self) -> int:
        return self.profiles.n_realizations

    @property
    def widths(self) -> pd.DataFrame:
        """Per pair: γ ± err, and per layer w, y0 ± errors (m), fit flags, N."""
        p, e, n = self.pooled, self.errors, self.n_realizations
        df = pd.DataFrame({"pair": np.arange(self.profiles.n_pairs), "gamma [1]": p.gamma,
                           "gamma_err [1]": e.gamma, "drive": self.profiles.drive})
        for ly in p.w:
            jk = n > 1
            ok = p.ok[ly] & (e.complete[ly] if jk else True)
            reason = [r if r or not jk or c else "a leave-one-out fit failed"
                      for r, c in zip(p.reason[ly], e.complete[ly], strict=True)]
            df[f"{ly}: w"] = p.w[ly]
            # one realization is one run: its error is the run's (ShearSeries: the pairs'
            # scatter with the propagated error in quadrature)
            df[f"{ly}: w_err"] = e.w[ly] if jk else np.hypot(width_scatter(p.w[ly]),
                                                             p.w_fit_err[ly])
            df[f"{ly}: y0"] = p.y0[ly]
            df[f"{ly}: y0_err"] = e.y0[ly] if jk else p.y0_fit_err[ly]
            df[f"{ly}: ok"] = ok
            df[f"{ly}: reason"] = reason
            df[f"{ly}: w_fit_err"] = p.w_fit_err[ly]
        df["n_realizations"] = n
        return df

    @property
    def profile_table(self) -> pd.DataFrame:
        """The pooled profiles in the long format of a run's ``profiles.csv``."""
        ens = self.profiles
        pooled = ens.pool()
        geo = ens.geometry == "straight"
        coord, du = ("y [m]", "u [m]") if geo else ("r [m]", "u [rad]")
        rows = []
        for ly in ens.layers:
            for k in range(ens.n_pairs):
                rows.append(pd.DataFrame({
                    "pair": k, "layer": ly, "gamma [1]": self.pooled.gamma[k], coord: ens.x,
                    "D [1]": pooled[ly]["D"][k], "D_err [1]": pooled[ly]["D_err"][k],
                    du: pooled[ly]["u"][k], "n [1]": pooled[ly]["n"][k],
                    "n_realizations": ens.n_realizations}))
        return pd.concat(rows, ignore_index=True)

    @property
    def realization_table(self) -> pd.DataFrame:
        """Per realization: its analysis directory and single-realization estimates (m)."""
        return pd.DataFrame({
            "index": np.arange(self.n_realizations),
            "analysis_dir": [os.path.relpath(s, self.base) if self.base is not None else s
                             for s in self.profiles.sources],
            "y0_s [m]": [s.y0_s for s in self.singles],
            "w_s [m]": [s.w_s for s in self.singles],
            "w_first [m]": [s.w["surface"][0] for s in self.singles],
            "w_last [m]": [s.w["surface"][-1] for s in self.singles]})

    def summary(self) -> dict:
        """The ``summary.json`` content (JSON-ready after :func:`json_clean`)."""
        p, e = self.pooled, self.errors
        t = self.error_table
        return {
            "kind": "ensemble",
            "params": self.profiles.params,
            "n_realizations": self.n_realizations,
            "errors": "jackknife over realizations (delete-one)" if self.n_realizations > 1
            else "erf fit covariance (one realization: no jackknife)",
            "stationary_zone": {"y0 [m]": p.y0_s, "y0_err [m]": e.y0_s, "w [m]": p.w_s,
                                "w_err [m]": e.w_s},
            "centre_wander": self.wander,
            "gamma_final": float(p.gamma_frames[-1]),
            "n_pairs": self.profiles.n_pairs,
            "realizations": self.realization_table.to_dict(orient="records"),
            "excluded": self.excluded,
            "error_vs_n": {"slope": t.attrs.get("slope"), "slope_err": t.attrs.get("slope_err"),
                           "expected_slope": -0.5},
        }


    def summary_lines(self) -> list[str]:
        """Human-readable summary in grain diameters (the CLI prints it)."""
        s = self.summary()
        d = self.profiles.d
        st, cw = s["stationary_zone"], s["centre_wander"]
        wt = self.widths
        lines = [f"ensemble of {s['n_realizations']} realizations ({s['errors']}), "
                 f"{s['n_pairs']} frame pairs, γ up to {s['gamma_final']:.3g}",
                 f"stationary zone (pooled): y0 = {st['y0 [m]'] / d:.3f} ± "
                 f"{st['y0_err [m]'] / d:.3f} d, w_s = {st['w [m]'] / d:.3f} ± "
                 f"{st['w_err [m]'] / d:.3f} d",
                 f"centre wander: y0_s spread {cw['y0_s_spread [m]'] / d:.3f} d over "
                 f"realizations, {cw['y0_pair_spread [m]'] / d:.3f} d over pairs (rms "
                 f"{cw['wander_rms [m]'] / d:.3f} d): it adds at most "
                 f"{cw['added_by_wander [m]'] / d:.3f} d to w_s (w_s without it "
                 f"{cw['w_s_without_wander [m]'] / d:.3f} d; fitted check: centred "
                 f"{cw['w_centred [m]'] / d:.3f} d, uncentred {cw['w_uncentred [m]'] / d:.3f} d)",
                 "per-realization w_s: " + ", ".join(f"{r['w_s [m]'] / d:.2f}"
                                                      for r in s["realizations"]) + " d",
                 f"error of w against N: exponent {s['error_vs_n']['slope']:.2f} ± "
                 f"{s['error_vs_n']['slope_err']:.2f} (N^-1/2: -0.5)",
                 "  gamma   ±err      w/d   ±err   ok"]
        for _, r in wt.iterrows():
            lines.append(f"  {r['gamma [1]']:.4f} {r['gamma_err [1]']:.4f}  "
                         f"{r['surface: w'] / d:6.3f} {r['surface: w_err'] / d:6.3f}  "
                         f"{'yes' if r['surface: ok'] else 'no: ' + str(r['surface: reason'])}")
        for e in s["excluded"]:
            lines.append(f"excluded realization {e['index']}: {e['status']} ({e['reason']})")
        return lines


def write_ensemble_results(result: EnsembleAnalysis, out) -> list[Path]:
    """Write the tables, ``summary.json`` and the plots of an ensemble analysis.

    Parameters
    ----------
    result : EnsembleAnalysis
    out : path-like
        Created if missing.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, df in (("widths.csv", result.widths), ("profiles.csv", result.profile_table),
                     ("realizations.csv", result.realization_table),
                     ("error_vs_n.csv", result.error_table)):
        df.to_csv(out / name, index=False)
        files.append(out / name)
    write_json(out / "summary.json", {**result.summary(), "provenance": provenance()})
    files.append(out / "summary.json")
    files.append(_plot_widths(result, out / "w_vs_gamma.png"))
    files.append(_plot_error_vs_n(result, out / "error_vs_n.png"))
    p = result.pooled
    files.append(plot_profiles(result.profile_table, result.widths, result.profiles.d,
                               "y" if result.profiles.geometry == "straight" else "r",
                               (p.y0_s, p.w_s), out / "profiles.png",
                               note=f"pooled over {result.n_realizations} realizations"))
    relax = {}
    wt = result.widths
    ok = wt["surface: ok"].to_numpy(bool)
    relax["w [m]"] = fit_relaxation(wt["gamma [1]"].to_numpy()[ok],
                                    wt["surface: w"].to_numpy()[ok],
                                    _sigma(wt["surface: w_err"].to_numpy()[ok]))
    for table, plot, ylabels in (
            ("density.csv", "density_vs_gamma.png", {"phi_zone [1]": "packing fraction φ"}),
            ("order.csv", "order_vs_gamma.png",
             {"S [1]": "order parameter S", "theta_av [deg]": "Θ_av (deg)"})):
        means = frame_means(result.profiles.sources, table, p.gamma_frames)
        if means is None:
            continue
        means.to_csv(out / table, index=False)
        files.append(out / table)
        for col in ylabels:
            relax[col] = fit_relaxation(means["gamma [1]"].to_numpy(),
                                        means[col].to_numpy(),
                                        _sigma(means[err_column(col)].to_numpy()))
        files.append(_plot_frame_means(means, ylabels, relax, result.n_realizations,
                                       out / plot))
    pd.DataFrame([{"quantity": k} | asdict(v) for k, v in relax.items()]).to_csv(
        out / "relaxation.csv", index=False)
    files.append(out / "relaxation.csv")
    return files


def _sigma(err) -> np.ndarray | None:
    """The ensemble errors as fit weights, or None (unweighted) unless all are finite and
    positive (one realization has none)."""
    e = np.asarray(err, dtype=float)
    return e if e.size and np.all(np.isfinite(e) & (e > 0)) else None


def _plot_frame_means(means: pd.DataFrame, ylabels: dict, relax: dict, n: int,
                      path: Path) -> Path:
    """Each quantity against the pooled γ: the mean ± its standard error, the band between
    the realizations' lowest and highest values, and its relaxation fit."""
    fig = Figure(figsize=(5.5 * len(ylabels), 4.2))
    axes = fig.subplots(1, len(ylabels), squeeze=False)[0]
    g = means["gamma [1]"].to_numpy()
    for ax, (col, label) in zip(axes, ylabels.items(), strict=True):
        ax.fill_between(g, means[err_column(col, "min")], means[err_column(col, "max")],
                        color="C0", alpha=0.2, label=f"range of the {n} realizations")
        ax.errorbar(g, means[col], yerr=means[err_column(col)], fmt="o", ms=3, color="C0",
                    label="mean ± standard error")
        plot_relaxation(ax, relax[col], float(np.nanmax(g)))
        ax.set_xlabel("strain γ (pooled)")
        ax.set_ylabel(label)
        ax.set_title(f"zone centre, mean over {n} realizations", fontsize=9)
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def _plot_widths(result: EnsembleAnalysis, path: Path) -> Path:
    d = result.profiles.d
    wt = result.widths
    fig = Figure(figsize=(6, 4.4))
    ax = fig.subplots()
    for r, s in enumerate(result.singles):
        ax.plot(s.gamma, s.w["surface"] / d, "-", color="0.75", lw=0.8,
                label="single realizations" if r == 0 else None)
    ok = wt["surface: ok"].to_numpy(bool)
    ax.errorbar(wt["gamma [1]"][ok], wt["surface: w"][ok] / d,
                yerr=wt["surface: w_err"][ok] / d, xerr=wt["gamma_err [1]"][ok], fmt="o",
                ms=3.5, color="C0", capsize=2,
                label=f"pooled, N = {result.n_realizations} (jackknife errors)")
    p, e = result.pooled, result.errors
    ax.axhline(p.w_s / d, ls="--", color="C1",
               label=f"w_s = {p.w_s / d:.2f} ± {e.w_s / d:.2f} d" if math.isfinite(e.w_s)
               else f"w_s = {p.w_s / d:.2f} d")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("zone width w / d")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def _plot_error_vs_n(result: EnsembleAnalysis, path: Path) -> Path:
    d = result.profiles.d
    t = result.error_table
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.subplots()
    if len(t):
        ax.loglog(t["n_realizations"], t["w_err_mean [m]"] / d, "o", label="mean error of w")
        ax.loglog(t["n_realizations"], t["reference [m]"] / d, "--", color="grey",
                  label="∝ N^-1/2")
        slope = t.attrs.get("slope")
        if slope is not None and math.isfinite(slope):
            ax.set_title(f"fitted exponent {slope:.2f} ± {t.attrs['slope_err']:.2f}",
                         fontsize=9)
        ax.legend(fontsize=8)
    ax.set_xlabel("realizations pooled N")
    ax.set_ylabel("error of w / d (mean over pairs)")
    return save_figure(fig, path)


def ensemble_curves(ensemble_dir) -> tuple[pd.DataFrame, list[pd.DataFrame]]:
    """The pooled w(γ) of an analysed ensemble and the w(γ) of each realization.

    Parameters
    ----------
    ensemble_dir : path-like
        An ensemble directory whose ``analysis/`` was written by
        :func:`analysis.pipelines.analyze.analyze_ensemble`.

    Returns
    -------
    (pandas.DataFrame, list of pandas.DataFrame)
        The pooled curve (``gamma``, ``w``, ``w_err`` in d, jackknife errors) and the
        realizations' curves (the same columns, the single-run fit errors), validated as
        :func:`analysis.calibration.load_curve` returns them, in the order of
        ``realizations.csv`` (whose ``analysis_dir`` is relative to the ensemble directory).
    """
    ed = EnsembleDir(ensemble_dir)
    pooled, _ = load_curve(ed.path)
    reals = read_table(ed.analysis / "realizations.csv")
    return pooled, [load_curve(ed.path / a)[0] for a in reals["analysis_dir"]]
