"""What a regression check found, and its presentations: the table, JUnit XML, JSON.

A check compares each case in one of two modes (:attr:`CaseCheck.mode`): ``exact`` (the
baseline's seeds rerun, every dump digest and observable equal; :mod:`analysis.regress.exact`)
or ``statistical`` (fresh seeds, Student / exact / Fisher tests Holm-corrected over all the
statistical observables; :mod:`analysis.regress.stats`), with the reason a case was checked
statistically.  A statistical row states its power: the smallest change it detects with
:data:`~analysis.regress.stats.POWER_LEVEL` at this check's realization counts and alpha, and
for the key observables (:data:`~analysis.regress.stats.KEY_EFFECTS`) the power for their stated
relative change; :meth:`CheckResult.power_warnings` lists the key observables below the level,
and a check with ``require_power`` fails on them.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from analysis.regress.baseline import Baseline, case_key
from analysis.regress.exact import ExactRow
from analysis.regress.stats import KEY_EFFECTS, POWER_LEVEL, Comparison, Summary
from dem_cases.case import Case

__all__ = ["CaseCheck", "CheckResult"]


@dataclass
class CaseCheck:
    """What a check did for one case of the baseline."""

    name: str
    case: Case
    source: str
    seeds: list[int]
    run_dirs: list[Path]
    changed: list[str] = field(default_factory=list)
    liggghts: str | None = None
    #: ``exact`` or ``statistical``, and why statistical (empty for exact)
    mode: str = "statistical"
    why: str = ""
    #: exact mode: the realizations whose rendered inputs are not the baseline's
    input_differs: list[int] = field(default_factory=list)
    #: exact mode: realizations resumed from a restart (restarts are not bit-exact)
    resumed: list[int] = field(default_factory=list)


@dataclass
class CheckResult:
    """The outcome of :func:`analysis.regress.check`."""

    baseline: Baseline
    alpha: float
    rows: list[Comparison]
    cases: dict[str, CaseCheck]
    wall_s: float = 0.0
    exact_rows: list[ExactRow] = field(default_factory=list)
    #: the power the key observables must have (None: a warning only, at POWER_LEVEL)
    require_power: float | None = None

    @property
    def regressions(self) -> list[Comparison]:
        return [r for r in self.rows if r.verdict == "REGRESSION"]

    @property
    def differences(self) -> list[ExactRow]:
        return [r for r in self.exact_rows if r.verdict == "DIFFERS"]

    @property
    def underpowered(self) -> list[Comparison]:
        """Key observables of statistical cases whose power for the stated change is below
        ``require_power`` (or :data:`POWER_LEVEL`), or cannot be stated."""
        level = POWER_LEVEL if self.require_power is None else self.require_power
        return [r for r in self.rows if r.observable in KEY_EFFECTS
                and not r.key_power >= level]

    @property
    def refused(self) -> bool:
        """A statistical check that cannot vouch for its key observables (``require_power``)."""
        return self.require_power is not None and bool(self.underpowered)

    @property
    def passed(self) -> bool:
        return not self.regressions and not self.differences and not self.refused

    def notes(self) -> list[str]:
        """The mode of each case and why, case and input changes, LIGGGHTS version changes,
        observables whose baseline spread is implausibly small against the check's
        (:attr:`~analysis.regress.stats.Comparison.spread_suspect`), untested observables."""
        lines = []
        for name, cc in self.cases.items():
            cb = self.baseline.cases[name]
            if cc.mode == "exact":
                lines.append(f"{name}: exact mode: reran the baseline's seeds "
                             f"{cc.seeds}; tolerance zero (LIGGGHTS is bitwise deterministic "
                             f"for one input, seed, binary and rank count)")
            else:
                lines.append(f"{name}: statistical mode ({cc.why})")
            if cc.changed:
                lines.append(f"{name}: the case differs from the baseline's (key {cb.key} -> "
                             f"{case_key(cc.case)}); changed fields:")
                lines += [f"    {c}" for c in cc.changed]
            if cc.input_differs:
                lines.append(f"{name}: input differs: the rendered LIGGGHTS inputs of "
                             f"realization(s) {cc.input_differs} are not the baseline's (a "
                             f"template, the case or dem_cases changed); the results decide")
            if cc.resumed and any(r.case == name for r in self.differences):
                lines.append(f"{name}: realization(s) {cc.resumed} were resumed from a restart, "
                             f"which LIGGGHTS does not restore bit-exactly: rerun them fresh "
                             f"before trusting a difference in the last digits")
            old = cb.provenance.get("liggghts")
            if cc.liggghts and old and cc.liggghts != old:
                lines.append(f"{name}: LIGGGHTS {old} (baseline) -> {cc.liggghts} (now)")
        for r in self.rows:
            if r.spread_suspect:
                lines.append(f"{r.case}:{r.observable}: note: the baseline's spread "
                             f"({r.baseline.std:.3g}, {r.baseline.n} realizations) is "
                             f"implausibly small against the check's ({r.now.std:.3g}, "
                             f"{r.now.n}): F-test p = {r.spread_p:.2g}; the t-test, its alpha "
                             f"and its power assume one normal scatter (a bimodal observable "
                             f"breaks it): record more realizations")
        untested = [r for r in self.rows if r.verdict == "untested"]
        if untested:
            lines.append("untested: " + ", ".join(f"{r.case}:{r.observable} ({r.note})"
                                                  for r in untested))
        return lines

    def power_warnings(self) -> list[str]:
        """One line per key observable below the power level (see :attr:`underpowered`)."""
        level = POWER_LEVEL if self.require_power is None else self.require_power
        out = []
        for r in self.underpowered:
            eff = KEY_EFFECTS[r.observable]
            what = (f"power {r.key_power:.2f}" if math.isfinite(r.key_power)
                    else "power unknown (" + (r.note or f"test {r.test}") + ")")
            det = (f"; it detects {_rel(r)} with {POWER_LEVEL:.0%} power"
                   if math.isfinite(r.detectable) else "")
            out.append(f"{'error' if self.require_power is not None else 'warning'}: "
                       f"{r.case}:{r.observable}: {what} for a {eff:.0%} change at "
                       f"{r.baseline.n} baseline and {r.now.n} check realization(s), "
                       f"alpha = {self.alpha:g} (Holm){det}; below {level:.0%}")
        return out

    def table_lines(self, only_moved: bool = False) -> list[str]:
        """The statistical table (observable, baseline mean ± std (n), now, difference /
        error, p, Holm p, the change detected with 80 % power, the key observables' power,
        verdict) and the exact one; ``only_moved`` keeps regressions and differences."""
        out = []
        rows = self.regressions if only_moved else self.rows
        if rows:
            head = ("case", "observable", "unit", "baseline", "now", "diff/err", "p",
                    "p_holm", f"detects@{POWER_LEVEL:.0%}", "power@key", "verdict")
            body = [(r.case, r.observable, r.unit, _ms(r.baseline), _ms(r.now), _g(r.z, 3),
                     _g(r.p, 2), _g(r.p_holm, 2), _det(r), _kp(r), r.verdict) for r in rows]
            out += _columns(head, body)
        ex = self.differences if only_moved else self.exact_rows
        if ex:
            head = ("case", "observable", "unit", "baseline", "now", "max|rel diff|",
                    "verdict")
            body = [(r.case, r.observable, r.unit, _vals(r.baseline), _vals(r.now), _rd(r),
                     r.verdict + (f" ({r.note})" if r.note else "")) for r in ex]
            out += _columns(head, body)
        return out

    def summary_line(self) -> str:
        parts = []
        tested = sum(r.verdict != "untested" for r in self.rows)
        if self.rows:
            parts.append(f"{tested} observables tested statistically, family-wise "
                         f"false-alarm rate alpha = {self.alpha:g}, Holm")
        if self.exact_rows:
            parts.append(f"{len(self.exact_rows)} compared exactly")
        bad = []
        if self.regressions:
            bad.append(f"{len(self.regressions)} observable(s) moved")
        if self.differences:
            bad.append(f"{len(self.differences)} of {len(self.exact_rows)} exact comparisons "
                       f"differ from the baseline")
        if self.refused:
            bad.append(f"{len(self.underpowered)} key observable(s) below the required power "
                       f"{self.require_power:g}")
        what = "PASSED" if not bad else "FAILED: " + "; ".join(bad)
        return f"{what} ({'; '.join(parts)}; {len(self.cases)} case(s))"

    def to_json(self) -> dict:
        """The JSON summary: verdict, modes, every row (with its power), warnings."""
        return {"kind": "splitbottom-regress-check", "passed": self.passed,
                "summary": self.summary_line(), "alpha": self.alpha,
                "power_level": POWER_LEVEL, "key_effects": KEY_EFFECTS,
                "require_power": self.require_power, "wall_s": self.wall_s,
                "cases": {n: {"mode": c.mode, "why": c.why, "seeds": c.seeds,
                              "changed": c.changed, "input_differs": c.input_differs,
                              "resumed": c.resumed, "liggghts": c.liggghts,
                              "run_dirs": [str(d) for d in c.run_dirs]}
                          for n, c in self.cases.items()},
                "rows": [_finite(r.to_dict()) for r in self.rows],
                "exact_rows": [_finite(r.to_dict()) for r in self.exact_rows],
                "notes": self.notes(), "power_warnings": self.power_warnings()}

    def write_json(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")
        return path

    def write_junit(self, path: str | os.PathLike) -> Path:
        """JUnit XML: one testsuite per case, one testcase per observable (regressions and
        differences are failures, untested observables skipped); a statistical testcase has
        properties ``detectable_change``, ``detectable_relative`` and, for key observables,
        ``key_effect`` and ``key_power``."""
        root = ET.Element("testsuites", name="splitbottom regress check")
        for name, cc in self.cases.items():
            rows = [r for r in self.rows if r.case == name]
            ex = [r for r in self.exact_rows if r.case == name]
            fails = sum(r.verdict == "REGRESSION" for r in rows) + \
                sum(r.verdict == "DIFFERS" for r in ex)
            suite = ET.SubElement(root, "testsuite", name=f"regress.{name}",
                                  tests=str(len(rows) + len(ex)), failures=str(fails),
                                  skipped=str(sum(r.verdict == "untested" for r in rows)),
                                  errors="0", time=f"{self.wall_s:.1f}")
            props = ET.SubElement(suite, "properties")
            ET.SubElement(props, "property", name="mode", value=cc.mode)
            if cc.why:
                ET.SubElement(props, "property", name="why", value=cc.why)
            for r in rows:
                _junit_row(suite, name, r)
            for r in ex:
                tc = ET.SubElement(suite, "testcase", classname=f"regress.{name}",
                                   name=r.observable, time="0")
                msg = f"exact: baseline {_vals(r.baseline)}, now {_vals(r.now)} {r.note}"
                if r.verdict == "DIFFERS":
                    ET.SubElement(tc, "failure", message=msg, type="regression").text = msg
                else:
                    ET.SubElement(tc, "system-out").text = msg
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        ET.indent(root)
        ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
        return path


def _junit_row(suite, name: str, r: Comparison) -> None:
    tc = ET.SubElement(suite, "testcase", classname=f"regress.{name}", name=r.observable,
                       time="0")
    props = ET.SubElement(tc, "properties")
    for k, v in (("detectable_change", r.detectable), ("detectable_relative",
                                                        r.detectable_relative),
                 ("key_effect", r.key_effect), ("key_power", r.key_power)):
        if k.startswith("detectable") or math.isfinite(v):
            ET.SubElement(props, "property", name=k, value=_g(v, 4))
    msg = (f"baseline {_ms(r.baseline)}, now {_ms(r.now)} {r.unit}, difference {_g(r.z, 3)} "
           f"errors, p = {_g(r.p, 2)}, Holm p = {_g(r.p_holm, 2)} ({r.test}); detects "
           f"{_det(r)} with {POWER_LEVEL:.0%} power")
    if r.verdict == "REGRESSION":
        ET.SubElement(tc, "failure", message=msg, type="regression").text = msg
    elif r.verdict == "untested":
        ET.SubElement(tc, "skipped", message=r.note)
    else:
        ET.SubElement(tc, "system-out").text = msg


def _columns(head: tuple, body: list[tuple]) -> list[str]:
    w = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    return ["  ".join(c.ljust(w[i]) for i, c in enumerate(x)).rstrip() for x in [head, *body]]


def _finite(d: dict) -> dict:
    """JSON has no NaN or infinity: None and strings instead."""
    def fix(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fix(x) for x in v]
        return v
    return fix(d)


def _g(v: float, digits: int) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def _ms(s: Summary) -> str:
    if s.n == 0:
        return "-"
    return f"{s.mean:.4g} ± {s.std:.2g} ({s.n})"


def _rel(r: Comparison) -> str:
    rel = r.detectable_relative
    unit = "" if r.unit in ("1", "?") else f" {r.unit}"
    return f"{r.detectable:.2g}{unit}" + (f" ({rel:.0%})" if math.isfinite(rel) else "")


def _det(r: Comparison) -> str:
    if r.test == "exact" and r.detectable == 0:
        return "any"
    if r.test == "fisher":
        return "all N" if r.detectable == 0 else "none"
    if not math.isfinite(r.detectable):
        return "-"
    return _rel(r)


def _kp(r: Comparison) -> str:
    if not math.isfinite(r.key_effect):
        return "-"
    return f"{_g(r.key_power, 2)}@{r.key_effect:.0%}"


def _rd(r: ExactRow) -> str:
    """The largest relative difference of an exact row's values ("-" for the dumps' row)."""
    if r.observable.startswith("dumps"):
        return "-"
    d = [abs(c - b) / abs(b) if b else abs(c - b) for b, c in zip(r.baseline, r.now, strict=True)
         if math.isfinite(b) and math.isfinite(c)]
    bad = any(math.isfinite(b) != math.isfinite(c) for b, c in zip(r.baseline, r.now,
                                                                     strict=True))
    if bad:
        return "nan vs value"
    return f"{max(d):.2g}" if d else "-"


def _vals(v: list) -> str:
    if v and all(isinstance(x, int) for x in v):
        return "/".join(str(x) for x in v)
    return ", ".join(_g(x, 10) for x in v)
