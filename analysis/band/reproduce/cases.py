"""Running one reproduce case as K sub-ensembles, and the shared table/figure helpers."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps

import bandmodel
from analysis.band.observables import BandRun, simulate
from analysis.band.plot import save
from analysis.band.reproduce.curves import curve_features
from analysis.band.reproduce.scales import G_PREP, G_REFR, Report, Scale
from analysis.band.stationary import NotStationaryWarning
from splitbase.stats import jackknife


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
    """One cumulative event count over all runs of a reproduce call, reported as
    ``callback(done, total)`` (each run reports its own count, shifted by the runs before it).
    """

    def __init__(self, total: int, callback: Callable[[int, int], None] | None = None):
        if callback is False:
            callback = None
        if callback is not None and not callable(callback):
            raise TypeError(
                f"progress must be a callable progress(done, total) or None, got {callback!r}"
            )
        self.callback = callback
        self.total = int(total)
        self.done = 0
        self.reported = 0

    def _report(self, now: int) -> None:
        self.reported = now
        self.callback(now, self.total)

    def for_run(self, n_run: int) -> Callable[[int, int], None] | None:
        """The ``progress(done, total)`` callback of the next run of ``n_run`` events."""
        base = self.done
        self.done += n_run
        if self.callback is None:
            return None

        def cb(n: int, _total: int) -> None:
            self._report(base + int(n))

        return cb

    def close(self) -> None:
        """Report the final count (the events of every run started)."""
        if self.callback is not None and self.reported != self.done:
            self._report(self.done)


def _run_case(name: str, params: dict, seed: int, K: int, n_bins: int, prog: _Progress,
              stationary_fraction: float = 0.25) -> CaseResult:
    sub_params = bandmodel.BandParams.from_dict({**params, "R": params["R"] // K})
    t0 = time.perf_counter()
    subs = []
    for k in range(K):
        cb = prog.for_run(sub_params.R * sub_params.T)
        subs.append(simulate(sub_params, seed=seed + k, progress=cb,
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
    errors = {k: jackknife(feats[k], [f[k] for f in loo_feats]) for k in feats}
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


def _params(sc: Scale, H, T, R, prep=G_PREP, refr=G_REFR, **kw):
    return {"H": H, "T": T, "R": R, **prep, **refr, "refresh": sc.refresh, **kw}


def _colors(n):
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
