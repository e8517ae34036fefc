"""Injection–recovery statistics of calibrations: bias and interval coverage.

A calibration's intervals per parameter have the shape
``{"best", "lo68", "hi68", "lo95", "hi95", "one_sided", "identifiable"}``
(:attr:`CalibrationResult.intervals` once the profile over H̃ provides them,
``posterior_intervals`` from :mod:`~analysis.calibration.posterior`).  :func:`baseline_intervals`
derives the same shape from a result's single-lattice errors (``best ± err``, ``H̃ ± H_tilde_err``,
1.96 σ for 95 %): the intervals the calibration quoted before the profile.

:func:`coverage_table` summarises injections: per parameter the bias of the best value, the
fraction of 68 % and 95 % intervals that contain the injected value with its binomial error
``sqrt(p (1 − p) / n)``, and the fractions of one-sided and unidentifiable intervals.
:func:`binomial_band` is the acceptance band of a coverage measured from ``n`` injections.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
from scipy import stats

from analysis.calibration.profile import PARAM_DISPLAY

__all__ = ["CALIBRATED_BAND", "MEASURED_COV68", "MEASURED_COV68_PROFILE", "MEASURED_JOINT",
           "MEASURED_N", "PARAMETERS", "baseline_intervals", "binomial_band", "coverage_note",
           "covers", "coverage_table", "joint_note", "joint_null_p"]

#: Parameters whose coverage is measured: (interval name, injection field).
PARAMETERS = (("a_d", "a_d"), ("ratio", "ratio"), ("H_tilde", "H_tilde"),
              ("strain_scale", "strain_scale"))

_Z95 = float(stats.norm.ppf(0.975))

#: The 68 % coverage of the posterior's (``MEASURED_COV68``) and the profile's
#: (``MEASURED_COV68_PROFILE``) intervals as measured by injection–recovery, per model R: 54
#: targets (H̃ = 4, 6, 10; σ_r/m_r = 0.25, 0.33, 0.4; s = 0.6, 1) on the demo's γ grid and
#: scatter, n_seed_boot = 8, H̃ scanned 2..14 whole (`splitbottom bench calibration -o DIR --R R
#: --H-min 2`; :doc:`/science/calibration`, "Coverage").  R = 128: 2026-12-25, records of
#: commit 56e4e64, benchmarks/results/calibration-56e4e641f9-20261225T064704Z.json; R = 256
#: (the demo's): records of a7e0cbe,
#: benchmarks/results/calibration-42dcdeb1fd-20261225T131332Z.json.
#: Binomial σ ≈ 0.06–0.07 at 54.
MEASURED_COV68 = {128: {"a_d": 0.89, "H_tilde": 0.89, "ratio": 0.81, "strain_scale": 0.91},
                  256: {"a_d": 0.93, "H_tilde": 0.93, "ratio": 0.81, "strain_scale": 0.91}}
MEASURED_COV68_PROFILE = {
    128: {"a_d": 0.74, "H_tilde": 0.74, "ratio": 0.76, "strain_scale": 0.63},
    256: {"a_d": 0.61, "H_tilde": 0.61, "ratio": 0.70, "strain_scale": 0.57}}
#: How many injections each measurement has (said in the notes).
MEASURED_N = {128: 54, 256: 54}

#: The band a measured 68 % coverage must lie in to call the intervals calibrated (the
#: issue's goal for 50+ injections).
CALIBRATED_BAND = (0.58, 0.78)


def coverage_note(kind: str = "posterior", R: int | None = None) -> str:
    """A plain-words note of which intervals (``kind``: ``"posterior"`` or ``"profile"``) the
    measured coverage does not support, and in which direction, at the model's ``R`` paths
    per evaluation; "" when all lie in the band.  At an R without a measurement the note says
    so, with the measured values of a at the R's that have one.  ``R = None``: the smallest
    measured R."""
    lo, hi = CALIBRATED_BAND
    names = {k: v[0] for k, v in PARAM_DISPLAY.items()}
    table = MEASURED_COV68 if kind == "posterior" else MEASURED_COV68_PROFILE
    if R is None:
        R = min(table)
    if R not in table:
        known = ", ".join(f"{table[r]['a_d']:.2f} at R = {r} ({MEASURED_N.get(r, '?')} "
                          f"injections)" for r in sorted(table))
        return (f"the {kind}'s intervals' coverage is not measured at R = {R} (the 68 % "
                f"coverage of a: {known})"
                + ("; quote the profile's intervals" if kind == "posterior" else ""))
    measured = table[R]
    bad = {k: v for k, v in measured.items() if not lo <= v <= hi}
    good = [f"{names[k]} {v:.2f}" for k, v in measured.items() if lo <= v <= hi]
    if not bad:
        return ""
    which = ", ".join(names[k] for k in bad)
    what = "; ".join(f"{names[k]} {v:.2f} ({'wider' if v > hi else 'narrower'} than stated)"
                     for k, v in bad.items())
    text = (f"the {kind}'s intervals are not calibrated for {which}: their measured 68 % "
            f"coverage is {what} ({MEASURED_N.get(R, '?')} injections at R = {R}; "
            f"{', '.join(good) or 'none'} within {lo}-{hi})")
    return text + ("; quote the profile's intervals" if kind == "posterior" else "")


#: The joint calibration's injection–recovery per model R (`splitbottom bench calibration
#: --joint ENSEMBLE2`: 36 pairs of depths, 15.6 d on the demo's γ grid and scatter and 23.4 d
#: on case_glass_beads_deep24's; records of d8bbe71,
#: benchmarks/results/calibration_joint-86a2496f20-20261225T131833Z.json, its null Δχ² listed
#: in calibration_joint-7dca2b141c-20261225T151721Z.json): the profile's 68 % coverage, the
#: one-a test's rejections at p < 0.05 with one a true, and its Δχ² under that null (χ²₂
#: would have a mean of 2), sorted, for the measured p-value (:func:`joint_null_p`).
MEASURED_JOINT = {256: {
    "n": 36, "cov68": {"a_d": 0.64, "ratio": 0.61, "H_tilde": 0.64},
    "false_alarm": 0.11, "null_delta_chi2_mean": 8.1, "n_depths": 2,
    "null_delta_chi2": (1.321, 1.52, 2.799, 4.028, 4.156, 4.358, 4.9, 4.948, 5.03, 5.089,
                        5.176, 5.209, 5.491, 6.475, 6.552, 6.917, 7.143, 7.242, 7.272, 7.408,
                        7.511, 7.567, 7.75, 8.443, 8.655, 8.874, 9.453, 9.665, 9.693, 10.33,
                        10.522, 14.315, 15.664, 18.686, 18.864, 21.725)}}


def joint_null_p(delta_chi2: float, R: int, n_depths: int) -> float:
    """The one-a test's p-value against its measured null: ``(1 + k) / (n + 1)`` for the
    ``k`` of the ``n`` null Δχ² of :data:`MEASURED_JOINT` at this ``R`` that reach
    ``delta_chi2`` (the rank p-value of a Monte Carlo test, valid at any level that is a
    multiple of ``1/(n + 1)``; its resolution is ``1/(n + 1)``).  NaN where the null is not
    measured (another R, or not two depths: the null is of two depths' fits).
    """
    m = MEASURED_JOINT.get(int(R))
    if m is None or int(n_depths) != m["n_depths"] or not math.isfinite(delta_chi2):
        return math.nan
    null = m["null_delta_chi2"]
    return (1 + sum(v >= delta_chi2 for v in null)) / (len(null) + 1)


def joint_note(R: int) -> str:
    """What the joint calibration's injection–recovery says of a joint fit at ``R`` model
    paths per evaluation: its intervals' measured coverage and that the one-a test's p-value
    is not calibrated (or that nothing is measured at this R)."""
    names = {k: v[0] for k, v in PARAM_DISPLAY.items()}
    if R not in MEASURED_JOINT:
        known = "; ".join(f"R = {r}: {m['n']} injections" for r, m in
                          sorted(MEASURED_JOINT.items()))
        return (f"the joint fit's coverage and its one-a test are not measured at R = {R} "
                f"(measured at {known})")
    m = MEASURED_JOINT[R]
    cov = ", ".join(f"{names[k]} {v:.2f}" for k, v in m["cov68"].items())
    return (f"measured by injection–recovery at R = {R} ({m['n']} injections): the joint "
            f"intervals' 68 % coverage is {cov}; the one-a test's nominal p-value is not "
            f"calibrated (with one a true it fell below 0.05 in "
            f"{m['false_alarm'] * 100:.0f} % of them, nominal 5 %; the null Δχ² has a mean "
            f"of {m['null_delta_chi2_mean']:g}, not 2), so for {m['n_depths']} depths the "
            f"verdict takes p_null, the rank of Δχ² among the {m['n']} measured null values "
            f"(resolution 1/{m['n'] + 1}; measured on the beads' γ grids and scatter at 15.6 "
            f"and 23.4 d, an approximation for other cells)")


def _sym(best: float, err: float) -> dict:
    ok = math.isfinite(err)
    e = err if ok else 0.0
    return {"best": float(best), "lo68": best - e, "hi68": best + e,
            "lo95": best - _Z95 * e, "hi95": best + _Z95 * e, "one_sided": None,
            "identifiable": bool(ok and e > 0)}


def baseline_intervals(res) -> dict:
    """Intervals from a result's quoted errors (the single-lattice calibration's).

    Parameters
    ----------
    res : CalibrationResult or mapping
        With ``a_d, a_err_d, ratio, ratio_err_total, H_tilde, H_tilde_err, strain_scale,
        strain_scale_err`` (attributes or keys).

    Returns
    -------
    dict
        Name -> interval; a NaN error gives a point interval and ``identifiable = False``.
    """
    get = (res.get if isinstance(res, Mapping) else lambda k: getattr(res, k))
    return {"a_d": _sym(get("a_d"), get("a_err_d")),
            "ratio": _sym(get("ratio"), get("ratio_err_total")),
            "H_tilde": _sym(get("H_tilde"), get("H_tilde_err")),
            "strain_scale": _sym(get("strain_scale"), get("strain_scale_err"))}


def covers(iv: Mapping, truth: float, level: int) -> bool:
    """Whether the ``level`` (68 or 95) interval contains ``truth`` (ends included; a small
    relative slack of 1e-9 for integer H̃ at an end)."""
    lo, hi = float(iv[f"lo{level}"]), float(iv[f"hi{level}"])
    tol = 1e-9 * max(1.0, abs(truth))
    return lo - tol <= truth <= hi + tol


def binomial_band(p: float, n: int, prob: float = 0.99) -> tuple[float, float]:
    """Central ``prob`` range of the fraction of ``n`` Bernoulli(p) successes (exact
    binomial quantiles divided by ``n``): where a measured coverage of nominal ``p`` lies
    with probability >= ``prob`` when the intervals are right."""
    lo = stats.binom.ppf((1 - prob) / 2, n, p) / n
    hi = stats.binom.ppf(1 - (1 - prob) / 2, n, p) / n
    return float(lo), float(hi)


def _frac(flags: list[bool]) -> dict:
    n = len(flags)
    p = float(np.mean(flags)) if n else math.nan
    return {"value": p, "err": math.sqrt(p * (1 - p) / n) if n else math.nan, "n": n}


def coverage_table(records: Iterable[Mapping], key: str = "intervals") -> list[dict]:
    """Bias and coverage per parameter over injection records.

    Parameters
    ----------
    records : iterable of mapping
        Each with ``injection`` (the injected ``a_d, ratio, H_tilde, strain_scale``) and
        ``key`` (name -> interval); records without ``key`` are skipped.
    key : str
        Which intervals: ``"intervals"`` (profile), ``"baseline"``, ``"posterior"`` ...

    Returns
    -------
    list of dict
        One row per parameter: ``parameter, n, bias, bias_err`` (mean and standard error of
        best − true), ``rel_bias`` (mean of (best − true)/true), ``cov68, cov68_err, cov95,
        cov95_err, one_sided, unidentifiable``.
    """
    recs = [r for r in records if r.get(key)]
    rows = []
    for name, field in PARAMETERS:
        got = [(r[key][name], float(r["injection"][field])) for r in recs if name in r[key]]
        if not got:
            continue
        d = np.array([iv["best"] - t for iv, t in got], float)
        rel = np.array([(iv["best"] - t) / t for iv, t in got], float)
        c68 = _frac([covers(iv, t, 68) for iv, t in got])
        c95 = _frac([covers(iv, t, 95) for iv, t in got])
        n = len(got)
        rows.append({
            "parameter": name, "n": n,
            "bias": float(d.mean()), "bias_err": float(d.std(ddof=1) / math.sqrt(n)) if n > 1
            else math.nan,
            "rel_bias": float(rel.mean()),
            "cov68": c68["value"], "cov68_err": c68["err"],
            "cov95": c95["value"], "cov95_err": c95["err"],
            "one_sided": float(np.mean([iv.get("one_sided") is not None for iv, _ in got])),
            "unidentifiable": float(np.mean([not iv.get("identifiable", True)
                                             for iv, _ in got])),
        })
    return rows
