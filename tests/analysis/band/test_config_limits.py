"""Band configurations refused before any work: memory estimate, empty, non-UTF-8 (issue 11)."""

from __future__ import annotations

import time

import pytest

import bandmodel
from analysis.band.config import ConfigError, estimate_bytes, load_config, parse_config


def test_a_lattice_beyond_the_memory_limit_is_refused_with_the_estimate(monkeypatch):
    """H = 100000 used to fail inside numpy ("Unable to allocate 298 GiB")."""
    monkeypatch.setenv("SPLITBOTTOM_MEMORY_LIMIT_GB", "4")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"H = 100000, W = 400000.* about [\d.e+]+ GiB, above "
                                          r"the limit of 4 GiB"):
        parse_config({"model": {"H": 100000}}, source="big.toml")
    assert time.perf_counter() - t0 < 1.0
    p = bandmodel.BandParams.from_dict({"H": 100000, "R": 1, "T": 1})
    assert estimate_bytes(p) > 400000 * 100000 * 64  # at least one realization's state
    monkeypatch.setenv("SPLITBOTTOM_MEMORY_LIMIT_GB", "1e6")
    assert parse_config({"model": {"H": 100000, "R": 1, "T": 1}}).params.H == 100000
    monkeypatch.setenv("SPLITBOTTOM_MEMORY_LIMIT_GB", "lots")
    with pytest.raises(ConfigError, match="SPLITBOTTOM_MEMORY_LIMIT_GB"):
        parse_config({"model": {"H": 20}})


def test_h_20000_is_refused_and_its_estimate_is_not_below_what_it_took(monkeypatch):
    """H = 20000 (default R, T) took 11.9 GiB before any check; on a machine whose limit is
    below that it must be refused before work, and the estimate must not understate it."""
    monkeypatch.setenv("SPLITBOTTOM_MEMORY_LIMIT_GB", "8")
    with pytest.raises(ConfigError, match=r"h2\.toml: \[model\] H = 20000, W = 80000.* above "
                                          r"the limit of 8 GiB"):
        parse_config({"model": {"H": 20000}}, source="h2.toml")
    assert estimate_bytes(bandmodel.BandParams.from_dict({"H": 20000})) > 11.9 * 2**30


def test_the_estimate_bounds_a_small_run_from_above():
    """Reference: the arrays bandmodel.run allocates for one batch of a small lattice."""
    p = bandmodel.BandParams.from_dict({"H": 20, "R": 4, "T": 10, "zone_stats": True})
    sites = 20 * (80 + 2)
    assert estimate_bytes(p) >= 4 * 64 * sites + 8 * 10 * 80 + 2 * 4 * 4 * 20 * 80


def test_an_empty_config_is_refused_naming_the_expected_keys(tmp_path):
    for text in ("", "[run]\nseed = 1\n", "[model]\n"):
        cfg = tmp_path / "empty.toml"
        cfg.write_text(text)
        with pytest.raises(ConfigError, match=r"empty\.toml: no \[model\] table.* H, m_p"):
            load_config(cfg)


def test_a_non_utf8_config_names_the_file(tmp_path):
    cfg = tmp_path / "latin1.toml"
    cfg.write_bytes("[model]\n# Größe\nH = 8\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1\.toml: not UTF-8"):
        load_config(cfg)
