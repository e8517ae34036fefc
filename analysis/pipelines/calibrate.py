"""Calibrate the band model against a measured w(γ), and compare a DEM run with it.

:class:`FitOptions` holds what a calibration needs beyond its
:class:`~analysis.calibration.CalibrationConfig` settings (the data's filling height and
stationary width, a fixed H̃, the model cache ...); :func:`calibrate_target` is
``splitbottom calibrate`` and ``splitbottom compare``; :func:`fit_curve` the fit alone (the demo);
:func:`calibrate_joint_targets` the joint calibration of several depths.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import replace as _replace
from pathlib import Path
from typing import Any

from pydantic import Field, field_validator, model_validator

from analysis.calibration import CalibrationConfig, CalibrationResult, calibrate
from analysis.calibration.compare import rms_residual, write_calibration, write_comparison
from analysis.calibration.posterior import posterior
from analysis.calibration.target import CalibrationTarget
from analysis.outputs import check_output, open_output, target_inputs
from analysis.pipelines.analyze import calibration_target, load_target
from analysis.pipelines.status import needs_analysis, run_status
from analysis.runs import record_quietly
from splitbase.validation import ConfigModel

__all__ = ["ONSET_STRAIN", "ONSET_STRAIN_NONSPHERICAL", "Calibrated", "FitOptions",
           "calibrate_joint_targets", "calibrate_target", "fit_curve", "onset_strain"]

#: The strain where the paper sees the transient start ("when the strain reached about
#: γ ≈ 0.1 ... approximately a factor of 2 smaller for the case of spherical beads"): below it
#: a curve shows the loading of the packing, which the band model (plastic events only) lacks.
ONSET_STRAIN = {"sphere": 0.05}
ONSET_STRAIN_NONSPHERICAL = 0.1


def onset_strain(shape: str | None) -> float:
    """The default ``gamma_min`` of a curve of grains of ``shape`` (0 when it is unknown: a
    CSV from elsewhere is fitted whole unless ``gamma_min`` says otherwise)."""
    if not shape:
        return 0.0
    return ONSET_STRAIN.get(shape, ONSET_STRAIN_NONSPHERICAL)


def _quiet(_line: str) -> None:
    """The default ``notify``: show nothing."""


def _positive(text: str) -> dict:
    return {"allowed": text}


class FitOptions(ConfigModel):
    """The choices of a calibration (``calibrate``, ``compare``, the demo).

    ``None`` means: take it from the curve's metadata (``run.json``, analyze's summary) or the
    configuration's default.  Lengths in grain diameters.

    Parameters
    ----------
    height_d : float, optional
        Filling height H of the cell (default: the curve's metadata).
    w_stationary_d : float, optional
        Stationary width (default: analyze's stationary zone, else the mean w of the last
        third of the γ range).
    H_tilde : int, optional
        Fix H̃ instead of solving the height condition.
    split_radius_d : float, optional
        Cylinder: the split radius R_s (default: the curve's metadata).
    unweighted : bool
        Ignore ``w_err``.
    quick : bool
        :meth:`CalibrationConfig.quick <analysis.calibration.CalibrationConfig.quick>` settings.
    model_cache : path, optional
        Directory of the model-evaluation cache (None: ``OUT/cache``); an evaluation depends on
        the band-model parameters, seed and R only, so calibrations of other data can share it.
    posterior : bool
        Also compute the posterior over the cached model evaluations
        (:mod:`~analysis.calibration.posterior`: no model run, ~1 s): its intervals become
        the result's ``posterior_intervals`` and its corner plot ``corner.png``.
    settings : dict
        Fields of :class:`~analysis.calibration.CalibrationConfig` (``fit_gamma0``, ``R``,
        ``n_boot``, ``allow_unreliable`` ...); the rest are its defaults, ``gamma_min`` the
        grains' :func:`onset_strain` and ``geometry`` the run's.  Checked on construction.
    """

    height_d: float | None = Field(None, gt=0, allow_inf_nan=False,
                                   json_schema_extra=_positive("a finite height > 0 [d]"))
    w_stationary_d: float | None = Field(None, gt=0, allow_inf_nan=False,
                                         json_schema_extra=_positive("a finite width > 0 [d]"))
    H_tilde: int | None = None
    split_radius_d: float | None = Field(None, gt=0, allow_inf_nan=False,
                                         json_schema_extra=_positive("a finite radius > 0 [d]"))
    unweighted: bool = False
    quick: bool = False
    model_cache: Path | None = None
    settings: dict[str, Any] = Field(default_factory=dict)
    posterior: bool = True

    @field_validator("model_cache")
    @classmethod
    def _cache_is_a_directory(cls, v: Path | None) -> Path | None:
        if v is not None and v.exists() and not v.is_dir():
            raise ValueError(f"model_cache = {str(v)!r} is not a directory (expected the cache "
                             f"directory of band-model evaluations, e.g. another calibration's "
                             f"OUTPUT/cache)")
        return v

    @model_validator(mode="after")
    def _settings_are_valid(self) -> FitOptions:
        unknown = sorted(set(self.settings) - set(CalibrationConfig.model_fields))
        if unknown:
            raise ValueError(f"settings: unknown CalibrationConfig field(s) {unknown}")
        # bad settings fail now, not after a DEM run; the geometry's needs (the split radius,
        # the height) are known only with the curve
        self.config(geometry="straight")
        return self

    def config(self, meta: Mapping | None = None, height_d: float | None = None,
               geometry: str | None = None) -> CalibrationConfig:
        """The validated :class:`~analysis.calibration.CalibrationConfig` for a curve's
        metadata ``meta`` and filling height ``height_d`` (``geometry`` overrides both the
        settings' and the metadata's)."""
        meta = meta or {}
        kw = dict(self.settings)
        kw.setdefault("gamma_min", onset_strain(meta.get("grain_shape")))
        kw["geometry"] = geometry or kw.get("geometry") or meta.get("geometry", "straight")
        if kw["geometry"] == "cylinder":
            rs = self.split_radius_d if self.split_radius_d is not None else meta.get(
                "split_radius_d")
            if rs is None:
                raise ValueError("split_radius_d: the cylinder's split radius is unknown "
                                 "(in grain diameters)")
            if height_d is None or not height_d > 0:
                raise ValueError("height_d: the cylinder's filling height is needed for "
                                 "R̃ = H̃·R_s/H")
            kw["split_radius_over_height"] = float(rs) / float(height_d)
        return CalibrationConfig.quick(**kw) if self.quick else CalibrationConfig(**kw)


def fit_curve(curve, meta: Mapping, options: FitOptions, out, progress=None
              ) -> CalibrationResult:
    """Calibrate the band model against a measured w(γ) (model evaluations cached in
    ``out/cache`` unless ``options.model_cache``).

    ``curve`` is a table or a :class:`~analysis.calibration.CalibrationTarget` (pooled curve
    with its realizations, for the bootstrap).  ``progress(n)`` is called with the number of
    model evaluations done so far.  Raises :class:`~analysis.calibration.CalibrationError`
    when the calibration is not meaningful (unless ``settings["allow_unreliable"]``).
    """
    height_d = options.height_d if options.height_d is not None else meta.get("height_d")
    if height_d is None and options.H_tilde is None:
        raise ValueError(f"{meta['source']}: height_d: the filling height is unknown (give it "
                         f"in grain diameters, or fix H_tilde)")
    ws = options.w_stationary_d if options.w_stationary_d is not None else meta.get(
        "w_stationary_d")
    cfg = options.config(meta, height_d)
    if not isinstance(curve, CalibrationTarget):
        curve = calibration_target(curve, dict(meta))
    if options.unweighted:
        if isinstance(curve, CalibrationTarget):
            curve = _replace(curve, curve=curve.curve.drop(columns="w_err"))
        else:
            curve = curve.drop(columns="w_err")
    cache = options.model_cache or Path(out) / "cache"
    res = calibrate(curve, height_d, w_stationary_d=ws, H_tilde=options.H_tilde, config=cfg,
                    cache_dir=cache, progress=progress)
    if options.posterior:
        _posterior(res, cfg, cache, Path(out))
    return res


def _posterior(res: CalibrationResult, cfg: CalibrationConfig, cache, out: Path) -> None:
    """The posterior's intervals into ``res.posterior_intervals`` and its corner plot into
    ``out/corner.png`` (a note instead when the evaluations do not allow one)."""
    t0 = time.perf_counter()
    try:
        post = posterior(res, None, cfg, cache)
    except ValueError as exc:
        res.notes.append(f"no posterior: {exc}")
        return
    res.posterior_intervals = post.intervals
    res.notes.extend(post.notes)  # e.g. which of its intervals are not calibrated
    t1 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    post.corner(out / "corner.png")
    res.timings.update({"posterior": t1 - t0, "corner": time.perf_counter() - t1})


@dataclass
class Calibrated:
    """What :func:`calibrate_target` fitted and wrote.

    Attributes
    ----------
    result : CalibrationResult
    files : dict
        File role -> path.
    curve : pandas.DataFrame
        The measured curve.
    meta : dict
        Its metadata (:func:`analysis.calibration.load_curve`).
    wall_s : float
        Wall time of the fit and the files.
    rms : (float, int) or None
        ``compare``: RMS of data − model of w/w_s and the number of fitted points.
    """

    result: CalibrationResult
    files: dict
    curve: Any
    meta: dict
    wall_s: float
    rms: tuple | None = None


def calibrate_target(target, out, options: FitOptions | None = None, *, compare: bool = False,
                     overwrite: bool = False, arguments: Mapping | None = None,
                     progress: Callable | None = None, frames: Callable | None = None,
                     notify: Callable[[str], None] = _quiet) -> Calibrated:
    """Calibrate the band model against the w(γ) of ``target`` and write the files into
    ``out`` (``splitbottom calibrate``; with ``compare`` also the comparison: ``splitbottom
    compare``).

    Parameters
    ----------
    target : path-like
        A CSV (``gamma, w[, w_err]`` in d), an analyze directory, a run directory or an
        ensemble directory (analysed first when its analysis is missing or stale).
    out : path-like
        Output directory; a rerun on the same input keeps its model cache (``out/cache``).
    options : FitOptions, optional
    compare : bool
        Also write comparison.csv/png (label "DEM").
    overwrite : bool
        Replace another command's or another input's results in ``out``.
    arguments : mapping, optional
        The command's arguments, recorded in ``out/manifest.json``.
    progress : callable, optional
        Called with the number of model evaluations done.
    frames : callable, optional
        Frame-iterator wrapper when the target is analysed first.
    notify : callable, optional
        Receives the lines worth showing (the analysis of the target starts, the curve read).

    Returns
    -------
    Calibrated
    """
    options = options or FitOptions()
    out = Path(out)
    command = "compare" if compare else "calibrate"
    # another calibration's directory is refused before the target is analysed
    check_output(out, command, target_inputs(target), overwrite=overwrite)
    if needs_analysis(target):
        notify(f"{target}: no current analysis/ (missing, or the run changed since): analyzing "
               f"the dumps (as `splitbottom analyze {target}`)")
    curve, meta = load_target(target, progress=frames)
    n_boot = options.settings.get("n_boot")
    if n_boot and not (isinstance(curve, CalibrationTarget) and curve.can_bootstrap):
        raise ValueError(f"n_boot (--boot) = {n_boot}: the bootstrap refits resample DEM "
                         f"realizations, and {meta['source']} is a single curve (no ensemble "
                         f"of at least 2 realizations); omit --boot or give --boot 0")
    notify(f"{meta['source']}: {len(curve)} points, γ = {curve['gamma'].min():.3g} .. "
           f"{curve['gamma'].max():.3g}")
    if compare and meta.get("n_realizations"):
        notify(f"{meta['ensemble_dir']}: pooled w(γ) of {meta['n_realizations']} realizations "
               f"(errors: jackknife over realizations)")
    t0 = time.perf_counter()
    with open_output(out, command, arguments or {"target": str(target)},
                     target_inputs(target), overwrite=overwrite, keep=("cache",)):
        res = fit_curve(curve, meta, options, out, progress=progress)
        label = "DEM" if compare else Path(meta["source"]).name
        files = write_calibration(res, out, label=label, run=run_status(target))
        if (out / "corner.png").is_file() and res.posterior_intervals:
            files["corner"] = out / "corner.png"
        if compare:
            files.update(write_comparison(res, out, label=label))
    record_quietly(out, None)  # into the run index of an ancestor, if one holds an index
    return Calibrated(res, files, curve, meta, time.perf_counter() - t0,
                      rms_residual(res) if compare else None)


def calibrate_joint_targets(targets, out, options: FitOptions | None = None, *,
                            heights: list | None = None, overwrite: bool = False,
                            arguments: Mapping | None = None, progress: Callable | None = None,
                            frames: Callable | None = None,
                            notify: Callable[[str], None] = _quiet):
    """Calibrate one a and one σ_r/m_r against several depths of one material (``splitbottom
    calibrate ENS1 ENS2 ...``) and write the joint files into ``out``.

    Parameters
    ----------
    targets : sequence of path-like
        At least two curves or directories (as for :func:`calibrate_target`).
    out : path-like
        Output directory (``out/cache`` keeps the model evaluations).
    options : FitOptions, optional
        Shared settings (``height_d``, ``w_stationary_d`` and ``H_tilde`` are per target:
        use ``heights``; ``fit_gamma0`` is not supported).
    heights : list of float, optional
        The filling height of each target [d], in order (default: each target's metadata).
    overwrite, arguments, progress, frames, notify
        As for :func:`calibrate_target`.

    Returns
    -------
    (JointResult, dict)
        The result and ``{role: path}`` of the files.
    """
    from analysis.calibration.joint import JointTarget, calibrate_joint
    from analysis.calibration.joint_files import write_joint

    options = options or FitOptions()
    targets = [Path(t) for t in targets]
    if heights is not None and len(heights) not in (0, len(targets)):
        raise ValueError(f"height_d: {len(heights)} height(s) for {len(targets)} targets: give "
                         f"one --height-d per target, in order (or none: from run.json)")
    loaded, inputs, metas = [], [], []
    for k, t in enumerate(targets):
        if needs_analysis(t):
            notify(f"{t}: no current analysis/: analyzing the dumps")
        curve, meta = load_target(t, progress=frames)
        h = heights[k] if heights else meta.get("height_d")
        if h is None:
            raise ValueError(f"{meta['source']}: height_d: the filling height is unknown (give "
                             f"--height-d once per target)")
        notify(f"{meta['source']}: {len(curve)} points, H = {h:g} d")
        metas.append(meta)
        loaded.append(JointTarget(calibration_target(curve, dict(meta)), float(h),
                                  meta.get("w_stationary_d"), name=Path(meta["source"]).name))
        inputs.extend(target_inputs(t))
    names = [j.name for j in loaded]
    for k, j in enumerate(loaded):  # equal names (e.g. analysis/ dirs): number them
        if names.count(j.name) > 1:
            j.name = f"{j.name}#{k}"
    cfg = options.config(metas[0])  # γ_min from the first target's grains
    if cfg.geometry == "cylinder":
        raise ValueError("geometry: the joint calibration supports the straight cell only (a "
                         "cylinder's R̃ = H̃·R_s/H differs per depth)")
    with open_output(out, "calibrate joint", arguments or {"targets": [str(t) for t in targets]},
                     inputs, overwrite=overwrite, keep=("cache",)):
        res = calibrate_joint(loaded, config=cfg,
                              cache_dir=options.model_cache or Path(out) / "cache",
                              progress=progress)
        files = write_joint(res, out, inputs=[str(t) for t in targets])
    return res, files
