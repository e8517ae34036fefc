"""Files written for one band-model run (used by ``splitbottom band run`` and ``demo``)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import tomli_w

from analysis.band.config import BandConfig
from analysis.band.observables import BandRun
from analysis.band.plot import plot_run, save
from analysis.band.stationary import NotStationaryWarning
from splitbase.files import atomic_write_text, json_clean
from splitbase.provenance import provenance

__all__ = ["default_profile_events", "write_run"]


def default_profile_events(T: int, n: int = 4) -> list[int]:
    """``n`` log-spaced events from 1 to T (the profiles shown by default)."""
    return sorted({int(round(x)) for x in np.geomspace(1, T, n)})


def write_run(brun: BandRun, cfg: BandConfig, outdir: str | Path, title: str | None = None,
              elapsed_s: float | None = None) -> dict[str, Path]:
    """Write the table, raw histograms, plot, parameters and a summary of one run.

    Files (in ``outdir``): ``wgamma.csv`` (the w(γ) table of the selected events),
    ``profiles.csv`` (profiles and fits of the profile events), ``histograms.npz`` (raw
    ``surface_hist``, ``bulk_hist``/``bulk_events`` when recorded, ``path_cost``, the parameters
    as TOML text and the seed), ``band.png``, ``params.toml`` (a configuration that reruns
    exactly this run), ``summary.json`` (stationary zone, run time) and, when recorded,
    ``bulk_widths.csv`` and ``zone_mu.csv``.

    Returns
    -------
    dict
        File role -> path.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStationaryWarning)
        st = brun.stationary
    wg = brun.wgamma(**cfg.analysis.selection())
    files["wgamma"] = out / "wgamma.csv"
    wg.to_csv(files["wgamma"], index=False)

    prof_ev = list(cfg.analysis.profile_events) or default_profile_events(brun.T)
    prof = brun.profiles(prof_ev, block=cfg.analysis.block)
    files["profiles"] = out / "profiles.csv"
    prof.to_csv(files["profiles"], index=False)

    res = brun.result
    toml_text = tomli_w.dumps(cfg.to_toml_dict())
    arrays = {"surface_hist": np.asarray(res.surface_hist), "params_toml": np.array(toml_text),
              "seed": np.array(cfg.seed)}
    if getattr(res, "bulk_hist", None) is not None:
        arrays["bulk_hist"] = np.asarray(res.bulk_hist)
        arrays["bulk_events"] = np.asarray(res.bulk_events)
    if getattr(res, "path_cost", None) is not None:
        arrays["path_cost"] = np.asarray(res.path_cost)
    files["histograms"] = out / "histograms.npz"
    np.savez_compressed(files["histograms"], **arrays)

    files["params"] = out / "params.toml"
    files["params"].write_text(toml_text)

    p = cfg.params
    gam = dict(zip(prof_ev, brun.gamma(prof_ev).tolist(), strict=True))
    fig = plot_run(wg, prof, gam, title or (
        f"band model {p.geometry}, H̃={p.H}, P_p=G({p.m_p},{p.sigma_p}), "
        f"P_r=G({p.m_r},{p.sigma_r}), R={p.R}, T={p.T}, seed={cfg.seed}"
    ))
    files["plot"] = save(fig, out / "band.png")

    summary = {**brun.stationary_attrs(), "T": brun.T, "R": brun.R, "H": brun.H, "W": brun.W,
               "gamma_final": float(brun.gamma([brun.T])[0]), "run_time_s": elapsed_s,
               "provenance": provenance()}
    if getattr(res, "bulk_hist", None) is not None:
        try:
            bw = brun.bulk_widths()
        except ValueError as exc:
            summary["bulk_widths"] = str(exc)
        else:
            files["bulk_widths"] = out / "bulk_widths.csv"
            bw.to_csv(files["bulk_widths"], index=False)
    if getattr(res, "mu_final", None) is not None:
        zs = brun.zone_mu_stats()
        files["zone_mu"] = out / "zone_mu.csv"
        zs.to_csv(files["zone_mu"])
        summary["zone_mu_mean"] = float(zs.loc["zone", "mu_mean"])
        summary["zone_mu_std"] = float(zs.loc["zone", "mu_std"])
    summary["stationary_ok"] = bool(st.ok)
    files["summary"] = out / "summary.json"
    # json_clean: numpy scalars -> Python, NaN -> None (strict JSON); otherwise as json.dumps
    atomic_write_text(files["summary"], json.dumps(json_clean(summary), indent=2))
    return files
