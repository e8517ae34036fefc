"""Coarse-grained fields resolved in the strain γ: one average per γ window.

:func:`field_series` coarse-grains a run (or pools an ensemble's completed realizations, as
:func:`~analysis.fields.run_fields` does) window by window.  A window ``[γ_lo, γ_hi)`` (the
last one closed) holds the samples whose strain lies inside it: a sample of consecutive
frames (``velocity = "positions"``) at the strain of its midpoint timestep, a frame
(``"columns"``) and a contact frame at their own timestep.  The strain of a timestep is the
analysis' strain of the frames (``analysis/density.csv``: ``timestep``, ``gamma [1]``, the
pooled strain of an ensemble) interpolated linearly between frames, so that the γ of the
fields is the γ of w(γ).  Every sample lands in exactly one window (or, outside every
window, in none), so that the windows partition the time average:

* the packing fraction and the stress σ are linear in the samples: the time-averaged field
  over the same samples is the sample-weighted mean of the windows' (``Σ n_k φ_k / Σ n_k``;
  σ weighted by the contact frames);
* the velocity is the ratio of the momentum and volume densities: its time average is the
  φ-weighted mean ``Σ n_k φ_k u_k / Σ n_k φ_k``;
* the strain rates and μ = τ/p are nonlinear in the sums: their time average is computed
  from the pooled sums (:attr:`FieldSeries.total`), not averaged over windows.

Pooling over realizations is the one of the time-averaged ensemble fields: every sample of
every realization in a window is deposited on one grid and the sums averaged over all of
them (:func:`~analysis.fields.compute.pooled_fields`).  The windows are by default those of
the w(γ) frame pairs (window k between the analysis' frames k and k + 1), or ``n`` equal
windows over the frames' γ range, or explicit edges.

:attr:`FieldSeries.zone` is the table of the zone-centre φ, shear rate and μ per window:
means over the grid points of the bulk (:meth:`RunFields.bulk` of the time average) with
``|a − y0_s| ≤ zone_halfwidth·d`` (the analysis' stationary zone centre and the half-width
of its zone-centre density), with delete-one jackknife errors over the realizations when
there are at least two (:func:`splitbase.stats.jackknife`, as the ensemble's w(γ) errors).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.fields.compute import (
    FieldOptions,
    _Accumulator,
    _samples,
    prepare_pooled,
)
from analysis.fields.run import RunFields, _load_runs, contact_dumps
from analysis.fields.stress import Stress, contact_stress, contacts_of_frame
from analysis.io import read
from analysis.io.tables import read_table
from analysis.observables.transient import keep_types
from splitbase import environment
from splitbase.errors import OverBudget
from splitbase.stats import jackknife

__all__ = ["FieldSeries", "check_field_series", "field_series", "frame_strains",
           "gamma_windows", "window_of", "zone_estimate"]

#: the zone-centre table's quantities: (column, what is averaged)
ZONE_COLUMNS = ("phi [1]", "shear_rate [1/s]", "mu [1]")


def frame_strains(target) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps, γ) of the analysed frames of a run or an ensemble directory.

    Parameters
    ----------
    target : path-like
        A run or an ensemble directory with its analysis (``analysis/density.csv``: the
        ``timestep`` and ``gamma [1]`` of every frame; an ensemble's is its pooled γ).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)

    Raises
    ------
    FileNotFoundError
        No analysis (``splitbottom analyze TARGET`` writes it).
    ValueError
        The table lacks the columns, or its timesteps do not increase or its γ is not finite
        and non-decreasing.
    """
    path = Path(target) / "analysis" / "density.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the γ of the frames comes from the analysis "
                                f"(timestep, gamma [1]); run `splitbottom analyze {target}` "
                                "first")
    t = read_table(path)
    missing = [c for c in ("timestep", "gamma [1]") if c not in t.columns]
    if missing:
        raise ValueError(f"{path}: columns {missing} missing (has {list(t.columns)}); "
                         "expected the analysis' per-frame table")
    steps, gamma = t["timestep"].to_numpy(float), t["gamma [1]"].to_numpy(float)
    if steps.size < 2 or not np.all(np.diff(steps) > 0):
        raise ValueError(f"{path}: timestep must increase over at least two frames")
    if not np.all(np.isfinite(gamma)) or np.any(np.diff(gamma) < 0):
        raise ValueError(f"{path}: gamma [1] must be finite and non-decreasing (the shear "
                         "has no stationary zone, or runs backwards); γ windows need it")
    return steps, gamma


def _span(gamma) -> str:
    return f"{gamma[0]:.6g} ≤ γ ≤ {gamma[-1]:.6g}"


def gamma_windows(gamma_frames, spec=None) -> tuple[np.ndarray, str]:
    """Edges of the γ windows and how they were chosen.

    Parameters
    ----------
    gamma_frames : array_like, shape (K + 1,)
        The γ of the analysed frames (:func:`frame_strains`).
    spec : None, "pairs", int or sequence of float
        None or ``"pairs"``: the w(γ) frame pairs (the frames' γ as edges, one window per
        pair); an int ``n``: ``n`` equal windows over the frames' γ range; a sequence: the
        edges themselves (at least two, increasing, inside the range).

    Returns
    -------
    (numpy.ndarray, str)
        The edges (W + 1,) and ``"pairs"``, ``"count"`` or ``"edges"``.

    Raises
    ------
    ValueError
        Edges outside the frames' γ range, not increasing, or a count < 1; the message
        names the range available.
    """
    g = np.asarray(gamma_frames, float)
    if spec is None or (isinstance(spec, str) and spec == "pairs"):
        if np.any(np.diff(g) <= 0):
            raise ValueError(f"γ windows of the frame pairs: the frames' γ does not increase "
                             f"strictly ({_span(g)}); give --gamma-windows N or edges")
        return g.copy(), "pairs"
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        if spec < 1:
            raise ValueError(f"γ windows: the count must be >= 1, got {spec}")
        if not g[-1] > g[0]:
            raise ValueError(f"γ windows: the frames span no strain ({_span(g)})")
        return np.linspace(g[0], g[-1], int(spec) + 1), "count"
    edges = np.asarray(spec, float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)):
        raise ValueError(f"γ windows: expected at least two finite edges, got {spec!r}")
    if np.any(np.diff(edges) <= 0):
        raise ValueError(f"γ windows: the edges {edges.tolist()} must increase strictly")
    tol = 1e-9 * max(g[-1] - g[0], 1e-12)
    if edges[0] < g[0] - tol or edges[-1] > g[-1] + tol:
        raise ValueError(f"γ windows [{edges[0]:.6g}, {edges[-1]:.6g}] reach outside the "
                         f"run's γ range: its analysed frames span {_span(g)}")
    return edges, "edges"


def window_of(gamma, edges) -> np.ndarray:
    """The window index of each γ (``edges[k] ≤ γ < edges[k+1]``, the last window closed),
    −1 outside every window or for NaN."""
    gamma, edges = np.asarray(gamma, float), np.asarray(edges, float)
    k = np.searchsorted(edges, gamma, side="right") - 1
    k = np.where(gamma == edges[-1], edges.size - 2, k)
    bad = ~np.isfinite(gamma) | (gamma < edges[0]) | (gamma > edges[-1])
    return np.where(bad, -1, k).astype(int)


def _strain_at(steps, table) -> np.ndarray:
    """γ at ``steps`` by linear interpolation between the analysed frames (NaN outside)."""
    t, g = table
    steps = np.asarray(steps, float)
    out = np.interp(steps, t, g)
    return np.where((steps < t[0]) | (steps > t[-1]), np.nan, out)


def _timesteps(traj) -> np.ndarray:
    if hasattr(traj, "timesteps"):
        return np.asarray(traj.timesteps, float)
    return np.array([f.timestep for f in traj], float)


@dataclass
class FieldSeries:
    """Fields resolved in γ.

    Attributes
    ----------
    edges : numpy.ndarray, shape (W + 1,)
        The windows' γ edges.
    choice : str
        ``"pairs"`` (the w(γ) frame pairs), ``"count"`` or ``"edges"``.
    windows : list of RunFields
        One per window, pooled over the realizations.
    n_samples, n_contacts : numpy.ndarray, shape (R, W)
        Grain samples and contact frames of each realization in each window.
    total : RunFields
        The time average of every chosen sample (those in no window included): what
        :func:`~analysis.fields.run_fields` gives.
    zone : pandas.DataFrame
        The zone-centre table (:func:`zone_table`).
    zone_info : dict
        ``y0_s [m]``, ``halfwidth [m]``, ``points`` (grid points averaged) or ``reason``.
    target : str
        The run or ensemble directory.
    """

    edges: np.ndarray
    choice: str
    windows: list
    n_samples: np.ndarray
    n_contacts: np.ndarray
    total: RunFields
    zone: pd.DataFrame
    zone_info: dict
    target: str = ""

    @property
    def gamma(self) -> np.ndarray:
        """Window centres ``(γ_lo + γ_hi) / 2``."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def n_realizations(self) -> int:
        return int(self.n_samples.shape[0])


def _plan(target, options, windows, stress):
    """Everything before a deposit: runs, preps, strains, the window of every sample and
    contact frame; raises on an empty window or a grid beyond the memory limit."""
    ensemble, runs, dumps, cells, trajs = _load_runs(target)
    table = frame_strains(target)
    edges, choice = gamma_windows(table[1], windows)
    patterns = [contact_dumps(run) if stress else None for run in runs]
    use_stress = stress and all(p is not None for p in patterns)
    preps, grid, kernel, totals, length = prepare_pooled(trajs, cells, options,
                                                         stress=use_stress)
    pairs = options.velocity == "positions"
    sample_win, contact = [], []
    for traj, (idx, _, _) in zip(trajs, preps, strict=True):
        t = _timesteps(traj)[idx]
        mid = 0.5 * (t[1:] + t[:-1]) if pairs else t
        sample_win.append(window_of(_strain_at(mid, table), edges))
        if use_stress:
            contact.append((t[0], t[-1]))
    w = edges.size - 1
    counts = np.array([[int(np.sum(s == k)) for k in range(w)] for s in sample_win])
    empty = np.flatnonzero(counts.sum(0) == 0)
    if empty.size:
        k = int(empty[0])
        have = np.concatenate([_strain_at(
            0.5 * (_timesteps(tr)[i][1:] + _timesteps(tr)[i][:-1]) if pairs
            else _timesteps(tr)[i], table) for tr, (i, _, _) in zip(trajs, preps, strict=True)])
        have = have[np.isfinite(have)]
        rng = (f"{have.min():.6g} ≤ γ ≤ {have.max():.6g}" if have.size else "none")
        raise ValueError(f"γ window {k} [{edges[k]:.6g}, {edges[k + 1]:.6g}] holds no sample "
                         f"({empty.size} of {w} windows empty); the samples' strains span "
                         f"{rng} (the analysed frames {_span(table[1])}); choose wider "
                         "windows (--gamma-windows N or edges)")
    n_r = len(runs)
    need = n_r * (w + 1) * grid.na * grid.nz * 8 * (6 + (9 if use_stress else 0))
    if need > environment.memory_limit():
        raise OverBudget(f"γ-resolved fields: {n_r} realization(s) x {w} windows on a "
                         f"{grid.na} x {grid.nz} grid need about {need / 2**30:.3g} GiB of "
                         f"sums, above the limit of {environment.memory_limit() / 2**30:.3g} "
                         "GiB ($SPLITBOTTOM_MEMORY_LIMIT_GB); expected fewer windows "
                         "(--gamma-windows N) or a coarser --spacing")
    return {"ensemble": ensemble, "runs": runs, "dumps": dumps, "cells": cells,
            "trajs": trajs, "table": table, "edges": edges, "choice": choice,
            "patterns": patterns if use_stress else None, "preps": preps, "grid": grid,
            "kernel": kernel, "totals": totals, "length": length, "sample_win": sample_win,
            "contact_span": contact, "pairs": pairs}


def check_field_series(target, options: FieldOptions | None = None, windows=None,
                       stress: bool = True) -> None:
    """Check a :func:`field_series` before any deposit: inputs, the analysis' γ, the windows
    (none empty), the grid and the memory of the windows' sums.

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`field_series` would, before its first sample.
    """
    _plan(target, options or FieldOptions(), windows, stress)


def _measure(geometry, length, theta_extent):
    if geometry == "straight":
        return lambda a: np.full(a.shape, float(length))
    return lambda a: theta_extent * a


def _merged(accs, grid, kernel) -> _Accumulator:
    out = _Accumulator(grid, kernel)
    for acc in accs:
        for s, t in zip(out.sums, acc.sums, strict=True):
            s += t
        out.n += acc.n
    return out


def _stress_of(sums, n: int, grid, geometry) -> Stress:
    """The mean stress of ``n`` contact frames whose stresses sum to ``sums`` (9, na, nz);
    NaN without a frame."""
    val = sums / n if n else np.full(sums.shape, np.nan)
    return Stress(geometry, grid.a, grid.z, val.reshape(3, 3, grid.na, grid.nz), int(n))


def field_series(target, options: FieldOptions | None = None, windows=None,
                 stress: bool = True, n_quad: int = 5,
                 progress: Callable[[int, int], None] | None = None) -> FieldSeries:
    """Coarse-grained fields of a run or an ensemble, one average per γ window.

    Parameters
    ----------
    target : path-like
        A run or an ensemble directory, analysed (``analysis/density.csv`` gives the γ of
        its frames).
    options : FieldOptions, optional
        Kernel, width, grid and frames, as for :func:`~analysis.fields.run_fields`.
    windows : None, "pairs", int or sequence of float
        The windows (:func:`gamma_windows`; default the w(γ) frame pairs).
    stress : bool
        Coarse-grain the contact dumps too (when every realization has one).
    n_quad : int
        Gauss–Legendre points of the branch-vector integral.
    progress : callable, optional
        Cumulative ``(done, total)`` over the samples, then the contact frames.

    Returns
    -------
    FieldSeries
    """
    options = options or FieldOptions()
    p = _plan(target, options, windows, stress)
    grid, kernel, cells = p["grid"], p["kernel"], p["cells"]
    n_w, n_r = p["edges"].size - 1, len(p["runs"])
    geometry = cells[0].geometry
    measure = _measure(geometry, p["length"], options.theta_extent)
    # accs[r][k]: realization r's sums in window k (k = n_w: outside every window)
    accs = [[_Accumulator(grid, kernel) for _ in range(n_w + 1)] for _ in range(n_r)]
    total = sum(p["totals"])
    done = 0
    for r, (traj, cell, (idx, first, setup)) in enumerate(zip(p["trajs"], cells, p["preps"],
                                                              strict=True)):
        win = p["sample_win"][r]
        for j, (a, z, vol, u) in enumerate(_samples(traj, idx, cell, setup[2], p["pairs"],
                                                    None, first)):
            accs[r][win[j] if win[j] >= 0 else n_w].add(a, z, vol, u)
            done += 1
            if progress is not None:
                progress(done, total)
    sig, nc, frames, by_window = _stress_sums(p, n_w, n_quad, options, done, progress)
    win_fields = [_window_run_fields([accs[r][k] for r in range(n_r)],
                                     None if sig is None else sig[:, k], nc[:, k], p, measure)
                  for k in range(n_w)]
    everything = _window_run_fields([a for row in accs for a in row],
                                    None if sig is None else sig.reshape(-1, *sig.shape[2:]),
                                    nc.ravel(), p, measure)
    everything.source = _source(p, everything, frames)
    for k, rf in enumerate(win_fields):
        rf.fields.meta = {"window": k, "gamma": [float(p["edges"][k]),
                                                 float(p["edges"][k + 1])]}
        rf.source = {"contact_frames": by_window[k]}
    zone, info = zone_table(p, accs, sig, nc, everything, target, measure)
    n_samples = np.array([[accs[r][k].n for k in range(n_w)] for r in range(n_r)])
    return FieldSeries(p["edges"], p["choice"], win_fields, n_samples, nc[:, :n_w],
                       everything, zone, info, str(target))


def _stress_sums(p, n_w, n_quad, options, done, progress):
    """Per realization and window the contact frames' summed stresses (R, W + 1, 9, na,
    nz), their counts (R, W + 1), the contact timesteps used per realization and per window
    (W + 1 lists; the last: outside every window); (None, zeros, [], empty lists) without a
    stress."""
    n_r = len(p["runs"])
    counts = np.zeros((n_r, n_w + 1), int)
    by_window = [[] for _ in range(n_w + 1)]
    if p["patterns"] is None:
        return None, counts, [], by_window
    grid, kernel = p["grid"], p["kernel"]
    sums = np.zeros((n_r, n_w + 1, 9, grid.na, grid.nz))
    cell = p["cells"][0]
    first = p["trajs"][0][p["preps"][0][0][0]]
    box = np.asarray(first.box, float)
    axis = cell.axis if cell.axis is not None else tuple(box[:2].mean(axis=1))
    plans, frames = [], []
    for r, pattern in enumerate(p["patterns"]):
        local = read(pattern, format="local")
        lo, hi = p["contact_span"][r]
        sel = [i for i, t in enumerate(local.timesteps) if lo <= int(t) <= hi]
        if not sel:
            raise ValueError(f"{pattern}: no contact frame between the chosen grain frames' "
                             f"timesteps {int(lo)} and {int(hi)}")
        steps = np.array([int(local.timesteps[i]) for i in sel], float)
        win = window_of(_strain_at(steps, p["table"]), p["edges"])
        plans.append((local, sel, win))
        frames.append([int(s) for s in steps])
    total = done + sum(len(s) for _, s, _ in plans)
    for r, (local, sel, win) in enumerate(plans):
        c = p["cells"][r]
        ids = None if c.types is None else keep_types(
            p["trajs"][r][p["preps"][r][0][0]], c.types)["id"]
        for i, k in zip(sel, win, strict=True):
            k = int(k) if k >= 0 else n_w
            # the stress of one frame; the mean over frames is linear in them
            st = contact_stress([contacts_of_frame(local[i], ids=ids)], grid, kernel,
                                c.geometry, length=p["length"],
                                theta_extent=options.theta_extent, axis=axis, n_quad=n_quad)
            sums[r, k] += st.sigma.reshape(9, grid.na, grid.nz)
            counts[r, k] += 1
            by_window[k].append(int(local.timesteps[i]))
            done += 1
            if progress is not None:
                progress(done, total)
    return sums, counts, frames, by_window


def _window_run_fields(accs, sig, nc, p, measure) -> RunFields:
    """RunFields of the merged accumulators ``accs`` and contact sums ``sig`` (m, 9, ...)."""
    f = _merged(accs, p["grid"], p["kernel"]).fields(p["cells"][0].geometry, measure)
    st = None
    if sig is not None:
        st = _stress_of(sig.sum(0), int(np.sum(nc)), p["grid"], p["cells"][0].geometry)
    return RunFields(f, st, p["cells"][0], {})


def _source(p, rf, frames) -> dict:
    runs = p["runs"]
    contacts = p["patterns"]
    if not p["ensemble"]:
        return {"dumps": p["dumps"][0], "contacts": contacts[0] if contacts else None,
                "contact_frames": frames[0] if frames else []}
    return {"dumps": p["dumps"], "contacts": contacts,
            "contact_frames": [t for fr in frames for t in fr],
            "realizations": [str(r) for r in runs]}


def _zone_mask(target, rf: RunFields, d: float):
    s = {}
    path = Path(target) / "analysis" / "summary.json"
    if path.is_file():
        s = json.loads(path.read_text())
    zone = s.get("stationary_zone") or {}
    y0 = zone.get("y0 [m]")
    hw = float((s.get("params") or {}).get("zone_halfwidth", 2.0)) * d
    if y0 is None or not np.isfinite(float(y0)):
        return None, {"reason": f"{path}: no stationary zone centre (stationary_zone y0 [m])"}
    near = np.abs(rf.fields.a - float(y0)) <= hw
    mask = rf.bulk() & near[:, None]
    info = {"y0_s [m]": float(y0), "halfwidth [m]": hw, "points": int(mask.sum())}
    if not mask.any():
        info["reason"] = (f"no bulk grid point within {hw:g} m of the zone centre y0_s = "
                          f"{float(y0):g} m")
        return None, info
    return mask, info


def _zone_values(rf: RunFields, mask) -> list[float]:
    with np.errstate(invalid="ignore"):
        vals = [np.nanmean(np.where(mask, rf.fields.packing, np.nan)),
                np.nanmean(np.where(mask, rf.fields.shear_rate, np.nan))]
        vals.append(float("nan") if rf.stress is None else
                    np.nanmean(np.where(mask, rf.stress.mu, np.nan)))
    return [float(v) for v in vals]


def zone_estimate(pooled: Callable[[list[int]], RunFields], n: int, mask
                  ) -> tuple[list[float], list[float]]:
    """Zone-centre φ, shear rate and μ of a pool of ``n`` realizations and their delete-one
    jackknife errors over the realizations.

    Parameters
    ----------
    pooled : callable
        ``pooled(members)``: the RunFields of the realizations ``members`` pooled.
    n : int
        Realizations.
    mask : numpy.ndarray of bool, shape (na, nz)
        The zone centre's grid points.

    Returns
    -------
    (list of float, list of float)
        The three values of all ``n`` pooled and their errors
        (:func:`splitbase.stats.jackknife` of the leave-one-out pools; NaN for n < 2).
    """
    full = _zone_values(pooled(list(range(n))), mask)
    loo = ([_zone_values(pooled([m for m in range(n) if m != r]), mask) for r in range(n)]
           if n >= 2 else [])
    return full, [jackknife(full[q], [v[q] for v in loo]) for q in range(len(full))]


def zone_table(p, accs, sig, nc, total: RunFields, target, measure):
    """The zone-centre φ, shear rate and μ of every window, pooled over the realizations,
    with delete-one jackknife errors over them (:func:`zone_estimate`; NaN for one
    realization); see the module docstring for the zone centre."""
    n_r, n_w = len(accs), len(accs[0]) - 1
    mask, info = _zone_mask(target, total, p["cells"][0].d)
    rows = []
    for k in range(n_w):
        row = {"window": k, "gamma_lo [1]": p["edges"][k], "gamma_hi [1]": p["edges"][k + 1],
               "gamma [1]": 0.5 * (p["edges"][k] + p["edges"][k + 1]),
               "n_samples": int(sum(accs[r][k].n for r in range(n_r))),
               "n_contact_frames": int(nc[:, k].sum()), "n_realizations": n_r}
        full, err = [float("nan")] * 3, [float("nan")] * 3
        if mask is not None:
            def pooled(members, k=k):
                return _window_run_fields([accs[r][k] for r in members],
                                          None if sig is None else sig[members, k],
                                          nc[members, k], p, measure)
            full, err = zone_estimate(pooled, n_r, mask)
        for q, col in enumerate(ZONE_COLUMNS):
            name, unit = col.split(" ")
            row[col], row[f"{name}_err {unit}"] = full[q], err[q]
        rows.append(row)
    return pd.DataFrame(rows), info


def windows_summary(series: FieldSeries) -> dict:
    """The windows as ``fields_series.json`` records them."""
    return {"choice": series.choice, "edges": [float(e) for e in series.edges],
            "gamma": [float(g) for g in series.gamma],
            "n_samples": series.n_samples.tolist(),
            "n_contact_frames": series.n_contacts.tolist(),
            "zone": series.zone_info}
