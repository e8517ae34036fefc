"""The files of a γ-resolved field series (``splitbottom fields TARGET -o DIR --gamma-windows``).

:func:`write_field_series` writes, beside the time average's ``fields.*``:

``fields_series.npz``
    ``y`` (or ``r``), ``z`` [m] (the grid), ``gamma_lo``, ``gamma_hi``, ``gamma`` (window
    edges and centres), ``n_samples``, ``n_contact_frames`` (W,), and each field of
    ``fields.npz`` with the window axis first (the names of :mod:`analysis.fields.names`):
    ``packing``, ``velocity_x`` or ``angular_velocity``, ``rate_y`` or ``rate_r``,
    ``rate_z``, ``shear_rate``, ``bulk`` (W, na, nz); with a stress also ``pressure``,
    ``shear_stress``, ``mu`` (W, na, nz) and ``sigma`` (W, 3, 3, na, nz).
``fields_series.csv``
    One row per window and grid point: ``window``, ``gamma_lo [1]``, ``gamma_hi [1]``,
    ``gamma [1]``, the columns of ``fields.csv``.
``zone_series.csv``
    The zone-centre table (:attr:`analysis.fields.windows.FieldSeries.zone`).
``fields_series.pvd`` and ``fields_series/window_NNN.vtr``
    The windows as ParaView rectilinear grids (the arrays of ``fields.vtr``,
    :func:`analysis.export.fields_grid`), the ``.pvd``'s time the window centre γ; each
    ``.vtr`` carries ``gamma_lo``, ``gamma_hi`` and ``n_samples`` as field data, and the
    units and provenance of :func:`analysis.export_parts.stamp`.
``fields_series.png``
    The zone-centre φ, shear rate and μ against γ.
``fields_series.json``
    The windows, their samples per realization, the zone centre.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from analysis.export import fields_grid, write_pvd
from analysis.export_parts import stamp
from analysis.fields.names import STRESS_FIELDS, csv_column
from analysis.fields.windows import FieldSeries, windows_summary
from splitbase.files import atomic_save, atomic_write_text

__all__ = ["series_plot", "write_field_series"]

#: (zone table column, axis label) of the plot's panels
_PANELS = (("phi [1]", "φ at the zone centre"), ("shear_rate [1/s]", "|γ̇| [1/s]"),
           ("mu [1]", "μ = τ/p"))


def series_plot(series: FieldSeries) -> Figure:
    """The zone-centre φ, shear rate and (with a stress) μ against the window centres γ,
    with jackknife error bars over the realizations when there are at least two."""
    t = series.zone
    panels = [p for p in _PANELS if np.isfinite(t[p[0]]).any()]
    fig = Figure(figsize=(4.0 * max(len(panels), 1), 3.4))
    axes = fig.subplots(1, max(len(panels), 1), squeeze=False)[0]
    half = 0.5 * (t["gamma_hi [1]"] - t["gamma_lo [1]"])
    for ax, (col, label) in zip(axes, panels, strict=False):
        name, unit = col.split(" ")
        err = t[f"{name}_err {unit}"].to_numpy(float)
        ax.errorbar(t["gamma [1]"], t[col], xerr=half,
                    yerr=err if np.isfinite(err).any() else None, fmt="o", ms=3, lw=0.8)
        g = t["gamma [1]"].to_numpy(float)
        if g.min() > 0 and g.max() > 100 * g.min():  # a transient over decades of γ
            ax.set_xscale("log")
        ax.set_xlabel("γ (window centre; bars: window)")
        ax.set_ylabel(label)
    n = series.n_realizations
    fig.suptitle(f"zone centre against γ, {len(t)} windows, "
                 f"{'one run' if n == 1 else f'{n} realizations pooled'}", fontsize=9)
    fig.tight_layout()
    return fig


def _long_table(series: FieldSeries) -> pd.DataFrame:
    parts = []
    for k, rf in enumerate(series.windows):
        df = rf.fields.to_frame()
        if rf.stress is not None:
            for name in STRESS_FIELDS:
                df[csv_column(name)] = getattr(rf.stress, name).ravel()
        df[csv_column("bulk")] = series.total.bulk().ravel()
        head = pd.DataFrame({"window": k, "gamma_lo [1]": series.edges[k],
                             "gamma_hi [1]": series.edges[k + 1],
                             "gamma [1]": series.gamma[k]}, index=df.index)
        parts.append(pd.concat([head, df], axis=1))
    return pd.concat(parts, ignore_index=True)


def _arrays(series: FieldSeries) -> dict:
    f0 = series.total.fields
    out = {f0.a_name: f0.a, "z": f0.z, "gamma_lo": series.edges[:-1],
           "gamma_hi": series.edges[1:], "gamma": series.gamma,
           "n_samples": series.n_samples.sum(0), "n_contact_frames": series.n_contacts.sum(0)}
    for name in f0.NAMES:
        out[f0.file_name(name)] = np.stack([getattr(rf.fields, name) for rf in series.windows])
    out["bulk"] = np.stack([series.total.bulk()] * len(series.windows))
    if series.total.stress is not None:
        for name in (*STRESS_FIELDS, "sigma"):
            out[name] = np.stack([getattr(rf.stress, name) for rf in series.windows])
    return out


def _case_hash(series: FieldSeries) -> str | None:
    """``case.hash`` of the run's ``run.json`` (an ensemble's first realization's)."""
    runs = series.total.source.get("realizations") or [series.target]
    try:
        return json.loads((Path(runs[0]) / "run.json").read_text())["case"]["hash"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _save(mesh, path: Path) -> None:
    """``mesh.save(path)`` atomically (:func:`splitbase.files.atomic_save`)."""
    atomic_save(path, mesh.save)


def write_field_series(series: FieldSeries, out_dir) -> list[Path]:
    """Write the series' files (the module docstring lists them) into ``out_dir``.

    Parameters
    ----------
    series : FieldSeries
        :func:`analysis.fields.windows.field_series`.
    out_dir : path-like
        Created if missing.

    Returns
    -------
    list of pathlib.Path
    """
    out = Path(out_dir)
    vtr_dir = out / "fields_series"
    vtr_dir.mkdir(parents=True, exist_ok=True)
    paths = [out / n for n in ("fields_series.npz", "fields_series.csv", "zone_series.csv",
                               "fields_series.png", "fields_series.json")]
    np.savez_compressed(paths[0], **_arrays(series))
    atomic_write_text(paths[1], _long_table(series).to_csv(index=False))
    atomic_write_text(paths[2], series.zone.to_csv(index=False))
    series_plot(series).savefig(paths[3], dpi=110)
    info = windows_summary(series)
    info["realizations"] = series.total.source.get("realizations")
    atomic_write_text(paths[4], json.dumps(info, indent=2, default=str) + "\n")
    width = len(str(max(len(series.windows) - 1, 0)))
    entries = []
    dumps = series.total.source.get("dumps")
    source = ";".join(dumps) if isinstance(dumps, list) else str(dumps)
    for k, rf in enumerate(series.windows):
        grid = fields_grid(rf.fields, rf.stress)
        grid.field_data["gamma_lo"] = [float(series.edges[k])]
        grid.field_data["gamma_hi"] = [float(series.edges[k + 1])]
        grid.field_data["n_samples"] = [int(series.n_samples[:, k].sum())]
        stamp(grid, source, _case_hash(series))  # units and provenance, as fields.vtr
        name = f"window_{k:0{max(width, 3)}d}.vtr"
        _save(grid, vtr_dir / name)
        paths.append(vtr_dir / name)
        entries.append((float(series.gamma[k]), f"fields_series/{name}"))
    paths.append(write_pvd(out / "fields_series.pvd", entries))
    return paths
