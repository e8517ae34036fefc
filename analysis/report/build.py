"""Build ``index.html``: the case and its provenance, w(γ), profiles with their fits,
packing fraction and S/Θ_av against γ, the coarse-grained velocity, packing, shear-rate and
μ = τ/p maps, the table of characteristic strains, a 3-D snapshot of the cell rendered
off-screen with pyvista (the ``viz`` extra; without it the section says so) and, for a
calibration, the calibrated model.

Every image is embedded as a base64 PNG, the page loads nothing from the network, and a
section that does not apply to the target says so instead of being left out (the section
list is :data:`SECTIONS`).
"""

from __future__ import annotations

import base64
import datetime as _dt
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
from jinja2 import Environment, PackageLoader, select_autoescape
from matplotlib.figure import Figure

from analysis.fields import FieldOptions, field_maps, run_fields
from analysis.snapshot import render_snapshot
from dem_cases.ensemble import EnsembleDir, is_ensemble_dir
from splitbase.extras import MissingExtra
from splitbase.files import atomic_write_text

__all__ = ["MAP_SPACING", "SECTIONS", "write_html_report"]

#: Grid spacing [d] of the report's field maps (``splitbottom report --spacing``'s default):
#: half the default kernel width c = 1 d resolves the maps, and the contact stress of an
#: ensemble costs a quarter of it at 0.25 d (the stress deposit dominates the report).
MAP_SPACING = 0.5

#: (id, title) of the sections of every report, in page order.
SECTIONS = (
    ("provenance", "Case and provenance"),
    ("widths", "Zone width w(γ)"),
    ("profiles", "Profiles and their fits"),
    ("density", "Packing fraction and rod order against γ"),
    ("fields", "Coarse-grained velocity and friction μ = τ/p"),
    ("strains", "Characteristic strains"),
    ("snapshot", "3D snapshot of the cell"),
    ("calibration", "Calibrated band model"),
)

_PLOTS = {"widths": ["w_vs_gamma.png", "error_vs_n.png"], "profiles": ["profiles.png"],
          "density": ["density_vs_gamma.png", "order_vs_gamma.png"]}


def _png(path: Path) -> str:
    return base64.b64encode(Path(path).read_bytes()).decode("ascii")


def _fig_png(fig: Figure) -> str:
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _kind(target: Path) -> str:
    if (target / "calibration.json").exists():
        return "calibration"
    if is_ensemble_dir(target):
        return "ensemble"
    if (target / "run.json").exists():
        return "run"
    raise FileNotFoundError(f"{target}: not a run directory (run.json), an ensemble directory "
                            "(ensemble.json) or a calibration directory (calibration.json)")


def _table(df: pd.DataFrame) -> str:
    return df.to_html(index=False, float_format=lambda v: f"{v:.4g}", border=0, na_rep="–")


def _provenance(target: Path, kind: str) -> dict:
    name = {"run": "run.json", "ensemble": "ensemble.json",
            "calibration": "calibration.json"}[kind]
    meta = json.loads((target / name).read_text())
    flat = {k: v for k, v in meta.items() if not isinstance(v, (dict, list))}
    tables = [_table(pd.DataFrame({"key": list(flat), "value": [str(v) for v in
                                                                flat.values()]}))]
    case = target / "case.toml"
    return {"tables": tables, "pre": case.read_text() if case.exists() else "",
            "text": f"from {name}" + (" and case.toml" if case.exists() else "")}


def _run_dirs(target: Path, kind: str) -> list[Path]:
    if kind == "run":
        return [target]
    if kind == "ensemble":
        # the completed realizations: those the ensemble's analysis and fields pool
        ed = EnsembleDir(target)
        return [ed.path / r["run_dir"] for r in ed.records() if r["status"] == "completed"]
    return []


def _fields_section(target: Path, options) -> dict:
    rf = run_fields(target, options or FieldOptions(spacing=MAP_SPACING))
    f = rf.fields
    runs = rf.source.get("realizations")
    dumps = (f"{Path(rf.source['dumps']).name}" if runs is None else
             f"{Path(rf.source['dumps'][0]).name} of each of {len(runs)} realizations, their "
             "samples pooled")
    text = (f"{f.kernel.name} kernel of width c = {f.kernel.width * 1e3:.3g} mm on the "
            f"{f.a_name}–z plane, averaged over the flow direction and {f.n_samples} "
            "samples; velocity from the displacements between consecutive frames of "
            f"{dumps} (see the fields page of the docs). ")
    if rf.stress is None:
        text += ("μ = τ/p needs the contact dump, which this run did not write (add "
                 "\"contacts\" to the case's [output] dumps)." if runs is None else
                 "μ = τ/p needs a contact dump in every realization (add \"contacts\" to "
                 "the case's [output] dumps).")
    else:
        info = rf.summary()
        contacts = rf.source["contacts"]
        name = Path(contacts if runs is None else contacts[0]).name
        text += (f"Contact stress from {info['contact_frames']} frames of {name}"
                 f"{'' if runs is None else ' (all realizations)'}; μ is shown farther than "
                 f"a kernel radius from the walls and the base, where φ ≥ 0.3: median "
                 f"{info['mu_median']:.3f} over {info['n_bulk']} grid points.")
    return {"images": [{"data": _fig_png(field_maps(rf)),
                        "alt": f"coarse-grained fields of {target.name}"}], "text": text}


def _snapshot_section(run: Path) -> dict:
    snap = render_snapshot(run)
    return {"images": [{"data": base64.b64encode(snap.png).decode("ascii"),
                        "alt": f"{run.name} at step {snap.timestep}: {snap.n_grains} grains "
                               "coloured by their displacement since the shear start "
                               f"(up to {snap.max_displacement:.3g} d)"}],
            "text": "rendered off-screen with pyvista (VTK); the last frame of the dump the "
                    "fields use"}


def _analysis_sections(an: Path) -> dict:
    out = {}
    for sid, names in _PLOTS.items():
        imgs = [{"data": _png(an / n), "alt": n} for n in names if (an / n).exists()]
        out[sid] = {"images": imgs}
    relax = an / "relaxation.csv"
    if relax.exists():
        out["strains"] = {"tables": [_table(pd.read_csv(relax))]}
    return out


def _dem_sections(target: Path, kind: str, field_options) -> dict:
    """The sections of a run or an ensemble (all but the provenance and the calibration)."""
    sections = {sid: {} for sid, _ in SECTIONS if sid not in ("provenance", "calibration")}
    runs = _run_dirs(target, kind)
    if kind == "ensemble" and runs:
        # realization 0's sections, replaced by the ensemble's own analysis where it has
        # them (w(γ) and the profiles pooled, density and strains averaged/fitted)
        first = _analysis_sections(runs[0] / "analysis")
        note = f"realization {runs[0].name} (the first of {len(runs)})"
        for sec in first.values():
            sec["text"] = note
        sections.update(first)
    own = _analysis_sections(target / "analysis")
    sections.update({k: v for k, v in own.items() if v.get("images") or v.get("tables")})
    if kind == "ensemble":
        sections["widths"]["text"] = (f"pooled over {len(runs)} realizations "
                                      "(errors of the ensemble's pooling)")
        if own.get("profiles", {}).get("images"):
            sections["profiles"]["text"] = (
                f"pooled over {len(runs)} realizations: the profiles whose erf fits "
                "give the widths above")
        if own.get("density", {}).get("images"):
            sections["density"]["text"] = (
                f"zone centre, mean over {len(runs)} realizations frame by frame "
                "(error bars: standard error; band: their range)")
        if own.get("strains", {}).get("tables"):
            sections["strains"]["text"] = (
                f"relaxation fits of the pooled w(γ) and of the density averaged over "
                f"{len(runs)} realizations, weighted by the ensemble errors")
    if runs:
        # the fields of an ensemble pool its realizations; the snapshot is one grain
        # configuration, realization 0's
        for sid, make in (("fields", lambda: _fields_section(target, field_options)),
                          ("snapshot", lambda: _snapshot_section(runs[0]))):
            try:
                sections[sid] = make()
            except (FileNotFoundError, ValueError, RuntimeError, MissingExtra) as exc:
                # no dumps, too few frames, no off-screen rendering, no pyvista (viz extra)
                sections[sid] = {"text": f"not available: {exc}"}
        if kind == "ensemble":
            sections["snapshot"]["text"] = (f"realization {runs[0].name}: "
                                            + sections["snapshot"].get("text", ""))
    return sections


def write_html_report(target, out_dir, field_options=None, calibration=None) -> Path:
    """Write ``out_dir/index.html`` for a run, an ensemble or a calibration directory.

    Parameters
    ----------
    target : path-like
        A run directory (``run.json``), an ensemble directory (``ensemble.json``) or a
        calibration output directory (``calibration.json``, ``splitbottom calibrate -o``).
    out_dir : path-like
        Created if missing.
    field_options : analysis.fields.FieldOptions, optional
        Coarse graining of the fields (an ensemble's are pooled over its completed
        realizations); default the kernel's defaults on a :data:`MAP_SPACING` grid.
    calibration : path-like, optional
        A calibration directory (``calibration.json``) of this run or ensemble: its model and
        parameters fill the calibration section.

    Returns
    -------
    pathlib.Path
        The ``index.html`` written.

    Notes
    -----
    The page shows the target's analysis as it is; :func:`analysis.pipelines.products.report`
    analyses a run or an ensemble first when its analysis is missing or stale.
    """
    target, out = Path(target), Path(out_dir)
    kind = _kind(target)
    sections = {sid: {} for sid, _ in SECTIONS}
    sections["provenance"] = _provenance(target, kind)
    if kind in ("run", "ensemble"):
        sections.update(_dem_sections(target, kind, field_options))
    else:
        sections["calibration"] = _calibration_section(target)
    if calibration is not None:
        sections["calibration"] = _calibration_section(Path(calibration))
    env = Environment(loader=PackageLoader("analysis.report", "templates"),
                      autoescape=select_autoescape(["html", "j2"]))
    page = env.get_template("index.html.j2").render(
        title=f"{target.name} ({kind})", kind=kind, target=str(target),
        written=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        sections=[{"id": sid, "title": title, "images": [], "tables": [], "pre": "",
                   "text": "", **sections[sid]} for sid, title in SECTIONS])
    out.mkdir(parents=True, exist_ok=True)
    path = out / "index.html"
    atomic_write_text(path, page)
    return path


def _calibration_section(target: Path) -> dict:
    summary = json.loads((target / "calibration.json").read_text())
    flat = {k: v for k, v in summary.items() if isinstance(v, (int, float, str, bool))
            and not (isinstance(v, float) and not np.isfinite(v))}
    def g(v):  # JSON null (a NaN) as "nan"
        return "nan" if v is None else f"{v:.4g}"

    for name, e in (summary.get("intervals") or {}).items():  # the profile's intervals
        flat[f"interval: {name}"] = (
            f"{g(e['best'])}; 68 % [{g(e['lo68'])}, {g(e['hi68'])}], 95 % [{g(e['lo95'])}, "
            f"{g(e['hi95'])}]" + (f"; one-sided ({e['one_sided']})" if e["one_sided"] else "")
            + ("" if e["identifiable"] else "; not identifiable"))
    imgs = [{"data": _png(p), "alt": p.name} for p in sorted(target.glob("*.png"))]
    return {"images": imgs, "tables": [_table(pd.DataFrame(
        {"quantity": list(flat), "value": [str(v) for v in flat.values()]}))]}
