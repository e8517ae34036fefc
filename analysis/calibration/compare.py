"""Measured w(γ) against the calibrated band model: tables, plots and the output files.

:func:`comparison_table` puts the measured and the calibrated model ``w/w_s`` side by side on
the measured strains, :func:`plot_calibration` / :func:`plot_comparison` draw them (on
:class:`matplotlib.figure.Figure` objects, no pyplot state), and :func:`write_calibration` /
:func:`write_comparison` write the files of ``splitbottom calibrate`` and ``compare``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from analysis.figures import save_figure, set_wrapped_title
from splitbase.files import write_json
from splitbase.provenance import provenance

__all__ = ["comparison_table", "plot_calibration", "plot_comparison", "plot_profile",
           "rms_residual",
           "write_calibration", "write_comparison", "write_tables"]


def comparison_table(result) -> pd.DataFrame:
    """Measured and calibrated-model widths on the measured strains.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.

    Returns
    -------
    pandas.DataFrame
        ``gamma``, ``w_d``, ``w_err_d``, ``w_over_ws``, ``w_over_ws_err``, ``model_w_d``,
        ``model_w_over_ws``, ``model_w_over_ws_err``, ``residual_over_ws`` (data − model),
        ``used`` (the point is in χ²), ``below_first_event`` (γ below the model's first
        event, where the model's width is the first event's).
    """
    c = result.curve
    ws = result.w_stationary_d
    return pd.DataFrame({
        "gamma": c["gamma"], "w_d": c["w"], "w_err_d": c["w_err"],
        "w_over_ws": c["w_over_ws"], "w_over_ws_err": c["w_err"] / ws,
        "model_w_d": c["w_model"], "model_w_over_ws": c["w_model_over_ws"],
        "model_w_over_ws_err": c["w_model_err"] / ws,
        "residual_over_ws": c["w_over_ws"] - c["w_model_over_ws"],
        "used": c["used"] if "used" in c else True,
        "below_first_event": c["below_first_event"] if "below_first_event" in c else False,
    })


def _iv(result, name: str, fmt: str) -> str:
    """``[lo, hi]`` of a parameter's 68 % interval ("" without one; ``≤``/``≥`` one-sided)."""
    e = getattr(result, "intervals", {}).get(name)
    if not e or e["lo68"] == e["hi68"]:
        return ""
    side = e["one_sided"]
    if side == "lower":
        return f" (≤ {e['hi95']:{fmt}} at 95 %)"
    if side == "upper":
        return f" (≥ {e['lo95']:{fmt}} at 95 %)"
    return f" [{e['lo68']:{fmt}}, {e['hi68']:{fmt}}]"


def _title(result) -> str:
    g0 = (f"γ0 = {result.gamma0:.2g}" if result.fit_gamma0 or result.gamma0 > 0
          else "γ0 off")
    # the flag on a line of its own: the reasons are in the calibration's summary and notes
    flag = "" if getattr(result, "reliable", True) else "UNRELIABLE (forced)\n"
    return (f"{flag}σ_r/m_r = {result.ratio:.3f}{_iv(result, 'ratio', '.3f')}, {g0}, "
            f"s = {result.strain_scale:.2g}, H̃ = {result.H_tilde}"
            f"{_iv(result, 'H_tilde', '.2g')}, a = {result.a_d:.2f}{_iv(result, 'a_d', '.2f')} d")


def _resolved(c) -> np.ndarray:
    """Points the model resolves: fitted and not below its first event."""
    used = c["used"].to_numpy(bool).copy() if "used" in c else np.ones(len(c), bool)
    if "below_first_event" in c:
        used &= ~c["below_first_event"].to_numpy(bool)
    return used


def _points(ax, x, y, yerr, used, label_used: str, label_unused: str) -> None:
    """Measured points: filled where resolved by the model (``used``), open elsewhere."""
    has_err = bool(np.all(np.isfinite(yerr)))
    for sel, kw in ((used, {"label": label_used}),
                    (~used, {"mfc": "none", "label": label_unused})):
        if sel.any():
            ax.errorbar(x[sel], y[sel], yerr=yerr[sel] if has_err else None, fmt="o", ms=4,
                        color="C0", **kw)


def plot_calibration(result, path, label: str = "data") -> Path:
    """Two panels: w(γ) data with the best model, and the χ² landscape.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.
    path : path-like
        PNG file to write.
    label : str
        Legend label of the data.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    c, m = result.curve, result.model
    fig = Figure(figsize=(11, 4.2))
    ax, bx = fig.subplots(1, 2)
    gmax = float(c["gamma"].max())
    used = _resolved(c)
    _points(ax, c["gamma"], c["w"], c["w_err"], used, label,
            f"{label} (not fitted: γ below γ_min or the model's first event)")
    sel = m["gamma"] <= 1.3 * gmax
    ax.plot(m["gamma"][sel], m["w_d"][sel], "-", color="C3", label="band model (best)")
    ax.fill_between(c["gamma"][used], (c["w_model"] - c["w_model_err"])[used],
                    (c["w_model"] + c["w_model_err"])[used], color="C3", alpha=0.2, lw=0)
    ax.axhline(result.w_stationary_d, color="0.5", ls=":", label="w_s (data)")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("zone width w [d]")
    set_wrapped_title(ax, _title(result))
    # below the axes: inside, any corner covers points of some curve (the first, large w)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2,
              frameon=False)
    land = result.landscape[(result.landscape["H_tilde"] == result.H_tilde)
                            & (result.landscape["seed"] == result.config.get("seed", 0))]
    if result.fit_gamma0:
        sc = bx.scatter(land["ratio"], land["gamma0"], c=np.log10(land["chi2"]), cmap="viridis",
                        s=25)
        bx.set_yscale("log")
        bx.plot([result.ratio], [result.gamma0], "r*", ms=14, label="best")
        bx.legend(loc="upper left", fontsize=8)
        bx.set_ylabel("γ0")
        fig.colorbar(sc, ax=bx, label="log10 χ²")
    else:
        land = land.sort_values("ratio")
        bx.plot(land["ratio"], land["chi2"], "o", ms=4, color="C0", label="evaluations")
        bx.axvline(result.ratio, color="C3", ls="--", label="best")
        e = getattr(result, "intervals", {}).get("ratio")
        if e and np.isfinite(e["lo68"]):
            bx.axvspan(e["lo68"], e["hi68"], color="C3", alpha=0.15,
                       label="68 % (profile over H̃)")
        bx.set_ylabel("χ²")
        bx.set_yscale("log")
    bx.set_xlabel("σ_r / m_r")
    set_wrapped_title(bx, f"χ² landscape at H̃ = {result.H_tilde} (seed "
                          f"{result.config.get('seed', 0)}); min χ²/dof = {result.chi2_red:.2f}")
    bx.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3,
              frameon=False)
    return save_figure(fig, path)


def plot_profile(result, path) -> Path:
    """The profile over H̃: χ²_tot, the shape's χ²/c and the height term against H̃ with the
    68 % and 95 % thresholds, and a = H/H̃ on a second axis.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration (its ``profile`` table).
    path : path-like
        PNG file to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from analysis.calibration.profile import thresholds

    t = result.profile.sort_values("H_tilde")
    thr = thresholds(getattr(result, "model_allowance", 0.0))
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    h = t["H_tilde"].to_numpy(float)
    ax.plot(h, t["chi2_tot"], "-", color="C0")
    done = t["refined"].to_numpy(bool) if "refined" in t else np.ones(h.size, bool)
    ax.plot(h[done], t["chi2_tot"][done], "o", color="C0", label="χ²_tot")
    if not done.all():  # the survey's grid alone: an upper bound, far beyond the threshold
        ax.plot(h[~done], t["chi2_tot"][~done], "o", mfc="none", color="C0",
                label="χ²_tot, the survey's grid alone")
    ax.plot(h, t["chi2"] / result.chi2_scale, "s--", color="C2", ms=4,
            label=f"shape χ² / {result.chi2_scale:.2f}")
    ax.plot(h, t["height_term"], "^:", color="C1", ms=4, label="height term")
    lo = float(t["chi2_tot"].min())
    for lev, ls in (("68", "--"), ("95", ":")):
        ax.axhline(lo + thr[lev], color="0.4", ls=ls, lw=0.8,
                   label=f"min + {thr[lev]:.2f} ({lev} %)")
    e = result.intervals.get("H_tilde")
    if e and e["lo95"] < e["hi95"]:
        ax.axvspan(e["lo95"], e["hi95"], color="C0", alpha=0.08)
        ax.axvspan(e["lo68"], e["hi68"], color="C0", alpha=0.15)
    top = max(lo + 4 * thr["95"], float(np.nanmin([t["chi2_tot"].max(), lo + 40])))
    ax.set_ylim(0, top)
    ax.set_xlabel("H̃ (lattice rows)")
    ax.set_ylabel("χ²")
    # below the axes: inside, it covered the profile's points at small H̃
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)
    bx = ax.twinx()
    bx.plot(h, t["a_d"], "x", color="C3", label="a [d]")
    bx.set_ylabel("a [d]", color="C3")
    ax.set_title(f"profile over H̃ (best H̃ = {result.H_tilde}, a = {result.a_d:.2f} d)",
                 fontsize=9)
    return save_figure(fig, path)


def plot_comparison(result, path, label: str = "DEM") -> Path:
    """Overlay of w/w_s against γ: the measured curve and the calibrated band model.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.
    path : path-like
        PNG file to write.
    label : str
        Legend label of the measured curve.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    t = comparison_table(result)
    m = result.model
    fig = Figure(figsize=(7, 6))
    ax, bx = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    used = _resolved(t)
    _points(ax, t["gamma"], t["w_over_ws"], t["w_over_ws_err"], used,
            f"{label}: w/w_s (w_s = {result.w_stationary_d:.2f} d)",
            "not fitted: γ below γ_min or the model's first event")
    gmax = float(t["gamma"].max())
    sel = m["gamma"] <= 1.3 * gmax
    ax.plot(m["gamma"][sel], m["w_over_ws"][sel], "-", color="C3",
            label=f"band model: w̃/(w̃_s f_tail) (w̃_s = {result.w_s_model:.2f} a)")
    ax.fill_between(t["gamma"][used], (t["model_w_over_ws"] - t["model_w_over_ws_err"])[used],
                    (t["model_w_over_ws"] + t["model_w_over_ws_err"])[used], color="C3",
                    alpha=0.2, lw=0)
    ax.axhline(1.0, color="0.5", ls=":")
    ax.set_ylabel("w / w_s")
    set_wrapped_title(ax, _title(result))
    ax.legend(fontsize=8)
    bx.axhline(0.0, color="0.5", lw=0.8)
    bx.plot(t["gamma"][used], t["residual_over_ws"][used], "o", ms=4, color="C0")
    bx.plot(t["gamma"][~used], t["residual_over_ws"][~used], "o", ms=4, color="C0", mfc="none")
    bx.set_xlabel("strain γ")
    bx.set_ylabel("data − model")
    return save_figure(fig, path)


def write_tables(out_dir, summary: tuple[str, dict],
                 tables: dict[str, tuple[str, pd.DataFrame]]) -> dict[str, Path]:
    """Create ``out_dir``; write the JSON summary ``(name, dict)`` with the provenance and
    each table ``role: (name, frame)`` as CSV.  Returns ``{role: path}`` (the summary's role
    ``"summary"``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"summary": out / summary[0]}
    write_json(files["summary"], {**summary[1], "provenance": provenance()})
    for role, (name, frame) in tables.items():
        files[role] = out / name
        frame.to_csv(files[role], index=False)
    return files


def write_calibration(result, out_dir, label: str = "data",
                      run: dict | None = None) -> dict[str, Path]:
    """Write ``calibration.csv`` (data and model on the data's γ), ``calibration.json``,
    ``landscape.csv``, ``model_curve.csv``, ``calibration.png``, ``profile.csv`` and
    ``profile.png`` (the profile over H̃) into ``out_dir``.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.
    out_dir : path-like
        Output directory (created).
    label : str
        Legend label of the data in the plot.
    run : dict, optional
        How complete the run calibrated against is (:func:`analysis.pipelines.status.run_status`),
        recorded as ``calibration.json`` key ``target_run``.

    Returns
    -------
    dict
        ``{role: path}``.
    """
    out = Path(out_dir)
    files = write_tables(out, ("calibration.json", {**result.to_dict(), "target_run": run}),
                         {"table": ("calibration.csv", result.curve),
                          "landscape": ("landscape.csv", result.landscape),
                          "model": ("model_curve.csv", result.model)})
    files["plot"] = plot_calibration(result, out / "calibration.png", label=label)
    if len(result.profile):
        files["profile"] = out / "profile.csv"
        result.profile.to_csv(files["profile"], index=False)
        files["profile_plot"] = plot_profile(result, out / "profile.png")
    return files


def write_comparison(result, out_dir, label: str = "DEM") -> dict[str, Path]:
    """Write ``comparison.csv`` (:func:`comparison_table`) and ``comparison.png``.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.
    out_dir : path-like
        Output directory (created).
    label : str
        Legend label of the measured curve in the plot.

    Returns
    -------
    dict
        ``{"comparison": csv path, "comparison_plot": png path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "comparison.csv"
    comparison_table(result).to_csv(path, index=False)
    return {"comparison": path, "comparison_plot": plot_comparison(result,
                                                                   out / "comparison.png",
                                                                   label=label)}


def rms_residual(result) -> tuple[float, int]:
    """RMS of (data − model) of w/w_s over the fitted points, and their number.

    Parameters
    ----------
    result : analysis.calibration.CalibrationResult
        The calibration.

    Returns
    -------
    (float, int)
        The RMS residual and the number of fitted points.
    """
    c = result.curve
    used = c["used"].to_numpy(bool) if "used" in c else np.ones(len(c), bool)
    r = (c["w_over_ws"] - c["w_model_over_ws"]).to_numpy(float)[used]
    return float(np.sqrt(np.mean(r ** 2))), int(used.sum())
