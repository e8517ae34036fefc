"""The paper's experimental observations ("Results": random start and reversal), measured on
DEM ensembles with errors and a verdict each.

``estimators``
    The quantity behind each claim, defined on one w(γ) curve (onset and end strains of the
    decrease, w0/w_s, the late slope, the rods' early rise, the reversal's jump and plateau).
``measure``
    Curves of an ensemble analysis (the pooled one and the leave-one-out ones), the jackknife
    of any estimator over realizations, the propagation across independent ensembles.
``verdict``
    The rule that turns a value ± error and the paper's range into reproduced / not
    reproduced / not resolved.
``table``
    The claims registry and the table (rows: claim, paper, ours ± error, verdict, figure).

The pipeline that runs or reuses the ensembles and writes the table is
:func:`analysis.pipelines.claims.run_claims` (``splitbottom claims``).
"""

from analysis.claims.estimators import (
    decrease_strains,
    early_rise,
    initial_width,
    late_slope,
    reversal_contrast,
    reversal_jump,
    slope,
)
from analysis.claims.measure import Curve, CurveSet, Measured, combine, jackknife_measure
from analysis.claims.verdict import NOT_REPRODUCED, NOT_RESOLVED, REPRODUCED, verdict

__all__ = ["NOT_REPRODUCED", "NOT_RESOLVED", "REPRODUCED", "Curve", "CurveSet", "Measured",
           "combine", "decrease_strains", "early_rise", "initial_width", "jackknife_measure",
           "late_slope", "reversal_contrast", "reversal_jump", "slope", "verdict"]
