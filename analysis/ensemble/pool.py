"""Pooling the displacement profiles of an ensemble's realizations, and the pooled estimate.

Each realization's analysis (``<run>/analysis/profiles.csv``, ``widths.csv``,
``summary.json``, written by :func:`analysis.pipelines.analyze.analyze_run`) gives per frame pair k,
layer and bin: the mean displacement ``u``, its standard error, and the grain count ``n``.
:class:`EnsembleProfiles` turns them back into per-bin sums (``Σ n``, ``Σ u``, ``Σ u²`` over
grains) so that any subset of realizations pools exactly as if all its grains had been binned
together: pooled mean ``Σ_r n_r u_r / Σ_r n_r``, pooled standard error from the pooled
per-grain variance, normalised by the drive of the pair (which must agree across the
realizations).  :func:`estimate` fits the pooled profiles with the single-run estimator
(:func:`analysis.observables.profiles.fit_zone`, errors from the per-bin standard errors as
:class:`~analysis.observables.series.ShearSeries` does), takes the stationary zone from the
pooled stationary profile (the last ``stationary_fraction`` of the pairs, the rule of
``ShearSeries``) and γ from the pooled surface increments (:func:`cumulative_strain`),
starting, as a single run's, at the strain γ0 before the first frame when the realizations'
``shear_start`` precedes it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.tables import read_table
from analysis.observables.profiles import cumulative_strain, fit_zone
from analysis.observables.transient import pre_shear_strain

__all__ = ["EnsembleProfiles", "PoolEstimate", "RealizationTables", "estimate",
           "read_realization", "stationary_profile"]

#: relative tolerance of the bin centres and drives that must agree across realizations
RTOL = 1e-6


@dataclass(frozen=True)
class RealizationTables:
    """The analysis tables of one realization (``<run>/analysis/``)."""

    source: str
    profiles: pd.DataFrame
    widths: pd.DataFrame
    summary: dict


def read_realization(analysis_dir: str | Path) -> RealizationTables:
    """Read ``profiles.csv``, ``widths.csv`` and ``summary.json`` of one analysis directory.

    Parameters
    ----------
    analysis_dir : path-like
        A ``<run>/analysis`` directory written by :func:`analysis.pipelines.analyze.analyze_run`.

    Returns
    -------
    RealizationTables
    """
    an = Path(analysis_dir)
    for name in ("profiles.csv", "widths.csv", "summary.json"):
        if not (an / name).is_file():
            raise FileNotFoundError(f"{an}: no {name} (analyse the run first)")
    return RealizationTables(str(an), read_table(an / "profiles.csv"),
                             read_table(an / "widths.csv"),
                             json.loads((an / "summary.json").read_text()))


def _columns(profiles: pd.DataFrame, source: str) -> tuple[str, str]:
    coord = next((c for c in ("y [m]", "r [m]") if c in profiles.columns), None)
    disp = next((c for c in ("u [m]", "u [rad]") if c in profiles.columns), None)
    missing = [c for c in ("pair", "layer", "D [1]", "D_err [1]", "n [1]")
               if c not in profiles.columns]
    if coord is None or disp is None or missing:
        raise ValueError(f"{source}/profiles.csv: expected the columns pair, layer, y [m] (or "
                         f"r [m]), D [1], D_err [1], u [m] (or u [rad]), n [1]; have "
                         f"{list(profiles.columns)}")
    return coord, disp


def _drives(t: RealizationTables) -> np.ndarray:
    """The relative drive of each pair (what D is normalised by): slider displacement minus
    the fixed side's (straight), or the disk rotation (cylinder)."""
    p = t.summary.get("params", {})
    w = t.widths
    if "drive" not in w.columns:
        raise ValueError(f"{t.source}/widths.csv: column 'drive' is missing")
    drive = w["drive"].to_numpy(float)
    if p.get("geometry") == "straight" and p.get("fixed_speed"):
        dt = (w["timestep1"] - w["timestep0"]).to_numpy(float) * float(p["timestep"])
        drive = drive - float(p["fixed_speed"]) * dt
    return drive


def _sums(t: RealizationTables, layer: str, n_pairs: int, coord: str, disp: str,
          drive: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x, n, Σu, Σu²) of one layer of one realization, arrays (K, B)."""
    sub = t.profiles[t.profiles["layer"] == layer].sort_values(["pair", coord], kind="stable")
    pairs = sub["pair"].to_numpy(int)
    if not np.array_equal(np.unique(pairs), np.arange(n_pairs)):
        raise ValueError(f"{t.source}/profiles.csv: layer {layer!r} does not cover pairs "
                         f"0..{n_pairs - 1}")
    nb = len(sub) // n_pairs
    shape = (n_pairs, nb)
    x = sub[coord].to_numpy(float).reshape(shape)[0]
    n = sub["n [1]"].to_numpy(float).reshape(shape)
    u = sub[disp].to_numpy(float).reshape(shape)
    sem = sub["D_err [1]"].to_numpy(float).reshape(shape) * np.abs(drive)[:, None]
    d = sub["D [1]"].to_numpy(float).reshape(shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        implied = u / d
    good = np.isfinite(implied) & (np.abs(d) > 1e-3)
    if good.any() and not np.allclose(implied[good], np.broadcast_to(drive[:, None], shape)[good],
                                      rtol=1e-5):
        raise ValueError(f"{t.source}: D [1] is not u / drive for layer {layer!r} (widths.csv "
                         f"drive); the ensemble pools u and normalises it by the drive")
    u = np.where(n > 0, u, 0.0)
    var_n = np.where(n > 1, np.nan_to_num(sem) ** 2 * n, 0.0)  # per-grain variance
    return x, n, n * u, n * u**2 + (n - 1).clip(0) * var_n


@dataclass(frozen=True)
class EnsembleProfiles:
    """Per-bin grain sums of every realization, frame pair and layer.

    Attributes
    ----------
    x : numpy.ndarray, shape (B,)
        Bin centres [m] (``y`` straight, ``r`` cylinder).
    layers : tuple of str
        Layer names (``surface`` first, then the slices).
    n, s1, s2 : dict of str to numpy.ndarray, shape (R, K, B)
        Per layer: grain count, Σu and Σu² per bin.
    drive : numpy.ndarray, shape (K,)
        The (relative) drive of each pair.
    geometry : str
    d : float
        Grain diameter [m].
    params : dict
        The first realization's analysis parameters (``summary.json`` ``params``).
    sources : tuple of str
        The realizations' analysis directories.
    """

    x: np.ndarray
    layers: tuple[str, ...]
    n: dict
    s1: dict
    s2: dict
    drive: np.ndarray
    geometry: str
    d: float
    params: dict
    sources: tuple[str, ...]
    #: timesteps (first frame, end of the first pair) of the first pair, for γ0
    first_pair: tuple[float, float] = (np.nan, np.nan)

    @property
    def n_realizations(self) -> int:
        return len(self.sources)

    @property
    def n_pairs(self) -> int:
        return self.drive.size

    @classmethod
    def from_tables(cls, tables: list[RealizationTables]) -> EnsembleProfiles:
        """Stack the realizations' tables; checks bins, pairs, drives and parameters agree."""
        if not tables:
            raise ValueError("an ensemble analysis needs at least one analysed realization")
        ref = tables[0]
        params = ref.summary.get("params", {})
        coord, disp = _columns(ref.profiles, ref.source)
        layers = tuple(dict.fromkeys(ref.profiles["layer"]))
        k = len(ref.widths)
        sums = {layer: [] for layer in layers}
        drives = []
        for t in tables:
            _check_same(t, ref, k, layers, (coord, disp))
            drive = _drives(t)
            if not np.allclose(drive, drives[0] if drives else drive, rtol=RTOL, atol=0):
                raise ValueError(f"{t.source}: the drives of the frame pairs differ from "
                                 f"{ref.source}'s (realizations of one case share the drive "
                                 f"and the dump schedule)")
            drives.append(drive)
            for layer in layers:
                sums[layer].append(_sums(t, layer, k, coord, disp, drive))
        x = sums[layers[0]][0][0]
        for layer in layers:
            for t, s in zip(tables, sums[layer], strict=True):
                if s[0].shape != x.shape or not np.allclose(s[0], x, rtol=RTOL,
                                                            atol=RTOL * np.ptp(x)):
                    raise ValueError(f"{t.source}: the profile bins of layer {layer!r} differ "
                                     f"from {ref.source}'s; the realizations must be analysed "
                                     f"with the same bins")
        stack = {q: {layer: np.stack([s[i] for s in sums[layer]]) for layer in layers}
                 for i, q in ((1, "n"), (2, "s1"), (3, "s2"))}
        w0 = ref.widths.iloc[0] if len(ref.widths) else {}
        first = (float(w0.get("timestep0", np.nan)), float(w0.get("timestep1", np.nan)))
        return cls(x=x, layers=layers, drive=drives[0], geometry=params.get("geometry",
                   "straight"), d=float(params["d"]), params=params,
                   sources=tuple(t.source for t in tables), first_pair=first, **stack)

    def pool(self, members=None) -> dict[str, dict[str, np.ndarray]]:
        """The pooled profiles of the realizations ``members`` (default all).

        Returns
        -------
        dict
            Per layer ``{"u", "D", "D_err", "n"}``, arrays (K, B): pooled mean displacement
            ``Σ n u / Σ n``, ``D = u / drive``, its standard error from the pooled per-grain
            variance, and the grain count (NaN where a bin is empty).
        """
        idx = np.arange(self.n_realizations) if members is None else np.asarray(members, int)
        out = {}
        for layer in self.layers:
            n = self.n[layer][idx].sum(0)
            s1, s2 = self.s1[layer][idx].sum(0), self.s2[layer][idx].sum(0)
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.where(n > 0, s1 / n, np.nan)
                var = np.where(n > 1, (s2 - n * u**2) / (n - 1), np.nan)
                sem = np.sqrt(np.clip(var, 0, None) / n)
            norm = self.drive[:, None]
            out[layer] = {"u": u, "D": u / norm, "D_err": sem / np.abs(norm), "n": n}
        return out


def _check_same(t: RealizationTables, ref: RealizationTables, k: int, layers, cols) -> None:
    if len(t.widths) != k:
        raise ValueError(f"{t.source}: {len(t.widths)} frame pairs, {ref.source}: {k}; the "
                         f"realizations of one case must have the same frames")
    if tuple(dict.fromkeys(t.profiles["layer"])) != layers:
        raise ValueError(f"{t.source}: layers {list(dict.fromkeys(t.profiles['layer']))} differ "
                         f"from {ref.source}'s {list(layers)}")
    if _columns(t.profiles, t.source) != cols:
        raise ValueError(f"{t.source}: profile columns differ from {ref.source}'s")
    p, q = t.summary.get("params", {}), ref.summary.get("params", {})
    for key in ("geometry", "d", "bin_width", "surface_depth", "stationary_fraction",
                "stationary_zone"):
        if p.get(key) != q.get(key):
            raise ValueError(f"{t.source}: analysis parameter {key} = {p.get(key)!r} differs "
                             f"from {ref.source}'s {q.get(key)!r}")


def stationary_profile(d_stack: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray,
                                                                      int]:
    """The stationary profile: mean over the last ``fraction`` of the pairs, with its standard
    error over those pairs (the rule of ``ShearSeries``: ``max(1, round(fraction · K))`` pairs).

    Returns
    -------
    mean, sem : numpy.ndarray, shape (B,)
        ``sem`` is None when only one pair is averaged or a bin has no spread.
    k0 : int
        The first pair averaged.
    """
    n_pairs = len(d_stack)
    k0 = n_pairs - max(1, int(round(fraction * n_pairs)))
    stack = np.asarray(d_stack[k0:], float)
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # bins empty in every pair
        mean = np.nanmean(stack, axis=0)
        sem = np.nanstd(stack, axis=0, ddof=1) / np.sqrt(len(stack)) if len(stack) > 1 \
            else None
    if sem is not None and not np.all(np.isfinite(sem) & (sem > 0)):
        sem = None
    return mean, sem, k0


@dataclass(frozen=True)
class PoolEstimate:
    """The estimate of one pool of realizations.

    Attributes
    ----------
    w, y0, w_fit_err, y0_fit_err : dict of str to numpy.ndarray, shape (K,)
        Per layer: erf fit of each pair's pooled profile (NaN where the fit failed), and the
        fit's own covariance errors.
    ok : dict of str to numpy.ndarray of bool, shape (K,)
    reason : dict of str to list of str
    gamma : numpy.ndarray, shape (K,)
        Strain at each pair's midpoint, from the pooled surface increments.
    gamma_frames : numpy.ndarray, shape (K + 1,)
    y0_s, w_s : float
        The stationary zone from the pooled stationary surface profile (NaN when no fit).
    stationary_ok : bool
    stationary_reason : str
    """

    w: dict
    y0: dict
    w_fit_err: dict
    y0_fit_err: dict
    ok: dict
    reason: dict
    gamma: np.ndarray
    gamma_frames: np.ndarray
    y0_s: float
    w_s: float
    stationary_ok: bool
    stationary_reason: str


def fit_bin_width(ens: EnsembleProfiles) -> float | None:
    """The bin width the fits correct for, as in the single-run analysis (None when the
    realizations were analysed without the bin correction)."""
    if not ens.params.get("bin_correction", True) or ens.x.size < 2:
        return None
    return float(np.mean(np.diff(ens.x)))


def _fit_pairs(x, prof, bin_width, geometry) -> tuple[np.ndarray, ...]:
    # the single-run estimator and weighting (ShearSeries._pair: fit_zone(x, D, D_err, b))
    fits = [fit_zone(x, prof["D"][k], prof["D_err"][k], bin_width=bin_width, geometry=geometry)
            for k in range(len(prof["D"]))]
    return (np.array([f.w for f in fits]), np.array([f.y0 for f in fits]),
            np.array([f.w_err for f in fits]), np.array([f.y0_err for f in fits]),
            np.array([f.ok for f in fits], bool), [f.reason for f in fits])


def _gamma0(ens: EnsembleProfiles, gamma_frames: np.ndarray) -> float:
    """γ0 of the pool: the strain between the realizations' shear start (``shear_start`` of
    their analyses) and the first frame, at the pooled strain per drive of the first pair
    (the single-run rule, ``ShearSeries._gamma_before_first_frame``)."""
    start = ens.params.get("shear_start")
    t0, t1 = ens.first_pair
    if start is None or not np.isfinite(t0) or t0 <= float(start) or gamma_frames.size < 2:
        return 0.0
    return float(pre_shear_strain(gamma_frames[1] - gamma_frames[0], t1 - t0,
                                  t0 - float(start)))


def estimate(ens: EnsembleProfiles, members=None, layers=None) -> PoolEstimate:
    """Fit the pooled profiles of ``members`` (default all realizations).

    Parameters
    ----------
    ens : EnsembleProfiles
    members : sequence of int, optional
        Realization indices pooled.
    layers : sequence of str, optional
        Layers fitted (default all; the surface is always fitted, it defines γ).

    Returns
    -------
    PoolEstimate
    """
    pooled = ens.pool(members)
    layers = list(dict.fromkeys(["surface", *(layers if layers is not None else ens.layers)]))
    res: dict[str, dict] = {q: {} for q in ("w", "y0", "w_fit_err", "y0_fit_err", "ok",
                                            "reason")}
    for layer in layers:
        vals = _fit_pairs(ens.x, pooled[layer], fit_bin_width(ens), ens.geometry)
        for q, v in zip(res, vals, strict=True):
            res[q][layer] = v
    fixed = ens.params.get("stationary_zone")
    if fixed is not None:
        y0_s, w_s = (float(v) for v in fixed)
        st_ok, st_reason = True, ""
    else:
        mean, sem, _ = stationary_profile(pooled["surface"]["D"],
                                          float(ens.params.get("stationary_fraction", 1 / 3)))
        fit = fit_zone(ens.x, mean, sem, bin_width=fit_bin_width(ens), geometry=ens.geometry)
        y0_s, w_s, st_ok, st_reason = fit.y0, fit.w, fit.ok, fit.reason
    n = ens.n_pairs
    if st_ok:
        gamma_frames = np.concatenate([[0.0], cumulative_strain(
            ens.x, pooled["surface"]["u"], y0_s, w_s, ens.geometry,
            ens.params.get("gamma_accumulation", "net"))])
    else:
        gamma_frames = np.full(n + 1, np.nan)
    gamma_frames = gamma_frames + _gamma0(ens, gamma_frames)
    gamma = 0.5 * (gamma_frames[1:] + gamma_frames[:-1])
    return PoolEstimate(gamma=gamma, gamma_frames=gamma_frames, y0_s=float(y0_s),
                        w_s=float(w_s), stationary_ok=bool(st_ok),
                        stationary_reason=st_reason, **res)
