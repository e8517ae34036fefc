import subprocess
import sys

from analysis.cli import build_parser, main


def test_help_lists_subcommands(capsys):
    parser = build_parser()
    text = parser.format_help()
    assert "doctor" in text and "bench" in text


def test_unknown_benchmark_is_a_clear_error(capsys):
    assert main(["bench", "no-such-bench"]) == 1
    err = capsys.readouterr().err
    assert "unknown benchmark" in err and "known:" in err


def test_doctor_reports_numba_and_liggghts(liggghts_bin, tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "analysis.cli", "doctor"], capture_output=True, text=True,
        cwd=tmp_path,
    )
    assert "numba threads" in out.stdout
    assert liggghts_bin in out.stdout
    assert "LIGGGHTS-PUBLIC 3.8.0" in out.stdout
    assert out.returncode == 0
    assert list(tmp_path.iterdir()) == []  # leaves no log.liggghts behind
