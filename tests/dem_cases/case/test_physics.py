"""Case: timestep, dt refusal, hashes, round trips, stages, presets (no LIGGGHTS)."""

from __future__ import annotations

import copy
import json
import math

import pytest
from case_helpers import BASE, CYL, GOLDEN, with_

from dem_cases.case import Case, CaseError, list_presets
from dem_cases.presets import preset_path
from dem_cases.render import stages


def reference_rayleigh(r, rho, E, nu):
    G = E / (2 * (1 + nu))
    return math.pi * r * math.sqrt(rho / G) / (0.1631 * nu + 0.8766)


def test_timestep_is_documented_fraction_of_rayleigh_and_hertz():
    c = Case.from_dict(BASE)
    t_r = reference_rayleigh(0.001, 2500.0, 5e6, 0.45)
    assert math.isclose(c.rayleigh_time, t_r, rel_tol=1e-12)
    assert c.hertz_time > 0
    assert math.isclose(c.timestep, min(0.1 * t_r, 0.04 * c.hertz_time), rel_tol=5e-3)
    assert c.timestep <= c.timestep_limit


def test_timestep_uses_the_smallest_sphere():
    mono = Case.from_dict(BASE)
    poly = Case.from_dict(with_(BASE, "grains.polydispersity", 0.2))
    r_min = min(k.diameter for k in poly.size_classes) / 2
    assert r_min < 0.001
    assert math.isclose(poly.rayleigh_time, reference_rayleigh(r_min, 2500, 5e6, 0.45))
    assert poly.timestep < mono.timestep


def test_user_dt_beyond_limit_refused_with_limit_in_message():
    c = Case.from_dict(BASE)
    limit = c.timestep_limit
    with pytest.raises(CaseError) as info:
        Case.from_dict(with_(BASE, "protocol.dt", 1.01 * limit))
    msg = str(info.value)
    assert "protocol.dt" in msg and f"{limit:.4g}" in msg and "Rayleigh" in msg
    ok = Case.from_dict(with_(BASE, "protocol.dt", 0.99 * limit))
    assert ok.timestep == 0.99 * limit


def test_hash_is_12_hex_and_stable():
    c = Case.from_dict(BASE)
    h = c.hash()
    assert len(h) == 12 and int(h, 16) >= 0
    assert len(c.packing_hash()) == 12
    # key order, name and description do not matter
    shuffled = {k: BASE[k] for k in reversed(list(BASE))}
    shuffled = copy.deepcopy(shuffled)
    shuffled["geometry"] = dict(reversed(list(shuffled["geometry"].items())))
    shuffled["name"] = "other"
    shuffled["description"] = "words"
    assert Case.from_dict(shuffled).hash() == h
    # a default written out explicitly is the same case
    assert Case.from_dict(with_(BASE, "material.friction", 0.5)).hash() == h


def test_golden_hashes_of_presets():
    """Pinned hashes: a change means every cached packing / run directory is invalidated."""
    golden = json.loads((GOLDEN / "hashes.json").read_text())
    for name, (h, ph) in golden.items():
        c = Case.from_preset(name)
        assert (c.hash(), c.packing_hash()) == (h, ph), name


@pytest.mark.parametrize(("field", "value", "packing_changes"), [
    ("protocol.speed", 0.03, False),
    ("protocol.shear_displacement", "8 d", False),
    ("output.dumps", ["bulk"], False),
    ("output.restart_every", 5000, False),
    ("seed", 8, True),
    ("material.friction", 0.4, True),
    ("geometry.width", "16 d", True),
    ("protocol.settle_ke", 1e-5, True),
    ("grains.diameter", 0.0021, True),
])
def test_packing_hash_depends_only_on_the_packing(field, value, packing_changes):
    a = Case.from_dict(BASE)
    b = Case.from_dict(with_(BASE, field, value))
    assert a.hash() != b.hash()
    assert (a.packing_hash() != b.packing_hash()) is packing_changes


def test_split_radius_does_not_change_the_packing():
    a = Case.from_dict(CYL)
    b = Case.from_dict(with_(CYL, "geometry.split_radius", "4 d"))
    assert a.hash() != b.hash() and a.packing_hash() == b.packing_hash()


@pytest.mark.parametrize("name", [p.name for p in list_presets()])
def test_toml_round_trip(tmp_path, name):
    c = Case.from_preset(name)
    back = Case.from_toml(c.to_toml(tmp_path / "c.toml"))
    assert back == c and back.hash() == c.hash()
    json.dumps(c.summary())


def test_invalid_toml_is_case_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[geometry\nkind = 1")
    with pytest.raises(CaseError, match="not valid TOML"):
        Case.from_toml(p)


def test_unknown_preset_lists_known():
    with pytest.raises(ValueError, match="tiny_spheres_straight"):
        preset_path("nope")


def test_inertial_number_formula_and_scaling():
    c = Case.from_dict(BASE)
    d, h = 0.002, 0.010
    w = 0.8 * d ** (1 / 3) * h ** (2 / 3)
    rate = 0.02 / (math.sqrt(2 * math.pi) * w)
    expected = rate * d / math.sqrt(0.6 * 9.81 * h)
    assert math.isclose(c.inertial_number, expected, rel_tol=1e-12)
    fast = Case.from_dict(with_(BASE, "protocol.speed", 0.04))
    assert math.isclose(fast.inertial_number, 2 * c.inertial_number)
    cyl = Case.from_dict(CYL)
    assert math.isclose(cyl.drive_speed, 2.0 * 0.010)


def test_stages_and_dump_cadence():
    c = Case.from_dict(BASE)
    specs = stages(c)
    assert [s.name for s in specs] == ["settle", "shear"]
    assert specs[0].steps is None
    shear = specs[1]
    assert shear.steps % c.dump_every == 0
    # frames every profile_every = 0.5 d of slider displacement (to one step)
    assert abs(c.dump_every * 0.02 * c.timestep - 0.001) <= 0.02 * c.timestep
    # the stage reaches the target displacement, overshooting by less than one frame
    moved = shear.steps * 0.02 * c.timestep
    assert 0.008 <= moved < 0.008 + c.dump_every * 0.02 * c.timestep
    rev = Case.from_dict({**BASE, "protocol": {**BASE["protocol"], "reverse": True}})
    specs = stages(rev)
    assert [s.name for s in specs] == ["settle", "shear", "reverse"]
    assert specs[2].first_step == specs[1].end_step and specs[2].steps == specs[1].steps


def test_profile_every_strain_and_shear_strain():
    d = with_(BASE, "protocol.shear_displacement", ...)
    d["protocol"]["shear_strain"] = 1.0
    d["output"]["profile_every_strain"] = 0.1
    c = Case.from_dict(d)
    w = c.zone_width_estimate
    assert math.isclose(c.shear_displacement, 2 * w / math.erf(1 / math.sqrt(2)))
    assert math.isclose(c.dump_every * c.drive_speed * c.timestep,
                        0.1 * c.shear_displacement, rel_tol=1e-3)


def test_settle_schedule():
    c = Case.from_dict(BASE)
    assert c.settle_min_steps % c.settle_check_steps == 0
    assert c.settle_max_steps > c.settle_min_steps
    fall = math.sqrt(2 * (c.insert_top - c.base_height) / 9.81)
    assert c.settle_min_steps * c.timestep >= 1.5 * fall
    assert math.isclose(c.settle_ke_threshold, 1e-4 * c.grain_mass * 9.81 * 0.002)


def test_grain_count_from_fill_height():
    c = Case.from_dict(BASE)
    expected = 0.6 * 0.012 * 0.028 * 0.010 / (math.pi / 6 * 0.002**3)
    assert c.n_grains == round(expected)


def test_presets_listed_with_size_and_runtime():
    infos = {p.name: p for p in list_presets()}
    tiny = [n for n in infos if n.startswith("tiny_")]
    assert sorted(tiny) == ["tiny_rods_cylinder", "tiny_rods_straight",
                            "tiny_rods_straight_reversal", "tiny_spheres_cylinder",
                            "tiny_spheres_straight", "tiny_spheres_straight_reversal"]
    for n in tiny:
        assert 100 <= infos[n].n_grains <= 800, (n, infos[n].n_grains)
    for info in infos.values():
        assert info.description
        assert info.expected_runtime_s is not None and info.expected_runtime_s > 0, info.name
