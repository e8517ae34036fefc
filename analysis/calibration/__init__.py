"""Calibration of the fluctuating band model against a measured shear-zone width w(γ).

The shape of ``w/w_s`` against γ fixes ``σ_r/m_r`` (and optionally γ0), the stationary width
the lattice length ``a`` and the filling height ``H̃``; see :mod:`analysis.calibration.fit`.

Modules
-------
:mod:`~analysis.calibration.config`
    :class:`CalibrationConfig`, the validated settings.
:mod:`~analysis.calibration.data`
    :func:`load_curve` and :func:`validate_curve`: the measured curve.
:mod:`~analysis.calibration.target`
    :class:`CalibrationTarget`: the pooled curve with its realizations and pool (bootstrap);
    :func:`curve_from_widths`, :func:`mean_pool`.
:mod:`~analysis.calibration.model`
    :func:`model_curve`, :class:`ModelCurve`, :class:`ModelCache`: band-model evaluations.
:mod:`~analysis.calibration.objective`
    The χ², profiled over the strain scale.
:mod:`~analysis.calibration.fit`
    :func:`calibrate`: the fit and the profile over H̃.
:mod:`~analysis.calibration.profile`
    The intervals from the profile (68 %, 95 %, one-sided, identifiable).
:mod:`~analysis.calibration.uncertainty`, :mod:`~analysis.calibration.bootstrap`
    Curvature and model-seed errors; the bootstrap over DEM realizations.
:mod:`~analysis.calibration.checks`
    :class:`CalibrationError` and the failure rules.
:mod:`~analysis.calibration.result`
    :class:`CalibrationResult`.
:mod:`~analysis.calibration.compare`
    Comparison tables, plots and the output files (imported on first use: matplotlib).
"""

from __future__ import annotations

import lazy_loader

from analysis.calibration.checks import CalibrationError
from analysis.calibration.config import CalibrationConfig
from analysis.calibration.data import MIN_POINTS, load_curve, validate_curve
from analysis.calibration.fit import calibrate
from analysis.calibration.model import CACHE_VERSION, ModelCache, ModelCurve, model_curve
from analysis.calibration.result import CalibrationResult
from analysis.calibration.target import CalibrationTarget, as_target, curve_from_widths, mean_pool

#: the names of :mod:`analysis.calibration.compare` are imported on first use (matplotlib)
__getattr__, _, _COMPARE = lazy_loader.attach(__name__, submod_attrs={"compare": [
    "comparison_table", "plot_calibration", "plot_comparison", "plot_profile", "rms_residual",
    "write_calibration", "write_comparison"]})

__all__ = [
    "CACHE_VERSION",
    "MIN_POINTS",
    "CalibrationConfig",
    "CalibrationError",
    "CalibrationResult",
    "CalibrationTarget",
    "ModelCache",
    "ModelCurve",
    "as_target",
    "calibrate",
    "curve_from_widths",
    "load_curve",
    "mean_pool",
    "model_curve",
    "validate_curve",
    *_COMPARE,
]


def __dir__():  # lazy_loader's lists the lazy names only; the module's own names stay in dir()
    return sorted(set(globals()) | set(__all__))
