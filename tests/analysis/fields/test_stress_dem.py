"""The contact dump of a real tiny LIGGGHTS run gives a physical stress field."""

import glob

import numpy as np
import pytest

import analysis
from analysis.fields import (
    FieldOptions,
    Grid,
    Kernel,
    compute_fields,
    contact_stress,
    contacts_of_frame,
)
from analysis.io.rundir import find_inputs
from analysis.observables.cell import CellParams
from dem_cases.case import Case
from dem_cases.runner import run_case

pytestmark = [pytest.mark.dem, pytest.mark.slow]


def test_contact_dump_gives_a_lithostatic_pressure(tmp_path, liggghts_bin):
    d = Case.from_preset("tiny_spheres_straight").to_dict()
    d["output"]["dumps"] = ["bulk", "contacts"]
    d["protocol"]["shear_displacement"] = "2 d"
    case = Case.from_dict(d)
    run = tmp_path / "run"
    res = run_case(case, run, use_cache=False, binary=liggghts_bin)
    assert res.status == "completed"
    contacts = sorted(glob.glob(str(run / "dumps" / "shear_contacts.*.txt")))
    assert len(contacts) >= 3
    dumps, meta, _ = find_inputs(run)
    cell = CellParams.from_mapping(meta)
    traj = analysis.read(dumps)
    fields = compute_fields(traj, cell, FieldOptions(width=1.0, spacing=0.5))
    g = fields.a[1] - fields.a[0], fields.z[1] - fields.z[0]
    grid = Grid(fields.a[0] - g[0] / 2, g[0], fields.a.size, fields.z[0] - g[1] / 2, g[1],
                fields.z.size)
    local = analysis.read(contacts, format="local")
    frame0 = traj[0]
    length = frame0.box[0, 1] - frame0.box[0, 0]
    flowing = frame0["id"][np.isin(frame0["type"], cell.types)]
    st = contact_stress([contacts_of_frame(f, ids=flowing) for f in local], grid,
                        Kernel("gaussian", cell.d), length=length)
    assert st.n_samples == len(local)
    # bulk: away from the side walls, the base and the surface
    ia = (fields.a > fields.a[0] + 3 * cell.d) & (fields.a < fields.a[-1] - 3 * cell.d)
    z_top = fields.z[-1]
    for zd in (1.5, 2.5):
        iz = np.argmin(np.abs(fields.z - (fields.z[0] + zd * cell.d)))
        phi = float(np.nanmean(fields.packing[ia, iz:].mean()))
        litho = 2500.0 * 9.81 * phi * (z_top - fields.z[iz])
        szz = float(np.mean(st.sigma[2, 2, ia, iz]))
        assert 0.3 * litho < szz < 1.5 * litho, (zd, szz, litho)
    bulk = st.pressure[ia][:, (fields.z > fields.z[0] + cell.d) & (fields.z < z_top - 2 * cell.d)]
    assert (bulk > 0).all()
    mu = st.mu[ia][:, (fields.z > fields.z[0] + cell.d) & (fields.z < z_top - 2 * cell.d)]
    assert 0.02 < np.nanmedian(mu) < 1.0
