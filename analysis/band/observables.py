"""The band-model run with the paper's observables (:class:`BandRun`) and :func:`simulate`.

The definitions of the observables are those of :mod:`analysis.band`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

import bandmodel
from analysis.band.profiles import fit_profile, quarter_circle, select_events, surface_profile
from analysis.band.stationary import (
    STATIONARY_FRACTION,
    NotStationaryWarning,
    Stationary,
    fit_stationary,
)
from analysis.band.stats import region_stats
from analysis.erffit import ErfFit, erf_profile
from analysis.strain import zone_strain

__all__ = ["BandRun", "simulate"]


@dataclass
class _Merged:
    """Outputs of several runs merged by :meth:`BandRun.combine` (a BandResult look-alike)."""

    surface_hist: np.ndarray
    bulk_hist: np.ndarray | None
    bulk_events: np.ndarray | None
    mu_final: np.ndarray | None
    gamma_loc_final: np.ndarray | None
    path_cost: np.ndarray | None
    snapshots: dict


def _param(params, name, default=None):
    if isinstance(params, dict):
        return params.get(name, default)
    return getattr(params, name, default)


class BandRun:
    """A band-model result with the paper's observables.

    Parameters
    ----------
    result : bandmodel.BandResult
        Raw outputs (``surface_hist`` is required; the others are used when present).
    params : bandmodel.BandParams or mapping
        The run parameters (``H``, ``delta``, ``geometry``, ``R`` are read).
    stationary_fraction : float, optional
        Fraction of the last events averaged for the stationary zone (0 < f <= 1).

    Notes
    -----
    Everything is computed lazily: only the events asked for are fitted.
    """

    def __init__(self, result, params, stationary_fraction: float = STATIONARY_FRACTION):
        if not (0 < stationary_fraction <= 1):
            raise ValueError(
                f"stationary_fraction must be in (0, 1], got {stationary_fraction}"
            )
        hist = getattr(result, "surface_hist", None)
        if hist is None:
            raise ValueError("result.surface_hist is None: run with surface_hist=True")
        hist = np.asarray(hist)
        if hist.ndim != 2:
            raise ValueError(f"result.surface_hist must be (T, W), got shape {hist.shape}")
        self.result = result
        self.params = params
        self.stationary_fraction = float(stationary_fraction)
        self.T, self.W = hist.shape
        self.H = int(_param(params, "H"))
        self.R = int(_param(params, "R", int(hist[0].sum())))
        self.delta = float(_param(params, "delta", 1.0))
        self.geometry = str(_param(params, "geometry", "straight"))
        if self.geometry not in ("straight", "cylinder"):
            raise ValueError(f"geometry must be 'straight' or 'cylinder', got {self.geometry!r}")
        sums = hist.sum(axis=1)
        if np.any(sums != self.R):
            raise ValueError(
                f"surface_hist rows must each sum to R = {self.R} (one top-row site per path)"
            )
        self.y = np.arange(self.W, dtype=float)
        self._hist = hist
        self._cum = None
        self._stationary = None
        self._fits: dict[tuple[int, int], ErfFit] = {}

    # ---- surface ------------------------------------------------------------------------

    def profile(self, event: int, block: int = 1):
        """Surface profile of one event, optionally averaged over the ``block`` events ending
        at it.

        Returns
        -------
        d, d_err : numpy.ndarray, shape (W,)
            Moved fraction and its standard error.
        """
        event = self._check_event(event)
        lo = max(0, event - int(block))
        counts = self._hist[lo:event].sum(axis=0)
        return surface_profile(counts, self.R * (event - lo), self.geometry)

    def fit(self, event: int, block: int = 1) -> ErfFit:
        """erf fit of :meth:`profile` (cached)."""
        key = (self._check_event(event), int(block))
        if key not in self._fits:
            event, block = key
            lo = max(0, event - block)
            counts = self._hist[lo:event].sum(axis=0)
            n = self.R * (event - lo)
            d, d_err = surface_profile(counts, n, self.geometry)
            self._fits[key] = fit_profile(self.y, d, self.geometry, p=counts / n, n=n,
                                          d_err=d_err)
        return self._fits[key]

    @property
    def local_strain(self) -> np.ndarray:
        """Accumulated local strain of each top-row column after each event, shape (T, W)."""
        if self._cum is None:
            self._cum = np.cumsum(self._hist, axis=0) * (self.delta / self.R)
        return self._cum

    @property
    def stationary(self) -> Stationary:
        """The stationary zone (fitted once; may warn :class:`NotStationaryWarning`)."""
        if self._stationary is None:
            self._stationary = fit_stationary(self._hist, self.R, self.y, self.geometry,
                                              self.stationary_fraction)
            if not self._stationary.ok:
                warnings.warn(self._stationary.reason, NotStationaryWarning, stacklevel=2)
        return self._stationary

    def gamma(self, events=None) -> np.ndarray:
        """Strain γ_n (zone-averaged local strain) after each of ``events`` (default all)."""
        ev = select_events(self.T, events)
        st = self.stationary
        return np.asarray(zone_strain(self.y, self.local_strain[ev - 1], st.y0, st.w))

    def wgamma(
        self,
        events: Iterable[int] | None = None,
        every: int | None = None,
        n_log: int | None = None,
        block: int = 1,
    ) -> pd.DataFrame:
        """The w(γ) table.

        Parameters
        ----------
        events, every, n_log
            Which events to fit (see :func:`select_events`; default all).
        block : int
            Average the profile over the ``block`` events ending at each event (default 1:
            the single-event profile, as in the paper).

        Returns
        -------
        pandas.DataFrame
            One row per event: ``event``, ``slider_displacement_lattice`` (n·δ),
            ``gamma`` (dimensionless), ``w_lattice``, ``w_err_lattice``, ``y0_lattice``,
            ``y0_err_lattice``, ``w_over_w_stationary``, ``w_over_w_stationary_err``,
            ``fit_ok``, ``fit_reason``.  ``df.attrs`` holds the stationary zone.
        """
        ev = select_events(self.T, events, every, n_log)
        st = self.stationary
        fits = [self.fit(int(e), block) for e in ev]
        w = np.array([f.w for f in fits])
        w_err = np.array([f.w_err for f in fits])
        rel = np.hypot(w_err / w, st.w_err / st.w) if ev.size else np.array([])
        df = pd.DataFrame(
            {
                "event": ev,
                "slider_displacement_lattice": ev * self.delta,
                "gamma": self.gamma(ev),
                "w_lattice": w,
                "w_err_lattice": w_err,
                "y0_lattice": [f.y0 for f in fits],
                "y0_err_lattice": [f.y0_err for f in fits],
                "w_over_w_stationary": w / st.w,
                "w_over_w_stationary_err": w / st.w * rel,
                "fit_ok": [f.ok for f in fits],
                "fit_reason": [f.reason for f in fits],
            }
        )
        df.attrs.update(self.stationary_attrs())
        return df

    def wgamma_binned(self, n_bins: int = 40) -> pd.DataFrame:
        """w(γ) from profiles summed over log-spaced bins of consecutive events.

        The first bins hold single events; later bins average the displacement profile over
        more events (the exact ensemble-and-bin average), so a long run costs ``n_bins`` fits.

        Parameters
        ----------
        n_bins : int
            Number of log-spaced bins between event 1 and T (fewer when early bins coincide).

        Returns
        -------
        pandas.DataFrame
            Columns ``first_event``, ``last_event``, ``event`` (bin centre, geometric),
            ``gamma`` (mean over the bin), ``w_lattice``, ``w_err_lattice`` (treats the
            bin's paths as independent, so it understates the error of long bins),
            ``y0_lattice``, ``w_over_w_stationary``, ``w_over_w_stationary_err``, ``fit_ok``.
        """
        if int(n_bins) < 1:
            raise ValueError(f"n_bins must be >= 1, got {n_bins}")
        edges = np.unique(np.rint(np.geomspace(1, self.T + 1, int(n_bins) + 1)).astype(int))
        st = self.stationary
        g_all = self.gamma()
        rows = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):  # events a .. b-1
            counts = self._hist[a - 1:b - 1].sum(axis=0)
            n = self.R * (b - a)
            d, d_err = surface_profile(counts, n, self.geometry)
            f = fit_profile(self.y, d, self.geometry, p=counts / n, n=n, d_err=d_err)
            rel = math.hypot(f.w_err / f.w, st.w_err / st.w) if f.ok else float("nan")
            rows.append({
                "first_event": int(a), "last_event": int(b - 1),
                "event": float(np.sqrt(a * (b - 1))), "gamma": float(g_all[a - 1:b - 1].mean()),
                "w_lattice": f.w, "w_err_lattice": f.w_err, "y0_lattice": f.y0,
                "w_over_w_stationary": f.w / st.w,
                "w_over_w_stationary_err": f.w / st.w * rel, "fit_ok": f.ok,
            })
        df = pd.DataFrame(rows)
        df.attrs.update(self.stationary_attrs())
        return df

    @classmethod
    def combine(cls, runs: Sequence[BandRun], stationary_fraction: float | None = None,
                surface_only: bool = False) -> BandRun:
        """One run from independent runs of the same parameters (their histograms summed).

        Realizations are independent, so summing the histograms of runs with different seeds
        is exactly a run with their total number of realizations.  Final fields are stacked
        along the realization axis; snapshots are those of the first run.

        Parameters
        ----------
        runs : sequence of BandRun
            Runs with equal H, W, T, geometry and δ.
        stationary_fraction : float, optional
            Default: that of the first run.
        surface_only : bool
            Merge only the surface histograms (w(γ) and γ; saves memory for resampling).

        Returns
        -------
        BandRun
        """
        if not runs:
            raise ValueError("combine: no runs given")
        first = runs[0]
        for r in runs[1:]:
            if (r.T, r.W, r.H, r.geometry, r.delta) != (
                first.T, first.W, first.H, first.geometry, first.delta
            ):
                raise ValueError("combine: runs differ in T, W, H, geometry or delta")
        res = [r.result for r in runs]

        def _stack(name, op):
            if surface_only:
                return None
            vals = [getattr(x, name, None) for x in res]
            return None if any(v is None for v in vals) else op(vals)

        b0 = getattr(res[0], "bulk_events", None)
        merged = _Merged(
            surface_hist=sum(np.asarray(x.surface_hist) for x in res),
            bulk_hist=_stack("bulk_hist", lambda v: sum(np.asarray(a) for a in v)),
            bulk_events=None if b0 is None or surface_only else np.asarray(b0),
            mu_final=_stack("mu_final", np.concatenate),
            gamma_loc_final=_stack("gamma_loc_final", np.concatenate),
            path_cost=_stack("path_cost", np.concatenate),
            snapshots={} if surface_only else dict(getattr(res[0], "snapshots", None) or {}),
        )
        params = {"H": first.H, "R": sum(r.R for r in runs), "delta": first.delta,
                  "geometry": first.geometry}
        frac = first.stationary_fraction if stationary_fraction is None else stationary_fraction
        return cls(merged, params, stationary_fraction=frac)

    def stationary_attrs(self) -> dict[str, Any]:
        """The stationary zone as a flat dict (for ``DataFrame.attrs`` and files)."""
        st = self.stationary
        return {
            "w_stationary_lattice": st.w,
            "w_stationary_err_lattice": st.w_err,
            "y0_stationary_lattice": st.y0,
            "stationary_first_event": st.first_event,
            "stationary_last_event": st.last_event,
            "stationary_drift": st.drift,
            "stationary_ok": st.ok,
            "stationary_reason": st.reason,
        }

    def profiles(self, events: Sequence[int], block: int = 1) -> pd.DataFrame:
        """Surface profiles with their erf fits, long format.

        Returns
        -------
        pandas.DataFrame
            Columns ``event``, ``y_lattice``, ``D`` (moved fraction), ``D_err``, ``D_fit``
            (the fitted erf, NaN when the fit failed), ``w_lattice``, ``y0_lattice``.
        """
        frames = []
        for e in select_events(self.T, events):
            d, d_err = self.profile(int(e), block)
            f = self.fit(int(e), block)
            fit_d = erf_profile(self.y, f.y0, f.w) if f.ok else np.full(self.W, np.nan)
            if self.geometry == "cylinder":
                fit_d = 1.0 - fit_d
            frames.append(
                pd.DataFrame(
                    {
                        "event": int(e), "y_lattice": self.y, "D": d, "D_err": d_err,
                        "D_fit": fit_d, "w_lattice": f.w, "y0_lattice": f.y0,
                    }
                )
            )
        cols = ["event", "y_lattice", "D", "D_err", "D_fit", "w_lattice", "y0_lattice"]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=cols)

    def event_at_gamma(self, gamma: float) -> int:
        """The first event whose strain reaches ``gamma`` (the last event if none does)."""
        g = self.gamma()
        idx = int(np.searchsorted(g, gamma, side="left"))
        return min(idx, self.T - 1) + 1

    # ---- bulk ---------------------------------------------------------------------------

    def _bulk(self):
        bh = getattr(self.result, "bulk_hist", None)
        if bh is None:
            raise ValueError("this run has no bulk histograms: run with bulk_every > 0")
        be = np.asarray(self.result.bulk_events, dtype=np.int64)
        return np.asarray(bh), be

    def bulk_widths(self, which: str = "stationary") -> pd.DataFrame:
        """Zone width per row, w(z), from the bulk histograms.

        Parameters
        ----------
        which : {"stationary", "each"}
            ``"stationary"``: one profile per row averaged over the recorded events inside the
            stationary window; ``"each"``: every recorded event separately.

        Returns
        -------
        pandas.DataFrame
            Columns ``event`` (−1 for the stationary average), ``row``, ``z_lattice`` (row
            centre height), ``z_over_H``, ``w_lattice``, ``w_err_lattice``, ``y0_lattice``,
            ``w_over_w_top`` (w over the top row's w of the same profile), ``quarter_circle``
            and ``fit_ok``.
        """
        bh, be = self._bulk()
        if which == "stationary":
            st = self.stationary
            sel = (be >= st.first_event) & (be <= st.last_event)
            if not sel.any():
                raise ValueError(
                    f"no bulk histogram recorded in the stationary window "
                    f"({st.first_event}..{st.last_event}); lower bulk_every"
                )
            groups = [(-1, bh[sel].sum(axis=0))]
        elif which == "each":
            groups = list(zip(be.tolist(), bh, strict=True))
        else:
            raise ValueError(f"which must be 'stationary' or 'each', got {which!r}")
        frames = []
        for event, h in groups:
            d, d_err = surface_profile(h, h.sum(axis=-1), self.geometry)
            tot = np.maximum(h.sum(axis=-1), 1)
            fits = [
                fit_profile(
                    self.y, d[z], self.geometry,
                    p=None if event == -1 else h[z] / tot[z], n=tot[z], d_err=d_err[z],
                )
                for z in range(h.shape[0])
            ]
            z = np.arange(h.shape[0]) + 0.5
            w = np.array([f.w for f in fits])
            frames.append(
                pd.DataFrame(
                    {
                        "event": event, "row": np.arange(h.shape[0]), "z_lattice": z,
                        "z_over_H": z / self.H, "w_lattice": w,
                        "w_err_lattice": [f.w_err for f in fits],
                        "y0_lattice": [f.y0 for f in fits],
                        "w_over_w_top": w / w[-1], "quarter_circle": quarter_circle(z / self.H),
                        "fit_ok": [f.ok for f in fits],
                    }
                )
            )
        return pd.concat(frames, ignore_index=True)

    # ---- mu_eff ---------------------------------------------------------------------------

    def zone_mask(self) -> np.ndarray:
        """Boolean (H, W) mask of the stationary zone ``|y − y0(z)| <= w(z)`` (see module doc)."""
        try:
            bw = self.bulk_widths("stationary")
            y0, w = bw["y0_lattice"].to_numpy(), bw["w_lattice"].to_numpy()
            ok = bw["fit_ok"].to_numpy()
        except ValueError:
            ok = np.zeros(self.H, dtype=bool)
        if not ok.all():
            st = self.stationary
            z_over_h = (np.arange(self.H) + 0.5) / self.H
            split = self.W // 2
            y0 = split + (st.y0 - split) * z_over_h
            w = st.w * quarter_circle(z_over_h)
        return np.abs(self.y[None, :] - y0[:, None]) <= w[:, None]

    def zone_mu_stats(self) -> pd.DataFrame:
        """Statistics of the final μ_eff field inside and outside the stationary zone.

        Returns
        -------
        pandas.DataFrame
            Index ``region`` in ``zone`` (sites of :meth:`zone_mask`), ``zone_visited`` (zone
            sites some path has refreshed, γ_loc > 0), ``outside``; columns ``n_sites``
            (over all realizations), ``mu_mean``, ``mu_std`` (pooled over sites and
            realizations), ``mu_mean_err`` (standard error from the spread of the
            per-realization means), ``mu_mean_spread`` (that spread: the standard deviation
            over realizations of the region's mean), ``fraction_of_zone``.

        Raises
        ------
        ValueError
            When the run did not keep the final field (``zone_stats=False``).
        """
        mu = getattr(self.result, "mu_final", None)
        if mu is None:
            raise ValueError("this run has no final mu_eff field: run with zone_stats=True")
        mu = np.asarray(mu, dtype=float)
        mask = self.zone_mask()
        regions = {"zone": np.broadcast_to(mask, mu.shape)}
        gl = getattr(self.result, "gamma_loc_final", None)
        if gl is not None:
            regions["zone_visited"] = regions["zone"] & (np.asarray(gl) > 0)
        regions["outside"] = np.broadcast_to(~mask, mu.shape)
        return region_stats(mu, regions)

    def snapshots(self) -> dict[int, np.ndarray]:
        """μ_eff snapshots of realization 0, ``{event: (H, W) array}`` (0 = preparation)."""
        return dict(getattr(self.result, "snapshots", None) or {})

    def _check_event(self, event: int) -> int:
        e = int(event)
        if not 1 <= e <= self.T:
            raise ValueError(f"event must lie in 1..{self.T}, got {event}")
        return e


def simulate(
    params,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    stationary_fraction: float = STATIONARY_FRACTION,
    checkpoint=None,
) -> BandRun:
    """Run the band model and wrap the result with the paper's observables.

    Parameters
    ----------
    params : bandmodel.BandParams or dict
        Model parameters; a dict goes through ``BandParams.from_dict`` (errors name the field).
    seed : int
        Seed of the whole ensemble (bit-for-bit reproducible).
    progress : callable, optional
        Called as ``progress(done, total)`` with the events done so far and ``total = R·T``
        (cumulative counts, after every chunk of events).  None (or False) reports nothing.
    stationary_fraction : float
        See :class:`BandRun`.
    checkpoint : path-like, optional
        Continue from and save to this file between kernel calls (``checkpoint`` of
        :func:`bandmodel.run`: bit for bit the uninterrupted run).

    Returns
    -------
    BandRun

    Raises
    ------
    TypeError
        When ``progress`` is neither a callable nor None/False (the library draws no bars).
    """
    if isinstance(params, dict):
        params = bandmodel.BandParams.from_dict(params)
    if progress is False:
        progress = None
    if progress is not None and not callable(progress):
        raise TypeError(
            f"progress must be a callable progress(done, total) or None, got {progress!r}"
        )
    cb = None
    if progress is not None:
        total = int(params.R) * int(params.T)

        def cb(n_done: int) -> None:
            progress(int(n_done), total)

    res = bandmodel.run(params, seed=seed, progress=cb, checkpoint=checkpoint)
    return BandRun(res, params, stationary_fraction=stationary_fraction)
