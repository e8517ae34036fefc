"""Dump readers, observables, fits, calibration and reports for split-bottom shear."""

from analysis.fit import ErfFit, fit_erf
from analysis.io import Frame, Trajectory, read
from analysis.strain import local_strain, zone_strain

__all__ = ["ErfFit", "Frame", "Trajectory", "fit_erf", "local_strain", "read", "zone_strain"]
