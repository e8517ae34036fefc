"""`splitbottom band run|reproduce` and `splitbottom demo` on tiny real runs."""

import json
import tomllib

import numpy as np
import pandas as pd
import pytest

from analysis.band.config import ConfigError, load_config, parse_config
from analysis.cli import main

SMALL = """
[model]
H = 6
R = 16
T = 80
m_p = 1.5
sigma_p = 0.85
m_r = 0.8
sigma_r = 0.2
bulk_every = 5
zone_stats = true

[run]
seed = 3

[analysis]
events = "every"
every = 4
"""


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_band_run_writes_all_files_and_params_rerun_identically(tmp_path, capsys):
    cfg = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["band", "run", str(cfg), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "stationary w" in printed
    for f in ("wgamma.csv", "profiles.csv", "histograms.npz", "band.png", "params.toml",
              "summary.json", "bulk_widths.csv", "zone_mu.csv"):
        assert (out / f).stat().st_size > 0, f
    wg = pd.read_csv(out / "wgamma.csv")
    assert wg["event"].tolist() == list(range(4, 81, 4))
    assert {"gamma", "w_lattice", "w_err_lattice", "y0_lattice", "w_over_w_stationary"} <= set(wg)
    assert np.all(np.diff(wg["gamma"]) > 0)
    npz = np.load(out / "histograms.npz")
    assert npz["surface_hist"].shape == (80, 24)
    assert npz["surface_hist"].sum(axis=1).tolist() == [16] * 80
    assert npz["bulk_hist"].shape == (16, 6, 24)
    saved = tomllib.loads(str(npz["params_toml"]))
    assert saved["model"]["sigma_r"] == 0.2 and saved["run"]["seed"] == 3
    # params.toml is a configuration that reruns exactly this run
    out2 = tmp_path / "out2"
    assert main(["band", "run", str(out / "params.toml"), "-o", str(out2)]) == 0
    np.testing.assert_array_equal(np.load(out2 / "histograms.npz")["surface_hist"],
                                  npz["surface_hist"])
    # --seed overrides [run].seed
    out3 = tmp_path / "out3"
    assert main(["band", "run", str(cfg), "-o", str(out3), "--seed", "4"]) == 0
    assert not np.array_equal(np.load(out3 / "histograms.npz")["surface_hist"],
                              npz["surface_hist"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["T"] == 80 and summary["w_stationary_lattice"] > 0


@pytest.mark.parametrize(
    "edit, field",
    [
        (("sigma_r = 0.2", "sigma_r = -1.0"), "sigma_r"),
        (("H = 6", "H = 1"), "H"),
        (("T = 80", "T = 80\ncolour = 3"), "colour"),
        (('every = 4', 'every = 0'), "[analysis].every"),
        (('events = "every"', 'events = "sometimes"'), "[analysis].events"),
        (("seed = 3", "seed = -2"), "[run].seed"),
        (("[run]", "[rnu]"), "rnu"),
    ],
)
def test_bad_config_is_a_clear_error_naming_the_field(tmp_path, capsys, edit, field):
    cfg = _write(tmp_path, SMALL.replace(*edit))
    out = tmp_path / "out"
    assert main(["band", "run", str(cfg), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert field in err
    assert not out.exists()  # validated before any work


def test_config_file_errors():
    with pytest.raises(ConfigError, match="not found"):
        load_config("/nonexistent/band.toml")
    with pytest.raises(ConfigError, match="surface_hist"):
        parse_config({"model": {"surface_hist": False}})


def test_example_config_is_valid():
    from pathlib import Path

    cfg = load_config(Path(__file__).parents[2] / "examples" / "band.toml")
    assert cfg.params.m_p == 1.5 and cfg.params.sigma_r == 0.2


@pytest.mark.slow
def test_reproduce_quick_writes_every_part(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["band", "reproduce", "-o", str(out), "--quick"]) == 0
    text = capsys.readouterr().out
    assert "[path] alpha" in text and "[path+neighbours] alpha" in text
    for sub in ("refresh_path", "refresh_neighbours"):
        for f in ("size_collapse.png", "size_exponents.csv", "size_curves.csv",
                  "same_distribution.png", "ratio_collapse.png", "mr_series.png",
                  "snapshots.png", "zone_mu.csv", "bulk_profile.png", "bulk_profile.csv",
                  "comparison.csv", "summary.json"):
            assert (out / sub / f).stat().st_size > 0, (sub, f)
        assert json.loads((out / sub / "summary.json").read_text())["provenance"]["version"]
        ex = pd.read_csv(out / sub / "size_exponents.csv")
        assert set(ex["exponent"]) == {"alpha", "beta_c", "beta_collapse", "beta_min", "nu_c"}
        assert np.isfinite(ex.set_index("exponent").loc["alpha", "value"])
        snaps = pd.read_csv(out / sub / "snapshots.csv")
        assert snaps["event"].iloc[0] == 0 and len(snaps) == 4
    comp = pd.read_csv(out / "comparison.csv")
    assert {"quantity", "paper", "refresh = path", "refresh = path+neighbours"} <= set(comp)
    assert "⟨μ_eff⟩ in zone" in set(comp["quantity"])


def test_reproduce_rejects_unknown_part(tmp_path, capsys):
    assert main(["band", "reproduce", "-o", str(tmp_path), "--only", "sizes"]) == 2
    assert "unknown part" in capsys.readouterr().err


def test_demo_writes_wgamma_table_and_plot(tmp_path, capsys, monkeypatch):
    import analysis.pipelines.demo as demo

    small = {**demo.DEMO_CONFIG, "model": {**demo.DEMO_CONFIG["model"], "H": 6, "R": 8,
                                          "T": 60}}
    monkeypatch.setattr(demo, "DEMO_CONFIG", small)
    assert main(["demo", "-o", str(tmp_path), "--band-only"]) == 0
    band = tmp_path / "band"
    assert (band / "band.png").stat().st_size > 0
    wg = pd.read_csv(band / "wgamma.csv")
    assert len(wg) > 0 and np.all(np.diff(wg["gamma"]) > 0)
    assert {"event", "gamma", "w_lattice", "w_err_lattice", "w_over_w_stationary"} <= set(wg)
    # the printed "stationary zone width w_s = ..." is the summary's
    summary = json.loads((band / "summary.json").read_text())
    assert (summary["H"], summary["R"], summary["T"]) == (6, 8, 60)
    assert isinstance(summary["stationary_ok"], bool)
    if summary["stationary_ok"]:
        assert summary["w_stationary_lattice"] > 0 and summary["w_stationary_err_lattice"] > 0
    else:
        assert summary["stationary_reason"]


#: about 30 kernel calls of ~0.2 s on this machine (two batches of realizations)
RESUME = """
[model]
H = 8
R = 400
T = 3000
bulk_every = 50
zone_stats = true

[run]
seed = 11
"""


def _interrupt_after_progress(proc, percent: int, timeout: float = 300.0) -> int:
    """Read the bar on ``proc``'s stderr until it shows ``percent`` % or more, then SIGINT;
    returns the percentage shown."""
    import os
    import re
    import select
    import signal
    import time

    buf, t_end = b"", time.monotonic() + timeout
    while time.monotonic() < t_end and proc.poll() is None:
        ready, _, _ = select.select([proc.stderr], [], [], 1.0)
        if ready:
            buf += os.read(proc.stderr.fileno(), 4096)
            shown = [int(x) for x in re.findall(rb"(\d+)%\|", buf)]
            if shown and shown[-1] >= percent:
                proc.send_signal(signal.SIGINT)
                return shown[-1]
    raise AssertionError(f"the run showed no {percent} % (stderr: {buf[-500:]!r})")


@pytest.mark.slow
def test_an_interrupted_band_run_resumes_to_the_uninterrupted_results(tmp_path):
    """A real ``band run`` subprocess stopped with SIGINT after a few kernel calls: it says
    interrupted and leaves its checkpoint (recorded in the manifest); the rerun continues from
    it (not from event 0) and its results are bit for bit those of an uninterrupted run."""
    import subprocess
    import sys
    from pathlib import Path

    from analysis.pipelines.band import CHECKPOINT

    cfg = _write(tmp_path, RESUME)
    root = Path(__file__).resolve().parents[2]
    # the bar into the pipe: stderr is no terminal (the test reads it to time the SIGINT)
    env = {**__import__("os").environ, "PYTHONPATH": str(root), "SPLITBOTTOM_PROGRESS": "always"}
    ref, out = tmp_path / "REF", tmp_path / "OUT"
    cmd = [sys.executable, "-m", "analysis.cli", "band", "run", str(cfg), "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            cwd=tmp_path)
    shown = _interrupt_after_progress(proc, 10)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()[-2000:]
    assert b"run the same command again to continue" in err
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and CHECKPOINT in man["files"]
    with np.load(out / CHECKPOINT) as z:
        resumed_at = int(z["done_events"])
    assert 0 < resumed_at < 400 * 3000 and shown < 100
    assert not (out / "histograms.npz").exists()

    again = subprocess.run(cmd, capture_output=True, env=env, cwd=tmp_path, timeout=600)
    assert again.returncode == 0, again.stderr.decode()[-2000:]
    shown = [int(x) for x in __import__("re").findall(rb"(\d+)%\|", again.stderr)]
    first = next(x for x in shown if x > 0)  # the bar opens at 0 %
    assert first >= 100 * resumed_at // (400 * 3000)  # continued, not from event 0
    assert b"continuing from" in again.stderr
    assert main(["band", "run", str(cfg), "-o", str(ref)]) == 0  # uninterrupted, in-process
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "completed" and CHECKPOINT not in man["files"]
    assert not (out / CHECKPOINT).exists()
    names = sorted(p.name for p in ref.iterdir() if p.name not in ("manifest.json",
                                                                    "summary.json"))
    assert "histograms.npz" in names and "zone_mu.csv" in names
    assert sorted(p.name for p in out.iterdir() if p.name not in ("manifest.json",
                                                                   "summary.json")) == names
    for name in names:
        if name.endswith(".npz"):
            a, b = np.load(ref / name), np.load(out / name)
            assert a.files == b.files
            for k in a.files:
                assert a[k].tobytes() == b[k].tobytes(), f"{name}:{k}"
        else:
            assert (ref / name).read_bytes() == (out / name).read_bytes(), name
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (ref, out))
    for s in (sa, sb):
        s.pop("run_time_s")  # wall time: of the continued part only, in OUT
    assert sa == sb
