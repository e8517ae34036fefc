"""Build ``index.html``: the case and its provenance, w(γ), profiles with their fits,
packing fraction (and, for rods, S/Θ_av) against γ, the coarse-grained velocity, packing,
shear-rate and μ = τ/p maps, the table of characteristic strains, a 3-D snapshot of the cell
rendered off-screen with pyvista (the ``viz`` extra) and, for a calibration, the calibrated
model, its profile intervals and its χ² profile.

Every image is embedded as a base64 PNG with a caption saying what it shows, from how many
realizations and over which γ; the page loads nothing from the network and opens with a
table of contents.  Only the sections the target has are written (the possible ones are
:data:`SECTIONS`); what could not be shown is listed under the contents with the reason.
Numbers are rounded to their errors (:mod:`analysis.report.numbers`); lengths are in grain
diameters d.
"""

from __future__ import annotations

import base64
import datetime as _dt
import io
import json
import math
import tomllib
from pathlib import Path

import pandas as pd
import tomli_w
from jinja2 import Environment, PackageLoader, select_autoescape
from matplotlib.figure import Figure

from analysis.fields import FieldOptions, field_maps, run_fields
from analysis.fields.series_files import series_plot
from analysis.fields.windows import field_series, frame_strains
from analysis.io.tables import read_table
from analysis.report.calibration import calibration_sections
from analysis.report.claims import claims_sections
from analysis.report.numbers import fmt_number, fmt_value, is_number
from analysis.snapshot import render_snapshot
from dem_cases.ensemble import EnsembleDir, is_ensemble_dir
from splitbase.extras import MissingExtra
from splitbase.files import atomic_write_text
from splitbase.provenance import provenance as _provenance_now

__all__ = ["MAP_SPACING", "SECTIONS", "write_html_report"]

#: Grid spacing [d] of the report's field maps (``splitbottom report --spacing``'s default):
#: half the default kernel width c = 1 d resolves the maps, and the contact stress of an
#: ensemble costs a quarter of it at 0.25 d (the stress deposit dominates the report).
MAP_SPACING = 0.5

#: At most this many γ windows in the report's fields against γ (more w(γ) frame pairs are
#: grouped: the table stays readable and the windows' sums, kept per realization, small).
MAX_SERIES_WINDOWS = 80

#: (id, title) of the sections a report can have, in page order; a report has those its
#: target has data for (the density section's title names the rod order only for rods).
SECTIONS = (
    ("provenance", "Case and provenance"),
    ("widths", "Zone width w(γ)"),
    ("profiles", "Profiles and their fits"),
    ("density", "Packing fraction against γ"),
    ("fields", "Coarse-grained velocity and friction μ = τ/p"),
    ("fieldseries", "Coarse-grained fields against γ"),
    ("strains", "Characteristic strains"),
    ("snapshot", "3D snapshot of the cell"),
    ("calibration", "Calibrated band model"),
    ("intervals", "Profile intervals of the calibration"),
    ("profile", "χ² profile over the lattice H̃"),
    ("posterior", "Posterior of the calibration"),
    ("claims", "The paper's claims on DEM ensembles"),
    ("claims_materials", "The claims' ensembles"),
)


#: the record of each kind of target
_RECORD = {"run": "run.json", "ensemble": "ensemble.json", "calibration": "calibration.json",
           "claims": "claims.json"}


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
    if (target / "claims.json").exists():
        return "claims"
    if is_ensemble_dir(target):
        return "ensemble"
    if (target / "run.json").exists():
        return "run"
    raise FileNotFoundError(f"{target}: not a run directory (run.json), an ensemble directory "
                            "(ensemble.json), a calibration directory (calibration.json) or a "
                            "claims directory (claims.json)")


def _cell(v) -> str:
    return fmt_number(v) if is_number(v) else ("–" if v is None else str(v))


def _table(df: pd.DataFrame) -> str:
    """HTML of ``df``: numbers to :data:`analysis.report.numbers.DIGITS` digits (cells that
    are already strings, e.g. ``fmt_value``'s, as they are)."""
    return df.map(_cell).to_html(index=False, border=0, na_rep="–", escape=True)


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text()) if path.exists() else {}
    except (OSError, ValueError):
        return {}


def _versions(target: Path, kind: str) -> list[tuple[str, str]]:
    """(what, value) rows: splitbottom version and commit of the data and of this report,
    the LIGGGHTS version and the case hash, each from the record that holds it."""
    meta = _read(target / _RECORD[kind])
    rows = []
    run = meta
    if kind == "ensemble":
        first = (meta.get("realizations") or [{}])[0].get("run_dir")
        run = _read(target / first / "run.json") if first else {}
        case = meta.get("case") or {}
        rows += [("case hash (realization 0; ensemble.json case.hash)", case.get("hash")),
                 ("ensemble hash (ensemble.json case.ensemble_hash)",
                  case.get("ensemble_hash"))]
    elif kind == "run":
        rows.append(("case hash (run.json case.hash)", (meta.get("case") or {}).get("hash")))
    manifest = _read(target / "manifest.json")
    if kind == "calibration":
        inputs = manifest.get("inputs") or [{}]
        rows.append((f"target hash (manifest.json inputs: {inputs[0].get('kind', '?')})",
                     inputs[0].get("hash")))
    prov = meta.get("provenance") or run.get("provenance") or {}
    src = _RECORD[kind] if kind in ("calibration", "claims") else "run.json"
    rows += [(f"splitbottom version ({src} provenance)", prov.get("version")),
             (f"splitbottom commit ({src} provenance)", prov.get("git_commit"))]
    an = _read(target / "analysis" / "manifest.json")
    if an:
        rows += [("splitbottom version / commit of the analysis (analysis/manifest.json)",
                  f"{an.get('version')} / {an.get('git_commit')}")]
    lig = (run.get("liggghts") or {}).get("version")
    lig = lig or (manifest.get("versions") or {}).get("liggghts")
    lig = lig or (an.get("versions") or {}).get("liggghts")
    rows.append(("LIGGGHTS version (run.json liggghts, else the manifest)", lig))
    now = _provenance_now()
    rows.append(("splitbottom version / commit of this report",
                 f"{now['version']} / {now['git_commit']}"))
    return [(k, "not recorded" if v is None else str(v)) for k, v in rows]


def _provenance(target: Path, kind: str) -> dict:
    name = _RECORD[kind]
    meta = json.loads((target / name).read_text())
    flat = {k: v for k, v in meta.items() if not isinstance(v, (dict, list))}
    ver = _versions(target, kind)
    tables = [_table(pd.DataFrame({"provenance": [k for k, _ in ver],
                                   "value": [v for _, v in ver]}))]
    if kind not in ("calibration", "claims"):  # their values are in their own sections
        tables.append(_table(pd.DataFrame({f"{name} key": list(flat),
                                           "value": [_cell(v) for v in flat.values()]})))
    case = target / "case.toml"
    return {"tables": tables, "pre": _case_text(case) if case.exists() else "",
            "text": f"from {name}" + (" and case.toml (below, SI units; floats to 15 "
                                      "significant digits)" if case.exists() else "")}


def _short_floats(v):
    if isinstance(v, dict):
        return {k: _short_floats(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_short_floats(x) for x in v]
    return float(f"{v:.15g}") if isinstance(v, float) else v


def _case_text(path: Path) -> str:
    """``case.toml`` for reading: every float to 15 significant digits, so that a length
    given in d shows as 0.072, not as its binary product 36 × 0.002 = 0.07200000000000001.
    The file keeps the exact floats: the case's hash is computed from them.  A file that is
    not TOML is shown as it is."""
    text = path.read_text()
    try:
        return tomli_w.dumps(_short_floats(tomllib.loads(text)))
    except (tomllib.TOMLDecodeError, TypeError, ValueError):
        return text


def _run_dirs(target: Path, kind: str) -> list[Path]:
    if kind == "run":
        return [target]
    if kind == "ensemble":
        # the completed realizations: those the ensemble's analysis and fields pool
        ed = EnsembleDir(target)
        return [ed.path / r["run_dir"] for r in ed.records() if r["status"] == "completed"]
    return []


def _field_sections(target: Path, options, d: float | None) -> tuple[dict, list[str]]:
    """The fields section and, when the target's analysis gives the frames' γ, the fields
    against γ (one pass over the samples: the maps are the series' time average); the
    second list says why the series is not shown."""
    options = options or FieldOptions(spacing=MAP_SPACING)
    try:
        windows, how = _report_windows(target)
        series = field_series(target, options, windows)
    except (FileNotFoundError, ValueError) as exc:  # no analysis, no γ, an empty window
        return {"fields": _fields_section(run_fields(target, options), target, d)}, [
            f"{dict(SECTIONS)['fieldseries']}: {exc}"]
    out = {"fields": _fields_section(series.total, target, d)}
    if "reason" in series.zone_info:
        return out, [f"{dict(SECTIONS)['fieldseries']}: {series.zone_info['reason']}"]
    out["fieldseries"] = _series_section(series, d, how)
    return out, []


def _report_windows(target: Path) -> tuple[object, str]:
    """The report's γ windows: one per w(γ) frame pair, or, beyond
    :data:`MAX_SERIES_WINDOWS` pairs, every k consecutive pairs together (k the smallest
    that keeps the windows within it); and how they were chosen, for the text."""
    _, gamma = frame_strains(target)
    pairs = gamma.size - 1
    k = math.ceil(pairs / MAX_SERIES_WINDOWS)
    if k <= 1:
        return "pairs", "one per w(γ) frame pair"
    edges = list(gamma[::k]) + ([] if pairs % k == 0 else [gamma[-1]])
    return edges, f"each {k} consecutive w(γ) frame pairs (the last fewer), of {pairs}"


def _series_section(series, d: float | None, how: str) -> dict:
    """The zone-centre φ, shear rate and μ against γ: table and plot."""
    t, info = series.zone, series.zone_info
    n = series.n_realizations
    stress = series.total.stress is not None
    rows = []
    for _, r in t.iterrows():
        row = {"window": int(r["window"]),
               "γ window [1]": f"{fmt_number(r['gamma_lo [1]'])} – "
                               f"{fmt_number(r['gamma_hi [1]'])}",
               "γ (centre) [1]": fmt_number(r["gamma [1]"]),
               "samples": int(r["n_samples"]),
               "φ [1]": fmt_value(r["phi [1]"], r["phi_err [1]"]),
               "|γ̇| [1/s]": fmt_value(r["shear_rate [1/s]"], r["shear_rate_err [1/s]"])}
        if stress:
            row["contact frames"] = int(r["n_contact_frames"])
            row["μ = τ/p [1]"] = fmt_value(r["mu [1]"], r["mu_err [1]"])
        rows.append(row)
    scale, unit = (1.0 / d, "d") if d else (1e3, "mm")
    where = (f"the zone centre |{series.total.fields.a_name} − y0_s| ≤ "
             f"{fmt_number(info['halfwidth [m]'] * scale, 3)} {unit} around y0_s = "
             f"{fmt_number(info['y0_s [m]'] * scale, 3)} {unit}, in the bulk "
             f"({info['points']} grid points)")
    errors = ("errors: delete-one jackknife over the realizations" if n >= 2 else
              "one run: no error across realizations")
    g = series.edges
    caption = ("Packing fraction φ, shear rate |γ̇|" + (" and μ = τ/p" if stress else "")
               + f" at {where} against γ, each from the samples of one of {len(t)} γ windows "
               f"({how}), {_n_text(n)}"
               + (", samples pooled" if n > 1 else "")
               + f"; {fmt_number(g[0], 2)} ≤ γ ≤ {fmt_number(g[-1], 2)} ({errors}).")
    text = (f"{len(t)} γ windows ({how}); in each window the coarse-grained fields of the "
            f"samples whose strain lies in it, {_n_text(n)}"
            + (" pooled as the maps above" if n > 1 else "")
            + f"; values at {where}, {errors}; the windows' sample-weighted mean is the "
            "time average of the maps above (see the fields page of the docs).")
    return {"images": [{"data": _fig_png(series_plot(series)), "caption": caption,
                        "alt": "zone-centre fields against γ"}],
            "tables": [_table(pd.DataFrame(rows))], "text": text}


def _fields_section(rf, target: Path, d: float | None) -> dict:
    f = rf.fields
    runs = rf.source.get("realizations")
    dumps = (f"{Path(rf.source['dumps']).name}" if runs is None else
             f"{Path(rf.source['dumps'][0]).name} of each of {len(runs)} realizations, their "
             "samples pooled")
    width = (f"{fmt_number(f.kernel.width / d, 3)} d" if d else
             f"{fmt_number(f.kernel.width * 1e3, 3)} mm")
    text = (f"{f.kernel.name} kernel of width c = {width} on the "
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
    n = 1 if runs is None else len(runs)
    caption = (f"Coarse-grained maps on the {f.a_name}–z plane of {_n_text(n)}: velocity, "
               "packing fraction φ, shear rate" + ("" if rf.stress is None else
                                                   " and μ = τ/p")
               + f", from {f.n_samples} samples of the sheared dumps.")
    return {"images": [{"data": _fig_png(field_maps(rf)), "caption": caption,
                        "alt": f"coarse-grained fields of {target.name}"}], "text": text}


def _snapshot_section(run: Path) -> dict:
    snap = render_snapshot(run)
    caption = (f"{run.name} at step {snap.timestep}: {snap.n_grains} grains coloured by "
               "their displacement since the shear start (up to "
               f"{fmt_number(snap.max_displacement, 3)} d); one realization's last frame.")
    return {"images": [{"data": base64.b64encode(snap.png).decode("ascii"),
                        "alt": caption, "caption": caption}],
            "text": "rendered off-screen with pyvista (VTK); the last frame of the dump the "
                    "fields use"}


def _n_text(n: int) -> str:
    return "one run" if n == 1 else f"{n} realizations"


def _gamma_range(an: Path, csv: str) -> str:
    """``"0.013 ≤ γ ≤ 2.5"`` from the ``gamma [1]`` column of ``an/csv`` (empty if none)."""
    try:
        g = read_table(an / csv)["gamma [1]"]
    except (FileNotFoundError, KeyError, ValueError):
        return ""
    return f"{fmt_number(g.min(), 2)} ≤ γ ≤ {fmt_number(g.max(), 2)}"


#: section: [(png, csv whose γ the caption quotes, what the figure shows)]
_PLOTS = {
    "widths": [("w_vs_gamma.png", "widths.csv",
                "Shear-zone width w [d] at the surface against the strain γ (erf fits of the "
                "velocity profiles; error bars from {errors})"),
               ("error_vs_n.png", "widths.csv",
                "Error of w against the number n of realizations pooled (subsets of the "
                "ensemble)")],
    "profiles": [("profiles.png", "profiles.csv",
                  "Velocity profiles D(y) across the zone and the erf fits that give w")],
    "density": [("density_vs_gamma.png", "density.csv",
                 "Packing fraction φ at the zone centre against γ (error bars: standard "
                 "error over the realizations; band: their range)"),
                ("order_vs_gamma.png", "order.csv",
                 "Rod order: nematic order S and the mean angle Θ_av to the flow against γ")],
}


def _analysis_sections(an: Path, who: str, d: float | None, errors: str) -> dict:
    """The analysis' figures (captions say ``who``: "4 realizations", "one run", ...) and
    the characteristic strains of the analysis directory ``an``."""
    out = {}
    for sid, plots in _PLOTS.items():
        imgs = []
        for png, csv, what in plots:
            if (an / png).exists():
                g = _gamma_range(an, csv)
                cap = (f"{what.format(errors=errors)}; {who}"
                       + (f", {g}" if g else "") + ".")
                imgs.append({"data": _png(an / png), "alt": cap, "caption": cap})
        out[sid] = {"images": imgs}
        if sid == "density" and (an / "order_vs_gamma.png").exists():
            out[sid]["title"] = "Packing fraction and rod order against γ"
    relax = an / "relaxation.csv"
    if relax.exists():
        out["strains"] = {"tables": [_strains_table(read_table(relax), d)]}
    return out


def _strains_table(t: pd.DataFrame, d: float | None) -> str:
    """The relaxation fits x(γ) = x_∞ + (x_0 − x_∞) e^(−γ/γ_c), lengths in d."""
    rows = []
    for _, r in t.iterrows():
        name, _, unit = str(r["quantity"]).partition(" [")
        unit = unit.rstrip("]")
        scale = 1.0
        if unit == "m" and d:
            unit, scale = "d", 1.0 / d
        ok = bool(r["ok"]) if "ok" in t else True
        rows.append({"quantity": name, "unit": unit,
                     "x_0 (γ = 0) [unit]": fmt_value(r["x0"] * scale, r["x0_err"] * scale),
                     "x_∞ (γ → ∞) [unit]": fmt_value(r["x_inf"] * scale,
                                                     r["x_inf_err"] * scale),
                     "γ_c [1]": fmt_value(r["gamma_c"], r["gamma_c_err"]),
                     "points [1]": _cell(int(r["n_points"])) if "n_points" in t else "–",
                     "fit": "ok" if ok else str(r.get("reason") or "failed")})
    return _table(pd.DataFrame(rows))


def _summary(target: Path) -> tuple[float | None, str]:
    s = _read(target / "analysis" / "summary.json")
    d = (s.get("params") or {}).get("d")
    return (float(d) if d else None), str(s.get("errors") or "the fits")


def _dem_sections(target: Path, kind: str, field_options) -> tuple[dict, list[str]]:
    """The sections of a run or an ensemble (all but the provenance and the calibration)
    and the list of what could not be shown, with the reason."""
    runs = _run_dirs(target, kind)
    d, errors = _summary(target)
    sections, missing = {}, []
    if kind == "ensemble" and runs:
        # realization 0's sections, replaced by the ensemble's own analysis where it has
        # them (w(γ) and the profiles pooled, density and strains averaged/fitted)
        d0, err0 = _summary(runs[0])
        first = _analysis_sections(runs[0] / "analysis", f"realization {runs[0].name} alone",
                                   d or d0, err0)
        for sec in first.values():
            sec["text"] = f"realization {runs[0].name} (the first of {len(runs)})"
        sections.update(first)
    own = _analysis_sections(target / "analysis", _n_text(len(runs) or 1), d, errors)
    sections.update({k: v for k, v in own.items() if v.get("images") or v.get("tables")})
    if kind == "ensemble":
        _ensemble_texts(sections, own, len(runs))
    if runs:
        # the fields of an ensemble pool its realizations; the snapshot is one grain
        # configuration, realization 0's
        for sid, make in (("fields", lambda: _field_sections(target, field_options, d)),
                          ("snapshot", lambda: ({"snapshot": _snapshot_section(runs[0])},
                                                []))):
            try:
                made, why = make()
                sections.update(made)
                missing += why
            except (FileNotFoundError, ValueError, RuntimeError, MissingExtra) as exc:
                # no dumps, too few frames, no off-screen rendering, no pyvista (viz extra)
                missing.append(f"{dict(SECTIONS)[sid]}: {exc}")
        if kind == "ensemble" and "snapshot" in sections:
            sections["snapshot"]["text"] = (f"realization {runs[0].name}: "
                                            + sections["snapshot"].get("text", ""))
    if not (target / "analysis").is_dir():
        missing.append(f"the analysis (w(γ), profiles, density, strains): {target / 'analysis'}"
                       " does not exist (`splitbottom analyze` writes it)")
    return sections, missing


def _ensemble_texts(sections: dict, own: dict, n: int) -> None:
    if "widths" in sections:
        sections["widths"]["text"] = f"pooled over {n} realizations (errors of the pooling)"
    if own.get("profiles", {}).get("images"):
        sections["profiles"]["text"] = (f"pooled over {n} realizations: the profiles whose erf "
                                        "fits give the widths above")
    if own.get("density", {}).get("images"):
        sections["density"]["text"] = (f"zone centre, mean over {n} realizations frame by "
                                       "frame (error bars: standard error; band: their range)")
    if own.get("strains", {}).get("tables"):
        sections["strains"]["text"] = (
            f"relaxation fits x(γ) = x_∞ + (x_0 − x_∞) exp(−γ/γ_c) of the pooled w(γ) and of "
            f"the density averaged over {n} realizations, weighted by the ensemble errors; "
            "values ± their fit errors, rounded to them")


def write_html_report(target, out_dir, field_options=None, calibration=None) -> Path:
    """Write ``out_dir/index.html`` for a run, an ensemble, a calibration or a claims
    directory.

    Parameters
    ----------
    target : path-like
        A run directory (``run.json``), an ensemble directory (``ensemble.json``) or a
        calibration output directory (``calibration.json``, ``splitbottom calibrate -o``):
        that gets a calibration report (result, profile intervals, χ² profile, corner plot
        when present); or a claims directory (``claims.json``, ``splitbottom claims -o``):
        its table, figures and materials (:mod:`analysis.report.claims`).
    out_dir : path-like
        Created if missing.
    field_options : analysis.fields.FieldOptions, optional
        Coarse graining of the fields (an ensemble's are pooled over its completed
        realizations); default the kernel's defaults on a :data:`MAP_SPACING` grid.
    calibration : path-like, optional
        A calibration directory (``calibration.json``) of this run or ensemble: its model,
        intervals and profile are added.

    Returns
    -------
    pathlib.Path
        The ``index.html`` written.

    Notes
    -----
    The page shows the target's analysis as it is; :func:`analysis.pipelines.products.report`
    analyses a run or an ensemble first when its analysis is missing or stale.  Sections
    without content are left out; what could not be shown is listed under the contents.
    """
    target, out = Path(target), Path(out_dir)
    kind = _kind(target)
    sections, missing = {"provenance": _provenance(target, kind)}, []
    if kind in ("run", "ensemble"):
        dem, missing = _dem_sections(target, kind, field_options)
        sections.update(dem)
    if kind == "claims":
        sections.update(claims_sections(target, _png, _table))
    cal = target if kind == "calibration" else calibration
    if cal is not None:
        sections.update(calibration_sections(Path(cal), _png))
    shown = [{"id": sid, "title": title, "images": [], "tables": [], "pre": "", "text": "",
              "notes": [], **sections[sid]} for sid, title in SECTIONS if sid in sections]
    shown = [s for s in shown if s["images"] or s["tables"] or s["pre"] or s["notes"]]
    env = Environment(loader=PackageLoader("analysis.report", "templates"),
                      autoescape=select_autoescape(["html", "j2"]))
    page = env.get_template("index.html.j2").render(
        title=f"{target.name} ({kind})", kind=kind, target=str(target), missing=missing,
        written=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"), sections=shown)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "index.html"
    atomic_write_text(path, page)
    return path
