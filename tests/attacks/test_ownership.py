"""Issue 24's attacks on ownership, staleness and foreign dumps, kept as tests.

Each test is one item of the attack table (Bad 1–3, the poor items of files and staleness, the
foreign-dumps items); :func:`test_no_command_deletes_a_file_it_did_not_write` is the property
test: foreign files and folders planted in every output and run directory of every command
survive byte-identical a run, a rerun and a rerun with ``--overwrite``.  The commands with
directories of their own layout have a test each: ``dem run`` (with ``--fresh``), ``demo
--band-only``, ``sweep`` (band points on a LocalCluster) and ``regress record``/``check`` (the
real LIGGGHTS).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main
from analysis.outputs import analysis_is_current, default_options
from dem_cases.case import Case
from dem_cases.errors import RunDirError
from dem_cases.rundir import RunDir
from dem_cases.runner import run_case
from tests.support import datafiles as df
from tests.support.band_sweep import write_band_sweep
from tests.support.owned import check_foreign, plant_foreign, plant_recorded

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "wgamma_rape_seeds_dem.csv"
BAND = "[model]\nH = 8\nR = 8\nT = 40\n[run]\nseed = 1\n"
#: contacts_run's run parameters as options (its dumps pooled as foreign dumps, no run.json)
PARAMS = ["--geometry", "straight", "--d", "0.002", "--speed", "0.02", "--z-bottom", "0.0023",
          "--timestep", "1.07e-05"]


@pytest.fixture
def run(tmp_path) -> Path:
    """A copy of the real run directory ``tests/data/contacts_run`` (5 gzip'd frames)."""
    dst = tmp_path / "run"
    shutil.copytree(df.DATA_DIR / "contacts_run", dst)
    return dst


def _manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


# -- Bad 1: dem run --fresh on a directory that was never a run directory --------------------

def test_fresh_start_removes_only_what_a_run_writes(tmp_path):
    """RunDir.clean_outputs (the ``--fresh`` path): the run's own names go, a user's stay."""
    d = tmp_path / "DIR"
    mine = {d / "analysis" / "my_script.py": b"print(1)\n",
            d / "dumps" / "experiment_2019.dat": b"\x00data",
            d / "dumps" / "notes.2019.txt": b"not a frame of a stage\n",
            d / "log.2024-lab-notebook": b"day 1\n",
            d / "restart" / "mine.bin": b"\x01"}
    for p, data in mine.items():
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    own = [d / "dumps" / "shear_grains.100.txt", d / "restart" / "restart.100.bin",
           d / "log.shear", d / "log.shear.r100", d / "screen.settle", d / "in.shear.liggghts"]
    for p in own:
        p.write_text("x")
    rd = RunDir(d)
    assert sorted(rd.outputs()) == sorted(p for p in own if not p.name.startswith("in."))
    rd.clean_outputs()
    assert not any(p.exists() for p in own)
    check_foreign(mine)


@pytest.mark.dem
@pytest.mark.slow
def test_dem_run_fresh_and_resume_leave_a_users_files_alone(tmp_path, liggghts_bin):
    """The real LIGGGHTS on tiny_spheres_straight: a first run, a resume of the completed run
    and a ``--fresh`` rerun into a directory holding a user's files in every folder."""
    d = tmp_path / "DIR"
    planted = {}
    for sub in ("", "analysis", "dumps", "restart"):
        planted.update(plant_foreign(d / sub, tag=f"u{len(planted)}"))
    (d / "log.2024-lab-notebook").write_text("day 1\n")
    planted[d / "log.2024-lab-notebook"] = b"day 1\n"
    args = ["dem", "run", "--preset", "tiny_spheres_straight", "-o", str(d), "--no-progress",
            "--cache-dir", str(tmp_path / "cache")]
    assert main(args) == 0  # foreign files are not a run's outputs: nothing to refuse
    check_foreign(planted)
    assert main(["analyze", str(d), "--no-progress"]) == 0
    check_foreign(planted)
    assert main(args) == 0  # completed: returns at once
    assert main([*args, "--fresh"]) == 0
    check_foreign(planted)
    assert json.loads((d / "run.json").read_text())["status"] == "completed"
    assert not (d / "analysis" / "widths.csv").exists()  # the old analysis went with --fresh


# -- Bad 2 and 3: analyze reruns ---------------------------------------------------------------

@pytest.mark.slow
def test_analyze_rerun_into_its_own_output_keeps_a_users_files(run, tmp_path):
    out = tmp_path / "OUT"
    assert main(["analyze", str(run), "-o", str(out), "--no-progress"]) == 0
    mine = plant_foreign(out)
    stale = plant_recorded(out, "stale.csv")
    assert main(["analyze", str(run), "-o", str(out), "--no-progress"]) == 0
    check_foreign(mine)
    assert not stale.exists() and (out / "widths.csv").is_file()
    files = _manifest(out)["files"]
    assert "widths.csv" in files and len(files["widths.csv"]["sha256"]) == 64
    assert not any(k.startswith("user_") for k in files)  # a user's file is never recorded


def test_analyze_into_the_default_analysis_without_a_manifest_keeps_a_users_file(run):
    mine = plant_foreign(run / "analysis")
    assert main(["analyze", str(run), "--no-progress"]) == 0
    check_foreign(mine)
    assert (run / "analysis" / "widths.csv").is_file()


# -- poor items: staleness, deleted dumps, seeds, inputs ---------------------------------------

def test_a_completed_run_whose_dumps_were_deleted_is_refused(run, liggghts_bin):
    next(iter(sorted((run / "dumps").glob("shear_grains.*"))))
    (run / "dumps" / "shear_grains.9346.txt.gz").unlink()
    assert "shear_grains: 1 of 5 frames" in RunDir(run).missing_frames()
    with pytest.raises(FileNotFoundError, match="shear_grains: 1 of 5 frames"):
        from analysis.pipelines.analyze import analyze_run
        analyze_run(run)
    case = Case.from_toml(run / "case.toml")
    with pytest.raises(RunDirError, match="frames it wrote are gone.*--fresh"):
        run_case(case, run, binary=liggghts_bin)
    assert json.loads((run / "run.json").read_text())["status"] == "completed"


def test_an_edit_keeping_size_and_mtime_and_a_repointed_symlink_make_the_analysis_stale(run):
    from analysis.pipelines.analyze import analyze_run
    analyze_run(run)
    opts = default_options(run)
    assert analysis_is_current(run, opts)
    dump = run / "dumps" / "shear_grains.18692.txt.gz"
    st = dump.stat()
    data = bytearray(dump.read_bytes())
    data[-9] ^= 0xFF  # inside the gzip trailer's CRC: same size
    dump.write_bytes(bytes(data))
    os.utime(dump, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert dump.stat().st_size == st.st_size and dump.stat().st_mtime_ns == st.st_mtime_ns
    assert not analysis_is_current(run, opts)
    data[-9] ^= 0xFF
    dump.write_bytes(bytes(data))
    os.utime(dump, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert analysis_is_current(run, opts)  # the same content again: current again
    # re-pointed: the frame becomes a symlink to another frame's file
    elsewhere = run.parent / "elsewhere.gz"
    shutil.copy(run / "dumps" / "shear_grains.14019.txt.gz", elsewhere)
    dump.unlink()
    dump.symlink_to(elsewhere)
    assert not analysis_is_current(run, opts)


@pytest.mark.slow
def test_band_run_with_another_seed_is_refused(tmp_path, capsys):
    cfg, out = tmp_path / "a.toml", tmp_path / "out"
    cfg.write_text(BAND)
    assert main(["band", "run", str(cfg), "-o", str(out)]) == 0
    before = (out / "summary.json").read_bytes()
    capsys.readouterr()
    assert main(["band", "run", str(cfg), "-o", str(out), "--seed", "5"]) == 2
    err = capsys.readouterr().err
    assert "seed:1" in err and "seed:5" in err and "--overwrite" in err
    assert (out / "summary.json").read_bytes() == before


def test_calibrate_into_another_calibrations_directory_is_refused_before_the_analysis(
        run, tmp_path, capsys):
    out = tmp_path / "cal"
    main(["calibrate", str(EXAMPLE), "-o", str(out), "--quick", "--no-progress"])
    assert _manifest(out)["command"] == "calibrate"
    capsys.readouterr()
    assert main(["calibrate", str(run), "-o", str(out), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "nothing was computed" in err and "--overwrite" in err
    assert not (run / "analysis").exists()  # refused before the run was analysed


def test_calibrate_with_overwrite_into_its_inputs_directory_keeps_the_input(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    csv = d / "curve.csv"
    shutil.copy(EXAMPLE, csv)
    data = csv.read_bytes()
    mine = plant_foreign(d)
    main(["calibrate", str(csv), "-o", str(d), "--quick", "--no-progress", "--overwrite"])
    assert csv.read_bytes() == data
    check_foreign(mine)
    # and once the directory is a calibration's, a rerun with --overwrite keeps it too
    main(["calibrate", str(csv), "-o", str(d), "--quick", "--no-progress", "--overwrite"])
    assert csv.read_bytes() == data and "curve.csv" not in _manifest(d)["files"]


# -- foreign dumps -----------------------------------------------------------------------------

def _foreign_copy(run: Path, dst: Path, pattern: str = "shear_grains.*.txt.gz") -> str:
    """The frames of ``run`` copied into ``dst`` without run.json: a foreign dump set."""
    dst.mkdir(parents=True)
    for p in sorted((run / "dumps").glob(pattern)):
        shutil.copy(p, dst / p.name)
    return str(dst / "shear_grains.*.txt.gz")


@pytest.mark.slow
def test_foreign_dumps_pool_with_one_command_like_a_single_run(run, tmp_path, monkeypatch,
                                                                capsys):
    """Two realizations (the same frames twice) pool to the single run's w(γ) and γ, the γ0
    before the first frame included (frames from step 4673 on, the shear started at 0)."""
    monkeypatch.chdir(tmp_path)
    a = _foreign_copy(run, tmp_path / "seedA", "shear_grains.[1-9]*.txt.gz")
    b = _foreign_copy(run, tmp_path / "seedB", "shear_grains.[1-9]*.txt.gz")
    opts = [*PARAMS, "--shear-start", "0", "--no-progress"]
    assert main(["analyze", a, "-o", str(tmp_path / "single"), *opts]) == 0
    assert main(["analyze", a, b, "--ensemble", *opts]) == 0
    out = tmp_path / "analysis-ensemble"  # the default: under the working directory
    single = pd.read_csv(tmp_path / "single" / "widths.csv")
    pooled = pd.read_csv(out / "widths.csv")
    # γ0 = 0.074 before frame 1 (the drive ran 4673 steps) + half the first increment 0.064:
    # 0.111; without γ0 the pooled γ would start at 0.032
    assert pooled["gamma [1]"].iloc[0] > 0.09
    np.testing.assert_allclose(pooled["gamma [1]"], single["gamma [1]"], rtol=1e-9)
    m = _manifest(out)
    assert m["command"] == "analyze --ensemble" and m["status"] == "completed"
    assert m["options"]["shear_start"] == 0 and len(m["inputs"]) == 8
    assert not (tmp_path / "seedA" / "analysis").exists()  # nothing beside an input


def test_two_paths_without_ensemble_and_one_with_are_clear_errors(run, tmp_path, capsys):
    a = _foreign_copy(run, tmp_path / "A")
    assert main(["analyze", a, a, "--no-progress", *PARAMS]) == 2
    assert "pass --ensemble" in capsys.readouterr().err
    assert main(["analyze", a, "--ensemble", "--no-progress", *PARAMS]) == 2
    assert "two or more realizations" in capsys.readouterr().err
    assert main(["analyze", a, str(run), "--ensemble", "-o", str(tmp_path / "o"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert a in err and "missing run parameters" in err
    # an unquoted glob: every frame file one realization
    frames = [str(p) for p in sorted(Path(a).parent.glob("*.gz"))]
    assert main(["analyze", *frames, "--ensemble", "-o", str(tmp_path / "o"), "--no-progress",
                 *PARAMS]) == 2
    assert "realization 0" in (err := capsys.readouterr().err) and "quote a glob" in err
    assert not (tmp_path / "o").exists()  # refused before anything was written


@pytest.mark.parametrize("option", [["--shear-start", "5"], ["--no-bin-correction"],
                                    ["--profile", "cumulative"], ["--types", "1", "2"],
                                    ["--every", "2"]])
def test_an_option_an_ensemble_directory_cannot_apply_is_refused_not_recorded(
        tmp_path, capsys, option):
    ens = tmp_path / "ens"
    ens.mkdir()
    (ens / "ensemble.json").write_text(json.dumps({"n_realizations": 0}))
    assert main(["analyze", str(ens), "--no-progress", *option]) == 2
    err = capsys.readouterr().err
    assert option[0] in err and "cannot be applied" in err
    assert not (ens / "analysis").exists()


def test_analyze_of_a_dump_writes_under_the_working_directory(tmp_path, monkeypatch):
    src = tmp_path / "data"
    src.mkdir()
    shutil.copy(df.SPHERES, src / "dump.spheres")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["analyze", str(src / "dump.spheres"), "--geometry", "straight", "--d", "2e-3",
                 "--timestep", "1e-5", "--speed", "0.1", "--stationary-zone", "0.008",
                 "0.004", "--zone-halfwidth", "8", "--density-z", "0", "15",
                 "--no-progress"]) == 0
    assert (work / "analysis-dump.spheres" / "widths.csv").is_file()
    assert sorted(p.name for p in src.iterdir()) == ["dump.spheres"]


# -- the property: no command deletes a file it did not write --------------------------------

def _analyze_out(run, tmp):
    return ["analyze", str(run), "-o", str(tmp / "OUT"), "--no-progress"], [tmp / "OUT"]


def _analyze_default(run, tmp):
    return ["analyze", str(run), "--no-progress"], [run / "analysis"]


def _analyze_ensemble(run, tmp):
    a = _foreign_copy(run, tmp / "A")
    return (["analyze", a, str(run), "--ensemble", "-o", str(tmp / "ENS"), *PARAMS,
             "--no-progress"], [tmp / "ENS", tmp / "ENS" / "realizations",
                                tmp / "ENS" / "realizations" / "r00", tmp / "A"])


def _calibrate(run, tmp):
    return (["calibrate", str(EXAMPLE), "-o", str(tmp / "CAL"), "--quick", "--no-progress",
             "--height-d", "10", "--force"], [tmp / "CAL", tmp / "CAL" / "cache"])


def _compare(run, tmp):
    return (["compare", str(EXAMPLE), "-o", str(tmp / "CMP"), "--quick", "--no-progress",
             "--height-d", "10", "--force"], [tmp / "CMP"])


def _band(run, tmp):
    (tmp / "band.toml").write_text(BAND)
    return ["band", "run", str(tmp / "band.toml"), "-o", str(tmp / "BAND")], [tmp / "BAND"]


def _fields(run, tmp):
    return ["fields", str(run), "-o", str(tmp / "F"), "--no-progress"], [tmp / "F"]


def _export(run, tmp):
    return ["export", str(run), "-o", str(tmp / "X"), "--no-progress"], [tmp / "X"]


def _report(run, tmp):
    return ["report", str(run), "-o", str(tmp / "R")], [tmp / "R", run / "analysis"]


COMMANDS = {"analyze -o": _analyze_out, "analyze default": _analyze_default,
            "analyze --ensemble": _analyze_ensemble, "calibrate": _calibrate,
            "compare": _compare, "band run": _band, "fields": _fields, "export": _export,
            "report": _report}


@pytest.mark.slow
@pytest.mark.parametrize("command", list(COMMANDS))
def test_no_command_deletes_a_file_it_did_not_write(run, tmp_path, command):
    """Foreign files and folders in every output directory (planted after the first run, so
    the directory is the command's own) and in the run directory and its dumps/ survive a
    rerun and a rerun with --overwrite byte-identical."""
    argv, outs = COMMANDS[command](run, tmp_path)
    planted = {}
    for i, d in enumerate([run, run / "dumps"]):
        planted.update(plant_foreign(d, tag=f"run{i}"))
    assert main(argv) == 0, command
    for i, d in enumerate(outs):
        planted.update(plant_foreign(d, tag=f"out{i}"))
    assert main(argv) == 0, command
    check_foreign(planted)
    assert main([*argv, "--overwrite"]) == 0, command
    check_foreign(planted)
    for d in outs:
        m = d / "manifest.json"
        if m.is_file():
            files = json.loads(m.read_text()).get("files", {})
            assert not any("out" in k.split("/")[0][:3] and "_notes" in k for k in files)


@pytest.mark.slow
def test_demo_band_only_rerun_keeps_a_users_files(tmp_path, monkeypatch):
    """``demo --band-only`` (a small lattice, as tests/cli/test_band.py runs it): foreign
    files in DIR and DIR/band survive a rerun and a rerun with --overwrite."""
    import analysis.pipelines.demo as demo

    small = {**demo.DEMO_CONFIG, "model": {**demo.DEMO_CONFIG["model"], "H": 6, "R": 8,
                                          "T": 60}}
    monkeypatch.setattr(demo, "DEMO_CONFIG", small)
    out = tmp_path / "DEMO"
    assert main(["demo", "-o", str(out), "--band-only"]) == 0
    planted = {**plant_foreign(out, "top"), **plant_foreign(out / "band", "band")}
    assert main(["demo", "-o", str(out), "--band-only"]) == 0
    check_foreign(planted)
    assert main(["demo", "-o", str(out), "--band-only", "--overwrite"]) == 0
    check_foreign(planted)
    assert "band/summary.json" in _manifest(out)["files"]


def _dirs_below(top: Path) -> list[Path]:
    """``top`` and every folder below it (before anything is planted)."""
    return [top, *sorted(p for p in top.rglob("*") if p.is_dir())]


@pytest.mark.slow
def test_a_band_sweep_rerun_keeps_a_users_files(tmp_path):
    """``sweep`` of two band points on a real LocalCluster of 2 workers: foreign files in the
    sweep directory and every folder the sweep made (points/, each point's band directory)
    survive a rerun (which resumes: nothing runs) and a rerun with --overwrite."""
    spec = write_band_sweep(tmp_path / "sweep.toml", shards=2, R=6, T=40, refresh=None)
    out = tmp_path / "SW"
    argv = ["sweep", str(spec), "-o", str(out), "--workers", "2", "--no-progress"]
    assert main(argv) == 0
    dirs = _dirs_below(out)
    assert len(dirs) >= 3, dirs  # the sweep's own folders are planted in too
    planted = {}
    for i, d in enumerate(dirs):
        planted.update(plant_foreign(d, tag=f"sw{i}"))
    assert main(argv) == 0
    check_foreign(planted)
    assert main([*argv, "--overwrite"]) == 0
    check_foreign(planted)
    files = _manifest(out).get("files", {})
    assert not any("_notes" in k or "_keep" in k for k in files)


@pytest.mark.dem
@pytest.mark.slow
def test_regress_record_and_check_reruns_keep_a_users_files(tmp_path, liggghts_bin,
                                                             monkeypatch):
    """The real LIGGGHTS on ``tiny_spheres_straight`` (two realizations recorded, one
    checked): foreign files in the baseline directory, the runs root and every folder of the
    ensembles (realizations, dumps/, analysis/, restart/) survive a rerun of ``regress
    record``, a rerun with --overwrite and a rerun of ``regress check``."""
    monkeypatch.chdir(tmp_path)
    base, root = tmp_path / "BASE", tmp_path / "ROOT"
    common = ["--runs-root", str(root), "--cache-dir", str(tmp_path / "cache"),
              "--sequential"]
    record = ["regress", "record", "tiny_spheres_straight", "-o", str(base),
              "--realizations", "2", *common]
    assert main(record) == 0
    planted = {}
    for i, d in enumerate(_dirs_below(base) + [
            p for p in _dirs_below(root) if "cache" not in p.parts]):
        planted.update(plant_foreign(d, tag=f"rg{i}"))
    assert main(record) == 0
    check_foreign(planted)
    assert main([*record, "--overwrite"]) == 0
    check_foreign(planted)
    check = ["regress", "check", str(base), "--realizations", "1", *common]
    before = set(_dirs_below(root))
    assert main(check) in (0, 1)  # a verdict either way; the files are the claim
    new = [p for p in _dirs_below(root) if p not in before and "cache" not in p.parts]
    assert new, "the check ran its realization under the runs root"
    for i, d in enumerate(new):
        planted.update(plant_foreign(d, tag=f"ck{i}"))
    assert main(check) in (0, 1)
    check_foreign(planted)
    files = _manifest(base).get("files", {})
    assert not any("_notes" in k or "_keep" in k for k in files)

