"""`splitbottom report`: index.html rendered in a real headless Chromium (Debian `chromium`,
installed by `make bootstrap`): every image decodes, every section is there, no console
error, nothing fetched from the network."""

import json
import re
import shutil
import subprocess

import pytest

from analysis.cli import main
from analysis.report import SECTIONS, write_html_report
from tests.support.datafiles import CONTACTS_RUN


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


@pytest.mark.dem
@pytest.mark.slow
def test_report_renders_in_headless_chromium(tiny_ensemble, tmp_path):
    # the conftest's two-realization ensemble of tiny_spheres_straight (real LIGGGHTS)
    assert main(["report", str(tiny_ensemble.ensemble_dir), "-o", str(tmp_path / "rep")]) == 0
    html = tmp_path / "rep" / "index.html"
    text = html.read_text()
    # self-contained: no reference to anything outside the page
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", text)
    # the profiles are the pooled ones the widths come from, not one realization's
    profiles = re.search(r'<section id="profiles">(.*?)</section>', text, re.S).group(1)
    assert "pooled over 2 realizations" in profiles and profiles.count("data:image/png") == 1
    # the packing fraction and the characteristic strains are the ensemble's, not realization 0's
    density = re.search(r'<section id="density">(.*?)</section>', text, re.S).group(1)
    assert "mean over 2 realizations" in density and density.count("data:image/png") == 1
    strains = re.search(r'<section id="strains">(.*?)</section>', text, re.S).group(1)
    assert "averaged over 2 realizations" in strains and "phi_zone [1]" in strains
    fields = re.search(r'<section id="fields">(.*?)</section>', text, re.S).group(1)
    assert "each of 2 realizations, their samples pooled" in fields
    dom, log = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-total"] >= 5  # w(γ), profiles, density, fields, snapshot
    assert attrs["images-ok"] == attrs["images-total"]
    assert attrs["sections"] == len(SECTIONS)
    for sid, title in SECTIONS:
        assert f'id="{sid}"' in dom and title in dom
    console = [ln for ln in log.splitlines() if "CONSOLE" in ln]
    assert not [ln for ln in console if "rror" in ln or "Uncaught" in ln], console


def rendered_attrs(dom):
    body = re.search(r"<body([^>]*)>", dom).group(1)
    return {k: int(v) for k, v in re.findall(r'data-([a-z-]+)="(\d+)"', body)}


@pytest.mark.slow
def test_report_with_mu_map_and_snapshot_renders_in_headless_chromium(tmp_path):
    # a real tiny run with a contact dump (tests/data/contacts_run), not re-analysed: the
    # fields section carries the u/φ/γ̇/μ maps, the snapshot section the pyvista render
    html = write_html_report(CONTACTS_RUN, tmp_path / "rep")
    text = html.read_text()
    fields = re.search(r'<section id="fields">(.*?)</section>', text, re.S).group(1)
    assert "Contact stress from 5 frames" in fields and "median 0." in fields
    snapshot = re.search(r'<section id="snapshot">(.*?)</section>', text, re.S).group(1)
    assert "481 grains coloured by their displacement" in snapshot
    assert fields.count("data:image/png") == 1 and snapshot.count("data:image/png") == 1
    dom, _ = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-total"] == 2 and attrs["images-ok"] == 2
    assert attrs["sections"] == len(SECTIONS)


def test_report_of_a_calibration_dir_and_bad_targets(tmp_path):
    cal = tmp_path / "cal"
    cal.mkdir()
    (cal / "calibration.json").write_text(json.dumps({"m_p": 1.5, "sigma_p": 0.8,
                                                      "chi2": 3.2, "nested": {"a": 1}}))
    page = write_html_report(cal, tmp_path / "out").read_text()
    assert "m_p" in page and "1.5" in page and 'id="calibration"' in page
    assert "not available for this target" in page  # the run-only sections say so
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"name": "r"}))
    page = write_html_report(run, tmp_path / "o2", calibration=cal).read_text()
    assert "sigma_p" in page and "run (run)" in page
    assert "not available: no dump file" in page
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        write_html_report(tmp_path / "out", tmp_path / "x")


def test_the_report_command_and_the_demo_draw_the_maps_on_one_grid():
    # write_html_report's default (what the demo gets) is `splitbottom report`'s default
    from analysis.cli import build_parser
    from analysis.report import MAP_SPACING

    args = build_parser().parse_args(["report", "TARGET", "-o", "OUT"])
    assert args.spacing == MAP_SPACING
