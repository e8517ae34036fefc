"""How complete the run or ensemble behind a target is, and whether it needs an analysis."""

from __future__ import annotations

import json
from pathlib import Path

from analysis.io.rundir import read_run_json
from analysis.outputs import analysis_is_current, default_options, ensemble_analysis_is_current
from dem_cases.ensemble import EnsembleDir, is_ensemble_dir, overall_status

__all__ = ["needs_analysis", "partial_run_note", "run_status"]


def needs_analysis(target: str | Path) -> bool:
    """True for a run or ensemble directory that :func:`analysis.pipelines.analyze.load_target`
    analyses first: a run whose ``analysis/`` is missing or stale
    (:func:`analysis.outputs.analysis_is_current`), an ensemble whose pooled analysis is
    (:func:`analysis.outputs.ensemble_analysis_is_current`)."""
    p = Path(target)
    if not p.is_dir():
        return False
    if is_ensemble_dir(p):
        return not ensemble_analysis_is_current(p)
    return (p / "run.json").exists() and not analysis_is_current(p, default_options(p))


def run_status(target: str | Path) -> dict | None:
    """How complete the run or ensemble behind ``target`` is, as the summaries record it
    (``summary.json`` key ``run``, ``calibration.json`` key ``target_run``): read from the
    run's run.json, the ensemble's records, or the ``run`` an analyze directory's summary.json
    recorded; None for a dump, a CSV or an analysis of dumps without run.json.

    Returns
    -------
    dict or None
        A run: ``path``, ``status``, ``reason``, ``frames`` (kind → count) and ``partial`` (not
        completed: its w(γ) covers only the frames written so far).  An ensemble: ``status``,
        ``completed`` and ``realizations`` counts and ``partial``.
    """
    p = Path(target)
    if is_ensemble_dir(p):
        recs = EnsembleDir(p).records()
        done = sum(r["status"] == "completed" for r in recs)
        return {"status": overall_status(recs), "completed": done, "realizations": len(recs),
                "partial": done < len(recs)}
    if p.is_dir() and not (p / "run.json").is_file() and (p / "summary.json").is_file():
        try:
            return json.loads((p / "summary.json").read_text(encoding="utf-8")).get("run")
        except (ValueError, UnicodeDecodeError, AttributeError):
            return None
    if not (p.is_dir() and (p / "run.json").is_file()):
        return None
    st = read_run_json(p)
    return {"path": str(p), "status": st.get("status"), "reason": st.get("reason"),
            "frames": {k: v.get("count") for k, v in (st.get("frames") or {}).items()},
            "partial": st.get("status") not in (None, "completed")}


def partial_run_note(target: str | Path) -> str | None:
    """A warning line when ``target`` is a run that has not completed (its w(γ) covers only
    the frames written so far) or an ensemble with realizations that have not; else None."""
    p = Path(target)
    st = run_status(p)
    if not st or not st["partial"]:
        return None
    if "realizations" in st:
        return (f"{p}: PARTIAL ensemble: {st['realizations'] - st['completed']} of "
                f"{st['realizations']} realizations not completed (pooled over the completed "
                f"ones); run `splitbottom dem run {p}` to finish them")
    run = st.get("path", p)
    return (f"{p}: PARTIAL run{'' if run == str(p) else ' ' + str(run)}: status "
            f"{st['status']!r}{' (' + st['reason'] + ')' if st.get('reason') else ''}, frames "
            f"so far {st['frames']}; w(γ) covers only these; resume with `splitbottom dem run "
            f"{run}`")
