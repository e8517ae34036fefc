"""manifest.json: provenance records and the output-directory guard (splitbase.provenance)."""

from __future__ import annotations

import errno
import json
import re

import pytest

from splitbase.provenance import (
    MANIFEST,
    Manifest,
    OutputConflict,
    describe_input,
    provenance,
    read_manifest,
)


def _manifest(out, src, command="band run"):
    return Manifest(out, command, {"x": 1}, [describe_input(src, "config")])


def test_manifest_records_inputs_versions_and_status(tmp_path, liggghts_bin):
    src = tmp_path / "a.toml"
    src.write_text("[model]\nH = 8\n")
    out = tmp_path / "out"
    with _manifest(out, src).claim():
        m = read_manifest(out)
        assert m["status"] == "running" and m["finished"] is None
        (out / "result.csv").write_text("1\n")
    m = read_manifest(out)
    assert m["status"] == "completed" and m["finished"] >= m["started"]
    rec = m["inputs"][0]
    assert rec["size"] == src.stat().st_size and rec["mtime"] == src.stat().st_mtime
    assert len(rec["sha256"]) == 64 and rec["role"] == "config"
    for lib in ("numpy", "numba", "scipy", "pandas", "dask"):
        assert m["versions"][lib], lib
    assert "3.8" in m["versions"]["liggghts"]  # the real binary's banner
    assert m["version"] == provenance()["version"] != "unknown"
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", m["git_commit"]), m["git_commit"]


def test_failed_command_leaves_status_failed_with_the_reason(tmp_path):
    src = tmp_path / "a.toml"
    src.write_text("x = 1\n")
    with pytest.raises(ZeroDivisionError), _manifest(tmp_path / "o", src).claim():
        raise ZeroDivisionError("division by zero")
    m = read_manifest(tmp_path / "o")
    assert m["status"] == "failed" and m["error"]["type"] == "ZeroDivisionError"


def test_other_inputs_are_refused_and_overwrite_removes_every_old_file(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("x = 1\n")
    b.write_text("x = 2\n")
    out = tmp_path / "o"
    with _manifest(out, a).claim():
        (out / "old.csv").write_text("stale")
        (out / "sub").mkdir()
        (out / "sub" / "f").write_text("stale")
    with pytest.raises(OutputConflict) as err:
        _manifest(out, b).claim()
    msg = str(err.value)
    assert str(out) in msg and str(a) in msg and str(b) in msg and "--overwrite" in msg
    assert (out / "old.csv").exists()  # a refusal touches nothing
    with pytest.raises(OutputConflict, match="`band run`.*`calibrate`"):
        _manifest(out, a, command="calibrate").claim()
    with _manifest(out, b).claim(force=True):
        pass
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST]
    assert json.loads((out / MANIFEST).read_text())["inputs"][0]["path"] == str(b)


def test_same_command_and_inputs_clear_old_results_but_keep_what_is_asked(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("x = 1\n")
    out = tmp_path / "o"
    with _manifest(out, a).claim():
        (out / "old.csv").write_text("stale")
        (out / "cache").mkdir()
    with _manifest(out, a).claim(keep=("cache",)):
        pass
    assert sorted(p.name for p in out.iterdir()) == ["cache", MANIFEST]
    with _manifest(out, a).claim(clear=False):
        (out / "resumable").write_text("")
    with _manifest(out, a).claim(clear=False):
        pass
    assert (out / "resumable").exists()


def test_a_directory_of_foreign_files_is_refused(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("x = 1\n")
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputConflict, match=r"no manifest\.json.*notes\.txt"):
        _manifest(out, a).claim()
    (out / ".git").mkdir()
    with pytest.raises(OutputConflict, match="git"):
        _manifest(out, a).claim(force=True)
    assert (out / "notes.txt").exists()


def test_run_directories_are_keyed_by_their_case_hash(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"case": {"hash": "abc123"}, "status":
                                              "completed", "frames": {"s": {"count": 3}}}))
    rec = describe_input(run)
    assert rec["key"] == "run:abc123" and rec["frames"] == {"s": 3}
    assert describe_input(tmp_path / "nope")["kind"] == "missing"


def test_a_directory_written_before_manifests_is_adopted_when_it_holds_only_known_names(
        tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("x = 1\n")
    out = tmp_path / "demo_out"
    (out / "dem").mkdir(parents=True)
    (out / "summary.json").write_text("{}")
    m = _manifest(out, a, command="demo")
    m.legacy = {"dem", "band", "calibration", "summary.json"}
    m.claim(keep=("dem",))
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "dem"])
    (out / "notes.txt").write_text("mine")
    (out / MANIFEST).unlink()
    with pytest.raises(OutputConflict, match="notes.txt"):
        m.claim(keep=("dem",))


def test_a_manifest_on_a_full_disk_says_failed_and_the_message_says_so_truly(tmp_path,
                                                                            monkeypatch):
    m = Manifest(tmp_path / "out", "band run", {}, []).claim()

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("splitbase.provenance.write_json", full)
    with pytest.raises(OSError, match=r"into .*out: free space .*; manifest\.json says failed"):
        with m:
            raise OSError(errno.ENOSPC, "No space left on device", "out/bulk_widths.csv")
    saved = json.loads(m.path.read_text())
    assert saved["status"] == "failed" and "No space left" in saved["error"]["message"]
    # not even that (here: the manifest is not a file): the message does not pretend
    m.path.unlink()
    m.path.mkdir()
    with pytest.raises(OSError, match=r"manifest\.json could not be updated"):
        with m:
            raise OSError(errno.ENOSPC, "No space left on device")


def test_only_recorded_files_are_removed_and_an_edited_one_is_refused_by_name(tmp_path):
    """Issue 24: the manifest lists what the command wrote (size, SHA-256); a rerun and
    ``force`` remove those files only; a user's files, folders and the inputs stay."""
    a = tmp_path / "a.toml"
    a.write_text("x = 1\n")
    out = tmp_path / "o"
    with _manifest(out, a).claim():
        (out / "sub").mkdir(parents=True)
        (out / "sub" / "r.csv").write_text("1\n")
        (out / "r.csv").write_text("2\n")
    files = read_manifest(out)["files"]
    assert sorted(files) == ["r.csv", "sub/r.csv"] and files["r.csv"]["size"] == 2
    (out / "notes.txt").write_text("mine")
    (out / "keep").mkdir()
    (out / "keep" / "data").write_text("mine")
    (out / "empty").mkdir()
    with _manifest(out, a).claim():
        pass
    assert sorted(p.name for p in out.iterdir()) == ["empty", "keep", MANIFEST, "notes.txt"]
    assert read_manifest(out)["files"] == {}  # a user's files are never recorded
    with _manifest(out, a).claim():
        (out / "r.csv").write_text("3\n")
    (out / "r.csv").write_text("4\n")  # edited by hand: same size
    with pytest.raises(OutputConflict, match=r"changed since \(r\.csv"):
        _manifest(out, a).claim()
    with _manifest(out, a).claim(force=True):
        pass
    assert not (out / "r.csv").exists() and (out / "keep" / "data").read_text() == "mine"
    # an input inside the directory is never removed, even when recorded
    inp = out / "in.csv"
    with _manifest(out, a).claim():
        inp.write_text("5\n")
    with _manifest(out, inp, command="calibrate").claim(force=True):
        pass
    assert inp.read_text() == "5\n"
    # a run directory another command wrote inside the directory, now an input: kept whole
    run = out / "dem"
    with _manifest(out, a).claim(force=True):
        (run / "dumps").mkdir(parents=True)
        (run / "dumps" / "shear_grains.0.txt").write_text("frame")
    with _manifest(out, run, command="analyze").claim(force=True):
        pass
    assert (run / "dumps" / "shear_grains.0.txt").read_text() == "frame"


def test_a_foreign_file_written_over_is_listed_as_replaced(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("x = 1\n")
    out = tmp_path / "o"
    out.mkdir()
    (out / "widths.csv").write_text("a user's table")
    with _manifest(out, a).claim(force=True):  # no manifest: refused without force
        (out / "widths.csv").write_text("the command's")
    m = read_manifest(out)
    assert m["replaced_foreign"] == ["widths.csv"] and "widths.csv" not in m["files"]


def test_a_tampered_record_never_reaches_outside_the_directory(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    out = tmp_path / "o"
    out.mkdir()
    from splitbase.provenance import remove_recorded
    assert remove_recorded(out, {"../outside.txt": {}, str(outside): {}}) == []
    assert outside.read_text() == "keep"


def _output(out, src, result, command="calibrate"):
    with _manifest(out, src, command).claim(keep=("cache",)):
        (out / "calibration.json").write_text(result)
        (out / "cache").mkdir(exist_ok=True)
        (out / "cache" / f"{len(list((out / 'cache').iterdir()))}.npz").write_text("curve")


def test_an_output_is_keyed_by_its_results_not_only_its_command_and_inputs(tmp_path):
    """Two outputs of one command on one input with other results (other settings) are other
    inputs to a later command; a grown cache with the same results is the same input."""
    src = tmp_path / "ensemble.toml"
    src.write_text("x = 1\n")
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    _output(a, src, '{"a": 0.1}')
    _output(b, src, '{"a": 0.2}')
    _output(c, src, '{"a": 0.1}')
    key = {d: describe_input(d)["key"] for d in (a, b, c)}
    assert key[a].startswith("output:") and key[a] != key[b] and key[a] == key[c]
    before = key[a]
    _output(a, src, '{"a": 0.1}')  # a rerun: same results, one more cache file
    assert len(list((a / "cache").iterdir())) == 2
    assert describe_input(a)["key"] == before
    report = tmp_path / "report"
    with _manifest(report, a, "report").claim():
        (report / "index.html").write_text("of a")
    with pytest.raises(OutputConflict, match="holds the results of"):
        _manifest(report, b, "report").claim()
