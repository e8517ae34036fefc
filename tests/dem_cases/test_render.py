"""Rendered LIGGGHTS inputs: golden skeletons and the key lines each scene needs (no LIGGGHTS).

The golden files hold every rendered line except the ``create_atoms`` lines of the rough
bottom (replaced by their count).  Regenerate after an intended change with
``SPLITBOTTOM_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/dem_cases/test_render.py``
and review the diff.
"""

from __future__ import annotations

import copy
import json
import os
import re
from pathlib import Path

import jinja2
import pytest
from case_helpers import BASE, GOLDEN, with_  # noqa: E402

from dem_cases.case import Case, list_presets
from dem_cases.render import SETTLE_NP, _env, dump_columns, liggghts_seed, render_stage, stages

UPDATE = os.environ.get("SPLITBOTTOM_UPDATE_GOLDEN") == "1"
GOLDEN_PRESETS = ["tiny_spheres_straight", "tiny_spheres_cylinder", "tiny_rods_straight",
                  "tiny_rods_cylinder", "small_corundum_cylinder"]


def skeleton(text: str) -> str:
    lines = text.splitlines()
    n = sum(1 for line in lines if line.startswith("create_atoms"))
    kept = [line for line in lines if not line.startswith("create_atoms")]
    return "\n".join(kept + [f"# golden: {n} create_atoms lines"]) + "\n"


def render_all(case: Case, run_dir: Path) -> dict[str, str]:
    out = {}
    for spec in stages(case):
        if spec.name == "settle":
            p = render_stage(case, "settle", run_dir)
        else:
            prev = "settled.restart" if spec.name == "shear" else "shear.end.restart"
            p = render_stage(case, spec.name, run_dir, read_restart=Path("restart", prev),
                             start_step=spec.first_step, steps=spec.steps)
        out[spec.name] = p.read_text()
    return out


@pytest.mark.parametrize("name", GOLDEN_PRESETS)
def test_golden_skeletons(tmp_path, name):
    case = Case.from_preset(name)
    for stage, text in render_all(case, tmp_path).items():
        path = GOLDEN / f"{name}.{stage}.liggghts"
        if UPDATE:
            path.write_text(skeleton(text))
        assert path.is_file(), f"missing golden file {path}; run with SPLITBOTTOM_UPDATE_GOLDEN=1"
        assert skeleton(text) == path.read_text(), f"{path.name} differs from the rendered input"


@pytest.mark.parametrize("name", ["tiny_rods_straight", "small_corundum_cylinder",
                                  "tiny_spheres_straight"])
def test_multisphere_restarts_are_written_right_after_a_reneighbouring(tmp_path, name):
    # calib_corundum_straight lost one clump (4 spheres) at the first steps of the shear in
    # 2 of 3 realizations: its centre had crossed the periodic boundary since the settle's last
    # reneighbouring, write_restart stored it outside the box and LIGGGHTS deleted the body on
    # reading; the same packing re-settled with `run 0` before write_restart lost nothing
    case = Case.from_preset(name)
    for stage, text in render_all(case, tmp_path).items():
        lines = commands(text)
        for i, line in enumerate(lines):
            if line.startswith("write_restart"):
                remapped = lines[i - 1].split() == ["run", "0"]
                assert remapped == case.is_multisphere, (stage, lines[i - 1])


def test_update_golden_hashes():
    path = GOLDEN / "hashes.json"
    if UPDATE:
        data = {p.name: [Case.from_preset(p.name).hash(), Case.from_preset(p.name).packing_hash()]
                for p in list_presets()}
        path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    assert set(json.loads(path.read_text())) == {p.name for p in list_presets()}


def commands(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip() and not line.startswith("#")]


def first_index(lines: list[str], pattern: str) -> int:
    rx = re.compile(pattern)
    for i, line in enumerate(lines):
        if rx.search(line):
            return i
    raise AssertionError(f"no line matches {pattern!r}")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = {}
    for name in GOLDEN_PRESETS:
        case = Case.from_preset(name)
        out[name] = render_all(case, tmp_path_factory.mktemp(name))
    return out


def test_spheres_have_no_multisphere_or_orientation(rendered):
    for name in ("tiny_spheres_straight", "tiny_spheres_cylinder"):
        for stage, text in rendered[name].items():
            body = "\n".join(commands(text))
            assert "multisphere" not in body, (name, stage)
            assert "orientation" not in body
            assert " mol " not in body
            assert "fix             integr flow nve/sphere" in body


def test_rods_insert_with_random_orientation_before_region(rendered):
    for name in ("tiny_rods_straight", "tiny_rods_cylinder", "small_corundum_cylinder"):
        settle = commands(rendered[name]["settle"])
        ins = settle[first_index(settle, r"^fix\s+ins\s")]
        assert "orientation random" in ins
        assert ins.index("orientation random") < ins.index(" region insreg")
        # the integrator exists before the bottom spheres are created (else LIGGGHTS
        # deletes them), and the per-sphere insertion frame carries the body id
        assert first_index(settle, r"multisphere allow_group_and_set yes") < first_index(
            settle, r"^create_atoms")
        assert first_index(settle, r"^dump\s+insdump .* mol ") < first_index(settle, "settle_loop")
        for stage, text in rendered[name].items():
            body = "\n".join(commands(text))
            assert "nve/sphere" not in body, stage
            assert "compute         kegrains all ke/multisphere" in body


def test_template_seeds_are_distinct_primes(rendered):
    settle = commands(rendered["small_corundum_cylinder"]["settle"])
    seeds = [int(line.split()[4]) for line in settle if "particletemplate/multisphere" in line]
    assert len(seeds) == 4 and len(set(seeds)) == 4
    assert all(s > 10000 and all(s % f for f in range(2, int(s**0.5) + 1)) for s in seeds)
    assert liggghts_seed(1, "a") != liggghts_seed(1, "b") != liggghts_seed(2, "b")


def test_surface_only_output_uses_thresh_and_no_bulk_dump(tmp_path):
    case = Case.from_preset("small_corundum_cylinder")
    assert case.output["dumps"] == ["surface"]
    text = render_stage(case, "shear", tmp_path, read_restart=Path("restart/settled.restart"))
    lines = commands(text.read_text())
    assert any(re.match(r"dump_modify\s+surface thresh z > \$\{zcut\}", ln) for ln in lines)
    assert not any(ln.startswith("dump ") and " bulk " in ln for ln in lines)
    both = Case.from_preset("tiny_spheres_straight")
    text = render_stage(both, "shear", tmp_path, read_restart=Path("restart/settled.restart"))
    assert "dump            bulk flow custom" in text.read_text()


def test_bulk_only_output_has_no_surface_dump(tmp_path):
    case = Case.from_dict(with_(BASE, "output.dumps", ["bulk"]))
    text = render_stage(case, "shear", tmp_path, read_restart=Path("restart/settled.restart"))
    assert "thresh" not in text.read_text()
    assert "dumps/shear_grains.*.txt" in text.read_text()


def test_contacts_output_is_off_by_default_and_adds_a_local_dump(tmp_path):
    plain = render_stage(Case.from_dict(BASE), "shear", tmp_path,
                         read_restart=Path("restart/settled.restart")).read_text()
    assert "pair/gran/local" not in plain and "dump local" not in plain
    case = Case.from_dict(with_(BASE, "output.dumps", ["bulk", "contacts"]))
    lines = commands(render_stage(case, "shear", tmp_path / "c",
                                  read_restart=Path("restart/settled.restart")).read_text())
    assert "compute pairs all pair/gran/local pos id force" in [" ".join(ln.split())
                                                               for ln in lines]
    dump = next(ln.split() for ln in lines if ln.startswith("dump ") and " local " in ln)
    assert dump[5] == "dumps/shear_contacts.*.txt"
    assert dump[6:] == [f"c_pairs[{k}]" for k in range(1, 13)]


def test_shear_stage_lines(rendered):
    c = Case.from_preset("tiny_spheres_straight")
    shear = commands(rendered["tiny_spheres_straight"]["shear"])
    assert shear[first_index(shear, "^read_restart")] .split()[1] == "restart/settled.restart"
    # reset_timestep right before run (LIGGGHTS insists after read_restart)
    i = first_index(shear, "^reset_timestep")
    assert shear[i].split() == ["reset_timestep", "0"]
    assert shear[i + 1].split() == ["run", str(c.shear_steps), "upto"]
    assert f"restart         {c.output.restart_every} restart/restart.*.bin" in shear
    assert "write_restart   restart/shear.end.restart" in shear
    assert any(ln.startswith("fix             drive basemoving move linear 0.02 0.0 0.0")
               for ln in shear)
    assert any("yplane 0.014 shear x 0.02" in ln for ln in shear)
    cols = " ".join(dump_columns(c))
    assert f"dump            surface flow custom {c.dump_every} dumps/shear_surface.*.txt {cols}" \
        in shear
    assert "thermo_style    custom step atoms v_ngrain v_kegrain v_vmax v_disp v_fdrive" in shear
    assert "compute         fdrive basemoving reduce sum fx" in shear


def test_reverse_stage_turns_the_drive_around(rendered):
    c = Case.from_preset("tiny_spheres_cylinder")
    assert c.protocol["reverse"]
    rev = commands(rendered["tiny_spheres_cylinder"]["reverse"])
    assert rev[first_index(rev, "^read_restart")].split()[1] == "restart/shear.end.restart"
    assert any(re.match(r"fix\s+drive_reverse basemoving move rotate 0.0 0.0 0.0 0.0 0.0 -1.0 ", ln)
               for ln in rev)
    # not the shear stage's fix ID: LIGGGHTS would restore that fix move's original
    # coordinates and time origin from the restart, and the bottom would jump at the reversal
    assert not any(re.match(r"fix\s+drive\s", ln) for ln in rev)
    assert f"reset_timestep  {c.shear_steps}" in rev
    assert f"run             {c.shear_steps + c.reverse_steps} upto" in rev
    assert "write_restart   restart/reverse.end.restart" in rev
    assert any("dumps/reverse_surface.*.txt" in ln for ln in rev)


def test_resume_renders_remaining_steps(tmp_path):
    c = Case.from_preset("tiny_spheres_straight")
    p = render_stage(c, "shear", tmp_path, read_restart=tmp_path / "restart/restart.20000.bin",
                     start_step=20000, steps=c.shear_steps - 20000)
    lines = commands(p.read_text())
    assert "read_restart    restart/restart.20000.bin" in lines
    assert "reset_timestep  20000" in lines
    assert f"run             {c.shear_steps} upto" in lines


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"start_step": -1}, "start_step"),
    ({"start_step": 0, "steps": 5}, "stage end"),
])
def test_render_stage_checks_arguments(tmp_path, kwargs, match):
    c = Case.from_preset("tiny_spheres_straight")
    with pytest.raises(ValueError, match=match):
        render_stage(c, "shear", tmp_path, read_restart=Path("restart/settled.restart"), **kwargs)
    with pytest.raises(ValueError, match="read_restart"):
        render_stage(c, "shear", tmp_path)
    with pytest.raises(ValueError, match="settle, shear"):
        render_stage(c, "reverse", tmp_path)


def test_settle_loop_lines(rendered):
    c = Case.from_preset("tiny_spheres_straight")
    s = commands(rendered["tiny_spheres_straight"]["settle"])
    n = c.settle_check_steps
    assert f"variable        settle_i loop {c.settle_max_steps // n}" in s
    assert f"run             {n}" in s
    cond = s[first_index(s, "^if ")]
    assert f"${{settle_i}} >= {c.settle_min_steps // n}" in cond
    assert "jump SELF settle_done" in cond
    assert "write_restart   restart/settled.restart" in s
    assert first_index(s, "ERROR: settle") < first_index(s, "label           settle_done")
    assert f"particles_in_region {c.n_grains}" in s[first_index(s, r"^fix\s+ins\s")]
    assert sum(1 for ln in s if ln.startswith("create_atoms    2 single")) > 100


def test_rolling_friction_only_when_used(tmp_path):
    plain = render_stage(Case.from_dict(BASE), "settle", tmp_path / "a").read_text()
    assert "rolling" not in plain
    d = copy.deepcopy(BASE)
    d["material"]["rolling_friction"] = 0.1
    text = render_stage(Case.from_dict(d), "settle", tmp_path / "b").read_text()
    assert "coefficientRollingFriction peratomtypepair 3" in text
    assert "pair_style      gran model hertz tangential history rolling_friction cdt" in text


def test_soft_particles_line(tmp_path):
    d = with_(BASE, "material.youngs_modulus", 1e6)
    d["material"]["soft_particles"] = True
    text = render_stage(Case.from_dict(d), "settle", tmp_path).read_text()
    assert "soft_particles  yes" in text.splitlines()
    lines = text.splitlines()
    assert lines.index("soft_particles  yes") < first_index(lines, "youngsModulus")


def test_templates_use_strict_undefined():
    env = _env()
    assert env.undefined is jinja2.StrictUndefined
    with pytest.raises(jinja2.UndefinedError):
        env.get_template("settle.liggghts.j2").render(c={"name": "x"})


@pytest.mark.parametrize("name", [p.name for p in list_presets()])
def test_every_preset_renders(tmp_path, name):
    case = Case.from_preset(name)
    texts = render_all(case, tmp_path)
    for text in texts.values():
        assert "None" not in text
    assert (tmp_path / "dumps").is_dir() and (tmp_path / "restart").is_dir()


@pytest.mark.parametrize("name", ["tiny_spheres_straight", "tiny_rods_cylinder"])
def test_resumed_settle_reads_its_restart_and_keeps_counting_checks(tmp_path, name):
    from dem_cases.render import settle_restart_every

    case = Case.from_preset(name)
    every = settle_restart_every(case)
    assert every % case.settle_check_steps == 0 and every > 0
    fresh = render_stage(case, "settle", tmp_path / "a").read_text()
    assert f"restart         {every} restart/settle.*.bin" in fresh
    start = 2 * every
    text = render_stage(case, "settle", tmp_path / "b", read_restart="restart/x.bin",
                        start_step=start).read_text()
    lines = [ln.split() for ln in text.splitlines() if ln and not ln.startswith("#")]
    cmds = [ln[0] for ln in lines]
    assert "read_restart" in cmds and "create_box" not in cmds and "create_atoms" not in cmds
    assert not any("insert/pack" in ln for ln in map(" ".join, lines))
    i = cmds.index("reset_timestep")
    assert lines[i] == ["reset_timestep", str(start)] and cmds[i + 1] == "run"
    done = (start - 1) // case.settle_check_steps
    n = case.settle_max_steps // case.settle_check_steps
    assert ["variable", "settle_i", "loop", str(done + 2), str(n)] in lines
    assert "write_restart   restart/settled.restart" in text
    # groups re-declared and the integrator of the grain kind
    assert ["group", "flow", "type", "1"] in lines
    integr = [ln for ln in lines if ln[:2] == ["fix", "integr"]]
    assert integr == [["fix", "integr", "flow", "multisphere", "allow_group_and_set", "yes"]
                      if case.is_multisphere else ["fix", "integr", "flow", "nve/sphere"]]
    for bad in (0, every + 1, case.settle_max_steps + every):
        with pytest.raises(ValueError, match="start_step of a resumed settle"):
            render_stage(case, "settle", tmp_path / "c", read_restart="r", start_step=bad)


def test_render_all_is_the_stage_chain(tmp_path):
    """dem_cases.render.render_all renders what chaining render_stage by hand gives."""
    from dem_cases.render import render_all as render_every_stage

    case = Case.from_preset("tiny_spheres_cylinder")
    by_hand = render_all(case, tmp_path / "a")
    paths = render_every_stage(case, tmp_path / "b")
    assert [p.name for p in paths] == [f"in.{s.name}.liggghts" for s in stages(case)]
    assert {p.name.split(".")[1]: p.read_text() for p in paths} == by_hand


def test_processors_are_a_template_variable(tmp_path):
    """np > 1 puts `processors px py 1` right after `units si` in the shear/reverse stages;
    np = 1 renders none, and the settle stage is rendered for one rank whatever np."""
    assert SETTLE_NP == 1
    case = Case.from_preset("tiny_spheres_straight")
    for spec in stages(case):
        kw = {} if spec.read_restart is None else {"read_restart": spec.read_restart}
        serial = render_stage(case, spec.name, tmp_path / "1", **kw).read_text()
        mpi = render_stage(case, spec.name, tmp_path / "2", np=2, **kw).read_text()
        assert "processors" not in serial
        if spec.name == "settle":
            assert mpi == serial
            continue
        lines = mpi.splitlines()
        i = lines.index("processors 1 2 1")  # the cell is wider than long
        assert lines[i - 1].startswith("units")
        assert "\n".join(lines[:i] + lines[i + 1:]) + "\n" == serial


def test_stages_chain_their_restarts():
    case = Case.from_preset("tiny_spheres_cylinder")
    specs = stages(case)
    assert specs[0].read_restart is None and specs[0].last_step == case.settle_max_steps
    for prev, spec in zip(specs, specs[1:], strict=False):
        assert spec.read_restart == prev.end_restart
        assert spec.last_step == spec.end_step == spec.first_step + spec.steps
