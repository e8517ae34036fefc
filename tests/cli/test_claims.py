"""``splitbottom claims``: bad input is refused before any work, naming the option."""

from __future__ import annotations

import pytest

from analysis.claims.table import CLAIMS
from analysis.cli.main import main


def test_bad_material_is_refused(tmp_path, capsys):
    code = main(["claims", "-o", str(tmp_path / "o"), "--ensemble", f"sand={tmp_path}"])
    assert code != 0
    err = capsys.readouterr().err
    assert "--ensemble 'sand=" in err and "beads, corundum, rods" in err
    assert not (tmp_path / "o").exists()


def test_bad_run_material_is_refused(tmp_path, capsys):
    assert main(["claims", "-o", str(tmp_path / "o"), "--run", "sand"]) != 0
    assert "--run sand: expected materials among beads" in capsys.readouterr().err


@pytest.mark.slow  # imports the pipeline (scipy, numba, matplotlib)
def test_a_directory_that_is_no_ensemble_is_named(tmp_path, capsys):
    code = main(["claims", "-o", str(tmp_path / "o"), "--ensemble", f"beads={tmp_path}"])
    assert code != 0
    assert f"ensembles['beads'] = {tmp_path}: not an ensemble directory" in \
        capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_nothing_there_writes_the_table_of_missing_claims(tmp_path, capsys):
    code = main(["claims", "-o", str(tmp_path / "o"), "--runs-root", str(tmp_path / "runs")])
    assert code == 0
    out = capsys.readouterr().out
    assert "missing beads: `splitbottom claims --run beads" in out
    text = (tmp_path / "o" / "claims.md").read_text()
    assert text.count("| missing |") == len(CLAIMS) and "H/d = 68" in text
