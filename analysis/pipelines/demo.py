"""The main job of ``make demo``: a DEM ensemble, its analysis, the band model's reference run,
the calibration and the comparison, and the report (:func:`run_demo`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from analysis.calibration import CalibrationConfig
from analysis.calibration.compare import rms_residual, write_calibration, write_comparison
from analysis.outputs import open_output
from analysis.pipelines.analyze import analyze_ensemble, analyze_run, load_target
from analysis.pipelines.band import run_band
from analysis.pipelines.calibrate import FitOptions, fit_curve
from analysis.pipelines.status import run_status
from analysis.report import write_html_report
from dem_cases.case import Case
from dem_cases.ensemble import run_ensemble
from dem_cases.errors import DEMRunError
from dem_cases.presets import DEMO_PRESET
from dem_cases.runner import run_case
from splitbase.files import write_json
from splitbase.provenance import provenance

__all__ = ["DEMO_CONFIG", "DEMO_PRESET", "DEMO_R", "DemoProgress", "band_reference", "claim_demo",
           "demo_case", "demo_options", "demo_report", "demo_run_dir", "run_demo"]

#: The demo's band-model configuration (a small version of examples/band.toml).
DEMO_CONFIG = {
    "model": {"H": 20, "m_p": 1.5, "sigma_p": 0.85, "m_r": 0.8, "sigma_r": 0.2,
              "refresh": "path+neighbours", "R": 128, "T": 800, "bulk_every": 5,
              "zone_stats": True},
    "run": {"seed": 0},
    "analysis": {"events": "log", "n_events": 150},
}

#: Realizations per model evaluation of the demo's calibration (``calibrate``'s default is
#: 1024).  Measured on the demo's ensemble, cold model cache, idle 2-core machine
#: (``splitbottom calibrate DIR -o OUT --R N``, ``timings`` in calibration.json): 239 s at
#: 1024 against 87 s at 256, the intervals wider (H̃ 68 % [2.9, 8.2] against [2.5, 10.2]).
#: Their coverage at 256 is measured as at 128 (docs/science/calibration.rst, "Coverage").
DEMO_R = 256

Notify = Callable[[str], None]


def _quiet(_line: str) -> None:
    """The default ``notify``: show nothing."""


def band_reference(out: Path, notify: Notify = _quiet, progress=None) -> dict:
    """The demo's band-model reference run of the paper's case into ``out/band``."""
    res = run_band(DEMO_CONFIG, Path(out) / "band", progress=progress, claim=False)
    brun, st = res.run, res.stationary
    wg = brun.wgamma(n_log=8)
    notify(f"band model demo: H~={brun.H}, R={brun.R}, T={brun.T} in {res.elapsed_s:.1f} s")
    notify(f"stationary zone width w_s = {st.w:.3f} ± {st.w_err:.3f} lattice units"
           + ("" if st.ok else "  [not stationary: " + st.reason + "]"))
    notify(wg[["event", "gamma", "w_lattice", "w_err_lattice", "w_over_w_stationary"]]
           .to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    for role, path in res.files.items():
        notify(f"  {role:12s} {path}")
    return {"H": brun.H, "R": brun.R, "T": brun.T, "w_s_lattice": st.w,
            "w_s_err_lattice": st.w_err, "stationary_ok": st.ok, "wall_s": res.elapsed_s,
            "files": {k: str(v) for k, v in res.files.items()}}


def demo_options(options: FitOptions) -> FitOptions:
    """The demo's calibration options: ``options`` with ``R =`` :data:`DEMO_R` unless it sets
    R or asks for the quick settings."""
    if options.quick or "R" in options.settings:
        return options
    return options.model_copy(update={"settings": {**options.settings, "R": DEMO_R}})


def demo_run_dir(out: Path, preset: str = DEMO_PRESET) -> Path:
    """The demo's DEM run directory under ``out``."""
    return Path(out) / "dem" / preset


def demo_case(preset: str = DEMO_PRESET, realizations: int | None = None) -> Case:
    """The demo's DEM case: the preset, with ``realizations`` when given."""
    case = Case.from_preset(preset)
    if realizations is not None:
        case = Case.from_dict(case.to_dict() | {"realizations": realizations})
    return case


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
    """Run the demo's DEM case (an ensemble when the preset asks for realizations); returns
    (realizations, DEM wall time of this call)."""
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


def _summary_lines(summary: dict, cal, curve, case, out: Path, an: Path) -> list[str]:
    """The demo's closing lines."""
    preset, band, files = summary["preset"], summary["band_reference"], summary["files"]
    rms, n_used = rms_residual(cal)
    lines = ["\n=== demo summary ===",
             f"DEM {preset}: {summary['realizations']} realization(s) of {case.n_grains} "
             f"grains, {len(curve)} frame pairs, γ up to {curve['gamma'].max():.2f}, "
             f"w_s = {cal.w_stationary_d:.2f} d, first w = {curve['w'].iloc[0]:.2f} d",
             "band model calibrated against it:"]
    lines += ["  " + line for line in cal.summary_lines()]
    lines.append(f"RMS(DEM − model) of w/w_s = {rms:.3f} over the {n_used} fitted points")
    if not getattr(cal, "reliable", True):
        lines.append("CALIBRATION NOT RELIABLE (the numbers above are flagged): "
                     + "; ".join(getattr(cal, "failures", [])))
    band_plot = band["files"].get("plot", out / "band" / "band.png")
    lines.append(f"plots: {files['plot']}, {files.get('profile_plot', '')}, "
                 f"{files['comparison_plot']}, "
                 f"{an / 'w_vs_gamma.png'}, {band_plot}")
    lines.append(f"tables: {files['comparison']}, {files['table']}; summary: "
                 f"{out / 'summary.json'}")
    lines.append(f"total wall time {summary['total_wall_s']:.1f} s (DEM "
                 f"{summary['dem_wall_s']:.1f} s, calibration "
                 f"{summary['calibration_wall_s']:.1f} s)")
    return lines


def run_demo(out: Path, preset: str = DEMO_PRESET, np: int = 1,
             options: FitOptions | None = None, notify: Notify = _quiet,
             progress: DemoProgress | None = None, executor=None,
             realizations: int | None = None) -> dict:
    """The DEM ensemble, its analysis, the band reference and the calibration of the demo.

    ``executor`` (a ``concurrent.futures.Executor``, e.g. the dask engine's) runs the
    realizations in parallel; None runs them one after another.  ``realizations`` overrides
    the preset's ensemble size.  Returns the summary written to ``out/summary.json``.  A failed
    DEM run raises :class:`dem_cases.errors.DEMRunError` (the run directories resume on the
    next call); a calibration that is not meaningful raises
    :class:`~analysis.calibration.CalibrationError` with its reasons.
    """
    t_start = time.perf_counter()
    out, options, progress = Path(out), options or FitOptions(), progress or DemoProgress()
    options = demo_options(options)
    case = demo_case(preset, realizations)
    run_dir = demo_run_dir(out, preset)
    n_real, t_dem = _demo_dem(case, run_dir, out, np, executor, progress, notify)
    notify("[2/4] analysis of the dumps (as `splitbottom analyze DIR`)")
    if n_real > 1:
        _, an = analyze_ensemble(run_dir, frames=progress.frames)
    else:
        an = analyze_run(run_dir, progress=progress.frames)
    curve, meta = load_target(run_dir)
    notify(f"      {an}: {len(curve)} w(γ) points, γ up to {curve['gamma'].max():.3g}, "
           f"w_s = {meta.get('w_stationary_d', float('nan')):.3f} d, "
           f"H = {meta.get('height_d', float('nan')):.2f} d")
    notify("[3/4] band model: reference run of the paper's case")
    band = band_reference(out, notify, progress=progress.events)
    R = options.settings.get("R") or (CalibrationConfig.quick() if options.quick
                                      else CalibrationConfig()).R
    notify(f"[4/4] calibration of the band model against the DEM w(γ) (R = {R} model paths "
           f"per evaluation; `splitbottom calibrate` defaults to 1024)")
    cal_dir = out / "calibration"
    t0 = time.perf_counter()
    cal = fit_curve(curve, meta, options, cal_dir, progress=progress.evaluations)
    files = write_calibration(cal, cal_dir, label=f"DEM {preset}", run=run_status(run_dir))
    files.update(write_comparison(cal, cal_dir, label=f"DEM {preset}"))
    t_cal = time.perf_counter() - t0
    rms, _ = rms_residual(cal)
    summary = {
        "preset": preset, "run_dir": str(run_dir), "analysis_dir": str(an),
        "realizations": n_real,
        "dem_wall_s": t_dem, "calibration_wall_s": t_cal,
        "total_wall_s": time.perf_counter() - t_start,
        "n_points": len(curve), "gamma_max": float(curve["gamma"].max()),
        "rms_w_over_ws": rms, "calibration": cal.to_dict(), "band_reference": band,
        # the calibration's intervals at the top (also under "calibration")
        **{k: getattr(cal, k) for k in ("a_interval", "a_interval95", "H_tilde_interval",
                                        "H_tilde_interval95", "ratio_interval",
                                        "ratio_interval95", "one_sided", "identifiable")},
        "files": {k: str(v) for k, v in files.items()}, "provenance": provenance(),
    }
    write_json(out / "summary.json", summary)
    for line in _summary_lines(summary, cal, curve, case, out, an):
        notify(line)
    return summary


def claim_demo(out, preset: str, band_only: bool, *, overwrite: bool = False,
               arguments: Mapping | None = None):
    """The manifest of the demo's output directory (its DEM runs are kept on a rerun)."""
    what = [{"role": "preset", "kind": "preset", "key": f"preset:{preset}",
             "band_only": band_only}]
    return open_output(out, "demo", arguments, what, overwrite=overwrite, keep=("dem",),
                       legacy=("dem", "band", "calibration", "summary.json"))


def demo_report(out, preset: str = DEMO_PRESET) -> Path:
    """The demo's HTML report (``out/report/index.html``) of its ensemble and calibration
    (analysed by :func:`run_demo`)."""
    return write_html_report(demo_run_dir(out, preset), Path(out) / "report",
                             calibration=Path(out) / "calibration")
