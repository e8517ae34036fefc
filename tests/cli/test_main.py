import subprocess
import sys

from analysis.cli import build_parser, main


def test_help_lists_subcommands(capsys):
    parser = build_parser()
    text = parser.format_help()
    assert "doctor" in text and "bench" in text


def test_unknown_benchmark_is_a_clear_error(capsys):
    assert main(["bench", "no-such-bench"]) == 2  # a usage error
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


def test_cli_start_up_imports_neither_scipy_nor_numba():
    """``import analysis`` and building the CLI stay light (the public names load on first
    use), so short commands such as ``splitbottom dem run`` do not pay ~0.5 s of imports."""
    code = (
        "import sys, analysis, analysis.cli\n"
        "analysis.cli.build_parser()\n"
        "heavy = ('scipy', 'numba', 'matplotlib', 'pandas')\n"
        "heavy = sorted(m for m in heavy if m in sys.modules)\n"
        "print(heavy)\n"
        "from analysis import fit_erf, read, zone_strain\n"
        "print('scipy' in sys.modules, callable(fit_erf) and callable(read))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[]", "True True"]
    err = subprocess.run([sys.executable, "-c", "import analysis; analysis.nope"],
                         capture_output=True, text=True)
    assert "AttributeError" in err.stderr and "nope" in err.stderr
