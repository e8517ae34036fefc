"""Coarse-grained fields of a real tiny cylindrical LIGGGHTS run (the θ-average path)."""

import numpy as np
import pytest

import analysis
from analysis.fields import FieldOptions, compute_fields, zone_width_profile
from analysis.io.rundir import find_inputs
from analysis.observables.cell import CellParams
from dem_cases.case import Case
from dem_cases.runner import run_case

pytestmark = [pytest.mark.dem, pytest.mark.slow]


def test_cylinder_fields_show_the_split(tmp_path, liggghts_bin):
    d = Case.from_preset("tiny_spheres_cylinder").to_dict()
    d["output"]["dumps"] = ["bulk"]
    d["protocol"].update(reverse=False, shear_displacement="2 d")
    d["protocol"].pop("reverse_displacement")
    run = tmp_path / "run"
    assert run_case(Case.from_dict(d), run, use_cache=False, binary=liggghts_bin).status \
        == "completed"
    dumps, meta, _ = find_inputs(run)
    cell = CellParams.from_mapping(meta)
    assert meta["geometry"]["angular_velocity"] == d["protocol"]["angular_velocity"]
    assert cell.angular_velocity == d["protocol"]["angular_velocity"]  # one name throughout
    f = compute_fields(analysis.read(dumps), cell, FieldOptions(width=0.75, spacing=0.5))
    dd, omega = cell.d, cell.angular_velocity
    rs = 5.5 * dd
    # the θ-average (1/(2π r)) leaves no trend with r: the column content is the same at
    # r ≈ 3 d and r ≈ 6 d (the bed is only 2.5 d deep, so φ itself is diluted by the kernel
    # reaching past the base and the surface)
    column = np.nansum(f.packing, axis=1)
    near, far = (np.mean(column[(f.a > lo * dd) & (f.a < (lo + 1) * dd)]) for lo in (2.5, 5.5))
    assert far == pytest.approx(near, rel=0.15)
    # and the grains' volume is in the field, less what the kernel spreads past the grid
    frame = analysis.read(dumps)[0]
    flowing = np.isin(frame["type"], cell.types)
    total = (4 / 3 * np.pi * frame["radius"][flowing] ** 3).sum()
    cg = np.nansum(f.packing * 2 * np.pi * f.a[:, None]) * (f.a[1] - f.a[0]) * (f.z[1] - f.z[0])
    assert 0.6 * total < cg <= 1.0001 * total
    # the bottom layer: one side of the split turns with the disk, the other does not
    low = np.argmin(np.abs(f.z - (f.z[0] + 1.0 * dd)))
    D = f.velocity[:, low] / omega
    inner = np.nanmean(D[(f.a > 1.5 * dd) & (f.a < rs - 1.5 * dd)])
    outer = np.nanmean(D[(f.a > rs + 1.0 * dd) & (f.a < 7.5 * dd)])
    assert abs(outer - inner) > 0.5, (inner, outer)
    # the shear is where the split is
    rate = f.shear_rate[:, low]
    r_peak = f.a[np.nanargmax(np.where(np.isfinite(rate) & (f.a > dd), rate, -1))]
    assert abs(r_peak - rs) < 2 * dd
    table = zone_width_profile(f, omega)
    assert table["ok"].any()
    good = table[table["ok"]]
    assert ((good["y0 [m]"] > 2 * dd) & (good["y0 [m]"] < 8 * dd)).all()
