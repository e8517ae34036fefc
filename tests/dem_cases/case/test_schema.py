"""Case schema: every invalid field gives a CaseError naming it and what is allowed."""

from __future__ import annotations

import copy
import math

import pytest
from case_helpers import BASE, CYL, with_  # noqa: E402

from dem_cases.case import SCHEMA, Case, CaseError, parse_length


def test_base_cases_are_valid():
    assert Case.from_dict(BASE).n_grains > 10
    assert Case.from_dict(CYL).kind == "cylinder"


# (field, bad value, text that must appear in the message besides the field name)
INVALID = [
    ("name", "has space", "letters, digits"),
    ("name", ..., "letters, digits"),
    ("seed", 0, "[1, "),
    ("seed", 1.5, "an integer"),
    ("realizations", 0, "an integer in [1, 10000]"),
    ("realizations", 2.0, "an integer"),
    ("realizations", True, "an integer"),
    ("geometry.kind", "annulus", "'straight', 'cylinder'"),
    ("geometry.kind", ..., "required"),
    ("geometry.length", "3 d", ">= 4 d"),
    ("geometry.length", -1.0, "(0, inf]"),
    ("geometry.length", "40 furlongs", '"<x> d|mm|cm|m"'),
    ("geometry.length", ..., "required"),
    ("geometry.width", "5 d", ">= 6 d"),
    ("geometry.width", True, "a length"),
    ("geometry.fill_height", "1 d", ">= 2 d"),
    ("geometry.fill_height", ..., "required"),
    ("geometry.base_spacing", 1.5, "[0.5, 1]"),
    ("geometry.base_jitter", -0.1, "[0, 0.45]"),
    ("geometry.base_diameter", "3 d", "[0.5 d, 2 d]"),
    ("geometry.outer_radius", "8 d", "only for kind = 'cylinder'"),
    ("grains.shape", "cube", "'sphere', 'rod', 'clump'"),
    ("grains.diameter", 1.0, "[0.0001, 0.05]"),
    ("grains.diameter", "2 d", "a number"),
    ("grains.diameter", ..., "required"),
    ("grains.polydispersity", 0.5, "[0, 0.25]"),
    ("grains.size_classes", 1, "[2, 20]"),
    ("grains.aspect_ratio", 3.0, "only for shape = 'rod'"),
    ("grains.clump_spheres", 4, "only for shape = 'clump'"),
    ("material.youngs_modulus", 1e5, "[5e+06, 1e+09]"),
    ("material.youngs_modulus", 1e10, "hard_particles"),
    ("material.youngs_modulus", "soft", "a number"),
    ("material.poisson_ratio", 0.5000001, "(0, 0.5]"),
    ("material.poisson_ratio", 0.0, "(0, 0.5]"),
    ("material.restitution", 0.0, "[0.05, 1]"),
    ("material.friction", 2.5, "[0, 2]"),
    ("material.wall_friction", -0.1, "[0, 2]"),
    ("material.rolling_friction", 1.5, "[0, 1]"),
    ("material.density", 50.0, "[100, 20000]"),
    ("material.soft_particles", "yes", "true or false"),
    ("protocol.fill_fraction", 0.8, "[0.3, 0.74]"),
    ("protocol.insert_fraction", 0.5, "[0.02, 0.35]"),
    ("protocol.settle_ke", 0.0, "[1e-09, 1]"),
    ("protocol.settle_check", 5.0, "[0.0001, 1]"),
    ("protocol.settle_max_time", 0.0, "[0.01, 100]"),
    ("protocol.speed", 0.0, "(0, 1]"),
    ("protocol.speed", ..., "required"),
    ("protocol.angular_velocity", 1.0, "only for kind = 'cylinder'"),
    ("protocol.shear_displacement", ..., "give exactly one"),
    ("protocol.shear_strain", 2.0, "give exactly one"),
    ("protocol.reverse", 1, "true or false"),
    ("protocol.reverse_displacement", "2 d", "only with protocol.reverse = true"),
    ("protocol.dt", 1.0, "(0, 0.01]"),
    ("protocol.dt", 1e-3, "stable limit"),
    ("output.dumps", ["surface", "movie"], "'surface', 'bulk'"),
    ("output.dumps", [], "non-empty"),
    ("output.profile_every", "0 d", "(0, inf]"),
    ("output.profile_every_strain", 0.1, "at most one"),
    ("output.surface_depth", "x", "a length"),
    ("output.restart_every", 10, "[100, "),
    ("output.restart_every", 1000.0, "an integer"),
    ("output.thermo_every", 5, "[10, "),
]


@pytest.mark.parametrize(("field", "value", "expected"), INVALID,
                         ids=[f"{f}={v!r}" for f, v, _ in INVALID])
def test_invalid_field_names_field_and_allowed(field, value, expected):
    case = with_(BASE, field, value)
    if field == "output.profile_every_strain":
        case["output"]["profile_every"] = "1 d"
    with pytest.raises(CaseError) as info:
        Case.from_dict(case)
    msg = str(info.value)
    assert field in msg
    assert expected in msg, msg


CYL_INVALID = [
    ("geometry.outer_radius", "4 d", ">= 5 d"),
    ("geometry.split_radius", "7 d", "[2 d, outer_radius - 2 d]"),
    ("geometry.split_radius", "1 d", "[2 d, outer_radius - 2 d]"),
    ("geometry.length", "6 d", "only for kind = 'straight'"),
    ("protocol.angular_velocity", ..., "required"),
    ("protocol.angular_velocity", 100.0, "(0, 50]"),
    ("protocol.speed", 0.02, "only for kind = 'straight'"),
]


@pytest.mark.parametrize(("field", "value", "expected"), CYL_INVALID,
                         ids=[f"{f}={v!r}" for f, v, _ in CYL_INVALID])
def test_invalid_cylinder_fields(field, value, expected):
    with pytest.raises(CaseError) as info:
        Case.from_dict(with_(CYL, field, value))
    assert field in str(info.value)
    assert expected in str(info.value), str(info.value)


def test_case_error_is_value_error():
    assert issubclass(CaseError, ValueError)


@pytest.mark.parametrize("section", ["geometry", "grains", "material", "protocol", "output"])
def test_unknown_key_lists_allowed_ones(section):
    d = copy.deepcopy(BASE)
    d[section]["colour"] = "red"
    with pytest.raises(CaseError) as info:
        Case.from_dict(d)
    msg = str(info.value)
    assert "colour" in msg and f"[{section}]" in msg
    for key in SCHEMA[section]:
        assert key in msg


def test_unknown_top_level_key_and_missing_section():
    d = copy.deepcopy(BASE)
    d["geometri"] = {}
    with pytest.raises(CaseError, match="geometri.*allowed: .*geometry"):
        Case.from_dict(d)
    d = copy.deepcopy(BASE)
    del d["material"]
    with pytest.raises(CaseError, match=r"missing section \[material\]"):
        Case.from_dict(d)


def test_soft_and_hard_flags_widen_the_modulus_range():
    soft = with_(BASE, "material.youngs_modulus", 1e5)
    soft["material"]["soft_particles"] = True
    assert Case.from_dict(soft).material["youngs_modulus"] == 1e5
    hard = with_(BASE, "material.youngs_modulus", 5e9)
    hard["material"]["hard_particles"] = True
    assert Case.from_dict(hard).material["youngs_modulus"] == 5e9
    both = copy.deepcopy(soft)
    both["material"]["hard_particles"] = True
    with pytest.raises(CaseError, match="at most one"):
        Case.from_dict(both)


def test_rolling_friction_refused_for_rods():
    d = with_(BASE, "grains.shape", "rod")
    d["grains"]["aspect_ratio"] = 3.0
    d["material"]["rolling_friction"] = 0.1
    with pytest.raises(CaseError, match="material.rolling_friction"):
        Case.from_dict(d)


def test_rough_bottom_with_holes_is_refused():
    # coarse big bottom spheres: a sphere of radius d/2 would reach the floor between them
    d = copy.deepcopy(BASE)
    d["geometry"].update(base_spacing=1.0, base_jitter=0.45, base_diameter="2 d")
    with pytest.raises(CaseError, match=r"geometry.base_spacing: .*holes of radius"):
        Case.from_dict(d)
    d["geometry"].update(base_spacing=0.8, base_jitter=0.25)
    assert Case.from_dict(d).geometry["base_diameter"] == 0.004


def test_rod_needs_aspect_ratio():
    with pytest.raises(CaseError, match="grains.aspect_ratio: required"):
        Case.from_dict(with_(BASE, "grains.shape", "rod"))


@pytest.mark.parametrize(("text", "metres"), [
    ("40 d", 0.08), ("40d", 0.08), (" 2.5 mm ", 0.0025), ("1.5 cm", 0.015), ("0.1 m", 0.1),
    (0.03, 0.03), (1, 1.0), ("1e1 d", 0.02),
])
def test_parse_length(text, metres):
    assert math.isclose(parse_length(text, 0.002, "f"), metres)


@pytest.mark.parametrize("bad", ["40", "d", "forty d", "4 in", None, [1], "nan d"])
def test_parse_length_rejects(bad):
    with pytest.raises(CaseError, match="f: expected a length"):
        parse_length(bad, 0.002, "f")


def test_lengths_in_d_equal_metres():
    a = Case.from_dict(BASE)
    b = copy.deepcopy(BASE)
    b["geometry"].update(length=0.012, width=0.028, fill_height=0.010)
    b["protocol"]["shear_displacement"] = "8 mm"
    assert Case.from_dict(b) == a
    assert Case.from_dict(b).hash() == a.hash()


def test_reference_rst_is_valid_and_lists_every_field():
    """The schema's reference page comes from the models: valid reST, one table per section."""
    import docutils.core
    import docutils.utils

    from dem_cases.case.schema import reference_rst

    text = reference_rst()
    doc = docutils.core.publish_doctree(
        text, settings_overrides={"report_level": docutils.utils.Reporter.WARNING_LEVEL,
                                  "halt_level": docutils.utils.Reporter.WARNING_LEVEL})
    tables = [n for n in doc.findall() if n.tagname == "table"]
    assert len(tables) == len(SCHEMA)
    for section, fields in SCHEMA.items():
        if section:
            assert f"[{section}]" in text
        for key in fields:
            assert f"``{key}``" in text
    assert "[0.0001, 0.05]" in text  # grains.diameter's range


def test_an_absurd_cell_is_refused_before_any_allocation(monkeypatch):
    """length = "1e9 d" used to grow past 4.4 GB in grains.rough_base."""
    import time

    t0 = time.perf_counter()
    with pytest.raises(CaseError, match=r"geometry: .*about 2\.\d+e\+10 rough-base spheres, "
                                        r"above the limit of 2e\+06"):
        Case.from_dict(with_(BASE, "geometry.length", "1e9 d"))
    assert time.perf_counter() - t0 < 1.0
    big = with_(with_(BASE, "geometry.length", "200 d"), "geometry.fill_height", "400 d")
    with pytest.raises(CaseError, match="grains"):
        Case.from_dict(with_(big, "geometry.width", "100 d"))
    monkeypatch.setenv("SPLITBOTTOM_MAX_PARTICLES", "1e12")
    assert Case.from_dict(with_(big, "geometry.width", "100 d")).n_grains > 2e6
    with pytest.raises(CaseError, match=r"rough-base spheres, above the limit of 1e\+12"):
        Case.from_dict(with_(BASE, "geometry.length", "1e12 d"))


def test_a_non_utf8_case_file_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "größe"\n'.encode("latin-1"))
    with pytest.raises(CaseError, match=r"latin1\.toml: not UTF-8"):
        Case.from_toml(path)


def test_a_timestep_far_below_the_automatic_one_is_refused():
    """dt = 1e-30 used to pass validation and fail inside LIGGGHTS."""
    auto = Case.from_dict(BASE).timestep
    with pytest.raises(CaseError, match=r"protocol\.dt: 1e-30 s is below 0\.001 × the "
                                        r"automatic timestep"):
        Case.from_dict(with_(BASE, "protocol.dt", 1e-30)).summary()
    assert Case.from_dict(with_(BASE, "protocol.dt", 0.01 * auto)).timestep == 0.01 * auto
