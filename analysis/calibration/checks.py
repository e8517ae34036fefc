"""When a calibration is not meaningful: :class:`CalibrationError` and the failure rules.

Failures (a :class:`CalibrationError` naming every reason, unless ``allow_unreliable``):

1. **Height inconsistent**: at the profile's best lattice the height condition's mismatch
   ``H̃ − H·w̃_s f_tail/w_s`` exceeds half a row (H̃ is an integer) plus ``height_tolerance_sigma``
   of its σ; or ``max_height_mismatch`` of H̃ whatever its σ (a large error must not make any
   depth pass).  A best lattice at a bound of the scanned range is *not* a failure: the
   intervals are then one-sided and the notes say so
   (:mod:`~analysis.calibration.profile`).
2. **Transient below the model's resolution**: more than ``max_below_first_event`` of the
   measured points lie at strains below the model's first event (the model's width is
   constant there).
3. **χ²/dof far above 1**: with the curve's errors (pooled over neighbouring points,
   :func:`~analysis.calibration.objective.pooled_variance`), ``χ²/dof > max_chi2_red``: the
   model does not describe the curve within its errors.

Warnings (recorded in the result's ``notes``): a one-sided or unidentifiable
interval, a parameter at a bound of its range, fewer points below the first event than rule 2
allows, χ²/dof above 1 with a p-value below 1 %, no
``w_err`` (χ² then carries no scale), a non-stationary best model run, no curvature error.
"""

from __future__ import annotations

import math

from scipy import stats

from splitbase.errors import Refused

__all__ = ["CalibrationError", "Verdict", "at_bound"]


def at_bound(val: float, lo: float, hi: float, log: bool = False) -> bool:
    """Whether ``val`` lies at ``lo`` or ``hi`` (within 1e-3 of the range; on a log scale for
    positive scale parameters)."""
    v, a, b = (math.log(val), math.log(lo), math.log(hi)) if log else (val, lo, hi)
    return min(abs(v - a), abs(v - b)) <= 1e-3 * (b - a)


class CalibrationError(Refused, RuntimeError):
    """The calibration is not meaningful; ``reasons`` lists why (the message joins them).

    Parameters
    ----------
    reasons : list of str
        One sentence per failed rule.
    """

    def __init__(self, reasons: list[str]):
        self.reasons = list(reasons)
        super().__init__("calibration not meaningful: " + "; ".join(self.reasons)
                         + " (force=True / --force returns the numbers anyway, flagged "
                           "unreliable)")


class Verdict:
    """Collects failed rules; raises them together, or records them when forced.

    Parameters
    ----------
    allow_unreliable : bool
        Record failures (``failures`` and ``notes``) instead of raising.
    notes : list of str
        The result's notes (appended to).
    """

    def __init__(self, allow_unreliable: bool, notes: list[str]):
        self.allow = bool(allow_unreliable)
        self.notes = notes
        self.failures: list[str] = []

    def fail(self, reason: str) -> None:
        """Record a failed rule."""
        self.failures.append(reason)

    def settle(self) -> None:
        """Raise :class:`CalibrationError` for the failures so far, or note them when forced."""
        if not self.failures:
            return
        if not self.allow:
            raise CalibrationError(self.failures)
        for r in self.failures:
            if f"UNRELIABLE (forced): {r}" not in self.notes:
                self.notes.append(f"UNRELIABLE (forced): {r}")

    @property
    def reliable(self) -> bool:
        """No rule failed."""
        return not self.failures

    # ---- the rules ---------------------------------------------------------------------
    def height(self, H: int, mismatch: float, sigma: float, k_sigma: float,
               max_fraction: float = math.inf, ws_over_h: float = math.nan,
               reach: str = "") -> None:
        """Rule 1: the best lattice misses the height condition by more than half a row plus
        ``k_sigma`` σ of its mismatch, or by more than ``max_fraction`` of H̃ whatever σ is.

        ``mismatch = H̃ − H·w̃_s f_tail/w_s`` in rows (a = H/H̃ makes the model predict
        w_s = a·w̃_s f_tail, its width where w_s was measured; the mismatch says by how many
        rows that prediction misses), ``sigma`` its σ.
        """
        if not math.isfinite(mismatch):
            return
        sig = sigma if math.isfinite(sigma) else 0.0
        tol = 0.5 + k_sigma * sig
        where = (f" (measured w_s/H = {ws_over_h:.3f}; {reach})" if reach else "")
        if abs(mismatch) > tol:
            self.fail(f"the height condition fails at the best lattice H̃ = {H}: the model's "
                      f"w̃_s puts the cell's depth {mismatch:+.2f} rows from H̃, more than "
                      f"half a row + {k_sigma:g}σ = {tol:.2f} rows{where}")
        elif abs(mismatch) > max_fraction * H:
            self.fail(f"the height condition at H̃ = {H} holds only within its large error: "
                      f"mismatch {mismatch:+.2f} ± {sig:.2f} rows, more than "
                      f"{max_fraction:.0%} of H̃; the lattice is no model of this depth")

    def below_first_event(self, n_below: int, n: int, g1: float, H: int,
                          max_fraction: float) -> None:
        """Rule 2 (and its warning): measured points below the model's first event."""
        if n_below == 0:
            return
        text = (f"{n_below} of {n} point(s) lie at γ below the model's first event (γ = "
                f"{g1:.3g} at H̃ = {H}), where the model's width is the first event's")
        if n_below > max_fraction * n:
            self.fail(text + f": more than {max_fraction:.0%} of the curve is below the "
                             f"model's strain resolution")
        else:
            self.notes.append(text)

    def chi2(self, chi2: float, dof: int, weighted: bool, max_red: float) -> None:
        """Rule 3 (and its warnings): χ²/dof with the curve's errors."""
        red = chi2 / dof
        if not weighted:
            self.notes.append(f"no w_err: χ²/dof = {red:.3g} is in units of an assumed error "
                              f"of 1 d (parameter errors scaled by the residuals)")
            return
        if red > max_red:
            self.fail(f"χ²/dof = {chi2:.1f}/{dof} = {red:.2f} exceeds {max_red:g}: the model "
                      f"does not describe the curve within its errors")
        elif stats.chi2.sf(chi2, dof) < 0.01:
            self.notes.append(f"χ²/dof = {red:.2f} (p = {stats.chi2.sf(chi2, dof):.2g}): the "
                              f"errors are scaled by sqrt(χ²/dof)")
