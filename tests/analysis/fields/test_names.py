"""One name per field in every file (:mod:`analysis.fields.names`): the keys of
``fields.npz``, the columns of ``fields.csv`` (``name [unit]``) and the arrays of
``fields.vtr`` are the same names, for the straight cell (a real run) and the cylinder; files
written under the names used before 2026-12-25 read back under the current ones, and a file
that is no fields file is refused naming the file and the field."""

import json
import re

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main
from analysis.fields import Grid, Kernel, fields_from_samples
from analysis.fields.names import FIELDS, csv_column, field_name, read_fields_file, units_of
from tests.support.datafiles import CONTACTS_RUN

UNIT = re.compile(r"(?P<name>\w+) \[(?P<unit>[^\]]+)\]")


def _csv_names(df: pd.DataFrame) -> dict[str, str]:
    """``{name: unit}`` of the CSV's columns, every one ``name [unit]``."""
    out = {}
    for col in df.columns:
        m = UNIT.fullmatch(col)
        assert m, col
        out[m["name"]] = m["unit"]
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("names")
    assert main(["fields", CONTACTS_RUN, "-o", str(out / "f"), "--spacing", "0.5",
                 "--no-progress"]) == 0
    assert main(["export", CONTACTS_RUN, "-o", str(out / "e"), "--no-progress"]) == 0
    return out


def test_npz_csv_and_vtr_name_every_field_alike_with_one_unit(written):
    pv = pytest.importorskip("pyvista")
    npz = set(np.load(written / "f" / "fields.npz").files)
    csv = _csv_names(pd.read_csv(written / "f" / "fields.csv"))
    vtr = pv.read(written / "e" / "fields.vtr")
    arrays = set(vtr.point_data)
    assert set(csv) == npz - {"sigma"}  # σ, a tensor, is in the NPZ and the .vtr only
    assert arrays == npz - {"y", "z", "bulk"}  # the .vtr's points are the grid
    assert {"velocity_x", "rate_y", "pressure", "shear_stress", "mu"} <= arrays
    assert "velocity" not in npz | arrays  # the grains' 3-vector only
    vtr_units = dict(UNIT.fullmatch(str(u)).groups() for u in vtr.field_data["units"])
    info = json.loads((written / "f" / "fields.json").read_text())["units"]
    for name, unit in csv.items():
        assert unit == info[name] == (FIELDS[name][0] if name in FIELDS else "m"), name
        if name in arrays:
            assert vtr_units[name] == unit, name
    assert set(info) == npz


def test_the_cylinder_names_its_velocity_and_first_rate_by_r():
    rng = np.random.default_rng(0)
    r, z = rng.uniform(1.0, 9.0, 400), rng.uniform(0.0, 4.0, 400)
    f = fields_from_samples([(r, z, np.full(r.size, 0.1), 0.5 / r)],
                            Grid(0.0, 1.0, 10, 0.0, 1.0, 5), Kernel("gaussian", 1.0),
                            "cylinder")
    names = ["r", "z", "packing", "angular_velocity", "rate_r", "rate_z", "shear_rate"]
    assert list(f.arrays()) == names
    assert list(f.to_frame().columns) == [csv_column(n) for n in names]
    assert csv_column("angular_velocity") == "angular_velocity [rad/s]"
    assert units_of(names)["angular_velocity"] == "rad/s"
    with pytest.raises(ValueError, match="expected 'straight' or 'cylinder'"):
        field_name("velocity", "annulus")


OLD_CSV = {"packing [1]": "packing", "velocity_x [m/s]": "velocity", "rate_y [1/s]": "rate_a",
           "rate_z [1/s]": "rate_z", "shear_rate [1/s]": "shear_rate",
           "pressure [Pa]": "p [Pa]", "shear_stress [Pa]": "tau [Pa]", "mu [1]": "mu",
           "bulk [1]": "bulk"}


def test_files_of_the_names_before_the_change_read_under_the_current_ones(written, tmp_path):
    """The CSV and NPZ as written before 2026-12-25 (the same numbers, the old names)."""
    new_csv = pd.read_csv(written / "f" / "fields.csv")
    new_csv.rename(columns=OLD_CSV).to_csv(tmp_path / "fields.csv", index=False)
    pd.testing.assert_frame_equal(read_fields_file(tmp_path / "fields.csv"), new_csv)
    with np.load(written / "f" / "fields.npz") as z:
        new = {k: z[k] for k in z.files}
    old = {{"y": "a", "velocity_x": "velocity", "rate_y": "rate_a"}.get(k, k): v
           for k, v in new.items()}
    np.savez(tmp_path / "fields.npz", **old)
    with pytest.raises(ValueError, match=r"fields\.npz: field 'a' .*fields\.json"):
        read_fields_file(tmp_path / "fields.npz")  # which axis 'a' is: in fields.json
    (tmp_path / "fields.json").write_text(json.dumps({"geometry": "straight"}))
    back = read_fields_file(tmp_path / "fields.npz")
    assert set(back) == set(new)
    for k in new:
        np.testing.assert_array_equal(back[k], new[k])
    assert set(read_fields_file(written / "f" / "fields.npz")) == set(new)  # current: as is


def test_a_file_that_is_no_fields_file_is_refused_naming_file_and_field(tmp_path):
    bad = tmp_path / "fields.csv"
    pd.DataFrame({"y [m]": [0.0], "z [m]": [0.0], "speed": [1.0]}).to_csv(bad, index=False)
    with pytest.raises(ValueError, match=r"fields\.csv: column 'speed' is no field"):
        read_fields_file(bad)
    pd.DataFrame({"x": [0.0], "packing": [0.6]}).to_csv(bad, index=False)
    with pytest.raises(ValueError, match=r"fields\.csv: no column 'y \[m\]' or 'r \[m\]'"):
        read_fields_file(bad)
    with pytest.raises(ValueError, match=r"fields\.txt: expected a fields file"):
        read_fields_file(tmp_path / "fields.txt")
