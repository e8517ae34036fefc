"""Dump readers, observables, fits, calibration and reports for split-bottom shear."""

from analysis.fit import ErfFit, fit_erf
from analysis.strain import local_strain, zone_strain

__all__ = ["ErfFit", "fit_erf", "local_strain", "zone_strain"]
