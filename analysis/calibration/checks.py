"""When a calibration is not meaningful: :class:`CalibrationError` and the failure rules.

Failures (a :class:`CalibrationError` naming every reason, unless ``allow_unreliable``):

1. **H̃ at the edge**: the height condition ``H̃·a = H`` has no root inside ``H_tilde_range``
   (its mismatch has one sign over the whole scan), so the best H̃ is a bound, not a solution.
2. **Height inconsistent**: ``|H̃·a − H|`` exceeds half a lattice step (``a/2``: H̃ is an
   integer) plus ``height_tolerance_sigma`` standard errors of ``H̃·a``; or by more than
   ``max_height_mismatch`` of H whatever its error (a lattice half again as deep as the cell,
   or half as deep, is no model of it: a large error of a must not make any depth pass).
3. **Transient below the model's resolution**: more than ``max_below_first_event`` of the
   measured points lie at strains below the model's first event (the model's width is
   constant there).
4. **χ²/dof far above 1**: with the curve's errors, ``χ²/dof > max_chi2_red``: the model does
   not describe the curve within its errors.

Warnings (recorded in the result's ``notes``): a parameter at a bound of its range, fewer
points below the first event than rule 3 allows, χ²/dof above 1 with a p-value below 1 %, no
``w_err`` (χ² then carries no scale), a non-stationary best model run, no curvature error.
"""

from __future__ import annotations

import math

from scipy import stats

__all__ = ["CalibrationError", "Verdict", "at_bound"]


def at_bound(val: float, lo: float, hi: float, log: bool = False) -> bool:
    """Whether ``val`` lies at ``lo`` or ``hi`` (within 1e-3 of the range; on a log scale for
    positive scale parameters)."""
    v, a, b = (math.log(val), math.log(lo), math.log(hi)) if log else (val, lo, hi)
    return min(abs(v - a), abs(v - b)) <= 1e-3 * (b - a)


class CalibrationError(RuntimeError):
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
    def edge(self, bracketed: bool, H: int, h_range, w_s: float, height_d: float,
             reach: str = "") -> None:
        """Rule 1: the height condition has no root inside the H̃ range.

        ``reach`` (see :func:`~analysis.calibration.fit.reach_note`) says what the model gives
        at that edge and which σ_r/m_r would give the measured w_s/H there.
        """
        if not bracketed:
            self.fail(f"H̃ = {H} is at the edge of the scanned range {tuple(h_range)}: the "
                      f"height condition H̃·a = H has no solution inside it (measured "
                      f"w_s/H = {w_s / height_d:.3f} is outside what the model gives there"
                      f"{'; ' + reach if reach else ''})")

    def height(self, H: int, a: float, a_err: float, height_d: float, k_sigma: float,
               max_fraction: float = math.inf) -> None:
        """Rule 2: H̃·a against the filling height H, beyond half a step plus k σ, or beyond
        ``max_fraction`` of H whatever σ is."""
        if not math.isfinite(height_d):
            return
        tol = 0.5 * a + k_sigma * H * (a_err if math.isfinite(a_err) else 0.0)
        mis = H * a - height_d
        if abs(mis) > tol:
            self.fail(f"H̃·a = {H * a:.2f} d differs from the filling height H = "
                      f"{height_d:.2f} d by {mis:+.2f} d, more than a/2 + {k_sigma:g}σ = "
                      f"{tol:.2f} d")
        elif abs(mis) > max_fraction * height_d:
            self.fail(f"H̃·a = {H * a:.2f} ± {H * a_err:.2f} d differs from the filling height "
                      f"H = {height_d:.2f} d by {abs(mis) / height_d:.0%} of H, more than "
                      f"{max_fraction:.0%}: within its error only because a's error is large "
                      f"(a = {a:.2f} ± {a_err:.2f} d), the lattice is no model of this depth")

    def below_first_event(self, n_below: int, n: int, g1: float, H: int,
                          max_fraction: float) -> None:
        """Rule 3 (and its warning): measured points below the model's first event."""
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
        """Rule 4 (and its warnings): χ²/dof with the curve's errors."""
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
