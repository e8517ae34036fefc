"""The files of a joint calibration (:func:`write_joint`): tables, summary and plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from analysis.calibration.compare import write_tables
from analysis.figures import save_figure

__all__ = ["plot_joint", "write_joint"]


def plot_joint(result, path) -> Path:
    """Left: each depth's w(γ) with the joint model; right: the profile over a (χ²_tot and
    each depth's part) with the 68 % and 95 % thresholds (with the model-noise allowance,
    :func:`~analysis.calibration.profile.thresholds`).

    Parameters
    ----------
    result : analysis.calibration.joint.JointResult
    path : path-like
        PNG file to write.

    Returns
    -------
    pathlib.Path
    """
    from analysis.calibration.profile import thresholds

    thr = thresholds(getattr(result, "model_allowance", 0.0))

    fig = Figure(figsize=(11, 4.2))
    ax, bx = fig.subplots(1, 2)
    for k, (name, c) in enumerate(result.curves.groupby("name", sort=False)):
        err = c["w_err"] if np.all(np.isfinite(c["w_err"])) else None
        ax.errorbar(c["gamma"], c["w"], yerr=err, fmt="o", ms=3, color=f"C{k}", label=name)
        ax.plot(c["gamma"], c["w_model"], "-", color=f"C{k}")
    ax.set_xlabel("strain γ")
    ax.set_ylabel("zone width w [d]")
    ax.set_title(f"joint: a = {result.a_d:.2f} d, σ_r/m_r = {result.ratio:.3f}; "
                 f"p(one a) = {result.p_value:.2g}", fontsize=9)
    ax.legend(fontsize=8)
    p = result.profile.sort_values("a_d")
    bx.plot(p["a_d"], p["chi2_tot"], "-", color="k", label="χ²_tot (joint)")
    for k, name in enumerate(result.targets["name"]):
        bx.plot(p["a_d"], p[f"chi2_tot:{name}"], "--", color=f"C{k}", lw=0.8, label=name)
    lo = float(p["chi2_tot"].min())
    for lev, ls in (("68", "--"), ("95", ":")):
        bx.axhline(lo + thr[lev], color="0.4", ls=ls, lw=0.8, label=f"min + {thr[lev]:.2f}")
    bx.set_ylim(0, lo + 10 * thr["95"])
    bx.set_xlabel("a [d]")
    bx.set_ylabel("χ²")
    bx.legend(fontsize=8)
    return save_figure(fig, path)


def write_joint(result, out_dir, inputs: list | None = None) -> dict[str, Path]:
    """Write ``joint.json``, ``joint_targets.csv``, ``joint_profile.csv``,
    ``joint_curves.csv`` and ``joint.png`` into ``out_dir``.

    Parameters
    ----------
    result : analysis.calibration.joint.JointResult
    out_dir : path-like
    inputs : list, optional
        The targets' sources (recorded in ``joint.json``).

    Returns
    -------
    dict
        ``{role: path}``.
    """
    files = write_tables(out_dir, ("joint.json", {**result.to_dict(), "inputs": inputs or []}),
                         {"targets": ("joint_targets.csv", result.targets),
                          "profile": ("joint_profile.csv", result.profile),
                          "curves": ("joint_curves.csv", result.curves)})
    files["plot"] = plot_joint(result, Path(out_dir) / "joint.png")
    return files
