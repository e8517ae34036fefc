"""Pipelines the command line runs: a run's inputs, its analysis, a calibration, the demo.

Library functions with callbacks: they never print. The CLI passes ``notify`` (a callable
receiving the lines to show, e.g. ``print``) and progress callbacks (see
:mod:`analysis.cli._progress` for the protocols).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["DEMO_CONFIG", "DEMO_PRESET", "DemoProgress", "FitOptions", "analyze_run",
           "band_reference", "check_model_cache", "demo_run_dir", "fit_curve", "load_target",
           "needs_analysis", "partial_run_note", "run_demo", "run_status"]

#: The demo's band-model configuration (a small version of examples/band.toml).
DEMO_CONFIG = {
    "model": {"H": 20, "m_p": 1.5, "sigma_p": 0.85, "m_r": 0.8, "sigma_r": 0.2,
              "refresh": "path+neighbours", "R": 128, "T": 800, "bulk_every": 5,
              "zone_stats": True},
    "run": {"seed": 0},
    "analysis": {"events": "log", "n_events": 150},
}

#: DEM preset of the demo: 4 realizations of 3198 spheres in the calibration preset's straight
#: cell (5 × 36 d, H = 15.6 d), sheared 30 d (γ ≈ 2.5); the former 4 × 30 d cell did not
#: calibrate at R = 1024 (docs/science/calibration.rst, "The demo").
DEMO_PRESET = "demo_glass_beads_straight"

Notify = Callable[[str], None]


def _quiet(_line: str) -> None:
    """The default ``notify``: show nothing."""


# ---- a run's analysis ----------------------------------------------------------------------
def analyze_run(run_dir, progress=None, force: bool = False) -> Path:
    """Write ``RUN_DIR/analysis/`` (widths.csv, summary.json, plots, manifest.json) unless it
    is current.

    The analysis is reused only when its ``manifest.json`` says it was completed from the
    run's present frames, case hash and (default) analysis options
    (:func:`analysis.outputs.analysis_is_current`); an analysis of an interrupted run that was
    resumed since, of a run started afresh, or without a manifest is recomputed, its old files
    removed first.

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory (``run.json``).
    progress : callable, optional
        Wraps the frame iterator (``frames -> iterable``, e.g. a progress bar).
    force : bool
        Recompute even when the analysis is current.

    Returns
    -------
    pathlib.Path
        The analysis directory.
    """
    from analysis.io import read
    from analysis.io.rundir import find_inputs
    from analysis.observables.series import CellParams, ShearSeries
    from analysis.outputs import analysis_is_current, open_output, run_state
    from analysis.results import write_run_results
    from splitbase.provenance import describe_input

    run_dir = Path(run_dir)
    if not (run_dir / "run.json").exists():
        raise FileNotFoundError(f"{run_dir}: no run.json (not a dem_cases run directory)")
    out = run_dir / "analysis"
    dumps, meta, _ = find_inputs(run_dir)
    params = CellParams.from_mapping(meta)
    options = params.as_dict()
    if not force and analysis_is_current(run_dir, options):
        return out
    manifest = open_output(out, "analyze", {"target": str(run_dir)},
                           [describe_input(run_dir, "target")], overwrite=True,
                           extra={"run_state": run_state(run_dir, options)})
    with manifest:
        series = ShearSeries(params).compute(read(dumps), progress=progress)
        write_run_results(series, out, run=run_status(run_dir))
    return out


def needs_analysis(target: str | Path) -> bool:
    """True for a run or ensemble directory that :func:`load_target` analyses first: a run
    whose ``analysis/`` is missing or stale (:func:`analysis.outputs.analysis_is_current`), an
    ensemble whose pooled analysis is (:func:`analysis.outputs.ensemble_analysis_is_current`)."""
    from analysis.outputs import analysis_is_current, default_options, ensemble_analysis_is_current
    from dem_cases.ensemble import is_ensemble_dir

    p = Path(target)
    if not p.is_dir():
        return False
    if is_ensemble_dir(p):
        return not ensemble_analysis_is_current(p)
    return (p / "run.json").exists() and not analysis_is_current(p, default_options(p))


def run_status(target: str | Path) -> dict | None:
    """How complete the run or ensemble behind ``target`` is, as the summaries record it
    (``summary.json`` key ``run``, ``calibration.json`` key ``target_run``): read from the
    run's run.json, the ensemble's records, or the ``run`` an analyze directory's summary.json
    recorded; None for a dump, a CSV or an analysis of dumps without run.json.

    Returns
    -------
    dict or None
        A run: ``path``, ``status``, ``reason``, ``frames`` (kind → count) and ``partial`` (not
        completed: its w(γ) covers only the frames written so far).  An ensemble: ``status``,
        ``completed`` and ``realizations`` counts and ``partial``.
    """
    from analysis.io.rundir import read_run_json
    from dem_cases.ensemble import EnsembleDir, is_ensemble_dir, overall_status

    p = Path(target)
    if is_ensemble_dir(p):
        recs = EnsembleDir(p).records()
        done = sum(r["status"] == "completed" for r in recs)
        return {"status": overall_status(recs), "completed": done, "realizations": len(recs),
                "partial": done < len(recs)}
    if p.is_dir() and not (p / "run.json").is_file() and (p / "summary.json").is_file():
        import json

        try:
            return json.loads((p / "summary.json").read_text(encoding="utf-8")).get("run")
        except (ValueError, UnicodeDecodeError, AttributeError):
            return None
    if not (p.is_dir() and (p / "run.json").is_file()):
        return None
    st = read_run_json(p)
    return {"path": str(p), "status": st.get("status"), "reason": st.get("reason"),
            "frames": {k: v.get("count") for k, v in (st.get("frames") or {}).items()},
            "partial": st.get("status") not in (None, "completed")}


def partial_run_note(target: str | Path) -> str | None:
    """A warning line when ``target`` is a run that has not completed (its w(γ) covers only
    the frames written so far) or an ensemble with realizations that have not; else None."""
    p = Path(target)
    st = run_status(p)
    if not st or not st["partial"]:
        return None
    if "realizations" in st:
        return (f"{p}: PARTIAL ensemble: {st['realizations'] - st['completed']} of "
                f"{st['realizations']} realizations not completed (pooled over the completed "
                f"ones); run `splitbottom dem run {p}` to finish them")
    run = st.get("path", p)
    return (f"{p}: PARTIAL run{'' if run == str(p) else ' ' + str(run)}: status "
            f"{st['status']!r}{' (' + st['reason'] + ')' if st.get('reason') else ''}, frames "
            f"so far {st['frames']}; w(γ) covers only these; resume with `splitbottom dem run "
            f"{run}`")


def load_target(target: str | Path, progress=None):
    """(curve, meta) of a CSV, an analyze directory, a run directory or an ensemble directory
    (analysed if needed: :func:`analyze_run`, :func:`analysis.ensemble.analyze_ensemble`).

    ``progress`` wraps the frame iterator when a run is analysed first.
    """
    from analysis.calibration import load_curve
    from dem_cases.ensemble import is_ensemble_dir

    if needs_analysis(target):
        if is_ensemble_dir(target):
            from analysis.ensemble import analyze_ensemble

            analyze_ensemble(target, frames=progress)
        else:
            analyze_run(target, progress=progress)
    return load_curve(Path(target))


def calibration_target(curve, meta: dict):
    """What the calibration fits: for an ensemble a
    :class:`~analysis.calibration.target.CalibrationTarget` whose bootstrap re-pools
    resamples of the realizations (:func:`analysis.ensemble.target.ensemble_target`), else
    the curve itself."""
    if meta.get("realization_analysis_dirs") and len(meta["realization_analysis_dirs"]) > 1:
        from analysis.ensemble.target import ensemble_target

        return ensemble_target(curve, meta)
    return curve


# ---- calibration -------------------------------------------------------------------------
@dataclass(frozen=True)
class FitOptions:
    """The calibration choices of ``calibrate``, ``compare`` and ``demo`` (their options).

    ``None`` means: take it from the curve's metadata (``run.json``, analyze's summary) or the
    configuration's default. Lengths in grain diameters.
    """

    height_d: float | None = None
    w_stationary: float | None = None
    H_tilde: int | None = None
    fit: str = "ratio"
    gamma0: float = 0.0
    refresh: str = "path+neighbours"
    geometry: str | None = None
    split_radius_d: float | None = None
    R: int | None = None
    seed: int = 0
    seed_boot: int | None = None
    unweighted: bool = False
    quick: bool = False
    strain_scale: float | None = None
    n_boot: int | None = None
    force: bool = False
    gamma_min: float | None = None
    #: directory of the model-evaluation cache (None: ``OUT/cache``); an evaluation depends on
    #: the band-model parameters, seed and R only, so calibrations of other data can share it
    model_cache: str | None = None

    def config(self, meta: dict | None = None, height: float | None = None):
        """The validated :class:`~analysis.calibration.CalibrationConfig` for a curve's metadata."""
        from analysis.calibration import CalibrationConfig

        meta = meta or {}
        kw = {"fit_gamma0": self.fit == "gamma0", "gamma0": self.gamma0,
              "refresh": self.refresh, "seed": self.seed, "allow_unreliable": self.force}
        if self.strain_scale is not None:  # fixed strain scale; None fits it
            kw.update(fit_strain_scale=False, strain_scale=self.strain_scale)
        if self.n_boot is not None:
            kw["n_boot"] = self.n_boot
        kw["gamma_min"] = (self.gamma_min if self.gamma_min is not None
                           else onset_strain(meta.get("grain_shape")))
        geometry = self.geometry or meta.get("geometry", "straight")
        kw["geometry"] = geometry
        if geometry == "cylinder":
            rs = self.split_radius_d if self.split_radius_d is not None else meta.get(
                "split_radius_d")
            if rs is None:
                raise ValueError("cylinder: the split radius is unknown: pass --split-radius-d "
                                 "R_s (in grain diameters)")
            if height is None or not height > 0:
                raise ValueError("cylinder: the filling height is needed for R̃ = H̃·R_s/H: "
                                 "pass --height-d")
            kw["split_radius_over_height"] = float(rs) / float(height)
        if self.seed_boot is not None:
            kw["n_seed_boot"] = self.seed_boot
        if self.R is not None:
            kw["R"] = self.R
        return CalibrationConfig.quick(**kw) if self.quick else CalibrationConfig(**kw)


#: The strain where the paper sees the transient start ("when the strain reached about
#: γ ≈ 0.1 ... approximately a factor of 2 smaller for the case of spherical beads"): below it
#: a curve shows the loading of the packing, which the band model (plastic events only) lacks.
ONSET_STRAIN = {"sphere": 0.05}
ONSET_STRAIN_NONSPHERICAL = 0.1


def onset_strain(shape: str | None) -> float:
    """The default ``gamma_min`` of a curve of grains of ``shape`` (0 when it is unknown: a
    CSV from elsewhere is fitted whole unless ``--gamma-min`` says otherwise)."""
    if not shape:
        return 0.0
    return ONSET_STRAIN.get(shape, ONSET_STRAIN_NONSPHERICAL)


def check_model_cache(path) -> Path | None:
    """``path`` as a Path (None when not given); ValueError when it exists and is not a
    directory."""
    if not path:
        return None
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--model-cache {p}: not a directory (expected the cache directory of "
                         f"band-model evaluations, e.g. another calibration's OUTPUT/cache)")
    return p


def fit_curve(curve, meta: dict, options: FitOptions, out: Path, progress=None):
    """Calibrate the band model against a measured w(γ) (model evaluations cached in out/cache).

    ``curve`` is a table or a :class:`~analysis.calibration.CalibrationTarget` (pooled curve
    with its realizations, for the bootstrap).  ``progress(n)`` is called with the number of
    model evaluations done so far.  Raises :class:`~analysis.calibration.CalibrationError`
    when the calibration is not meaningful (unless ``options.force``).
    """
    from dataclasses import replace as _replace

    from analysis.calibration import calibrate
    from analysis.calibration.target import CalibrationTarget

    height = options.height_d if options.height_d is not None else meta.get("height_d")
    if height is None and options.H_tilde is None:
        raise ValueError(f"{meta['source']}: the filling height is unknown: pass --height-d H "
                         f"(in grain diameters) or --H-tilde")
    ws = options.w_stationary if options.w_stationary is not None else meta.get(
        "w_stationary_d")
    cfg = options.config(meta, height)
    if not isinstance(curve, CalibrationTarget):
        curve = calibration_target(curve, meta)
    if options.unweighted:
        if isinstance(curve, CalibrationTarget):
            curve = _replace(curve, curve=curve.curve.drop(columns="w_err"))
        else:
            curve = curve.drop(columns="w_err")
    cache = check_model_cache(options.model_cache) or Path(out) / "cache"
    return calibrate(curve, height, w_stationary_d=ws, H_tilde=options.H_tilde, config=cfg,
                     cache_dir=cache, progress=progress)


# ---- the demo ----------------------------------------------------------------------------
def band_reference(out: Path, notify: Notify = _quiet, progress=None) -> dict:
    """The demo's band-model reference run of the paper's case into ``out/band``."""
    from analysis.band import simulate
    from analysis.band.config import parse_config
    from analysis.band.output import write_run

    cfg = parse_config(DEMO_CONFIG, source="demo")
    t0 = time.perf_counter()
    brun = simulate(cfg.params, seed=cfg.seed, progress=progress)
    elapsed = time.perf_counter() - t0
    files = write_run(brun, cfg, Path(out) / "band", elapsed_s=elapsed)
    st = brun.stationary
    wg = brun.wgamma(n_log=8)
    notify(f"band model demo: H~={brun.H}, R={brun.R}, T={brun.T} in {elapsed:.1f} s")
    notify(f"stationary zone width w_s = {st.w:.3f} ± {st.w_err:.3f} lattice units"
           + ("" if st.ok else "  [not stationary: " + st.reason + "]"))
    notify(wg[["event", "gamma", "w_lattice", "w_err_lattice", "w_over_w_stationary"]]
           .to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    for role, path in files.items():
        notify(f"  {role:12s} {path}")
    return {"H": brun.H, "R": brun.R, "T": brun.T, "w_s_lattice": st.w,
            "w_s_err_lattice": st.w_err, "stationary_ok": st.ok, "wall_s": elapsed,
            "files": {k: str(v) for k, v in files.items()}}


def demo_run_dir(out: Path, preset: str = DEMO_PRESET) -> Path:
    """The demo's DEM run directory under ``out``."""
    return Path(out) / "dem" / preset


@dataclass
class DemoProgress:
    """The demo's progress callbacks (each optional): DEM stages (sequential runs), frames,
    realizations done ``(done, total)``, band-model events, calibration evaluations."""

    dem: Callable | None = None
    frames: Callable | None = None
    runs: Callable | None = None
    events: Callable | None = None
    evaluations: Callable | None = None


def _demo_dem(case, run_dir: Path, out: Path, np: int, executor, progress: DemoProgress,
              notify: Notify) -> tuple[int, float]:
    """Run the demo's DEM case (an ensemble when the preset asks for realizations) and analyse
    it; returns (realizations, DEM wall time of this call)."""
    from dem_cases.ensemble import run_ensemble
    from dem_cases.errors import DEMRunError
    from dem_cases.runner import run_case

    t0 = time.perf_counter()
    n = case.realizations
    where = "in parallel on the dask engine" if executor is not None else "one after another"
    notify(f"[1/4] DEM: preset {case.name}: {n} realization(s) of {case.n_grains} grains, "
           f"dt {case.timestep:.3g} s, {where} -> {run_dir}")
    cache = out / "dem" / ".cache"
    if n > 1:
        res = run_ensemble(case, run_dir, np=np, executor=executor, progress=progress.runs,
                           run_progress=progress.dem if executor is None else None,
                           cache_dir=cache)
        if res.failed:
            i, reason = next(iter(res.failed.items()))
            raise DEMRunError(f"{len(res.failed)} of {n} realizations did not complete "
                              f"(realization {i}: {reason}); run again to resume")
        notify(f"      {res.status}: {n} realizations in {res.wall_s:.1f} s (this call)")
    else:
        res = run_case(case, run_dir, np=np, progress=progress.dem, cache_dir=cache)
        notify(f"      {res.status} in {res.wall_s:.1f} s (this call)")
    return n, time.perf_counter() - t0


def run_demo(out: Path, preset: str = DEMO_PRESET, np: int = 1,
             options: FitOptions | None = None, notify: Notify = _quiet,
             progress: DemoProgress | None = None, executor=None,
             realizations: int | None = None) -> dict:
    """The main job of ``make demo``: DEM ensemble, analysis, band reference, calibration.

    ``executor`` (a ``concurrent.futures.Executor``, e.g. the dask engine's) runs the
    realizations in parallel; None runs them one after another.  ``realizations`` overrides
    the preset's ensemble size.  Returns the summary written
    to ``out/summary.json``.  A failed DEM run raises :class:`dem_cases.errors.DEMRunError`
    (the run directories resume on the next call); a calibration that is not meaningful raises
    :class:`~analysis.calibration.CalibrationError` with its reasons.
    """
    from analysis.calibration.compare import rms_residual, write_calibration, write_comparison
    from dem_cases.case import Case
    from splitbase.files import write_json
    from splitbase.provenance import provenance

    t_start = time.perf_counter()
    out, options, progress = Path(out), options or FitOptions(), progress or DemoProgress()
    case = Case.from_preset(preset)
    if realizations is not None:
        case = Case.from_dict(case.to_dict() | {"realizations": realizations})
    replace(options, geometry="straight").config()  # bad options fail now, not after the DEM
    run_dir = demo_run_dir(out, preset)
    n_real, t_dem = _demo_dem(case, run_dir, out, np, executor, progress, notify)
    notify("[2/4] analysis of the dumps (as `splitbottom analyze DIR`)")
    if n_real > 1:
        from analysis.ensemble import analyze_ensemble

        _, an = analyze_ensemble(run_dir, frames=progress.frames)
    else:
        an = analyze_run(run_dir, progress=progress.frames)
    curve, meta = load_target(run_dir)
    notify(f"      {an}: {len(curve)} w(γ) points, γ up to {curve['gamma'].max():.3g}, "
           f"w_s = {meta.get('w_stationary_d', float('nan')):.3f} d, "
           f"H = {meta.get('height_d', float('nan')):.2f} d")
    notify("[3/4] band model: reference run of the paper's case")
    band = band_reference(out, notify, progress=progress.events)
    notify("[4/4] calibration of the band model against the DEM w(γ)")
    cal_dir = out / "calibration"
    t0 = time.perf_counter()
    cal = fit_curve(curve, meta, options, cal_dir, progress=progress.evaluations)
    files = write_calibration(cal, cal_dir, label=f"DEM {preset}", run=run_status(run_dir))
    files.update(write_comparison(cal, cal_dir, label=f"DEM {preset}"))
    t_cal = time.perf_counter() - t0
    rms, n_used = rms_residual(cal)
    wall = time.perf_counter() - t_start
    summary = {
        "preset": preset, "run_dir": str(run_dir), "analysis_dir": str(an),
        "realizations": n_real,
        "dem_wall_s": t_dem, "calibration_wall_s": t_cal, "total_wall_s": wall,
        "n_points": len(curve), "gamma_max": float(curve["gamma"].max()),
        "rms_w_over_ws": rms, "calibration": cal.to_dict(), "band_reference": band,
        "files": {k: str(v) for k, v in files.items()}, "provenance": provenance(),
    }
    write_json(out / "summary.json", summary)
    notify("\n=== demo summary ===")
    notify(f"DEM {preset}: {n_real} realization(s) of {case.n_grains} grains, "
           f"{len(curve)} frame pairs, "
           f"γ up to {curve['gamma'].max():.2f}, w_s = {cal.w_stationary_d:.2f} d, "
           f"first w = {curve['w'].iloc[0]:.2f} d")
    notify("band model calibrated against it:")
    for line in cal.summary_lines():
        notify("  " + line)
    notify(f"RMS(DEM − model) of w/w_s = {rms:.3f} over the {n_used} fitted points")
    if not getattr(cal, "reliable", True):
        notify("CALIBRATION NOT RELIABLE (the numbers above are flagged): "
               + "; ".join(getattr(cal, "failures", [])))
    notify(f"plots: {files['plot']}, {files['comparison_plot']}, {an / 'w_vs_gamma.png'}, "
           f"{band['files'].get('plot', out / 'band' / 'band.png')}")
    notify(f"tables: {files['comparison']}, {files['table']}; summary: {out / 'summary.json'}")
    notify(f"total wall time {wall:.1f} s (DEM {t_dem:.1f} s, calibration {t_cal:.1f} s)")
    return summary
