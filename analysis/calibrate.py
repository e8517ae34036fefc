"""Calibrate the fluctuating band model against a measured shear-zone width transient w(γ).

Following the paper ("Model results"), the *shape* of ``w/w_s`` against γ fixes the refresh
distribution through ``σ_r/m_r`` (``m_r`` fixed, default 0.8) and optionally the
strain-dependent refresh ``γ0``; the lattice length ``a`` (in grain diameters ``d``) then
follows from the stationary width, ``w_s[d] = w̃_s · a``, and the reduced height from the
filling height, ``H̃ = H[d] / a``.  Because ``w̃_s`` depends on ``H̃`` (and on σ_r/m_r) the
two conditions are solved together by a scan: at each integer ``H̃`` the shape is fitted, and
``H̃`` is the integer that best satisfies ``H̃ = H[d] · w̃_s(H̃) / w_s[d]``.

Each model evaluation is a stochastic ensemble; all parameter values use the same seeds
(common random numbers), so the χ² landscape is smooth enough for a coarse grid scan followed
by a bounded refinement (:func:`scipy.optimize.minimize_scalar` in 1-D, Nelder–Mead with
bounds in 2-D).  Evaluations are cached on disk (``<cache_dir>/<sha>.npz`` keyed by the full
parameter set and seed), so a rerun or an interrupted calibration resumes without
recomputing.

χ² (``n`` data points)::

    χ² = Σ_i (w_i − w_s · f(γ_i))² / (σ_i² + (w_s · σ_f,i)²)

with ``f = w̃/w̃_s`` the model curve interpolated (linearly in γ) to the data's strains,
``σ_f`` its ensemble error and ``σ_i`` the data error (``w_err``; without it ``σ_i = 1`` and
the parameter errors are scaled by the residuals, as ``curve_fit(absolute_sigma=False)``).
Parameter errors come from the curvature of χ² at the minimum (``Δχ² = 1``, scaled by
``χ²/dof`` when that exceeds 1) and, optionally, from the spread of the best fit over
``n_seed_boot`` further seeds (model noise).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "CalibrationConfig",
    "CalibrationResult",
    "ModelCurve",
    "ModelCache",
    "calibrate",
    "load_curve",
    "model_curve",
    "validate_curve",
]

#: Bumped when the cached model curve changes meaning.
CACHE_VERSION = 1
MIN_POINTS = 4


@dataclass(frozen=True)
class CalibrationConfig:
    """Settings of a calibration.

    Parameters
    ----------
    fit_gamma0 : bool
        Also fit γ0 (strain-dependent refresh); otherwise ``gamma0`` is kept fixed.
    gamma0 : float
        γ0 when not fitted (0 = off), start value otherwise.
    ratio_bounds : (float, float)
        Search range of ``σ_r/m_r`` (``0 <= lo < hi``).
    gamma0_bounds : (float, float)
        Search range of γ0 (``0 < lo < hi``; scanned logarithmically).
    n_grid : int
        Grid points per fitted parameter of the coarse scan (``>= 3``).
    m_r, m_p, sigma_p : float
        Refresh mean and preparation distribution (lattice μ_eff units).
    refresh, geometry : str
        Band-model options (see :class:`bandmodel.BandParams`).
    split_radius_over_height : float or None
        Cylinder only: R_s/H of the cell, so that ``R̃ = R_s/a = H̃ · R_s/H`` at every H̃;
        the lattice width is then ``W = min(4 H̃, 2⌈R̃⌉ − 1)`` (the model needs ``R̃ > W//2``).
    R : int
        Realizations per model evaluation.
    seed : int
        Seed of every evaluation (common random numbers).
    n_seed_boot : int
        Further seeds ``seed + 1 ..`` whose refits give the model-noise spread (0 = off).
    H_tilde_range : (int, int)
        Integers scanned for ``H̃``.
    gamma_target : float
        Minimum strain a model run reaches (its last 25 % define w̃_s).
    """

    fit_gamma0: bool = False
    gamma0: float = 0.0
    ratio_bounds: tuple[float, float] = (0.05, 1.0)
    gamma0_bounds: tuple[float, float] = (0.1, 10.0)
    n_grid: int = 9
    m_r: float = 0.8
    m_p: float = 1.5
    sigma_p: float = 0.85
    refresh: str = "path+neighbours"
    geometry: str = "straight"
    split_radius_over_height: float | None = None
    R: int = 256
    seed: int = 0
    n_seed_boot: int = 3
    H_tilde_range: tuple[int, int] = (4, 40)
    gamma_target: float = 20.0

    def __post_init__(self):
        def bad(name, allowed):
            raise ValueError(f"CalibrationConfig.{name} = {getattr(self, name)!r} is invalid: "
                             f"allowed {allowed}")

        lo, hi = self.ratio_bounds
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            bad("ratio_bounds", "two finite numbers 0 <= lo < hi")
        lo, hi = self.gamma0_bounds
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            bad("gamma0_bounds", "two finite numbers 0 < lo < hi")
        if not (math.isfinite(self.gamma0) and self.gamma0 >= 0):
            bad("gamma0", "a finite number >= 0")
        if int(self.n_grid) != self.n_grid or self.n_grid < 3:
            bad("n_grid", "an integer >= 3")
        if int(self.R) != self.R or self.R < 8:
            bad("R", "an integer >= 8")
        if int(self.n_seed_boot) != self.n_seed_boot or self.n_seed_boot < 0:
            bad("n_seed_boot", "an integer >= 0")
        h0, h1 = self.H_tilde_range
        if not (int(h0) == h0 and int(h1) == h1 and 2 <= h0 <= h1):
            bad("H_tilde_range", "two integers 2 <= lo <= hi")
        if not (math.isfinite(self.gamma_target) and self.gamma_target > 0):
            bad("gamma_target", "a finite number > 0")
        if not (math.isfinite(self.m_r) and self.m_r > 0):
            bad("m_r", "a finite number > 0")
        if self.geometry not in ("straight", "cylinder"):
            bad("geometry", "'straight' or 'cylinder'")
        if self.geometry == "cylinder":
            q = self.split_radius_over_height
            if q is None or not (math.isfinite(q) and q > 0.5):
                bad("split_radius_over_height", "a finite R_s/H > 0.5 for the cylinder "
                                                "(--split-radius-d)")

    @classmethod
    def quick(cls, **kw) -> CalibrationConfig:
        """Coarse settings for smoke runs (5-point grid, R = 96)."""
        base = {"n_grid": 5, "R": 96, "H_tilde_range": (4, 16),
                "n_seed_boot": 0}
        base.update(kw)
        return cls(**base)


# ----------------------------------------------------------------------------- input curves
def validate_curve(df: pd.DataFrame, source: str = "curve") -> pd.DataFrame:
    """Check a measured w(γ) table and return it cleaned and sorted by γ.

    Parameters
    ----------
    df : pandas.DataFrame
        Columns ``gamma`` (strain, >= 0), ``w`` (width in grain diameters, > 0) and optionally
        ``w_err`` (> 0).
    source : str
        Name used in error messages.

    Returns
    -------
    pandas.DataFrame
        Columns ``gamma``, ``w`` and ``w_err`` (NaN when not given), sorted by ``gamma``.

    Raises
    ------
    ValueError
        A column is missing, holds non-finite or out-of-range values, or fewer than
        :data:`MIN_POINTS` points remain.
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{source}: expected a table (DataFrame) with columns gamma, w")
    for col in ("gamma", "w"):
        if col not in df.columns:
            raise ValueError(f"{source}: column {col!r} is missing (have {list(df.columns)}); "
                             f"need gamma [1] and w [d], optional w_err [d]")
    out = pd.DataFrame({"gamma": pd.to_numeric(df["gamma"], errors="coerce"),
                        "w": pd.to_numeric(df["w"], errors="coerce")})
    out["w_err"] = pd.to_numeric(df["w_err"], errors="coerce") if "w_err" in df else np.nan
    for col in ("gamma", "w") + (("w_err",) if "w_err" in df else ()):
        bad = ~np.isfinite(out[col].to_numpy(float))
        if bad.any():
            raise ValueError(f"{source}: column {col!r} has {int(bad.sum())} non-finite "
                             f"value(s) (first at row {int(np.argmax(bad))}); allowed finite "
                             f"numbers")
    if (out["gamma"] < 0).any():
        raise ValueError(f"{source}: column 'gamma' has negative values; allowed >= 0")
    if (out["w"] <= 0).any():
        raise ValueError(f"{source}: column 'w' has values <= 0; allowed > 0 (grain diameters)")
    if "w_err" in df and (out["w_err"] <= 0).any():
        raise ValueError(f"{source}: column 'w_err' has values <= 0; allowed > 0")
    if len(out) < MIN_POINTS:
        raise ValueError(f"{source}: {len(out)} point(s); need at least {MIN_POINTS} (gamma, w) "
                         f"points")
    if out["gamma"].nunique() < 2:
        raise ValueError(f"{source}: column 'gamma' spans no range; need distinct strains")
    return out.sort_values("gamma", kind="stable").reset_index(drop=True)


def load_curve(path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a w(γ) curve from a CSV, an ``splitbottom analyze`` directory or a DEM run directory.

    Parameters
    ----------
    path : str or pathlib.Path
        A CSV with ``gamma, w[, w_err]`` (w in d); or a directory with ``widths.csv`` and
        ``summary.json`` (``splitbottom analyze`` output); or a dem_cases run directory
        (``run.json``) whose ``analysis/`` subdirectory holds those files (run
        :func:`analyze_run` first if it does not).

    Returns
    -------
    (pandas.DataFrame, dict)
        The validated curve and metadata: ``source``, and when known ``height_d`` (filling
        height in d), ``w_stationary_d`` (stationary width in d), ``d_m``, ``run_dir``,
        ``geometry`` and (cylinder run directories) ``split_radius_d``.
    """
    p = Path(path)
    meta: dict[str, Any] = {"source": str(p)}
    if p.is_file():
        try:
            df = pd.read_csv(p, comment="#")
        except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
            raise ValueError(f"{p}: not a readable CSV ({exc})") from exc
        return validate_curve(df, str(p)), meta
    if not p.is_dir():
        raise FileNotFoundError(f"{p}: no such file or directory")
    an = p
    run_dir = p if (p / "run.json").exists() else (
        p.parent if (p.parent / "run.json").exists() and (p / "widths.csv").exists() else None)
    if run_dir is not None:  # a run directory, or the analysis/ directory inside one
        meta["run_dir"] = str(run_dir)
        run = json.loads((run_dir / "run.json").read_text())
        geo = run.get("geometry", {}) if isinstance(run.get("geometry"), dict) else {}
        if geo.get("fill_height_m") and geo.get("d_m"):
            meta["height_d"] = float(geo["fill_height_m"]) / float(geo["d_m"])
        if geo.get("kind"):
            meta["geometry"] = str(geo["kind"])
        if geo.get("split_radius_m") and geo.get("d_m"):
            meta["split_radius_d"] = float(geo["split_radius_m"]) / float(geo["d_m"])
        an = p / "analysis" if run_dir == p else p
        if not (an / "widths.csv").exists():
            raise FileNotFoundError(f"{p}: no analysis/widths.csv; run `splitbottom analyze "
                                    f"{p}` first")
    if not (an / "widths.csv").exists():
        raise FileNotFoundError(f"{an}: no widths.csv (not a `splitbottom analyze` directory, "
                                f"not a run directory with run.json)")
    widths = pd.read_csv(an / "widths.csv")
    summary = json.loads((an / "summary.json").read_text()) if (an / "summary.json").exists() \
        else {}
    d = summary.get("params", {}).get("d")
    if not d:
        raise ValueError(f"{an}/summary.json: params.d (grain diameter) is missing")
    meta["d_m"] = float(d)
    meta.setdefault("geometry", summary.get("params", {}).get("geometry", "straight"))
    for col in ("gamma [1]", "surface: w"):
        if col not in widths.columns:
            raise ValueError(f"{an}/widths.csv: column {col!r} is missing")
    ok = widths["surface: ok"].astype(bool) if "surface: ok" in widths else True
    wd = widths[ok]
    df = pd.DataFrame({"gamma": wd["gamma [1]"], "w": wd["surface: w"] / d})
    if "surface: w_err" in wd:
        df["w_err"] = wd["surface: w_err"] / d
    ws = summary.get("stationary_zone", {}).get("w [m]")
    if ws:
        meta["w_stationary_d"] = float(ws) / float(d)
    meta["analysis_dir"] = str(an)
    return validate_curve(df, f"{an}/widths.csv"), meta


# ----------------------------------------------------------------------------- model curves
@dataclass
class ModelCurve:
    """One band-model evaluation reduced to what the calibration needs (lattice units).

    Attributes
    ----------
    params : dict
        The :class:`bandmodel.BandParams` fields.
    seed : int
    gamma : ndarray, shape (n,)
        Strain after events ``1..n`` (fitted events only).
    w, w_err : ndarray, shape (n,)
        Surface width w̃ and its error after each of those events.
    w_s, w_s_err : float
        Stationary width w̃_s and its error.
    stationary_ok : bool
    gamma_end : float
        Strain after the last event T.
    """

    params: dict
    seed: int
    gamma: np.ndarray
    w: np.ndarray
    w_err: np.ndarray
    w_s: float
    w_s_err: float
    stationary_ok: bool
    gamma_end: float

    def shape_at(self, gamma) -> tuple[np.ndarray, np.ndarray]:
        """``f = w̃/w̃_s`` and its error, interpolated linearly in γ (held beyond the ends)."""
        g = np.asarray(gamma, float)
        good = np.isfinite(self.w)
        f = self.w[good] / self.w_s
        fe = np.hypot(self.w_err[good] / self.w_s, f * self.w_s_err / self.w_s)
        return np.interp(g, self.gamma[good], f), np.interp(g, self.gamma[good], fe)


def _key(params: dict, seed: int, gamma_cover: float) -> str:
    blob = json.dumps({"v": CACHE_VERSION, "p": params, "seed": int(seed),
                       "cover": round(float(gamma_cover), 6)}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


class ModelCache:
    """On-disk cache of :class:`ModelCurve` objects (``dir/<sha>.npz``); ``None`` = in memory."""

    def __init__(self, directory=None):
        self.dir = Path(directory) if directory is not None else None
        if self.dir is not None:
            self.dir.mkdir(parents=True, exist_ok=True)
        self.mem: dict[str, ModelCurve] = {}
        self.hits = 0
        self.misses = 0

    def get(self, key: str) -> ModelCurve | None:
        """The cached curve of ``key`` (memory, then disk), or None; counts a hit."""
        if key in self.mem:
            self.hits += 1
            return self.mem[key]
        if self.dir is not None and (self.dir / f"{key}.npz").exists():
            try:
                z = np.load(self.dir / f"{key}.npz", allow_pickle=False)
                m = ModelCurve(params=json.loads(str(z["params"])), seed=int(z["seed"]),
                               gamma=z["gamma"], w=z["w"], w_err=z["w_err"],
                               w_s=float(z["w_s"]), w_s_err=float(z["w_s_err"]),
                               stationary_ok=bool(z["stationary_ok"]),
                               gamma_end=float(z["gamma_end"]))
            except (OSError, KeyError, ValueError):
                return None  # a truncated file from an interrupted write: recompute
            self.mem[key] = m
            self.hits += 1
            return m
        return None

    def put(self, key: str, m: ModelCurve) -> None:
        """Store ``m`` (written to a temporary file, then renamed: never half a file)."""
        self.misses += 1
        self.mem[key] = m
        if self.dir is not None:
            tmp = self.dir / f"{key}.tmp.npz"
            np.savez(tmp, params=json.dumps(m.params), seed=m.seed, gamma=m.gamma, w=m.w,
                     w_err=m.w_err, w_s=m.w_s, w_s_err=m.w_s_err,
                     stationary_ok=m.stationary_ok, gamma_end=m.gamma_end)
            tmp.replace(self.dir / f"{key}.npz")


def _band_params(cfg: CalibrationConfig, H: int, ratio: float, gamma0: float,
                 gamma_cover: float) -> dict:
    # γ per event ≈ 2 / H̃ (measured: T = 30 H̃ reaches γ ≈ 60-70 for H̃ = 4..12)
    g_need = max(cfg.gamma_target, 2.0 * gamma_cover)
    T = int(max(40, math.ceil(g_need * H / 2.0)))
    p = {"H": int(H), "geometry": cfg.geometry, "m_p": float(cfg.m_p),
         "sigma_p": float(cfg.sigma_p), "m_r": float(cfg.m_r),
         "sigma_r": float(ratio) * float(cfg.m_r), "refresh": cfg.refresh,
         "gamma0": float(gamma0), "R": int(cfg.R), "T": T}
    if cfg.geometry == "cylinder":
        r_tilde = float(cfg.split_radius_over_height) * H
        p["R_tilde"] = r_tilde
        p["W"] = int(max(3, min(4 * H, 2 * math.ceil(r_tilde) - 1)))
    return p


def model_curve(params: dict, seed: int, gamma_cover: float,
                cache: ModelCache | None = None) -> ModelCurve:
    """Run (or fetch from ``cache``) the band model and fit w̃ up to strain ``gamma_cover``.

    Parameters
    ----------
    params : dict
        :class:`bandmodel.BandParams` fields.
    seed : int
        Ensemble seed.
    gamma_cover : float
        Every event up to the first one past this strain is fitted (plus a log grid beyond,
        for plots).
    cache : ModelCache, optional

    Returns
    -------
    ModelCurve
    """
    import warnings

    from analysis.band import NotStationaryWarning
    from analysis.band import run as band_run

    key = _key(params, seed, gamma_cover)
    if cache is not None:
        hit = cache.get(key)
        if hit is not None:
            return hit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStationaryWarning)
        r = band_run(params, seed=seed, progress=False)
        st = r.stationary
        g = r.gamma()
    n_cov = int(min(r.T, np.searchsorted(g, gamma_cover, side="right") + 2))
    extra = np.unique(np.rint(np.geomspace(max(n_cov, 1), r.T, 25)).astype(int))
    events = np.unique(np.concatenate([np.arange(1, n_cov + 1), extra]))
    wg = r.wgamma(events=events)
    ok = wg["fit_ok"].to_numpy(bool)
    w = np.where(ok, wg["w_lattice"].to_numpy(float), np.nan)
    m = ModelCurve(params=dict(params), seed=int(seed), gamma=wg["gamma"].to_numpy(float),
                   w=w, w_err=np.where(ok, wg["w_err_lattice"].to_numpy(float), np.nan),
                   w_s=float(st.w), w_s_err=float(st.w_err), stationary_ok=bool(st.ok),
                   gamma_end=float(g[-1]))
    if cache is not None:
        cache.put(key, m)
    return m


# ----------------------------------------------------------------------------- result
@dataclass
class CalibrationResult:
    """Best band-model parameters for a measured w(γ).

    Attributes
    ----------
    ratio, ratio_err : float
        σ_r/m_r and its error (curvature of χ²).
    ratio_seed_std : float
        Spread of the best ratio over further seeds (NaN when ``n_seed_boot = 0``).
    ratio_err_total : float
        ``hypot(ratio_err, ratio_seed_std)`` of the finite ones (the error to quote).
    gamma0, gamma0_err : float
        γ0 (fixed value and NaN error when not fitted).
    H_tilde : int
        Reduced height H̃ = H/a.
    a_d, a_err_d : float
        Lattice length a in grain diameters (``w_s / w̃_s``) and its error.
    w_stationary_d, w_s_model : float
        Stationary width of the data (d) and of the best model (lattice units).
    height_d : float
        Filling height of the cell (d); ``H̃ · a`` differs from it by ``height_mismatch``.
    chi2, dof, chi2_red : float
    params : dict
        Best :class:`bandmodel.BandParams` fields.
    curve : pandas.DataFrame
        On the data's γ grid: ``gamma, w, w_err, w_model, w_model_err, w_over_ws,
        w_model_over_ws, pull, used`` (``used``: in χ²; strains below the model's first
        event are not).
    model : pandas.DataFrame
        The best model curve on its own events: ``gamma, w_d, w_over_ws``.
    landscape : pandas.DataFrame
        Every evaluation: ``H_tilde, ratio, gamma0, seed, chi2``.
    history : list of dict
        ``H̃`` iterations.
    n_eval, cache_hits : int
    notes : list of str
        Warnings (H̃ at the edge of its range, non-stationary model, ...).
    """

    ratio: float
    ratio_err: float
    ratio_seed_std: float
    ratio_err_total: float
    gamma0: float
    gamma0_err: float
    fit_gamma0: bool
    H_tilde: int
    a_d: float
    a_err_d: float
    w_stationary_d: float
    w_s_model: float
    height_d: float
    height_mismatch: float
    chi2: float
    dof: int
    chi2_red: float
    weighted: bool
    params: dict
    curve: pd.DataFrame
    model: pd.DataFrame
    landscape: pd.DataFrame
    history: list = field(default_factory=list)
    n_eval: int = 0
    cache_hits: int = 0
    notes: list = field(default_factory=list)
    config: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (no tables)."""
        out = {k: v for k, v in asdict(self).items()
               if k not in ("curve", "model", "landscape")}

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, np.generic):
                return clean(v.item())
            return v

        return clean(out)

    def summary_lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        g0 = (f"γ0 = {self.gamma0:.3g} ± {self.gamma0_err:.2g}" if self.fit_gamma0
              else f"γ0 = {self.gamma0:g} (fixed)")
        seed = ("" if not math.isfinite(self.ratio_seed_std)
                else f" (curvature {self.ratio_err:.2g}, seed spread "
                     f"{self.ratio_seed_std:.2g})")
        return [
            f"σ_r/m_r = {self.ratio:.3f} ± {self.ratio_err_total:.3f}{seed};  {g0}",
            f"H̃ = {self.H_tilde},  a = {self.a_d:.3f} ± {self.a_err_d:.3f} d  "
            f"(w_s = {self.w_stationary_d:.3f} d = {self.w_s_model:.3f} a;  H̃·a = "
            f"{self.H_tilde * self.a_d:.2f} d vs H = {self.height_d:.2f} d)",
            f"χ² = {self.chi2:.2f} for {self.dof} dof (χ²/dof = {self.chi2_red:.2f}"
            f"{'' if self.weighted else ', unweighted: errors scaled by residuals'});  "
            f"{self.n_eval} model evaluations, {self.cache_hits} from the cache",
        ] + [f"note: {n}" for n in self.notes]


# ----------------------------------------------------------------------------- calibration
class _Objective:
    def __init__(self, data, w_s, cfg, cache, progress):
        self.g = data["gamma"].to_numpy(float)
        self.w = data["w"].to_numpy(float)
        e = data["w_err"].to_numpy(float)
        self.weighted = bool(np.all(np.isfinite(e)))
        self.e = e if self.weighted else np.ones_like(self.w)
        self.w_s = float(w_s)
        self.cfg = cfg
        self.cache = cache
        self.progress = progress
        self.cover = float(self.g.max())
        self.rows: list[dict] = []
        self.n_eval = 0
        self.mask = np.ones(self.g.size, bool)

    def set_mask(self, m: ModelCurve) -> None:
        """Use only the data strains the model resolves: γ >= strain after its first event."""
        g1 = float(m.gamma[0]) if m.gamma.size else 0.0
        mask = self.g >= g1
        if mask.sum() < MIN_POINTS:  # keep the largest strains
            mask = self.g >= np.sort(self.g)[-MIN_POINTS]
        self.mask = mask

    def curve(self, H, ratio, gamma0, seed):
        p = _band_params(self.cfg, H, ratio, gamma0, self.cover)
        m = model_curve(p, seed, self.cover, self.cache)
        self.n_eval += 1
        if self.progress is not None:
            self.progress(self.n_eval)
        return m

    def chi2(self, H, ratio, gamma0, seed=None) -> float:
        seed = self.cfg.seed if seed is None else seed
        m = self.curve(H, ratio, gamma0, seed)
        f, fe = m.shape_at(self.g)
        if self.weighted:
            var = self.e ** 2 + (self.w_s * fe) ** 2
        else:
            var = np.ones_like(self.w)
        c2 = float(np.sum(((self.w - self.w_s * f) ** 2 / var)[self.mask]))
        if not math.isfinite(c2):
            c2 = 1e12
        self.rows.append({"H_tilde": int(H), "ratio": float(ratio), "gamma0": float(gamma0),
                          "seed": int(seed), "chi2": c2})
        return c2


def _parabola_err(x, y, xbest, scale):
    """σ from a parabola through the points nearest the minimum (Δχ² = scale)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    order = np.argsort(np.abs(x - xbest))[: min(7, x.size)]
    if order.size < 3:
        return math.nan
    c = np.polyfit(x[order], y[order], 2)
    if c[0] <= 0:
        return math.nan
    return math.sqrt(scale / c[0])


def _hessian_cov(fun, x0, h, scale):
    """Covariance 2·scale·H⁻¹ from a central finite-difference Hessian of χ²."""
    x0 = np.asarray(x0, float)
    n = x0.size
    f0 = fun(x0)
    hess = np.zeros((n, n))
    for i in range(n):
        ei = np.zeros(n)
        ei[i] = h[i]
        hess[i, i] = (fun(x0 + ei) - 2 * f0 + fun(x0 - ei)) / h[i] ** 2
        for j in range(i + 1, n):
            ej = np.zeros(n)
            ej[j] = h[j]
            hess[i, j] = hess[j, i] = (fun(x0 + ei + ej) - fun(x0 + ei - ej)
                                       - fun(x0 - ei + ej) + fun(x0 - ei - ej)) / (4 * h[i] * h[j])
    try:
        cov = 2.0 * scale * np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        return None
    if np.any(np.diag(cov) <= 0):
        return None
    return cov


def calibrate(
    curve: pd.DataFrame,
    height_d: float,
    *,
    w_stationary_d: float | None = None,
    H_tilde: int | None = None,
    config: CalibrationConfig | None = None,
    cache_dir=None,
    progress: Callable[[int], None] | None = None,
) -> CalibrationResult:
    """Fit σ_r/m_r (and optionally γ0), H̃ and a of the band model to a measured w(γ).

    Parameters
    ----------
    curve : pandas.DataFrame
        ``gamma`` [1], ``w`` [d], optional ``w_err`` [d] (see :func:`validate_curve`).
    height_d : float
        Filling height of the cell in grain diameters (> 0).
    w_stationary_d : float, optional
        Stationary width in d; default the mean ``w`` of the points in the last third of the
        γ range.
    H_tilde : int, optional
        Fix H̃ instead of solving ``H̃ = H[d] · w̃_s(H̃) / w_s[d]`` (``height_d`` is then only
        reported).
    config : CalibrationConfig, optional
    cache_dir : path-like, optional
        Directory of the model-evaluation cache (reruns reuse it); None = memory only.
    progress : callable, optional
        Called with the number of model evaluations done.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ValueError
        Invalid curve, height or stationary width.
    """
    from scipy import optimize

    cfg = config or CalibrationConfig()
    data = validate_curve(curve)
    if H_tilde is not None and (int(H_tilde) != H_tilde or H_tilde < 2):
        raise ValueError(f"H_tilde = {H_tilde!r} is invalid: allowed an integer >= 2")
    if height_d is None and H_tilde is not None:
        height_d = math.nan
    elif height_d is None or not (math.isfinite(float(height_d)) and float(height_d) > 0):
        raise ValueError(f"height_d = {height_d!r} is invalid: allowed a finite filling height "
                         f"> 0 in grain diameters (pass --height-d)")
    height_d = float(height_d)
    if w_stationary_d is None:
        g = data["gamma"].to_numpy()
        tail = g >= g.min() + (2.0 / 3.0) * (g.max() - g.min())
        w_stationary_d = float(data["w"][tail].mean())
    if not (math.isfinite(w_stationary_d) and w_stationary_d > 0):
        raise ValueError(f"w_stationary_d = {w_stationary_d!r} is invalid: allowed > 0 (d)")
    cache = ModelCache(cache_dir)
    obj = _Objective(data, w_stationary_d, cfg, cache, progress)
    notes: list[str] = []
    r_lo, r_hi = cfg.ratio_bounds
    lg_lo, lg_hi = math.log(cfg.gamma0_bounds[0]), math.log(cfg.gamma0_bounds[1])
    ratio = float(np.clip(0.25, r_lo, r_hi))
    gamma0 = cfg.gamma0 if not cfg.fit_gamma0 else (
        cfg.gamma0 if cfg.gamma0 > 0 else math.sqrt(cfg.gamma0_bounds[0] * cfg.gamma0_bounds[1]))
    hmin, hmax = (int(v) for v in cfg.H_tilde_range)

    def fit_at(H, ratio, gamma0):
        """Grid scan + bounded refinement at fixed H̃: (ratio, gamma0, χ²)."""
        obj.set_mask(obj.curve(H, ratio, gamma0, cfg.seed))
        if not cfg.fit_gamma0:
            grid = np.linspace(r_lo, r_hi, cfg.n_grid)
            vals = [obj.chi2(H, r, gamma0) for r in grid]
            k = int(np.argmin(vals))
            lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
            res = optimize.minimize_scalar(lambda r: obj.chi2(H, r, gamma0),
                                           bounds=(lo, hi), method="bounded",
                                           options={"xatol": 1e-3 * (r_hi - r_lo),
                                                    "maxiter": 20})
            if res.fun <= vals[k]:
                return float(res.x), gamma0, float(res.fun)
            return float(grid[k]), gamma0, float(vals[k])
        gr = np.linspace(r_lo, r_hi, cfg.n_grid)
        gg = np.linspace(lg_lo, lg_hi, cfg.n_grid)
        vals = np.array([[obj.chi2(H, r, math.exp(lg)) for lg in gg] for r in gr])
        i, j = np.unravel_index(int(np.argmin(vals)), vals.shape)
        res = optimize.minimize(
            lambda x: obj.chi2(H, x[0], math.exp(x[1])),
            x0=[gr[i], gg[j]], method="Nelder-Mead",
            bounds=[(r_lo, r_hi), (lg_lo, lg_hi)],
            options={"xatol": 1e-3, "fatol": 1e-3, "maxfev": 40,
                     "initial_simplex": [[gr[i], gg[j]],
                                         [gr[i] + 0.5 * (gr[1] - gr[0]), gg[j]],
                                         [gr[i], gg[j] + 0.5 * (gg[1] - gg[0])]]})
        if res.fun <= vals[i, j]:
            return float(res.x[0]), float(math.exp(res.x[1])), float(res.fun)
        return float(gr[i]), float(math.exp(gg[j])), float(vals[i, j])

    # H̃ scan: at each H̃ the shape fit gives (σ_r/m_r, γ0) and w̃_s; the height condition
    # H̃ = H_d · w̃_s / w_s (i.e. H̃·a = H_d) picks H̃.  The mismatch H̃ − H_d·w̃_s/w_s grows
    # with H̃ (w̃_s ∝ H̃^0.6), so the scan stops after its first sign change.
    history = []
    fits: dict[int, tuple] = {}
    H_scan = [int(H_tilde)] if H_tilde is not None else range(hmin, hmax + 1)
    for H in H_scan:
        ratio, gamma0, c2 = fit_at(H, ratio, gamma0)
        m = obj.curve(H, ratio, gamma0, cfg.seed)
        mis = H - height_d * m.w_s / w_stationary_d if math.isfinite(height_d) else math.nan
        fits[H] = (ratio, gamma0, c2, mis)
        history.append({"H_tilde": H, "ratio": ratio, "gamma0": gamma0, "chi2": c2,
                        "mismatch_lattice": mis, "w_s_model": m.w_s,
                        "n_fitted": int(obj.mask.sum())})
        if mis > 0:
            break
    if H_tilde is not None:
        H = int(H_tilde)
    else:
        H = min(fits, key=lambda k: abs(fits[k][3]))
        mis_all = [v[3] for v in fits.values()]
        if all(v > 0 for v in mis_all) or all(v < 0 for v in mis_all):
            notes.append(f"H̃ = {H} is at the edge of the scanned range {cfg.H_tilde_range}: "
                         f"the measured w_s/H = {w_stationary_d / height_d:.3f} is outside "
                         f"what the model gives there (H̃·a ≠ H)")
    ratio, gamma0, chi2_best, _ = fits[H]
    obj.set_mask(obj.curve(H, ratio, gamma0, cfg.seed))
    for name, val, lo, hi in (("σ_r/m_r", ratio, r_lo, r_hi),) + (
            (("γ0", gamma0, *cfg.gamma0_bounds),) if cfg.fit_gamma0 else ()):
        if min(abs(val - lo), abs(val - hi)) <= 1e-3 * (hi - lo):
            notes.append(f"{name} = {val:.3g} is at a bound of its range [{lo:g}, {hi:g}]: the "
                         f"data do not bracket a minimum there")
    n = int(obj.mask.sum())
    if n < len(data):
        notes.append(f"{len(data) - n} point(s) at γ below the model's strain per event "
                     f"({obj.g[obj.mask].min():.3g} at H̃ = {H}) are not fitted (used = False)")
    n_par = 2 if cfg.fit_gamma0 else 1
    dof = max(n - n_par, 1)
    chi2_best = obj.chi2(H, ratio, gamma0)
    chi2_red = chi2_best / dof
    scale = max(chi2_red, 1.0) if obj.weighted else chi2_red
    gamma0_err = math.nan
    if not cfg.fit_gamma0:
        # parabola through the coarse-grid points within two spacings of the best (the
        # refinement points lie too close together to measure a curvature in a noisy χ²)
        grid = np.linspace(r_lo, r_hi, cfg.n_grid)
        near = grid[np.abs(grid - ratio) <= 2.01 * (grid[1] - grid[0])]
        xs = np.concatenate([near, [ratio]])
        ys = np.array([obj.chi2(H, r, gamma0) for r in xs])
        ratio_err = _parabola_err(xs, ys, ratio, scale)
        if not math.isfinite(ratio_err):
            notes.append("χ² not convex near the minimum: no curvature error for σ_r/m_r "
                         "(use n_seed_boot for the seed spread)")
    else:
        h = np.array([0.1 * (r_hi - r_lo), 0.15 * (lg_hi - lg_lo)])
        x0 = np.array([np.clip(ratio, r_lo + h[0], r_hi - h[0]),
                       np.clip(math.log(gamma0), lg_lo + h[1], lg_hi - h[1])])
        cov = _hessian_cov(lambda x: obj.chi2(H, x[0], math.exp(x[1])), x0, h, scale)
        if cov is None:
            ratio_err = math.nan
            notes.append("χ² Hessian not positive definite: no curvature errors (flat or "
                         "noisy landscape; try more realizations R)")
        else:
            ratio_err = float(math.sqrt(cov[0, 0]))
            gamma0_err = float(gamma0 * math.sqrt(cov[1, 1]))
    seed_std = math.nan
    if cfg.n_seed_boot > 0:
        fits = []
        for s in range(cfg.seed + 1, cfg.seed + 1 + cfg.n_seed_boot):
            res = optimize.minimize_scalar(lambda r, s=s: obj.chi2(H, r, gamma0, seed=s),
                                           bounds=(max(r_lo, ratio - 0.3 * (r_hi - r_lo)),
                                                   min(r_hi, ratio + 0.3 * (r_hi - r_lo))),
                                           method="bounded", options={"maxiter": 15})
            fits.append(float(res.x))
        seed_std = float(np.std(fits + [ratio], ddof=1))
    best = obj.curve(H, ratio, gamma0, cfg.seed)
    if not best.stationary_ok:
        notes.append("the best model run is not stationary by the band-model test")
    a = w_stationary_d / best.w_s
    tail = data["gamma"] >= data["gamma"].min() + (2 / 3) * (data["gamma"].max()
                                                            - data["gamma"].min())
    ws_err_data = (float(data["w"][tail].std(ddof=1) / math.sqrt(max(int(tail.sum()), 1)))
                   if tail.sum() > 1 else math.nan)
    a_err = a * math.hypot(best.w_s_err / best.w_s,
                           (ws_err_data / w_stationary_d) if math.isfinite(ws_err_data) else 0)
    f, fe = best.shape_at(data["gamma"])
    curve_df = pd.DataFrame({
        "gamma": data["gamma"], "w": data["w"], "w_err": data["w_err"],
        "w_model": w_stationary_d * f, "w_model_err": w_stationary_d * fe,
        "w_over_ws": data["w"] / w_stationary_d, "w_model_over_ws": f,
    })
    curve_df["pull"] = (curve_df["w"] - curve_df["w_model"]) / np.sqrt(
        (obj.e if obj.weighted else np.full(len(data), math.sqrt(max(chi2_red, 1e-12)))) ** 2
        + (curve_df["w_model_err"] if obj.weighted else 0) ** 2)
    curve_df["used"] = obj.mask
    good = np.isfinite(best.w)
    model_df = pd.DataFrame({"gamma": best.gamma[good], "w_d": a * best.w[good],
                             "w_over_ws": best.w[good] / best.w_s})
    return CalibrationResult(
        ratio=ratio, ratio_err=float(ratio_err), ratio_seed_std=seed_std,
        ratio_err_total=float(np.sqrt(np.nansum([ratio_err ** 2, seed_std ** 2]))
                              if np.isfinite([ratio_err, seed_std]).any() else math.nan),
        gamma0=float(gamma0), gamma0_err=float(gamma0_err), fit_gamma0=cfg.fit_gamma0,
        H_tilde=int(H), a_d=float(a), a_err_d=float(a_err),
        w_stationary_d=float(w_stationary_d), w_s_model=float(best.w_s),
        height_d=height_d, height_mismatch=float(H * a - height_d),
        chi2=float(chi2_best), dof=int(dof), chi2_red=float(chi2_red), weighted=obj.weighted,
        params=dict(best.params), curve=curve_df, model=model_df,
        landscape=pd.DataFrame(obj.rows).drop_duplicates(), history=history,
        n_eval=obj.n_eval, cache_hits=cache.hits, notes=notes,
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
    )
