"""Band-model curves for the calibration: one ensemble run reduced to w̃(γ) and w̃_s.

:func:`model_curve` runs the band model (:func:`analysis.band.simulate`) for one parameter set and
seed, or fetches the result from a :class:`ModelCache` (``<dir>/<key>.npz``, the key being the
canonical digest of the parameters, the seed and the strain covered).
"""

from __future__ import annotations

import io
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.band import NotStationaryWarning, simulate
from analysis.calibration.config import CalibrationConfig
from bandmodel import BandParams
from splitbase.files import atomic_write_bytes, canonical_digest

__all__ = ["CACHE_VERSION", "ModelCache", "ModelCurve", "model_curve"]

#: Bumped when the cached model curve (or its key) changes meaning.  3: the key holds every
#: :class:`bandmodel.BandParams` field with its default filled in (the default refresh became
#: ``path+neighbours``; a key made of the given fields only would have served old-default runs).
CACHE_VERSION = 3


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

    @property
    def gamma_first(self) -> float:
        """Strain after the first event (strain scale 1): the model's strain per event."""
        return float(self.gamma[0]) if self.gamma.size else math.nan

    def shape_at(self, gamma, scale: float = 1.0, *, w_s_error: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``f = w̃/w̃_s`` and its error at the measured strains ``gamma``.

        Parameters
        ----------
        gamma : array_like
            Measured strains.
        scale : float
            Strain scale ``s`` (> 0): the model's strain is multiplied by ``s``, i.e. the
            measured γ corresponds to the model strain ``γ / s``.
        w_s_error : bool
            Include w̃_s's error in ``f``'s (False: the widths' own errors only, for a shape
            normalised otherwise, whose scale w̃_s cancels).

        Returns
        -------
        (ndarray, ndarray)
            ``f`` and its error, interpolated linearly in γ between events and held beyond the
            ends: below the first event the model's width is the first event's (during event 1
            its displacement profile is event 1's profile).
        """
        g = np.asarray(gamma, float) / float(scale)
        good = np.isfinite(self.w)
        f = self.w[good] / self.w_s
        fe = (np.hypot(self.w_err[good] / self.w_s, f * self.w_s_err / self.w_s) if w_s_error
              else self.w_err[good] / self.w_s)
        return np.interp(g, self.gamma[good], f), np.interp(g, self.gamma[good], fe)

    def slope_at(self, gamma, scale: float = 1.0) -> np.ndarray:
        """``df/dγ`` at the measured strains (piecewise linear model curve, 0 beyond the ends)."""
        g = np.asarray(gamma, float) / float(scale)
        good = np.isfinite(self.w)
        x, f = self.gamma[good], self.w[good] / self.w_s
        if x.size < 2:
            return np.zeros_like(g)
        k = np.clip(np.searchsorted(x, g, side="right") - 1, 0, x.size - 2)
        sl = (f[k + 1] - f[k]) / np.where(x[k + 1] > x[k], x[k + 1] - x[k], np.inf)
        return np.where((g < x[0]) | (g > x[-1]), 0.0, sl) / float(scale)


def _key(params: dict, seed: int, gamma_cover: float) -> str:
    """Cache key of one evaluation: the canonical digest of everything it depends on (all
    band-model fields, defaults filled in, so a changed default never serves an old run)."""
    full = BandParams.from_dict(params).to_dict()
    return canonical_digest({"v": CACHE_VERSION, "p": full, "seed": int(seed),
                             "cover": round(float(gamma_cover), 6)}, length=20)


class ModelCache:
    """On-disk cache of :class:`ModelCurve` objects (``dir/<key>.npz``).

    Parameters
    ----------
    directory : path-like, optional
        Cache directory (created); None keeps the curves in memory only.

    Attributes
    ----------
    hits, misses : int
        Curves served from the cache, and curves stored.
    """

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
        """Store ``m`` (written atomically: never half a file)."""
        self.misses += 1
        self.mem[key] = m
        if self.dir is not None:
            buf = io.BytesIO()
            np.savez(buf, params=json.dumps(m.params), seed=m.seed, gamma=m.gamma, w=m.w,
                     w_err=m.w_err, w_s=m.w_s, w_s_err=m.w_s_err,
                     stationary_ok=m.stationary_ok, gamma_end=m.gamma_end)
            atomic_write_bytes(self.dir / f"{key}.npz", buf.getvalue())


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
    key = _key(params, seed, gamma_cover)
    if cache is not None:
        hit = cache.get(key)
        if hit is not None:
            return hit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStationaryWarning)
        r = simulate(params, seed=seed, progress=False)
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
