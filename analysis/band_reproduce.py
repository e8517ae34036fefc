"""The paper's model results (section "Model results"), measured with this implementation.

:func:`reproduce` runs the cases below, writes PNG + CSV per part and returns a
:class:`Report` whose numbers are the measured ones (nothing is hard-coded from the paper;
the paper's values only appear as labelled reference lines and in the comparison table).

Parts
-----
size
    w/w_stationary vs γ for P_p = G(1.5, 0.85), P_r = G(0.8, 0.2) at several H̃, the collapse
    w* = w̃/H̃^α, γ* = γ/H̃^β, and the fitted exponents: α from a log-log fit of the stationary
    width w_s(H̃); β three ways: the β minimising the spread of the w/w_s(γ/H̃^β) curves
    (:func:`collapse_beta`), a log-log fit of the decay strain γ_c (:func:`curve_features`),
    and of the position γ_min of the minimum when there is one.  The exponent ν of the decay
    *event count* n_c ∝ H̃^ν is reported too, because it fixes β for any other strain
    definition (e.g. the nominal strain nδ/H̃ has β = ν − 1).
    Run lengths grow as T ∝ H̃^1.6 so that every height ends at about the same γ/H̃ (the
    paper's β = 1 and α = 0.6 assumed only for choosing T).
same
    The same with P_p = P_r = G(0.8, 0.2): no minimum expected.
ratio
    Fixed σ_r/m_r (0.5 and 0.25) for several m_r (P_p = G(1.5, 0.85)).
mr
    P_p = G(0.8, 0.7), P_r = G(m_r, 0.7) for several m_r.
snapshots, mu, bulk
    One large run (H̃ = 100 in the full mode) with P_p = G(1.5, 0.85), P_r = G(0.8, 0.2):
    μ_eff snapshots at γ ≈ 0, 0.5, 2.5 and the end; the stationary mean and standard deviation of
    μ_eff inside the zone; the bulk zone profile w(z)/w_top against the quarter circle.

Errors
------
Every case is run as ``K`` independent sub-ensembles (seeds ``seed + k``); the curves use
their sum (exactly one ensemble of all realizations) and every derived number gets a
delete-one jackknife error over the sub-ensembles.  Exponent errors are jackknife errors
of the whole fit; the table also gives the fit's own standard error (scatter about the power
law).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.band import BandRun, NotStationaryWarning, quarter_circle
from analysis.band import run as band_run
from analysis.band_plot import new_figure, plot_wgamma, save

__all__ = ["PAPER", "PARTS", "Report", "Scale", "curve_features", "power_law_fit", "reproduce"]

#: What the paper reports for the model (for the comparison table only).
PAPER = {
    "alpha": 0.6,
    "beta": 1.0,
    "mu_mean": 0.83,
    "mu_std": 0.058,
}

PARTS = ("size", "same", "ratio", "mr", "snapshots", "mu", "bulk")

#: A curve has settled once its smoothed w/w_s is within this of 1 (collapse fits stop there).
TRANSIENT_EXCESS = 0.03

G_PREP = {"m_p": 1.5, "sigma_p": 0.85}
G_REFR = {"m_r": 0.8, "sigma_r": 0.2}


@dataclass(frozen=True)
class Scale:
    """Sizes of the reproduce runs.

    ``T`` of a case at height ``H`` is ``round(T_ref * (H / H_ref) ** T_exp)``.
    """

    sizes: tuple[int, ...]
    same_sizes: tuple[int, ...]
    H_cases: int
    H_big: int
    R: int
    K: int
    T_ref: int
    H_ref: int
    T_exp: float
    T_big: int
    R_big: int
    n_bins: int
    ratio_mr: tuple[float, ...] = (0.4, 0.8, 1.2)
    mr_series: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2)
    refresh: str = "path"

    def T(self, H: int) -> int:
        return max(20, int(round(self.T_ref * (H / self.H_ref) ** self.T_exp)))


FULL = Scale(sizes=(10, 14, 20, 28, 40), same_sizes=(10, 20), H_cases=16, H_big=100, R=128,
             K=4, T_ref=3000, H_ref=20, T_exp=1.6, T_big=8000, R_big=16, n_bins=45)
QUICK = Scale(sizes=(6, 8, 10), same_sizes=(8,), H_cases=8, H_big=12, R=16, K=4,
              T_ref=150, H_ref=8, T_exp=1.6, T_big=200, R_big=8, n_bins=20,
              ratio_mr=(0.4, 0.8), mr_series=(0.8, 0.2))
#: With the path's neighbours refreshed the transient is over by γ ≈ 10 (not ≈ 200): shorter.
FULL_NEIGHBOURS = replace(FULL, refresh="path+neighbours", T_ref=600, T_big=2000)
QUICK_NEIGHBOURS = replace(QUICK, refresh="path+neighbours", T_ref=60, T_big=80)
SCALES = {("path", False): FULL, ("path", True): QUICK,
          ("path+neighbours", False): FULL_NEIGHBOURS, ("path+neighbours", True): QUICK_NEIGHBOURS}
REFRESH_DIRS = {"path": "refresh_path", "path+neighbours": "refresh_neighbours"}


@dataclass
class Report:
    """What :func:`reproduce` measured and wrote."""

    outdir: Path
    quick: bool
    refresh: str = "path"
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    numbers: dict[str, float | str | bool] = field(default_factory=dict)
    run_time_s: float = 0.0

    def text(self) -> str:
        """A plain-text summary of the measured numbers and the files written."""
        lines = [f"band reproduce ({'quick' if self.quick else 'full'}) in "
                 f"{self.run_time_s:.0f} s -> {self.outdir}"]
        for k, v in self.numbers.items():
            lines.append(f"  {k:34s} {v:.4g}" if isinstance(v, float) else f"  {k:34s} {v}")
        if "comparison" in self.tables:
            lines.append("")
            lines.append(self.tables["comparison"].to_string(index=False))
        lines.append("")
        lines += [f"  wrote {p.name}" for p in self.files]
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# curve analysis
# --------------------------------------------------------------------------------------------


def _log_interp(x0, x1, y0, y1, level):
    """x (log-interpolated) where the segment (x0, y0)-(x1, y1) crosses ``level``."""
    if y1 == y0:
        return float(x1)
    t = (level - y0) / (y1 - y0)
    return float(math.exp(math.log(x0) + t * (math.log(x1) - math.log(x0))))


def _smooth(r: np.ndarray) -> np.ndarray:
    """Running mean over three neighbouring log-spaced bins (ends: two)."""
    if r.size < 3:
        return r.copy()
    out = np.convolve(r, np.ones(3) / 3, mode="same")
    out[0] = r[:2].mean()
    out[-1] = r[-2:].mean()
    return out


def curve_features(binned: pd.DataFrame) -> dict[str, float]:
    """Characteristic numbers of a w/w_s(γ) curve from :meth:`BandRun.wgamma_binned`.

    Returns
    -------
    dict
        ``r0``: initial w/w_s (mean of the first three bins, i.e. events 1-3);
        ``gamma_c``, ``event_c``: the decay strain and event count,
        ``ln γ_c = ln γ_1 + ∫ (r − 1) d ln γ / (r0 − 1)`` over the run (the area of the excess
        width in log strain; for ``r = 1 + A exp(−γ/g)`` it is ∝ g), NaN when r0 <= 1;
        ``r_min``, ``gamma_min``: the smallest w/w_s of the curve smoothed over three bins and
        its position (NaN when it lies in the last three bins or is not below 1, i.e. no
        interior minimum);
        ``depth = 1 − r_min``.
    """
    d = binned[binned["fit_ok"] & (binned["gamma"] > 0)]
    g = d["gamma"].to_numpy()
    ev = d["event"].to_numpy()
    r = d["w_over_w_stationary"].to_numpy()
    nan = float("nan")
    out = {"r0": nan, "r_min": nan, "gamma_min": nan, "gamma_c": nan, "event_c": nan,
           "depth": nan}
    if r.size < 4:
        return out
    r0 = float(r[:3].mean())
    out["r0"] = r0
    rs = _smooth(r)
    i = int(np.argmin(rs[: rs.size]))
    out["r_min"] = float(rs[i])
    out["depth"] = 1.0 - float(rs[i])
    if i < rs.size - 3 and rs[i] < 1.0:
        out["gamma_min"] = float(g[i])
    if r0 > 1:
        for key, x in (("gamma_c", g), ("event_c", ev)):
            lx = np.log(x)
            area = float(np.trapezoid(r - 1.0, lx))
            out[key] = float(np.exp(lx[0] + area / (r0 - 1.0)))
    return out


def collapse_beta(curves: list[tuple[float, pd.DataFrame]],
                  betas=None) -> tuple[float, np.ndarray]:
    """β that best collapses w/w_s(γ/H̃^β) curves of several heights.

    The cost of a β is the mean squared difference between every pair of curves (smoothed
    over three bins, interpolated linearly in log γ*) on their common γ* range, each pair on
    30 points, each curve up to where it first settles within :data:`TRANSIENT_EXCESS` of
    w_s (the stationary tails carry no information on β).  A β at which some pair overlaps
    over less than half of the shorter curve's log-strain range is not admissible (cost NaN):
    sliding the curves apart until little overlaps would otherwise look like a collapse.

    Parameters
    ----------
    curves : list of (H, binned DataFrame)
    betas : array_like, optional
        Grid scanned (default −2 to 3 in steps of 0.01).

    Returns
    -------
    beta : float
        The minimiser (NaN when no pair overlaps).
    cost : numpy.ndarray
        The cost on the grid.
    """
    betas = np.linspace(-2.0, 3.0, 501) if betas is None else np.asarray(betas, float)
    prepared = []
    for H, b in curves:
        d = b[b["fit_ok"] & (b["gamma"] > 0)]
        x, r = np.log(d["gamma"].to_numpy()), _smooth(d["w_over_w_stationary"].to_numpy())
        settled = np.nonzero(r <= 1.0 + TRANSIENT_EXCESS)[0]
        end = int(settled[0]) + 1 if settled.size and settled[0] >= 3 else x.size
        prepared.append((math.log(H), x[:end], r[:end]))
    cost = np.full(len(betas), np.nan)
    for k, beta in enumerate(betas):
        tot, n, admissible = 0.0, 0, True
        for i in range(len(prepared)):
            for j in range(i + 1, len(prepared)):
                hi, xi, ri = prepared[i]
                hj, xj, rj = prepared[j]
                xi_, xj_ = xi - beta * hi, xj - beta * hj
                lo, up = max(xi_[0], xj_[0]), min(xi_[-1], xj_[-1])
                shorter = min(xi[-1] - xi[0], xj[-1] - xj[0])
                if up - lo < 0.5 * shorter:
                    admissible = False
                    break
                grid = np.linspace(lo, up, 30)
                tot += float(np.mean((np.interp(grid, xi_, ri) - np.interp(grid, xj_, rj)) ** 2))
                n += 1
            if not admissible:
                break
        if admissible and n:
            cost[k] = tot / n
    if not np.any(np.isfinite(cost)):
        return float("nan"), cost
    return float(betas[int(np.nanargmin(cost))]), cost


def power_law_fit(x, y, y_err=None) -> tuple[float, float, float]:
    """Fit ``y = c · x^p`` by weighted least squares in log-log.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positive values; non-finite points are dropped.
    y_err : array_like, shape (n,), optional
        Standard errors of ``y`` (weights ``y/y_err`` in log space).

    Returns
    -------
    p, p_err, c : float
        Exponent, its standard error (scaled by the reduced χ² when > 1; NaN for two
        points without errors) and prefactor.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    e = np.ones_like(y) * np.nan if y_err is None else np.asarray(y_err, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    x, y, e = x[ok], y[ok], e[ok]
    nan = float("nan")
    if x.size < 2:
        return nan, nan, nan
    lx, ly = np.log(x), np.log(y)
    sig = e / y
    weighted = np.all(np.isfinite(sig) & (sig > 0))
    wts = 1.0 / sig if weighted else np.ones_like(ly)
    A = np.column_stack([lx, np.ones_like(lx)])
    Aw = A * wts[:, None]
    coef, *_ = np.linalg.lstsq(Aw, ly * wts, rcond=None)
    resid = (ly - A @ coef) * wts
    dof = x.size - 2
    cov = np.linalg.inv(Aw.T @ Aw)
    if weighted:
        chi2 = float(resid @ resid) / dof if dof > 0 else 1.0
        cov = cov * max(1.0, chi2)
    elif dof > 0:
        cov = cov * float(resid @ resid) / dof
    else:
        cov = cov * nan
    return float(coef[0]), float(np.sqrt(cov[0, 0])), float(np.exp(coef[1]))


def _jackknife(full: float, leave_one_out: list[float]) -> float:
    v = np.asarray(leave_one_out, float)
    if v.size < 2 or not np.all(np.isfinite(v)):
        return float("nan")
    k = v.size
    return float(np.sqrt((k - 1) / k * np.sum((v - v.mean()) ** 2)))


# --------------------------------------------------------------------------------------------
# running cases
# --------------------------------------------------------------------------------------------


@dataclass
class CaseResult:
    """A case: its combined run, the delete-one runs and derived numbers with errors."""

    name: str
    params: dict
    run: BandRun
    loo: list[BandRun]
    binned: pd.DataFrame
    features: dict[str, float]
    errors: dict[str, float]
    run_time_s: float
    loo_features: list = field(default_factory=list)
    loo_binned: list = field(default_factory=list)


class _Progress:
    """One tqdm bar over all events of all cases (each run reports its own count)."""

    def __init__(self, total: int, enabled):
        self.bar = None
        self.callback: Callable[[int], None] | None = None
        if enabled is True:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, unit="ev", unit_scale=True, desc="band reproduce")
        elif callable(enabled):
            self.callback = enabled
        self.done = 0

    def for_run(self, n_run: int):
        base = self.done

        def cb(n: int) -> None:
            now = base + int(n)
            if self.bar is not None:
                self.bar.update(now - self.bar.n)
            elif self.callback is not None:
                self.callback(now)

        self.done += n_run
        return cb

    def close(self):
        if self.bar is not None:
            self.bar.update(self.done - self.bar.n)
            self.bar.close()


def _run_case(name: str, params: dict, seed: int, K: int, n_bins: int, prog: _Progress,
              stationary_fraction: float = 0.25) -> CaseResult:
    import bandmodel

    sub_params = bandmodel.BandParams.from_dict({**params, "R": params["R"] // K})
    t0 = time.perf_counter()
    subs = []
    for k in range(K):
        cb = prog.for_run(sub_params.R * sub_params.T)
        subs.append(band_run(sub_params, seed=seed + k, progress=cb,
                             stationary_fraction=stationary_fraction))
    elapsed = time.perf_counter() - t0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStationaryWarning)
        full = BandRun.combine(subs)
        loo = [BandRun.combine(subs[:k] + subs[k + 1:], surface_only=True)
               for k in range(K)] if K > 1 else []
        binned = full.wgamma_binned(n_bins)
        feats = curve_features(binned)
        feats["w_s"] = full.stationary.w
        feats["gamma_final"] = float(full.gamma([full.T])[0])
        loo_feats, loo_binned = [], []
        for r in loo:
            lb = r.wgamma_binned(n_bins)
            f = curve_features(lb)
            f["w_s"] = r.stationary.w
            f["gamma_final"] = float(r.gamma([r.T])[0])
            loo_feats.append(f)
            loo_binned.append(lb)
    errors = {k: _jackknife(feats[k], [f[k] for f in loo_feats]) for k in feats}
    return CaseResult(name, params, full, loo, binned, feats, errors, elapsed, loo_feats,
                      loo_binned)


def _case_row(c: CaseResult, **extra) -> dict:
    st = c.run.stationary
    row = {"case": c.name, **extra, "H": c.run.H, "R": c.run.R, "T": c.run.T,
           "m_p": c.params["m_p"], "sigma_p": c.params["sigma_p"], "m_r": c.params["m_r"],
           "sigma_r": c.params["sigma_r"], "w_stationary_lattice": st.w,
           "w_stationary_err_lattice": c.errors["w_s"], "stationary_ok": st.ok,
           "stationary_drift": st.drift}
    for k in ("r0", "r_min", "depth", "gamma_c", "event_c", "gamma_min", "gamma_final"):
        row[k] = c.features[k]
        row[k + "_err"] = c.errors[k]
    row["has_minimum"] = bool(
        np.isfinite(c.features["gamma_min"]) and c.features["depth"] > 2 * c.errors["depth"]
        and c.features["depth"] > 0
    ) if np.isfinite(c.errors["depth"]) else bool(c.features["depth"] > 0.02)
    row["run_time_s"] = c.run_time_s
    return row


def _curves(cases: list[CaseResult], **labels) -> pd.DataFrame:
    frames = []
    for c in cases:
        df = c.binned.copy()
        df.insert(0, "case", c.name)
        df.insert(1, "H", c.run.H)
        for k, v in labels.items():
            df.insert(2, k, v(c))
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------------------------
# the parts
# --------------------------------------------------------------------------------------------


def _params(sc: Scale, H, T, R, prep=G_PREP, refr=G_REFR, **kw):
    return {"H": H, "T": T, "R": R, **prep, **refr, "refresh": sc.refresh, **kw}


def _part_size(sc: Scale, seed, prog, out: Path, rep: Report):
    cases = [
        _run_case(f"size_H{H}", _params(sc, H, sc.T(H), sc.R, bulk_every=max(1, sc.T(H) // 200)),
                  seed + 100 * i, sc.K, sc.n_bins, prog)
        for i, H in enumerate(sc.sizes)
    ]
    table = pd.DataFrame([_case_row(c) for c in cases])
    H = np.array(sc.sizes, float)

    # γ_min only where the full ensemble shows a significant minimum, and only from 3 heights
    sig_min = table["has_minimum"].to_numpy()

    def exps(per_case_feats, binned):
        col = {k: [f[k] for f in per_case_feats] for k in ("w_s", "gamma_c", "gamma_min",
                                                           "event_c")}
        col["gamma_min"] = [g if ok else float("nan")
                            for g, ok in zip(col["gamma_min"], sig_min, strict=True)]
        if sum(sig_min) < 3:
            col["gamma_min"] = [float("nan")] * len(sig_min)
        return {
            "alpha": power_law_fit(H, col["w_s"])[0],
            "beta_c": power_law_fit(H, col["gamma_c"])[0],
            "beta_collapse": collapse_beta(list(zip(sc.sizes, binned, strict=True)))[0],
            "beta_min": power_law_fit(H, col["gamma_min"])[0],
            "nu_c": power_law_fit(H, col["event_c"])[0],
        }

    full = exps([c.features for c in cases], [c.binned for c in cases])
    loo = [exps([c.loo_features[k] for c in cases], [c.loo_binned[k] for c in cases])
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
    what = {
        "alpha": "w_s ∝ H̃^α (log-log fit)",
        "beta_c": "decay strain γ_c ∝ H̃^β (log-log fit)",
        "beta_collapse": "β minimising the spread of w/w_s vs γ/H̃^β",
        "beta_min": "position of the minimum γ_min ∝ H̃^β (NaN: fewer than 3 heights with a "
                    "significant minimum)",
        "nu_c": "decay event count n_c ∝ H̃^ν (nominal strain nδ/H̃ has β = ν − 1)",
    }
    ex = pd.DataFrame([
        {"exponent": k, "value": v, "err_jackknife": _jackknife(v, [d[k] for d in loo]),
         "err_fit": fit_err[k], "n_sizes": len(sc.sizes), "definition": what[k]}
        for k, v in full.items()
    ]).set_index("exponent")
    curves = _curves(cases)
    a, b = full["alpha"], full["beta_collapse"]
    curves["w_star"] = curves["w_lattice"] / curves["H"] ** a
    curves["gamma_star"] = curves["gamma"] / curves["H"] ** b
    curves["w_star_paper"] = curves["w_lattice"] / curves["H"] ** PAPER["alpha"]
    curves["gamma_star_paper"] = curves["gamma"] / curves["H"] ** PAPER["beta"]
    _write(rep, out, "size_runs", table)
    _write(rep, out, "size_exponents", ex.reset_index())
    _write(rep, out, "size_curves", curves)
    for k in full:
        rep.numbers[k] = float(ex.loc[k, "value"])
        rep.numbers[k + "_err"] = float(ex.loc[k, "err_jackknife"])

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
    return cases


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


def _part_big(sc: Scale, seed, prog, out: Path, rep: Report, parts, size_cases=None):
    H, T = sc.H_big, sc.T_big
    snap = sorted({0, *np.unique(np.rint(np.geomspace(1, T, 120)).astype(int)).tolist()})
    p = _params(sc, H, T, sc.R_big, snapshot_events=tuple(snap), zone_stats=True,
                bulk_every=max(1, T // 200))
    c = _run_case(f"big_H{H}", p, seed + 4000, 1 if sc.R_big < 8 else 4, sc.n_bins, prog)
    brun = c.run
    st = brun.stationary
    _write(rep, out, "big_run", pd.DataFrame([_case_row(c)]))
    if "snapshots" in parts:
        snaps = brun.snapshots()
        g_all = brun.gamma()
        targets = [("0 (preparation)", 0)]
        for g in (0.5, 2.5):
            e = min((e for e in snaps if e > 0), key=lambda e, g=g: abs(g_all[e - 1] - g))
            targets.append((f"{g_all[e - 1]:.2f} (target {g})", e))
        last = max(snaps)
        targets.append((f"{g_all[last - 1]:.3g} (end of run, stationary)", last))
        rows = []
        fig, axes = new_figure(2, 2, width=5.0, height=4.2)
        half = min(brun.W // 2, int(max(6 * st.w, H / 4)))
        y_lo, y_hi = int(round(st.y0)) - half, int(round(st.y0)) + half
        z = np.arange(H) + 0.5
        for ax, (lab, e) in zip(axes.ravel(), targets, strict=True):
            field_ = np.asarray(snaps[e])
            im = ax.imshow(field_[:, max(0, y_lo):y_hi + 1], origin="lower", aspect="auto",
                           extent=(max(0, y_lo) - 0.5, min(brun.W - 1, y_hi) + 0.5, 0, H),
                           cmap="viridis", vmin=0, vmax=2.5)
            w_now = brun.fit(e).w if e > 0 else brun.fit(1).w
            changed = (field_ != np.asarray(snaps[0]))[:, max(0, y_lo):y_hi + 1]
            if changed.any():
                ax.contour(np.arange(max(0, y_lo), max(0, y_lo) + changed.shape[1]), z,
                           changed.astype(float), levels=[0.5], colors="red",
                           linewidths=0.7)
            for sgn in (-1, 1):
                ax.plot(st.y0 + sgn * w_now * quarter_circle(z / H), z, "w--", lw=1)
                ax.plot(st.y0 + sgn * st.w * quarter_circle(z / H), z, "w:", lw=0.8)
            ax.set_title(f"event {e}, γ = {lab}", fontsize=9)
            ax.set_ylabel("z (a)")
            ax.set_xlabel("y (lattice units a)")
            fig.colorbar(im, ax=ax, label="μ_eff", pad=0.01)
            rows.append({"event": e, "gamma": float(g_all[e - 1]) if e else 0.0,
                         "label": lab, "w_lattice": w_now})
            np.save(out / f"snapshot_event{e}.npy", field_)
        fig.suptitle(f"μ_eff snapshots of one realization, H̃={H}, P_p=G(1.5,0.85), "
                     f"P_r=G(0.8,0.2); white dashed: y0 ± w of this event (quarter-circle "
                     f"shape), dotted: stationary;\nred: sites refreshed since the preparation",
                     fontsize=9)
        _write(rep, out, "snapshots", pd.DataFrame(rows))
        _save(rep, fig, out / "snapshots.png")
    if "mu" in parts:
        zs = brun.zone_mu_stats()
        zs_out = zs.reset_index()
        _write(rep, out, "zone_mu", zs_out)
        rep.numbers["<mu_eff> in zone"] = float(zs.loc["zone", "mu_mean"])
        rep.numbers["std mu_eff in zone"] = float(zs.loc["zone", "mu_std"])
        rep.numbers["std over realizations of zone-mean mu_eff"] = float(
            zs.loc["zone", "mu_mean_spread"])
        if "zone_visited" in zs.index:
            rep.numbers["<mu_eff> refreshed zone sites"] = float(zs.loc["zone_visited", "mu_mean"])
            rep.numbers["std mu_eff refreshed zone sites"] = float(
                zs.loc["zone_visited", "mu_std"])
        fig, axes = new_figure(1, 1, width=5.5, height=3.8)
        ax = axes[0, 0]
        mu = np.asarray(brun.result.mu_final, float)
        mask = np.broadcast_to(brun.zone_mask(), mu.shape)
        ax.hist(mu[mask], bins=60, range=(0, 3), density=True, alpha=0.6, label="zone, end")
        ax.hist(mu[~mask], bins=60, range=(0, 3), density=True, histtype="step",
                label="outside zone, end")
        ax.axvline(PAPER["mu_mean"], color="k", ls=":", label="paper ⟨μ_eff⟩ = 0.83")
        ax.set_xlabel("μ_eff")
        ax.set_ylabel("density")
        ax.set_title(f"stationary μ_eff, H̃={H}: zone mean {zs.loc['zone', 'mu_mean']:.3f}, "
                     f"std {zs.loc['zone', 'mu_std']:.3f}", fontsize=9)
        ax.legend(fontsize=8)
        _save(rep, fig, out / "zone_mu.png")
    if "bulk" in parts:
        runs = [(c.run.H, c.run) for c in (size_cases or [])] + [(H, brun)]
        frames = []
        fig, axes = new_figure(1, 1, width=5.0, height=4.4)
        ax = axes[0, 0]
        cols = _colors(len(runs))
        for (h, r), col in zip(runs, cols, strict=True):
            bw = r.bulk_widths("stationary")
            bw.insert(0, "H", h)
            bw.insert(1, "R", r.R)
            frames.append(bw)
            ok = bw[bw["fit_ok"]]
            dev = ok["w_over_w_top"] - ok["quarter_circle"]
            rms = float(np.sqrt(np.mean(dev**2)))
            rep.numbers[f"bulk: rms(w/w_top − quarter circle), H={h}, R={r.R}"] = rms
            ax.plot(ok["w_over_w_top"], ok["z_over_H"], "o-", ms=3, lw=0.8, color=col,
                    label=f"H̃={h}, R={r.R} (rms dev {rms:.3f})")
        _write(rep, out, "bulk_profile", pd.concat(frames, ignore_index=True))
        zz = np.linspace(0, 1, 200)
        ax.plot(quarter_circle(zz), zz, "k--", lw=1.5, label="quarter circle")
        ax.set_xlabel("w(z) / w_top")
        ax.set_ylabel("z / H")
        ax.set_xlim(0, 1.3)
        ax.set_ylim(0, 1)
        ax.set_title("stationary bulk zone profile, P_p=G(1.5,0.85), P_r=G(0.8,0.2)",
                     fontsize=9)
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=7, loc="lower right")
        _save(rep, fig, out / "bulk_profile.png")


def _comparison(rep: Report) -> pd.DataFrame:
    n = rep.numbers

    def fmt(v, e=None):
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return "n/a"
        return f"{v:.3g} ± {e:.2g}" if e is not None and np.isfinite(e) else f"{v:.3g}"

    rows = []
    if "alpha" in n:
        rows.append(("α (w_s ∝ H̃^α)", "0.6", fmt(n["alpha"], n["alpha_err"])))
        rows.append(("β (collapse of w/w_s vs γ/H̃^β)", "1.0",
                     fmt(n["beta_collapse"], n["beta_collapse_err"])))
        rows.append(("β (decay strain γ_c ∝ H̃^β)", "1.0", fmt(n["beta_c"], n["beta_c_err"])))
        rows.append(("β (γ_min ∝ H̃^β)", "1.0", fmt(n["beta_min"], n["beta_min_err"])))
        rows.append(("ν (decay event count n_c ∝ H̃^ν)", "—", fmt(n["nu_c"], n["nu_c_err"])))
    if "<mu_eff> in zone" in n:
        rows.append(("⟨μ_eff⟩ in zone", "0.83", fmt(n["<mu_eff> in zone"])))
        rows.append(("std μ_eff in zone", "0.058", fmt(n["std mu_eff in zone"])))
    if "same: any minimum" in n:
        rows.append(("minimum when P_p = P_r", "no",
                     f"{'yes' if n['same: any minimum'] else 'no'} "
                     f"(min w/w_s = {n['same: r_min (deepest, P_p=P_r)']:.3f})"))
    for key in [k for k in n if k.startswith("same: w_s")]:
        rows.append((key.replace("same: ", "stationary width ratio "), "1 (same width)",
                     fmt(n[key])))
    for key in [k for k in n if k.startswith("mr: depth")]:
        rows.append((key.replace("mr: ", "P_p=G(0.8,0.7) series: "),
                     "0 at m_r=0.8, growing as m_r falls", fmt(n[key])))
    for key in [k for k in n if k.startswith("ratio: rms")]:
        rows.append((key.replace("ratio: ", "σ_r/m_r collapse: "), "collapse", fmt(n[key])))
    if "<mu_eff> refreshed zone sites" in n:
        rows.append(("⟨μ_eff⟩, std of refreshed zone sites", "0.83, 0.058",
                     f"{n['<mu_eff> refreshed zone sites']:.3g}, "
                     f"{n['std mu_eff refreshed zone sites']:.3g}"))
    if "std over realizations of zone-mean mu_eff" in n:
        rows.append(("std over realizations of the zone mean μ_eff", "(0.058?)",
                     fmt(n["std over realizations of zone-mean mu_eff"])))
    for key in [k for k in n if k.startswith("bulk: rms")]:
        rows.append((key.replace("bulk: rms(w/w_top − quarter circle)",
                                 "bulk w/w_top vs quarter circle, rms"),
                     "quarter circle", fmt(n[key])))
    return pd.DataFrame(rows, columns=["quantity", "paper", "this model"])


def _colors(n):
    from matplotlib import colormaps

    cm = colormaps["plasma"]
    return [cm(x) for x in np.linspace(0.0, 0.85, max(n, 1))]


def _write(rep: Report, out: Path, name: str, df: pd.DataFrame):
    path = out / f"{name}.csv"
    df.to_csv(path, index=False)
    rep.tables[name] = df
    rep.files.append(path)


def _save(rep: Report, fig, path: Path):
    fig.text(0.995, 0.003, f"refresh = {rep.refresh}", ha="right", va="bottom", fontsize=7,
             color="0.35")
    rep.files.append(save(fig, path))


def reproduce_one(outdir: str | Path, quick: bool = False, seed: int = 0, progress=True,
                  only: list[str] | None = None, scale: Scale | None = None) -> Report:
    """Run the paper's model cases for one refresh mode and write PNG + CSV per part.

    Parameters
    ----------
    outdir : path
        Output directory (created).
    quick : bool
        Small H̃, R, T (:data:`QUICK`), a smoke run of every code path.
    seed : int
        Base seed; every case derives its own.
    progress : bool or callable
        tqdm bar over all events (True), a callable receiving the events done, or nothing.
    only : list of str, optional
        Subset of :data:`PARTS`.
    scale : Scale, optional
        Run sizes and refresh mode (default :data:`FULL`, or :data:`QUICK` when ``quick``).

    Returns
    -------
    Report
    """
    parts = list(PARTS) if not only else list(only)
    bad = set(parts) - set(PARTS)
    if bad:
        raise ValueError(f"unknown part(s) {sorted(bad)}; known: {', '.join(PARTS)}")
    sc = scale or (QUICK if quick else FULL)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick, sc.refresh)
    total = 0
    if "size" in parts:
        total += sum(sc.R // sc.K * sc.K * sc.T(H) for H in sc.sizes)
    if "same" in parts:
        total += sum(sc.R // sc.K * sc.K * sc.T(H) for H in sc.same_sizes)
    if "ratio" in parts:
        total += 2 * len(sc.ratio_mr) * sc.R // sc.K * sc.K * sc.T(sc.H_cases)
    if "mr" in parts:
        total += len(sc.mr_series) * sc.R // sc.K * sc.K * sc.T(sc.H_cases)
    if {"snapshots", "mu", "bulk"} & set(parts):
        total += sc.R_big * sc.T_big
    prog = _Progress(total, progress)
    t0 = time.perf_counter()
    try:
        size_cases = _part_size(sc, seed, prog, out, rep) if "size" in parts else None
        if "same" in parts:
            _part_same(sc, seed, prog, out, rep, size_cases)
        if "ratio" in parts:
            _part_ratio(sc, seed, prog, out, rep)
        if "mr" in parts:
            _part_mr(sc, seed, prog, out, rep)
        big = [p for p in ("snapshots", "mu", "bulk") if p in parts]
        if big:
            _part_big(sc, seed, prog, out, rep, big, size_cases)
    finally:
        prog.close()
    rep.run_time_s = time.perf_counter() - t0
    rep.numbers["run time (s)"] = rep.run_time_s
    comp = _comparison(rep)
    _write(rep, out, "comparison", comp)
    summary = {k: (v if not isinstance(v, float) or np.isfinite(v) else None)
               for k, v in rep.numbers.items()}
    (out / "summary.json").write_text(json.dumps(
        {"quick": quick, "seed": seed, "scale": sc.__dict__, "numbers": summary},
        indent=2, default=str))
    rep.files.append(out / "summary.json")
    return rep


def reproduce(outdir: str | Path, quick: bool = False, seed: int = 0, progress=True,
              only: list[str] | None = None, refresh: str = "both") -> Report:
    """The paper's model results for one or both refresh modes.

    Each mode writes its parts into ``outdir/refresh_path`` or ``outdir/refresh_neighbours``
    (see :func:`reproduce_one`); ``outdir/comparison.csv`` puts the paper's values next to
    each mode's.

    Parameters
    ----------
    refresh : {"both", "path", "path+neighbours"}
        Which refresh modes to run (the model default ``path`` refreshes only the path's
        sites; ``path+neighbours`` also its 8 neighbours).
    outdir, quick, seed, progress, only
        As for :func:`reproduce_one`.

    Returns
    -------
    Report
        Numbers prefixed by the mode, the merged comparison table and all files.
    """
    modes = ["path", "path+neighbours"] if refresh == "both" else [refresh]
    if any(m not in REFRESH_DIRS for m in modes):
        raise ValueError(f"refresh must be 'both', 'path' or 'path+neighbours', got {refresh!r}")
    if only and set(only) - set(PARTS):
        raise ValueError(f"unknown part(s) {sorted(set(only) - set(PARTS))}; "
                         f"known: {', '.join(PARTS)}")
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick, refresh)
    t0 = time.perf_counter()
    comp = None
    for m in modes:
        sub = reproduce_one(out / REFRESH_DIRS[m], quick=quick, seed=seed, progress=progress,
                            only=only, scale=SCALES[(m, quick)])
        rep.files += sub.files
        rep.numbers.update({f"[{m}] {k}": v for k, v in sub.numbers.items()})
        c = sub.tables["comparison"].rename(columns={"this model": f"refresh = {m}"})
        comp = c if comp is None else comp.merge(c, on=["quantity", "paper"], how="outer",
                                                 sort=False)
    rep.run_time_s = time.perf_counter() - t0
    rep.numbers["total run time (s)"] = rep.run_time_s
    _write(rep, out, "comparison", comp.fillna("—"))
    return rep
