"""The sweep file: points of a grid and a list, validation messages naming file and point."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.sweep.spec import SweepError, load_sweep


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_grid_product_then_explicit_points(tmp_path):
    sw = load_sweep(_write(tmp_path, """
[sweep]
case = "tiny_spheres_straight"
[grid]
material.friction = [0.3, 0.5]
protocol.speed = [0.01, 0.02, 0.03]
[[points]]
seed = 7
"""))
    assert len(sw.points) == 7 and not sw.invalid
    assert sw.points[0].overrides == {"material.friction": 0.3, "protocol.speed": 0.01}
    assert sw.points[5].overrides == {"material.friction": 0.5, "protocol.speed": 0.03}
    assert sw.points[6].case.seed == 7
    assert sw.points[1].case.protocol["speed"] == 0.02
    # content-addressed: distinct parameters, distinct run directories
    assert len({p.run_dir(tmp_path) for p in sw.points}) == 7
    # "6 d" lengths stay in grain diameters when the diameter changes
    big = load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\n'
                            '[[points]]\ngrains.diameter = 0.003\n', "d.toml"))
    assert big.points[0].case.geometry["length"] == pytest.approx(6 * 0.003)


def test_a_bad_value_gets_the_case_message_with_file_and_point(tmp_path):
    path = _write(tmp_path, """
[sweep]
case = "tiny_spheres_straight"
[[points]]
material.friction = 0.4
[[points]]
material.friction = -1.0
[[points]]
material.colour = "red"
""")
    sw = load_sweep(path)
    assert [p.index for p in sw.invalid] == [1, 2]
    err = sw.points[1].error
    assert err.startswith(f"{path}: point 1 (material.friction=-1.0): material.friction")
    assert "colour" in sw.points[2].error
    with pytest.raises(SweepError, match="2 of 3 points are invalid"):
        sw.check()


def test_errors_of_the_file_itself(tmp_path):
    with pytest.raises(SweepError, match="unknown key 'materials.friction'"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\n'
                          '[grid]\nmaterials.friction = [0.3]\n'))
    with pytest.raises(SweepError, match=r"\[grid\] material.friction = 0.3: expected a non-empty"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\n'
                          '[grid]\nmaterial.friction = 0.3\n'))
    with pytest.raises(SweepError, match="unknown name 'no_such_preset'"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "no_such_preset"\n'))
    with pytest.raises(SweepError, match="names no case and no band model"):
        load_sweep(_write(tmp_path, "[sweep]\nnp = 2\n"))
    with pytest.raises(SweepError, match=r"\[sweep\] np = 0"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\nnp = 0\n'))
    # [sweep] is a ConfigModel: the same one-line messages as the other configurations
    with pytest.raises(SweepError, match=r"\[sweep\] np = 0 is invalid: allowed an integer >= 1"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\nnp = 0\n'))
    with pytest.raises(SweepError, match=r"\[sweep\] analyze = 1 is invalid: allowed true or"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\nanalyze = 1\n'))
    with pytest.raises(SweepError, match=r"\[sweep\] unknown key\(s\) \['cores'\]"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\ncores = 2\n'))
    with pytest.raises(SweepError, match=r"unknown table\(s\) \['grids'\]"):
        load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\n[grids]\n'))


def test_case_file_relative_to_the_sweep_file_and_band_points(tmp_path):
    from dem_cases.presets import preset_path

    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "mine.toml").write_text(preset_path("tiny_spheres_straight")
                                                   .read_text())
    sw = load_sweep(_write(tmp_path, """
[sweep]
case = "cases/mine.toml"
[band.model]
H = 6
R = 4
T = 20
[grid]
model.sigma_r = [0.1, 0.2]
"""))
    assert [p.band["model"]["sigma_r"] for p in sw.points] == [0.1, 0.2]
    assert sw.points[0].case == sw.points[1].case
    assert sw.points[0].band_dir(tmp_path) != sw.points[1].band_dir(tmp_path)
    bad = load_sweep(_write(tmp_path, '[band.model]\nH = 6\n[[points]]\nmodel.sigma_r = -1.0\n',
                            "b.toml"))
    assert "point 0 (model.sigma_r=-1.0)" in bad.points[0].error
    assert "[model]" in bad.points[0].error and "sigma_r" in bad.points[0].error


def test_an_ensemble_point_is_one_run_per_realization(tmp_path):
    from analysis.sweep.table import point_complete
    from dem_cases.ensemble import is_ensemble_dir, realization_seed

    sw = load_sweep(_write(tmp_path, '[sweep]\ncase = "tiny_spheres_straight"\n'
                           '[[points]]\nrealizations = 3\n'))
    (p,) = sw.points
    assert p.realizations == 3 and p.dem_runs(tmp_path) == []  # not prepared yet
    runs = p.dem_runs(tmp_path, prepare=True)
    assert is_ensemble_dir(p.run_dir(tmp_path))
    assert [c["seed"] for c, _ in runs] == [realization_seed(p.case.seed, i) for i in range(3)]
    assert len({rd for _, rd in runs}) == 3
    assert all(rd.parent == p.run_dir(tmp_path) / "realizations" for _, rd in runs)
    assert not point_complete(p, tmp_path)


def test_a_sweep_file_or_base_band_that_is_not_utf8_is_named(tmp_path):
    """A non-UTF-8 sweep file gave a bare UnicodeDecodeError (one TOML reader now:
    splitbase.files.read_toml)."""
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b'[sweep]\n# caf\xe9\ncase = "tiny_spheres_straight"\n')
    with pytest.raises(SweepError, match=r"latin\.toml: not UTF-8 text"):
        load_sweep(bad)
    (tmp_path / "band.toml").write_bytes(b"[model]\n# caf\xe9\nH = 8\n")
    with pytest.raises(SweepError, match=r"band\.toml: not UTF-8 text"):
        load_sweep(_write(tmp_path, '[sweep]\nband = "band.toml"\n'))


def test_sweep_options_are_a_config_model():
    from analysis.sweep.spec import SweepOptions
    from splitbase.validation import ConfigModel

    assert issubclass(SweepOptions, ConfigModel)
    assert SweepOptions(case="x").np == 1
    with pytest.raises(TypeError, match="unexpected keyword argument 'cores'"):
        SweepOptions(cores=2)
    with pytest.raises(ValueError, match=r"shards = 0 is invalid: allowed an integer >= 1"):
        SweepOptions(shards=0)
