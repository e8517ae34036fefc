"""``splitbottom claims``: the paper's experimental observations measured on DEM ensembles.

:func:`run_claims` takes, for each material of the claims (:data:`analysis.claims.table.
MATERIALS`), an ensemble directory given by the caller, or the one of its preset
(:data:`PRESETS`) under ``runs_root`` (the content-addressed
:func:`dem_cases.ensemble.default_ensemble_dir`), run or resumed first when asked
(``run``: :func:`dem_cases.ensemble.run_ensemble`, on the given executor, e.g. the dask
engine's).  Each ensemble is analysed forward and, when its runs have a reverse stage,
reversed (:func:`analysis.pipelines.analyze.analyze_ensemble`, ``branch="reverse"``), into
``OUT/<material>/`` — the ensemble directories themselves are never written (a realization's
own analysis is reused while current).  The claims table
(:func:`analysis.claims.table.claims_table`) is written as ``claims.csv``, ``claims.json``,
``claims.md`` and ``claims.rst`` with ``materials.csv`` (per material: depth, N, w0, w_s,
γ_on, γ_end) and the figures ``decrease.png`` and ``reversal.png``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.claims import estimators as est
from analysis.claims.measure import CurveSet, jackknife_measure
from analysis.claims.plots import plot_decrease, plot_reversal
from analysis.claims.table import MATERIALS, Material, claims_table
from analysis.outputs import open_output
from analysis.pipelines.analyze import analyze_ensemble
from dem_cases.case import Case
from dem_cases.case.hashing import case_hash
from dem_cases.ensemble import EnsembleDir, default_ensemble_dir, is_ensemble_dir, run_ensemble
from dem_cases.rundir import read_run_json
from splitbase.files import atomic_write_text, write_json
from splitbase.provenance import describe_input, provenance

__all__ = ["DEPTH_NOTE", "OLD_REVERSAL", "PRESETS", "ClaimsResult", "display_table",
           "markdown", "missing_commands", "reversal_input", "rst", "run_claims"]

#: the reversal presets of the claims' ensembles
PRESETS = {"beads": "calib_glass_beads_straight_reversal",
           "corundum": "calib_corundum_straight_reversal",
           "rods": "calib_glass_rods_straight_reversal"}

#: what the table says of the depth
DEPTH_NOTE = ("The paper's straight cell at H/d = 68 (glass beads vs sand, claim 1's 1.4) is "
              "out of reach: 4.4x the grains of the H/d = 15.6 cells and, since γ ∝ "
              "displacement / H, 4.4x the displacement for the same strain, about 20x a "
              "calibration realization.  Every ensemble here is a straight cell at the depth "
              "listed in materials (the paper's cylindrical H/d = 15.6 for beads and "
              "corundum, 14.7 for rods); the paper's reversal was done in the cylindrical "
              "cell, ours in the straight cell (the drive reversed).")


@dataclass
class ClaimsResult:
    """What :func:`run_claims` measured and wrote."""

    table: pd.DataFrame
    materials: pd.DataFrame
    out: Path
    files: list = field(default_factory=list)
    ensembles: dict = field(default_factory=dict)


def _ensemble_for(name: str, given: Mapping, presets: Mapping, runs_root: Path, run: bool, n,
                  executor, progress, notify) -> Path | None:
    """The ensemble directory of material ``name``: given, or its preset's (run first when
    asked); None when there is none."""
    if name in given:
        path = Path(given[name])
        if not is_ensemble_dir(path):
            raise ValueError(f"ensembles[{name!r}] = {path}: not an ensemble directory (no "
                             f"ensemble.json)")
        return path
    case = Case.from_preset(presets[name])
    path = default_ensemble_dir(case, runs_root, n)
    if run:
        notify(f"{name}: running {presets[name]} into {path} (resumable)")
        res = run_ensemble(case, path, n=n, executor=executor, progress=progress)
        if res.failed:
            notify(f"{name}: {len(res.failed)} realizations did not complete; the completed "
                   f"ones are used (run again to resume)")
    return path if is_ensemble_dir(path) else None


#: the materials row of a reversed branch run with an input of before REVERSE_VERSION 2
OLD_REVERSAL = ("made before dem_cases REVERSE_VERSION 2: the driven bottom jumped at the "
                "reversal (docs/science/claims.rst, 'The reversed branch'); run it again")


def reversal_input(ed: EnsembleDir) -> str:
    """``current``; :data:`OLD_REVERSAL` when the ensemble's recorded case hash is the one
    its case had before :data:`dem_cases.case.hashing.REVERSE_VERSION` (the reverse stage
    re-declared the shear stage's drive fix); else a line naming both hashes."""
    recorded = (ed.load().get("case") or {}).get("hash")
    case = ed.case()
    if recorded in (None, case.hash()):
        return "current"
    if recorded == case_hash(case.to_dict(), case.timestep, reverse_version=None):
        return OLD_REVERSAL
    return f"case hash {recorded} recorded, {case.hash()} now (another model version)"


def _has_reverse(ed: EnsembleDir) -> bool:
    recs = [r for r in ed.records() if r["status"] == "completed"]
    return bool(recs) and all(
        ((read_run_json(ed.path / r["run_dir"]).get("stages") or {}).get("reverse") or {})
        .get("status") == "completed" for r in recs)


def _material(path: Path, out: Path, notify) -> tuple[Material, dict]:
    """Analyse both branches of one ensemble into ``out``; the material and its summary."""
    ed = EnsembleDir(path)
    fwd, _ = analyze_ensemble(ed.path, out / "forward", overwrite=True,
                              realization_root=out / "realizations" / "forward")
    rev = None
    if _has_reverse(ed) and reversal_input(ed) != "current":
        notify(f"{path}: reversed branch {OLD_REVERSAL}")
    if _has_reverse(ed):
        rev, _ = analyze_ensemble(ed.path, out / "reverse", overwrite=True, branch="reverse",
                                  realization_root=out / "realizations" / "reverse")
    else:
        notify(f"{path}: no completed reverse stage (the reversal claims need a reversal "
               f"preset)")
    cs = CurveSet.from_analysis(fwd)
    m = Material(cs, CurveSet.from_analysis(rev) if rev is not None else None,
                 tuple(fwd.profiles.sources))
    if rev is not None and [_run_name(s) for s in rev.profiles.sources] != \
            [_run_name(s) for s in m.sources]:
        raise ValueError(f"{path}: the forward and reversed branches pooled different "
                         f"realizations")
    return m, _summary(ed, m, fwd)


def _run_name(analysis_dir) -> str:
    """The run directory name of a realization's analysis (its own ``RUN/analysis*`` or
    ``ROOT/<run name>``)."""
    p = Path(analysis_dir)
    return p.parent.name if p.name.startswith("analysis") else p.name


def _summary(ed: EnsembleDir, m: Material, fwd) -> dict:
    case = Case.from_toml(ed.path / "case.toml")
    on, end = m.strains()
    w0 = jackknife_measure(lambda c: est.initial_width(c.gamma, c.w), m.forward)
    ws = jackknife_measure(lambda c: c.w_s, m.forward)
    row = {"ensemble": str(ed.path), "case": case.name, "geometry": case.kind,
           "H/d": case.geometry["fill_height"] / case.d, "N": m.forward.n,
           "reversed": m.reverse is not None,
           "reverse_input": reversal_input(ed) if m.reverse is not None else "",
           "gamma_max": float(fwd.pooled.gamma_frames[-1]),
           "gamma_of_w0": float(m.forward.full.gamma[:est.N_START].mean())
           if m.forward.full.gamma.size else math.nan}
    for key, q in (("w0 [d]", w0), ("w_s [d]", ws), ("gamma_on", on), ("gamma_end", end)):
        row[key], row[key.split(" ")[0] + "_err" + (" [d]" if "[d]" in key else "")] = \
            q.value, q.err
    return row


def run_claims(out, *, ensembles: Mapping[str, str | Path] | None = None, run=(),
               presets: Mapping[str, str] | None = None, runs_root: str | Path = "runs",
               n: int | None = None, executor=None,
               progress: Callable[[int, int], None] | None = None,
               notify: Callable[[str], None] | None = None, overwrite: bool = False,
               arguments: Mapping | None = None) -> ClaimsResult:
    """Measure the paper's claims on the ensembles there are and write the table.

    Parameters
    ----------
    out : path-like
        Output directory (the table, figures and the per-material analyses).
    ensembles : mapping of str to path-like, optional
        Ensemble directories by material (keys among :data:`MATERIALS`); never written.
    run : iterable of str
        Materials whose preset ensemble is run or resumed first under ``runs_root`` when not
        given.
    presets : mapping of str to str, optional
        The preset of a material (default :data:`PRESETS`; e.g. a tiny one in the tests).
    runs_root : path-like
        Where the presets' ensembles live (content-addressed directory names).
    n : int, optional
        Realizations of a run ensemble (default the preset's).
    executor : concurrent.futures.Executor, optional
        Where the realizations run (None: one after another here).
    progress : callable, optional
        ``(done, total)`` realizations of a run ensemble.
    notify : callable, optional
        Receives one line per step.
    overwrite : bool
        Replace another command's results in ``out``.
    arguments : mapping, optional
        Recorded in ``out/manifest.json``.

    Returns
    -------
    ClaimsResult
    """
    given = dict(ensembles or {})
    run = list(run)
    presets = PRESETS | dict(presets or {})
    bad = sorted((set(given) | set(run) | set(presets)) - set(MATERIALS))
    if bad:
        raise ValueError(f"materials: expected among {list(MATERIALS)}, got {bad}")
    notify = notify or (lambda _line: None)
    out, runs_root = Path(out), Path(runs_root)
    dirs = {}
    for name in MATERIALS:  # every input located (and run) before the output is claimed
        d = _ensemble_for(name, given, presets, runs_root, name in run, n, executor, progress,
                          notify)
        if d is not None:
            dirs[name] = d
    inputs = [describe_input(d, name) for name, d in dirs.items()]
    manifest = open_output(out, "claims", arguments or {k: str(v) for k, v in dirs.items()},
                           inputs, overwrite=overwrite)
    with manifest:
        data, rows = {}, []
        for name, d in dirs.items():
            notify(f"{name}: analysing {d}")
            data[name], summary = _material(d, out / name, notify)
            rows.append({"material": name} | summary)
        table = claims_table(data, lambda what: _hint(what, runs_root, presets))
        materials = pd.DataFrame(rows)
        files = _write(table, materials, data, out)
    return ClaimsResult(table, materials, out, files, dirs)


def _hint(what: str, runs_root: Path, presets: Mapping) -> str:
    name = what.split(" ")[0]
    return (f"`splitbottom claims --run {name} --runs-root {runs_root} -o OUT` runs "
            f"{presets.get(name, '?')} (resumable), or give one with --ensemble {name}=DIR")


def _fmt(v: float, e: float) -> str:
    if not math.isfinite(v):
        return "—"
    if not math.isfinite(e) or e <= 0:
        return f"{v:.3g}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    return f"{v:.{digits}f} ± {e:.{digits}f}"


def display_table(table: pd.DataFrame) -> pd.DataFrame:
    """The table as shown (one "ours" column, value ± error, and short notes)."""
    return pd.DataFrame({
        "claim": "(" + table["id"] + ") " + table["claim"], "paper": table["paper"],
        "quantity": table["quantity"], "rule": table["rule"],
        "ours": [_fmt(v, e) + (f" {u}" if u and math.isfinite(v) else "")
                 for v, e, u in zip(table["value"], table["err"], table["unit"], strict=True)],
        "N": table["n"], "verdict": table["verdict"], "figure": table["figure"],
        "note": [n.split(":")[0] for n in table["note"]]})


def missing_commands(table: pd.DataFrame) -> list[str]:
    """One line per missing material: the command (from the rows' notes) that runs it."""
    out = {}
    for v, n in zip(table["verdict"], table["note"], strict=True):
        if v == "missing" and ": " in n:
            out.setdefault(n.split(" ")[1], n.split(": ", 1)[1])
    return [f"{k}: {v}" for k, v in out.items()]


def markdown(df: pd.DataFrame) -> str:
    """A pipe table (no extra dependency)."""
    cells = [[str(c).replace("|", "\\|") for c in row] for row in df.itertuples(index=False)]
    head = "| " + " | ".join(df.columns) + " |\n|" + "---|" * len(df.columns) + "\n"
    return head + "".join("| " + " | ".join(r) + " |\n" for r in cells)


def _rst_cell(text: str) -> str:
    """A cell that does not start an enumerated list (``(3) ...``, ``3. ...``)."""
    return "\\" + text if re.match(r"^\(?\d+[a-z]?[.)]", text) else text


def rst(df: pd.DataFrame) -> str:
    """A ``list-table`` directive."""
    lines = [".. list-table::", "   :header-rows: 1", ""]
    for row in [list(df.columns), *df.astype(str).map(_rst_cell).values.tolist()]:
        lines.append("   * - " + str(row[0]))
        lines += [f"     - {c}" for c in row[1:]]
    return "\n".join(lines) + "\n"


def _write(table: pd.DataFrame, materials: pd.DataFrame, data: dict, out: Path) -> list[Path]:
    files = []
    table.to_csv(out / "claims.csv", index=False)
    materials.to_csv(out / "materials.csv", index=False)
    write_json(out / "claims.json", {"claims": table.to_dict(orient="records"),
                                     "materials": materials.to_dict(orient="records"),
                                     "depth_note": DEPTH_NOTE, "provenance": provenance()})
    disp = display_table(table)
    todo = missing_commands(table)
    tail = "\n" + DEPTH_NOTE + "\n" + ("\nMissing ensembles:\n\n" + "".join(
        f"- {line}\n" for line in todo) if todo else "")
    atomic_write_text(out / "claims.md", markdown(disp) + tail)
    atomic_write_text(out / "claims.rst", rst(disp) + tail)
    files += [out / f for f in ("claims.csv", "materials.csv", "claims.json", "claims.md",
                                "claims.rst")]
    if data:
        files.append(plot_decrease(data, out / "decrease.png"))
        files.append(plot_reversal(data, out / "reversal.png"))
    return files
