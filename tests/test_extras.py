"""The optional dependencies (:mod:`splitbase.extras`): the core of ``pip install splitbottom``
(reading dumps, ``analyze``, the band model, the calibration) runs without dask and pyvista,
and what needs an extra says which one.

The commands run in a subprocess under ``tests/support/without_extras.py``, whose import
finder makes dask, distributed, bokeh, pyvista and VTK missing (``make bare`` checks the same
with a real ``pip install .`` without extras).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from splitbase.extras import EXTRAS, MissingExtra, optional

ROOT = Path(__file__).resolve().parents[1]
WITHOUT_EXTRAS = ROOT / "tests" / "support" / "without_extras.py"
RUN = ROOT / "tests" / "data" / "contacts_run"  # a tiny run with gzip'd grain and contact dumps
CURVE = ROOT / "examples" / "wgamma_rape_seeds_dem.csv"

#: runs each argv (a JSON list of lists) through the CLI's main with the extras blocked; prints
#: the exit codes and the blocked modules that were asked for (none on the core paths)
RUN_CLI = """
import json, sys
from without_extras import attempted
from analysis.cli import main
codes = [main(argv) for argv in json.loads(sys.argv[1])]
print(json.dumps({"codes": codes, "attempted": attempted()}))
"""

SMALL_BAND = """
[model]
H = 6
R = 16
T = 80
[run]
seed = 3
"""


def without_extras(commands: list[list[str]], cwd: Path) -> tuple[dict, str]:
    """Run ``splitbottom`` ``commands`` one after another with the extras blocked:
    ``({"codes": exit codes, "attempted": blocked modules asked for}, stderr)``."""
    out = subprocess.run([sys.executable, str(WITHOUT_EXTRAS), "-c", RUN_CLI,
                          json.dumps(commands)], capture_output=True, text=True, cwd=cwd,
                         timeout=900)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_the_core_imports_and_analyzes_without_dask_and_pyvista(tmp_path):
    """``import`` of the core modules and ``splitbottom analyze`` of a run never reach an
    extra: the import chain of io, observables, the pipelines, band, calibration, the report
    and the CLI's commands, and the analysis itself."""
    code = ("import analysis.io, analysis.observables, analysis.band, analysis.calibration\n"
            "import analysis.calibration.compare, analysis.ensemble, analysis.fields\n"
            "import analysis.report, analysis.sweep.runner, bandmodel, dem_cases.runner\n"
            "import analysis.pipelines.analyze, analysis.pipelines.band\n"
            "import analysis.pipelines.calibrate, analysis.pipelines.products\n"
            "from analysis.cli import build_parser\n"
            "from analysis.cli.commands import analyze, band, calibrate, compare\n"
            "build_parser()\n" + RUN_CLI)
    out = subprocess.run([sys.executable, str(WITHOUT_EXTRAS), "-c", code, json.dumps(
        [["analyze", str(RUN), "-o", str(tmp_path / "an"), "--no-progress"]])],
        capture_output=True, text=True, cwd=tmp_path, timeout=900)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res == {"codes": [0], "attempted": []}, out.stderr
    for name in ("widths.csv", "summary.json"):
        assert (tmp_path / "an" / name).stat().st_size > 0


@pytest.mark.slow
def test_band_model_and_calibration_run_without_the_extras(tmp_path):
    cfg = tmp_path / "band.toml"
    cfg.write_text(SMALL_BAND)
    res, err = without_extras([
        ["band", "run", str(cfg), "-o", str(tmp_path / "band")],
        ["calibrate", str(CURVE), "-o", str(tmp_path / "cal"), "--height-d", "8",
         "--w-stationary", "3.007", "--quick", "--R", "8", "--no-progress", "--force"],
    ], tmp_path)
    assert res == {"codes": [0, 0], "attempted": []}, err
    assert (tmp_path / "band" / "summary.json").exists()
    assert (tmp_path / "cal" / "calibration.json").exists()


def test_export_and_sweep_name_their_extra_without_a_traceback(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\ncase = "tiny_spheres_straight"\n[grid]\n'
                     'material.friction = [0.4]\n')
    res, err = without_extras([
        ["export", str(RUN), "-o", str(tmp_path / "vtk")],
        ["sweep", str(sweep), "-o", str(tmp_path / "sweep"), "--no-progress"],
    ], tmp_path)
    assert res["codes"] == [2, 2], err  # a missing optional dependency: an input error
    assert ("splitbottom export: error: the ParaView export needs the optional dependency "
            "pyvista: pip install 'splitbottom[viz]'") in err
    assert re.search(r"splitbottom sweep: error: the dask engine .*needs the optional "
                     r"dependency distributed: pip install 'splitbottom\[distributed\]'", err)
    assert "Traceback" not in err
    assert not (tmp_path / "vtk" / "frames").exists()  # nothing read or written


@pytest.mark.slow
def test_the_report_renders_without_pyvista_and_says_why_there_is_no_snapshot(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(RUN, run)
    res, err = without_extras([["report", str(run), "-o", str(tmp_path / "report")]], tmp_path)
    assert res == {"codes": [0], "attempted": ["pyvista"]}, err
    html = (tmp_path / "report" / "index.html").read_text()
    # no snapshot section; the page's list of what it leaves out says why
    assert '<section id="snapshot">' not in html
    missing = re.search(r'Not in this report:(.*?)</div>', html, re.S).group(1)
    assert "the 3-D snapshot needs the optional dependency pyvista" in missing
    assert "splitbottom[viz]" in missing
    fields = re.search(r'<section id="fields">(.*?)</section>', html, re.S).group(1)
    assert "data:image/png" in fields  # the rest of the report is there


def test_optional_names_the_extra_of_a_missing_module(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyvista", None)  # `import pyvista` raises, as if missing
    with pytest.raises(MissingExtra) as info, optional("viz", "the thing"):
        import pyvista  # noqa: F401
    assert str(info.value) == ("the thing needs the optional dependency pyvista: "
                               "pip install 'splitbottom[viz]'")
    assert info.value.extra == "viz" and info.value.name == "pyvista"
    assert isinstance(info.value, ImportError)
    # the outer block's words replace an inner one's (the command knows best what it needs)
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingExtra, match="^outer needs .* distributed"), \
            optional("distributed", "outer"), optional("distributed", "inner"):
        import distributed  # noqa: F401


def test_optional_passes_other_import_errors():
    with pytest.raises(ModuleNotFoundError) as info, optional("viz", "x"):
        import no_such_module_of_splitbottom  # noqa: F401
    assert type(info.value) is ModuleNotFoundError
    with pytest.raises(ImportError, match="broken"), optional("viz", "x"):
        raise ImportError("broken", name="pyvista")  # installed but failing: not "missing"
    with pytest.raises(ValueError, match="allowed distributed, viz"), optional("sweep", "x"):
        pass
    assert set(EXTRAS) == {"distributed", "viz"}
