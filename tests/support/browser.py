"""The headless-browser checks of an HTML page (the report's): render it in the Debian
``chromium`` (installed by ``make bootstrap``) and read the DOM as a reader would
(:func:`check_page`)."""

import re
import shutil
import subprocess

import pytest


def chromium() -> str:
    path = shutil.which("chromium")
    if path is None:
        pytest.fail("chromium is not on PATH: run `make bootstrap` (it installs the Debian "
                    "package)")
    return path


def render(html, tmp_path):
    """The DOM after load and the browser's console log."""
    proc = subprocess.run(
        [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
         "--virtual-time-budget=10000", "--dump-dom", html.as_uri()],
        capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, proc.stderr


def rendered_attrs(dom):
    body = re.search(r"<body([^>]*)>", dom).group(1)
    return {k: int(v) for k, v in re.findall(r'data-([a-z-]+)="(\d+)"', body)}


def figure_captions(dom):
    return [re.sub(r"<[^>]+>", "", c).strip()
            for c in re.findall(r"<figcaption>(.*?)</figcaption>", dom, re.S)]


#: a decimal number in a table cell (not part of a hash, a date or a version)
_NUMBER = re.compile(r"(?<![\w.:-])-?(\d+\.\d+|\d+)(?:e[-+]?\d+)?(?![\w.:-])")


def significant_digits(number: str) -> int:
    mantissa = number.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mantissa)


def check_page(dom, attrs):
    """The reader's checks on the rendered DOM; returns the section ids in page order.

    Every section has content (a figure, a table, a list or the case file) besides its
    heading; the table of contents lists every section and each link's target exists (the
    page's load script counts them); every figure has a caption that says what it shows (not
    a file name); no table cell prints a number with more than 6 significant digits (the
    report prints 4 without an error and two digits of the error with one)."""
    ids = re.findall(r'<section id="([a-z0-9_-]+)">', dom)
    assert ids and len(ids) == len(set(ids)) == attrs["sections"]
    for sid, body in re.findall(r'<section id="([a-z0-9_-]+)">(.*?)</section>', dom, re.S):
        assert re.search(r"<(img|table|pre|li)\b", body), f"section {sid} is empty"
        assert "not available" not in body, sid
    toc = re.search(r'<nav id="toc">(.*?)</nav>', dom, re.S).group(1)
    assert re.findall(r'href="#([a-z0-9_-]+)"', toc) == ids
    assert attrs["toc-links"] == attrs["toc-ok"] == len(ids)
    caps = figure_captions(dom)
    assert len(caps) == attrs["figures"] == attrs["captioned"] == attrs["images-total"]
    for cap in caps:
        assert len(cap) > 40 and not re.search(r"\.png\b", cap), cap
    for cell in re.findall(r"<td>(.*?)</td>", dom, re.S):
        for m in _NUMBER.finditer(cell):
            assert significant_digits(m.group(0)) <= 6, f"{m.group(0)!r} in {cell!r}"
    return ids
