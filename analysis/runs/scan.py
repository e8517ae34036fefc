"""What the run index records of one directory, read from the files splitbottom wrote there.

The kinds of directory (:func:`kind_of`, by the file that marks them):

``run``
    a DEM run directory (``run.json``)
``ensemble``
    a DEM ensemble directory (``ensemble.json``); its realizations are runs
``band``
    a band-model run (``summary.json`` and ``params.toml``: a sweep's ``band/<digest>/``,
    ``splitbottom band run -o DIR``)
``calibration``
    a calibration's output (``calibration.json`` and ``manifest.json``)

:func:`describe` flattens a directory's files into ``{key: value}`` of scalars: every field of
``case.toml`` under its dotted name (``material.friction``), the short names of
:data:`ALIASES`, provenance and key results (see ``docs/runs.rst`` for the list).  Nothing here
writes a file.
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from collections.abc import Iterator
from pathlib import Path

__all__ = ["ALIASES", "KINDS", "describe", "kind_of", "stamp", "walk"]

KINDS = ("run", "ensemble", "band", "calibration")
#: the short keys, each the first of its sources (dotted keys of the flattened record) present
ALIASES = {
    "preset": ("name",),
    "shape": ("grains.shape",),
    "friction": ("material.friction",),
    "geometry": ("geometry.kind",),
    "I": ("inertial_number",),
    "drive": ("protocol.speed",),
    "N": ("n_grains",),
    "seed": ("run.seed",),
}
#: the files whose (mtime, size) say whether a row is stale, per kind
STAMP_FILES = {
    "run": ("run.json", "case.toml", "analysis/summary.json"),
    "ensemble": ("ensemble.json", "case.toml", "analysis/summary.json"),
    "band": ("summary.json", "params.toml"),
    "calibration": ("calibration.json", "manifest.json"),
}
#: calibration.json's scalar results recorded as ``cal.<name>``
CALIBRATION_KEYS = ("ratio", "ratio_err", "ratio_err_total", "a_d", "a_err_d", "gamma0",
                    "strain_scale", "w_stationary_d", "w_s_model", "height_d", "chi2_red",
                    "reliable", "n_realizations")
#: the grade words that start a preset's name and the geometry words that end it
_PRESET = re.compile(r"^(?:tiny|small|calib|demo)_(?P<material>.+?)_(?:straight|cylinder)"
                     r"(?:_reversal)?$")


def kind_of(path: Path) -> str | None:
    """The kind of directory ``path`` is (:data:`KINDS`), or None."""
    if (path / "ensemble.json").is_file():
        return "ensemble"
    if (path / "run.json").is_file():
        return "run"
    if (path / "calibration.json").is_file() and (path / "manifest.json").is_file():
        return "calibration"
    if (path / "summary.json").is_file() and (path / "params.toml").is_file():
        return "band"
    return None


def walk(top: Path) -> Iterator[tuple[Path, str]]:
    """``(directory, kind)`` of every recorded kind of directory at or under ``top``.

    Hidden directories (``.cache``, the packing cache) are skipped, symbolic links not
    followed, and nothing below a run, band or calibration directory is visited (its dumps
    may be thousands of files); below an ensemble directory only its ``realizations/``.
    """
    top = Path(top)
    if not top.is_dir():
        return
    stack = [top]
    while stack:
        here = stack.pop()
        kind = kind_of(here)
        if kind is not None:
            yield here, kind
            if kind != "ensemble":
                continue
        try:
            with os.scandir(here) as it:
                subdirs = sorted(e.name for e in it if e.is_dir(follow_symlinks=False)
                                 and not e.name.startswith("."))
        except OSError:  # vanished or unreadable meanwhile: nothing to record there
            continue
        if kind == "ensemble":
            subdirs = [s for s in subdirs if s == "realizations"]
        stack.extend(here / s for s in reversed(subdirs))


def stamp(path: Path, kind: str) -> str:
    """``{file: [mtime_ns, size]}`` of the files of :data:`STAMP_FILES` present, as JSON: a
    row whose stamp differs from the directory's is stale."""
    out = {}
    for name in STAMP_FILES[kind]:
        try:
            st = (path / name).stat()
        except OSError:
            continue
        out[name] = [st.st_mtime_ns, st.st_size]
    return json.dumps(out, sort_keys=True)


def _json(path: Path) -> dict:
    try:
        out = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return out if isinstance(out, dict) else {}


def _toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def _scalar(v):
    """A value the index stores: bool, int, float (finite) or str; None otherwise."""
    if isinstance(v, bool | int | str):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    return None


def _flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables as dotted keys; lists of scalars as comma-joined text."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, list):
            if v and all(_scalar(x) is not None for x in v):
                out[key] = ",".join(str(x) for x in v)
        elif _scalar(v) is not None:
            out[key] = _scalar(v)
    return out


def _summary_results(summary: dict) -> dict:
    """w_s (in d), its error and γ_final of an analysis' ``summary.json``."""
    out = {}
    try:
        d = float(summary["params"]["d"])
        zone = summary["stationary_zone"]
        out["w_s"] = float(zone["w [m]"]) / d
        if zone.get("w_err [m]") is not None:
            out["w_s_err"] = float(zone["w_err [m]"]) / d
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        pass
    if summary.get("gamma_final") is not None:
        out["gamma_final"] = summary["gamma_final"]
    return out


def _provenance(prov: dict) -> dict:
    return {"splitbottom_version": prov.get("version"), "splitbottom_commit":
            prov.get("git_commit")}


def _run(path: Path) -> dict:
    st = _json(path / "run.json")
    case = _toml(path / "case.toml")
    rec = _flatten(case)
    lig, seeds, info = st.get("liggghts") or {}, st.get("seeds") or {}, st.get("case") or {}
    rec.update({
        "status": st.get("status"), "reason": st.get("reason"), "created": st.get("created"),
        "updated": st.get("updated"), "case_hash": info.get("hash"),
        "packing_hash": info.get("packing_hash"), "inertial_number": st.get("inertial_number"),
        "n_grains": st.get("n_grains"), "liggghts_version": lig.get("version"),
        "ranks": lig.get("np"), "wall_s": st.get("wall_s"), "cpu_s": st.get("cpu_s"),
        "seed": seeds.get("seed", case.get("seed")),
        "drive_speed": (st.get("geometry") or {}).get("drive_speed",
                                                      (st.get("geometry") or {}).get(
                                                          "drive_speed_m_s")),
    })
    rec.update(_provenance(st.get("provenance") or {}))
    rec.update(_summary_results(_json(path / "analysis" / "summary.json")))
    return rec


def _ensemble(path: Path) -> dict:
    m = _json(path / "ensemble.json")
    rec = _flatten(_toml(path / "case.toml"))
    info, recs = m.get("case") or {}, m.get("realizations") or []
    statuses = [r.get("status") for r in recs if isinstance(r, dict)]
    done = sum(s == "completed" for s in statuses)
    rec.update({"case_hash": info.get("hash"), "ensemble_hash": info.get("ensemble_hash"),
                "seed": info.get("seed"), "created": m.get("created"),
                "updated": m.get("updated"), "realizations": m.get("n_realizations"),
                "completed": done,
                "status": ("completed" if statuses and done == len(statuses) else
                           "failed" if "failed" in statuses else
                           "interrupted" if "interrupted" in statuses else "pending")})
    first = next((r for r in recs if isinstance(r, dict) and isinstance(r.get("run_dir"), str)
                  and (path / r["run_dir"] / "run.json").is_file()), None)
    if first is not None:  # what every realization shares (their case but the seed)
        st = _json(path / first["run_dir"] / "run.json")
        rec.update({"inertial_number": st.get("inertial_number"),
                    "n_grains": st.get("n_grains"),
                    "liggghts_version": (st.get("liggghts") or {}).get("version"),
                    "ranks": (st.get("liggghts") or {}).get("np")})
        rec.update(_provenance(st.get("provenance") or {}))  # the pooled analysis' wins
    summary = _json(path / "analysis" / "summary.json")
    rec.update(_summary_results(summary))
    if summary.get("provenance"):
        rec.update(_provenance(summary["provenance"]))
    return rec


def _band(path: Path) -> dict:
    s = _json(path / "summary.json")
    rec = _flatten(_toml(path / "params.toml"))
    rec.update({"status": "completed", "w_s_lattice": s.get("w_stationary_lattice"),
                "w_s_err_lattice": s.get("w_stationary_err_lattice"),
                "gamma_final": s.get("gamma_final"), "wall_s": s.get("run_time_s")})
    rec.update(_provenance(s.get("provenance") or {}))
    return rec


def _calibration(path: Path, root: Path) -> dict:
    c = _json(path / "calibration.json")
    man = _json(path / "manifest.json")
    rec = {f"cal.{k}": c.get(k) for k in CALIBRATION_KEYS}
    rec.update({"status": man.get("status"), "command": man.get("command"),
                "created": man.get("started"), "updated": man.get("finished")})
    rec.update(_provenance(man))  # a manifest's version and git_commit
    target = next((i for i in man.get("inputs") or [] if isinstance(i, dict)
                   and i.get("role") == "target"), None)
    if target and target.get("path"):
        tpath = Path(target["path"])
        try:
            rec["target"] = tpath.resolve().relative_to(root.resolve()).as_posix()
        except ValueError:
            rec["target"] = str(tpath)
        tkind = kind_of(tpath) if tpath.is_dir() else None
        if tkind in ("run", "ensemble"):  # the target's case, to find calibrations by it
            case = _toml(tpath / "case.toml")
            rec.update({k: v for k, v in _flatten(case).items() if k not in rec})
    return rec


def _aliases(rec: dict) -> dict:
    for short, sources in ALIASES.items():
        v = next((rec[s] for s in sources if rec.get(s) is not None), None)
        if v is not None and short not in rec:
            rec[short] = v
    m = _PRESET.match(str(rec.get("name") or ""))
    if m and "material" not in rec:
        rec["material"] = m.group("material")
    return rec


def describe(path: Path, kind: str, root: Path) -> dict:
    """``{key: scalar}`` of the directory ``path`` of ``kind`` (None values dropped).

    Parameters
    ----------
    path : pathlib.Path
        The directory.
    kind : str
        One of :data:`KINDS` (:func:`kind_of`).
    root : pathlib.Path
        The index's root: paths recorded (an ensemble of a realization, a calibration's
        target) are relative to it.
    """
    if kind == "run":
        rec = _run(path)
        ens = path.parent.parent
        if path.parent.name == "realizations" and (ens / "ensemble.json").is_file():
            rec["ensemble"] = _relative(ens, root)
    elif kind == "ensemble":
        rec = _ensemble(path)
    elif kind == "band":
        rec = _band(path)
    else:
        rec = _calibration(path, root)
    rec = _aliases(rec)
    return {k: v for k, v in rec.items() if _scalar(v) is not None}


def _relative(path: Path, root: Path) -> str:
    try:
        return Path(os.path.relpath(path, root)).as_posix()
    except ValueError:  # another drive
        return str(path)
