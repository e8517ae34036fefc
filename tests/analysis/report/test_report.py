"""`splitbottom report`: index.html rendered in a real headless Chromium (Debian `chromium`,
installed by `make bootstrap`): every image decodes, no console error, nothing fetched from
the network, and the page reads as a report (:func:`check_page`): a table of contents whose
links resolve, no empty section, a caption on every figure, no number printed beyond its
precision."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import main
from analysis.report import write_html_report
from tests.support.browser import (
    _NUMBER,
    check_page,
    figure_captions,
    render,
    rendered_attrs,
    significant_digits,
)
from tests.support.datafiles import CONTACTS_RUN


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
    assert "averaged over 2 realizations" in strains and "<td>phi_zone</td>" in strains
    assert re.search(r"<td>w</td>\s*<td>d</td>", strains) and "[m]" not in strains  # in d
    assert "rod order" not in text  # spheres: no rod-order heading
    fields = re.search(r'<section id="fields">(.*?)</section>', text, re.S).group(1)
    assert "each of 2 realizations, their samples pooled" in fields
    # the fields against γ: the windows of the pooled w(γ) frame pairs, jackknife errors
    series = re.search(r'<section id="fieldseries">(.*?)</section>', text, re.S).group(1)
    assert "(one per w(γ) frame pair)" in series and "2 realizations pooled" in series
    assert "delete-one jackknife over the realizations" in series and " ± " in series
    dom, log = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-total"] >= 6  # w(γ), profiles, density, fields, γ series, snapshot
    assert attrs["images-ok"] == attrs["images-total"]
    ids = check_page(dom, attrs)
    assert ids == ["provenance", "widths", "profiles", "density", "fields", "fieldseries",
                   "strains", "snapshot"]
    assert "2 realizations" in figure_captions(dom)[0]
    console = [ln for ln in log.splitlines() if "CONSOLE" in ln]
    assert not [ln for ln in console if "rror" in ln or "Uncaught" in ln], console


def test_the_precision_check_catches_a_17_digit_float():
    cell = "<td>0.011800107246490102</td>"
    assert [significant_digits(m.group(0)) for m in _NUMBER.finditer(cell)] == [17]
    ok = "<td>5.90 ± 0.21</td><td>9ab9df718202</td><td>2026-12-24T12:41:11+00:00</td>"
    assert max(significant_digits(m.group(0)) for m in _NUMBER.finditer(ok)) == 3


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
    assert check_page(dom, attrs) == ["provenance", "fields", "snapshot"]
    # provenance: the versions and the case hash run.json records
    prov = re.search(r'<section id="provenance">(.*?)</section>', text, re.S).group(1)
    run = json.loads((Path(CONTACTS_RUN) / "run.json").read_text())
    for value in (run["provenance"]["version"], run["provenance"]["git_commit"],
                  run["liggghts"]["version"], run["case"]["hash"]):
        assert f"<td>{value}</td>" in prov
    # no analysis: said once under the contents, no empty sections for it (nor for the
    # fields against γ, which need the frames' γ of the analysis)
    assert "Not in this report" in text and "splitbottom analyze" in text
    assert "Coarse-grained fields against γ: " in text and "density.csv" in text


@pytest.fixture(scope="module")
def analysed_run(tmp_path_factory):
    """An analysed copy of tests/data/contacts_run (5 frames: 4 w(γ) frame pairs)."""
    from analysis.pipelines.analyze import analyze_run

    run = tmp_path_factory.mktemp("analysed") / "run"
    shutil.copytree(CONTACTS_RUN, run, symlinks=False)
    analyze_run(run)
    return run


@pytest.mark.slow
def test_report_of_an_analysed_run_has_the_fields_against_gamma(analysed_run, tmp_path):
    # the contacts run analysed (the frames' γ): the γ windows of its 4 w(γ) frame pairs as
    # a table and a plot, beside the time-averaged maps of the same pass
    html = write_html_report(analysed_run, tmp_path / "rep")
    text = html.read_text()
    series = re.search(r'<section id="fieldseries">(.*?)</section>', text, re.S).group(1)
    assert series.count("data:image/png") == 1 and series.count("<tr>") == 4  # the 4 windows
    assert "4 γ windows (one per w(γ) frame pair)" in series
    assert "|y − y0_s| ≤ 2 d" in series and "[m]" not in series  # lengths in d
    assert "<th>μ = τ/p [1]</th>" in series and "one run: no error" in series
    dom, log = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-ok"] == attrs["images-total"]
    ids = check_page(dom, attrs)
    assert ids[ids.index("fields") + 1] == "fieldseries"
    cap = [c for c in figure_captions(dom) if "γ windows" in c]
    assert len(cap) == 1 and "one run" in cap[0] and "0 ≤ γ ≤ 0.26" in cap[0], cap
    console = [ln for ln in log.splitlines() if "CONSOLE" in ln]
    assert not [ln for ln in console if "rror" in ln or "Uncaught" in ln], console


def test_report_groups_many_frame_pairs_into_fewer_windows(analysed_run, monkeypatch):
    from analysis.fields.windows import frame_strains
    from analysis.report import build

    _, gamma = frame_strains(analysed_run)
    assert build._report_windows(analysed_run) == ("pairs", "one per w(γ) frame pair")
    monkeypatch.setattr(build, "MAX_SERIES_WINDOWS", 2)
    edges, how = build._report_windows(analysed_run)
    np.testing.assert_array_equal(edges, gamma[[0, 2, 4]])
    assert how == "each 2 consecutive w(γ) frame pairs (the last fewer), of 4"
    monkeypatch.setattr(build, "MAX_SERIES_WINDOWS", 1)
    np.testing.assert_array_equal(build._report_windows(analysed_run)[0], gamma[[0, 4]])


@pytest.fixture(scope="module")
def calibration_dir(tmp_path_factory):
    """A real calibration output (``write_calibration``) of a band-model curve with 4 %
    noise, at R = 128 over H̃ = 4..6 (about 5 s once the kernels are compiled)."""
    from analysis.calibration import CalibrationConfig, calibrate
    from analysis.calibration.compare import write_calibration
    from tests.support.injected_curve import injected_curve

    curve = injected_curve(5, 0.3, 3.0, np.geomspace(0.05, 2.5, 20), 0.04, 1, R=128)
    cfg = CalibrationConfig.quick(R=128, H_tilde_range=(4, 6), n_boot=0, n_seed_boot=0,
                                  allow_unreliable=True)
    out = tmp_path_factory.mktemp("cal") / "cal"
    write_calibration(calibrate(curve, height_d=15.0, config=cfg), out)
    return out


@pytest.mark.slow
def test_report_of_a_calibration_dir_renders_a_calibration_report(calibration_dir, tmp_path):
    assert main(["report", str(calibration_dir), "-o", str(tmp_path / "rep")]) == 0
    html = tmp_path / "rep" / "index.html"
    text = html.read_text()
    summary = json.loads((calibration_dir / "calibration.json").read_text())
    cal = re.search(r'<section id="calibration">(.*?)</section>', text, re.S).group(1)
    # one ratio error: half the 68 % profile interval, rounded to it
    from analysis.report.numbers import fmt_value

    ratio = fmt_value(summary["ratio"], summary["ratio_err_total"])
    assert f"<td>{ratio}</td>" in cal and "ratio_err_total" in cal
    err = f"{summary['ratio_err']:.2g}"
    assert err not in text.replace(ratio, "")  # the curvature error is not shown
    iv = re.search(r'<section id="intervals">(.*?)</section>', text, re.S).group(1)
    assert "σ_r/m_r" in iv and "68 %" in iv
    dom, log = render(html, tmp_path)
    attrs = rendered_attrs(dom)
    assert attrs["images-ok"] == attrs["images-total"] == 2  # calibration.png, profile.png
    assert check_page(dom, attrs) == ["provenance", "calibration", "intervals", "profile"]
    caps = figure_captions(dom)
    assert all("one run" in c and "γ ≤ 2.5" in c for c in caps), caps
    assert summary["provenance"]["git_commit"] in dom


def test_report_of_a_bare_run_and_bad_targets(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"name": "r", "x": 0.011800107246490102}))
    page = write_html_report(run, tmp_path / "o2").read_text()
    assert "run (run)" in page and "0.0118" in page and "0.01180010" not in page
    sections = re.findall(r'<section id="([a-z]+)">', page)
    assert sections == ["provenance"]  # nothing else to show: no empty sections
    assert "no dump file" in page and "Not in this report" in page
    assert page.count("not recorded") >= 3  # the versions and the hash this run.json lacks
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        write_html_report(tmp_path / "o2", tmp_path / "x")


def test_the_report_command_and_the_demo_draw_the_maps_on_one_grid():
    # write_html_report's default (what the demo gets) is `splitbottom report`'s default
    from analysis.cli import build_parser
    from analysis.report import MAP_SPACING

    args = build_parser().parse_args(["report", "TARGET", "-o", "OUT"])
    assert args.spacing == MAP_SPACING


def test_the_case_file_shows_lengths_given_in_d_without_binary_noise(tmp_path):
    """The provenance's case.toml: the demo's 36 d width is 0.072 m, not the product
    0.07200000000000001 that the file holds (exactly, for the case's hash); every float of the
    shown file reads back equal to the file's to 15 significant digits."""
    import tomllib

    from analysis.report.build import _provenance
    from dem_cases.case import Case

    shutil.copy(Path(CONTACTS_RUN) / "run.json", tmp_path / "run.json")
    Case.from_preset("demo_glass_beads_straight").to_toml(tmp_path / "case.toml")
    written = (tmp_path / "case.toml").read_text()
    assert "width = 0.07200000000000001" in written  # the exact float, kept in the file
    shown = _provenance(tmp_path, "run")["pre"]
    assert "width = 0.072\n" in shown
    for m in _NUMBER.finditer(shown):
        assert significant_digits(m.group(0)) <= 15, m.group(0)

    def floats(d, out):
        for v in d.values():
            floats(v, out) if isinstance(v, dict) else out.append(v)
        return out
    for a, b in zip(floats(tomllib.loads(shown), []), floats(tomllib.loads(written), []),
                    strict=True):
        assert a == b if not isinstance(a, float) else abs(a - b) <= 1e-15 * abs(b)
