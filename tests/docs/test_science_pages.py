"""The science pages (``docs/science/``) are reference pages: no test function named in the
prose (a "checked by" pointer names a test module), and every figure is made when the docs are
built (the gallery's images or a ``plot`` directive), none committed by hand."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCIENCE = ROOT / "docs" / "science"
PAGES = sorted(SCIENCE.glob("*.rst"))


def test_the_science_pages_are_there():
    assert {p.stem for p in PAGES} >= {"definitions", "band_model", "calibration", "claims",
                                       "solver"}


def test_no_test_function_is_named_in_the_prose():
    for page in PAGES:
        text = page.read_text()
        # a test module's path (tests/x/test_y.py, tests.x.test_y) is a pointer; a bare
        # test_... name or a pytest node id (module::test_...) is not
        for m in re.finditer(r"(?<![/.\w])test_\w+|::test_\w+", text):
            raise AssertionError(f"{page.name}: {m.group(0)!r} named in the prose")


def test_no_figure_is_committed_by_hand():
    images = [p for p in SCIENCE.rglob("*") if p.suffix.lower() in {".png", ".jpg", ".svg"}]
    assert not images, images
    for page in PAGES:
        for target in re.findall(r"^\.\. (?:figure|image):: (\S+)", page.read_text(), re.M):
            assert target.startswith("/auto_examples/images/"), (page.name, target)
