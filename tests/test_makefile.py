"""The Makefile compiles the numba kernels into the cache the ``splitbottom`` command loads."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from splitbase.numbacache import default_cache_dir

ROOT = Path(__file__).resolve().parents[1]


def _make_value(env: dict) -> str:
    """``$(NUMBA_CACHE_DIR)`` as the Makefile sets it (a rule added with --eval prints it)."""
    out = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(ROOT), "--eval",
                          "show-numba-cache: ; @echo $(NUMBA_CACHE_DIR)", "show-numba-cache"],
                         env=env, capture_output=True, text=True, check=True)
    return out.stdout.strip()


@pytest.mark.skipif(shutil.which("make") is None, reason="needs GNU make")
@pytest.mark.parametrize("xdg", [True, False])
def test_the_makefiles_numba_cache_is_the_commands_default(tmp_path, monkeypatch, xdg):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "MAKEFLAGS", "MAKELEVEL")}
    env["HOME"] = str(tmp_path / "home")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("HOME", env["HOME"])
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    if xdg:
        env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
        monkeypatch.setenv("XDG_CACHE_HOME", env["XDG_CACHE_HOME"])
    assert _make_value(env) == str(default_cache_dir())
    assert str(default_cache_dir()).startswith(str(tmp_path))
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")  # a cache the user set is kept
    assert _make_value(env) == str(tmp_path / "mine")
