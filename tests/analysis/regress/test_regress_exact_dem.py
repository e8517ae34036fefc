"""Exact mode with the real LIGGGHTS on ``tiny_spheres_straight``: a baseline of 2
realizations, then checks at N = 1 (its first seed rerun): unchanged it passes (every dump and
observable identical), and each of friction 0.5 -> 0.05, Young's modulus 5e6 -> 2e7 Pa and a
one-character edit of a template (gravity 9.81 -> 9.71 in ``_common.j2``, rendered by the real
code from a copy) fails, the edit saying "input differs".

The statistical mode passed the friction change at two realizations (issue 25); at one
realization it has no test at all for most observables (one degree of freedom).  Costs 6 tiny
runs (~20 s each with the analysis); run under ``flock /tmp/liggghts.slot``.
"""

from __future__ import annotations

import shutil

import pytest

from analysis.regress import check, load_baseline, record
from dem_cases.case import Case

pytestmark = [pytest.mark.dem, pytest.mark.slow]

CASE = "tiny_spheres_straight"


@pytest.fixture(scope="module")
def exact_baseline(liggghts_bin, tmp_path_factory):
    root = tmp_path_factory.mktemp("exact")
    record([CASE], root / "base", 2, runs_root=root / "runs", binary=liggghts_bin,
           cache_dir=root / "runs" / ".cache")
    return root


def _case_file(tmp_path, section: str, **fields):
    d = Case.from_preset(CASE).to_dict()
    d[section] = dict(d[section]) | fields
    return str(Case.from_dict(d).to_toml(tmp_path / "changed.toml"))


def _check(root, tmp_path, **kw):
    return check(root / "base", 1, runs_root=tmp_path / "runs", **kw)


def test_the_baseline_records_what_exact_mode_needs(exact_baseline):
    cb = load_baseline(exact_baseline / "base").cases[CASE]
    ex = cb.exact
    assert ex is not None and len(ex.realizations) == 2
    assert [r["seed"] for r in ex.realizations] == cb.seeds
    assert ex.provenance["np"] == 1 and len(ex.provenance["liggghts_sha256"]) == 64
    assert ex.provenance["liggghts_version"].startswith("LIGGGHTS-PUBLIC")
    r0 = ex.realizations[0]
    assert len(r0["dumps"]) == 18 and len(r0["input_sha256"]) == 64
    assert {"drive_force", "w_s", "phi_bulk_sheared", "n_grains"} <= set(r0["values"])


def test_an_unchanged_rerun_passes_bit_for_bit(exact_baseline, tmp_path):
    res = _check(exact_baseline, tmp_path)
    cc = res.cases[CASE]
    assert cc.mode == "exact" and cc.seeds == load_baseline(exact_baseline / "base") \
        .cases[CASE].seeds[:1]
    assert res.passed, "\n".join(res.notes() + res.table_lines())
    assert res.rows == [] and len(res.exact_rows) >= 20
    assert all(r.verdict == "identical" for r in res.exact_rows)
    assert res.exact_rows[0].note == "18 files identical"
    assert cc.input_differs == [] and cc.changed == []


@pytest.mark.parametrize(("section", "fields", "diff"), [
    ("material", {"friction": 0.05}, "material.friction: 0.5 -> 0.05"),
    ("material", {"youngs_modulus": 2e7}, "material.youngs_modulus: 5000000.0 -> 20000000.0"),
])
def test_a_material_change_fails_at_one_realization(exact_baseline, tmp_path, section, fields,
                                                    diff):
    res = _check(exact_baseline, tmp_path, cases=[_case_file(tmp_path, section, **fields)])
    cc = res.cases[CASE]
    assert cc.mode == "exact" and not res.passed
    assert diff in cc.changed and cc.input_differs == [0]
    moved = {r.observable for r in res.differences}
    assert "dumps (SHA-256)" in moved and "drive_force" in moved, moved
    assert "input differs" in "\n".join(res.notes())
    assert res.summary_line().startswith("FAILED: ")


def test_a_one_character_template_edit_fails(exact_baseline, tmp_path, monkeypatch):
    import dem_cases.render as render

    tpl = tmp_path / "templates"
    shutil.copytree(render._TEMPLATES, tpl)
    common = tpl / "_common.j2"
    text = common.read_text()
    assert text.count("gravity 9.81") == 1
    common.write_text(text.replace("gravity 9.81", "gravity 9.71"))  # one character
    monkeypatch.setattr(render, "_TEMPLATES", tpl)
    render._env.cache_clear()
    try:
        res = _check(exact_baseline, tmp_path)
    finally:
        render._env.cache_clear()
    cc = res.cases[CASE]
    assert cc.mode == "exact" and cc.changed == [] and cc.input_differs == [0]
    assert not res.passed, "\n".join(res.table_lines())
    assert "dumps (SHA-256)" in {r.observable for r in res.differences}
    notes = "\n".join(res.notes())
    assert "input differs: the rendered LIGGGHTS inputs of realization(s) [0]" in notes
