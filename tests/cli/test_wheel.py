"""``pip install`` of the built wheel into a fresh virtual environment runs ``splitbottom
--version`` and ``splitbottom bench band --quick`` (issue 25: the benchmarks are part of the
installed package, the commit comes from the wheel's build file).

The wheel is built from a copy of the source tree (``pip wheel --no-deps
--no-build-isolation``: this environment's setuptools, no download; setuptools writes
``build/`` and ``*.egg-info`` beside the sources, so not into the repository), with the
copy's ``.git`` pointing at this checkout's repository so that the build reads the commit.
The fresh venv has no packages of its own but the wheel: instead of downloading numba, scipy
and the rest it sees this interpreter's site-packages through a ``.pth`` file (appended after
its own site-packages, and without this environment's ``.pth`` hooks, so that an editable
install of the source tree stays out of it) — the effect of ``--system-site-packages`` for an
environment that is itself a venv.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import time
from pathlib import Path

import pytest

from splitbase import buildinfo

ROOT = Path(__file__).resolve().parents[2]
#: what the copy leaves out: environments, outputs, caches, results, the docs' build
_PATTERNS = shutil.ignore_patterns(".git", ".venv*", "build", "*.egg-info", "__pycache__",
                                   ".*_cache", ".hypothesis", "_build", "results", "*.nbi",
                                   "*.nbc")
#: output folders left out only at the top (``analysis/runs`` is a package)
TOP_ONLY = {"runs", "demo_out"}


def IGNORE(dirpath, names):  # noqa: N802  (shutil.copytree's ignore)
    out = set(_PATTERNS(dirpath, names))
    if Path(dirpath).resolve() == ROOT:
        out |= TOP_ONLY & set(names)
    return out
#: the bench's wall time from the installed wheel once numba has compiled its kernels (the
#: cache is keyed by the files' paths, so the first run compiles them all): 407 s cold, 15 s
#: warm at a load average of 8.4 on 2 cores; 162 s cold, 7 s warm at 9.6 (printed by
#: ``pytest -s tests/cli/test_wheel.py``); the cold run is bounded only by COLD_TIMEOUT_S
BENCH_LIMIT_S = 60
COLD_TIMEOUT_S = 900


def _source_copy(dest: Path) -> Path:
    shutil.copytree(ROOT, dest, ignore=IGNORE)
    git = ROOT / ".git"
    # a worktree's .git is a file naming its git directory; a clone's is that directory
    text = git.read_text() if git.is_file() else f"gitdir: {git}\n"
    (dest / ".git").write_text(text)
    return dest


def _venv(dest: Path) -> Path:
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(dest)], check=True)
    py = dest / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_path("
                              "'purelib'))"], capture_output=True, text=True, check=True)
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    Path(purelib.stdout.strip(), "_splitbottom_test_deps.pth").write_text("\n".join(deps) + "\n")
    return py


@pytest.mark.slow  # ~15 s for the wheel, 1-4 min for the bench's numba kernels (cold)
def test_installed_wheel_runs_version_and_bench(tmp_path):
    src = _source_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--quiet", "-w", str(wheels), str(src)], check=True, cwd=tmp_path)
    (wheel,) = wheels.glob("splitbottom-*.whl")
    py = _venv(tmp_path / "venv")
    # this interpreter's pip installs into the fresh venv (the venv has none of its own)
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                    "--quiet", str(wheel)], check=True)
    work = tmp_path / "work"  # an empty working directory: nothing of the source tree around
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTEST_CURRENT_TEST")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               SPLITBOTTOM_BENCH_RESULTS=str(tmp_path / "results"))
    exe = tmp_path / "venv" / "bin" / "splitbottom"

    where = subprocess.run([str(py), "-c", "import analysis, benchmarks; print(analysis.__file__,"
                            " benchmarks.__file__)"], capture_output=True, text=True, env=env,
                           cwd=work, check=True).stdout.split()
    assert all(str(tmp_path / "venv") in p for p in where), where  # the wheel's, not the tree
    # the gallery's data (analysis/data/, package data) are installed with the wheel
    shipped = subprocess.run([str(py), "-c", "from analysis import exampledata as e; "
                              "print(*(e.path(n) for n in e.NAMES))"], capture_output=True,
                             text=True, env=env, cwd=work)
    assert shipped.returncode == 0, shipped.stderr
    assert all(str(tmp_path / "venv") in p for p in shipped.stdout.split()), shipped.stdout

    version = subprocess.run([str(exe), "--version"], capture_output=True, text=True, env=env,
                             cwd=work)
    assert version.returncode == 0, version.stderr
    built = buildinfo.git_commit(src)
    assert built is not None
    assert f"commit {built['commit_short']}" in version.stdout and "from build" in version.stdout

    walls = []
    for _ in range(2):  # numba compiles the kernels of the installed files, then reuses them
        t0 = time.perf_counter()
        bench = subprocess.run([str(exe), "bench", "band", "--quick"], capture_output=True,
                               text=True, env=env, cwd=work, timeout=COLD_TIMEOUT_S)
        walls.append(time.perf_counter() - t0)
        assert bench.returncode == 0, bench.stderr[-3000:]
    records = sorted((tmp_path / "results").glob("band-*-quick.json"))
    assert len(records) == 2
    for path in records:
        rec = json.loads(path.read_text())
        assert rec["commit"] == built["commit"]  # the wheel's build file, not git
        assert rec["figures"]["throughput"]["solvers_agree"] is True
    print(f"bench band --quick from the wheel: {walls[0]:.0f} s cold (numba compiling), "
          f"{walls[1]:.0f} s warm; load average {os.getloadavg()[0]:.1f}")
    assert walls[1] < BENCH_LIMIT_S, f"bench band --quick took {walls[1]:.0f} s from the wheel"
    assert list(work.iterdir()) == []  # nothing written into the working directory
