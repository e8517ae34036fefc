"""Shared fixtures.  DEM tests (marker ``dem``) need the real ``liggghts`` binary: they fail,
not skip, when it is missing, because ``make test`` installs it."""

from __future__ import annotations

import shutil

import hyp  # noqa: F401  (registers and loads the hypothesis profile: tests/support/hyp.py)
import pytest


@pytest.fixture(scope="session")
def liggghts_bin() -> str:
    path = shutil.which("liggghts")
    if path is None:
        pytest.fail("liggghts is not on PATH: run `make test` (it installs the Debian package)")
    return path
