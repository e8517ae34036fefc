"""A run whose only dump is the surface dump writes no packing fraction.

The surface dump of the shear template (``dump_modify thresh z > ${zcut}``, ``zcut`` = the
top grain centre at the stage start minus ``output.surface_depth``) holds only the grains
near the top, so a packing fraction computed from it lacks the grains below and comes out
far too small (0.02-0.04 for the deep ensembles instead of ~0.6).  The surface run here is
the real tiny run of ``tests/data/contacts_run`` with its grains dump thresholded the way
LIGGGHTS thresholds it (every frame at the zcut of frame 0, the flowing grains only).
"""

from __future__ import annotations

import gzip
import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.io.rundir import is_surface_dump_name, read_run_json
from analysis.pipelines.analyze import analyze_dumps, analyze_run
from tests.support.datafiles import CONTACTS_RUN

DEPTH = 0.003  # m: a surface dump of the top 1.5 d of the 5 d deep bed


def _threshold(lines: list[str], zcut: float) -> list[str]:
    """A dump frame's text with only the type-1 rows whose z exceeds ``zcut``."""
    head = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    cols = lines[head].split()[2:]
    iz, it = cols.index("z"), cols.index("type")
    rows = [ln for ln in lines[head + 1:] if ln.strip()
            and ln.split()[it] == "1" and float(ln.split()[iz]) > zcut]
    out = list(lines[:head + 1]) + rows
    out[out.index("ITEM: NUMBER OF ATOMS") + 1] = str(len(rows))
    return out


def _surface_run(tmp_path: Path) -> Path:
    """``contacts_run`` as a run with only a ``shear_surface`` dump."""
    src = Path(CONTACTS_RUN)
    run = tmp_path / "surface_run"
    (run / "dumps").mkdir(parents=True)
    shutil.copy(src / "case.toml", run)
    meta = json.loads((src / "run.json").read_text())
    files = sorted((src / "dumps").glob("shear_grains.*.txt.gz"),
                   key=lambda p: int(p.name.split(".")[1]))
    frames = [gzip.open(p, "rt").read().splitlines() for p in files]
    first = _threshold(frames[0], -np.inf)
    zcol = first[8].split()[2:].index("z")
    zcut = max(float(ln.split()[zcol]) for ln in first[9:]) - DEPTH
    for p, lines in zip(files, frames, strict=True):
        step = p.name.split(".")[1]
        text = "\n".join(_threshold(lines, zcut)) + "\n"
        (run / "dumps" / f"shear_surface.{step}.txt").write_text(text)
    meta["dumps"] = {"shear_surface": "dumps/shear_surface.*.txt"}
    meta["frames"] = {"shear_surface": meta["frames"]["shear_grains"]}
    (run / "run.json").write_text(json.dumps(meta))
    return run


def test_a_surface_dump_gives_no_packing_fraction_and_says_why(tmp_path, caplog):
    grains = tmp_path / "grains_run"
    shutil.copytree(CONTACTS_RUN, grains)
    surface = _surface_run(tmp_path)
    n_all = int(gzip.open(next((grains / "dumps").glob("shear_grains.0.*")), "rt")
                .read().splitlines()[3])
    n_top = int((surface / "dumps" / "shear_surface.0.txt").read_text().splitlines()[3])
    assert 0 < n_top < 0.5 * n_all  # the surface frames hold a minority of the grains

    with caplog.at_level(logging.WARNING, logger="analysis.observables.series"):
        an_grains = analyze_run(grains, out=tmp_path / "an_grains")
        assert not [r for r in caplog.records if "surface dump" in r.message]
        an_surface = analyze_run(surface, out=tmp_path / "an_surface")
    said = [r.getMessage() for r in caplog.records if "surface dump" in r.getMessage()]
    assert len(said) == 1 and str(surface) in said[0] and "grains dump" in said[0]

    # the grains dump: a dense packing in the zone centre and in the bulk
    phi = pd.read_csv(an_grains / "density.csv")["phi_zone [1]"].to_numpy()
    assert np.all((phi > 0.5) & (phi < 0.7)), phi
    # the surface dump: no φ at all (a φ from it would be far below 0.5), in every table
    den = pd.read_csv(an_surface / "density.csv")
    assert len(den) == len(phi) and den["phi_zone [1]"].isna().all()
    for name in ("density_profiles.csv", "density_height.csv"):
        t = pd.read_csv(an_surface / name)
        assert t.filter(like="phi [1]").isna().all().all(), name
    relax = pd.read_csv(an_surface / "relaxation.csv").set_index("quantity")
    assert not relax.loc["phi_zone [1]", "ok"] and relax.loc["phi_zone [1]", "n_points"] == 0
    summary = json.loads((an_surface / "summary.json").read_text())
    assert summary["relaxation"]["phi_zone [1]"]["gamma_c"] is None or np.isnan(
        summary["relaxation"]["phi_zone [1]"]["gamma_c"])
    # the widths come from the surface layer, which the surface dump holds (nearly) in full:
    # the same fits fail, and the others agree within their quoted error
    wg, ws = (pd.read_csv(a / "widths.csv") for a in (an_grains, an_surface))
    assert np.array_equal(wg["surface: w"].isna(), ws["surface: w"].isna())
    ok = wg["surface: w"].notna()
    assert ok.sum() >= 2
    assert np.all(np.abs(ws["surface: w"] - wg["surface: w"])[ok] < wg["surface: w_err"][ok])


def test_surface_dumps_given_by_name_give_no_packing_fraction(tmp_path, caplog):
    surface = _surface_run(tmp_path)
    meta = read_run_json(surface)
    cell = {"geometry": "straight", "d": 0.002, "timestep": meta["timestep"], "speed": 0.02,
            "z_bottom": 0.0023}
    pattern = str(surface / "dumps" / "shear_surface.*.txt")  # no run.json beside them
    with caplog.at_level(logging.WARNING, logger="analysis.observables.series"):
        res = analyze_dumps(pattern, tmp_path / "by_name", cell=cell)
    assert not res.params.complete_dump
    assert pd.read_csv(res.out / "density.csv")["phi_zone [1]"].isna().all()
    assert sum("surface dump" in r.getMessage() for r in caplog.records) == 1
    # the user may say the frames are complete (then φ is computed, here of the top only)
    res = analyze_dumps(pattern, tmp_path / "forced", cell=cell | {"complete_dump": True})
    phi = pd.read_csv(res.out / "density.csv")["phi_zone [1]"].to_numpy()
    assert res.params.complete_dump and np.all(np.isfinite(phi)) and np.all(phi < 0.5)
    names = ("shear_surface.*.txt", "reverse_surface.100.txt", "surface.dump", "dump.surface")
    assert all(is_surface_dump_name(n) for n in names)
    assert not any(is_surface_dump_name(n) for n in ("shear_grains.*.txt", "dump.surfaces",
                                                      "subsurface.txt"))
