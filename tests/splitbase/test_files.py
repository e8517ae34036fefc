"""splitbase.files: the atomic writes."""

from __future__ import annotations

import errno

import pytest

from splitbase.files import write_json


def test_a_write_error_names_the_file(tmp_path, monkeypatch):
    def full(_fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("splitbase.files.os.fsync", full)
    with pytest.raises(OSError, match=r"No space left on device \(writing\): '.*run\.json'"):
        write_json(tmp_path / "run.json", {"status": "running"})
    assert list(tmp_path.iterdir()) == []  # no temporary file left behind


def test_atomic_save_renames_a_writers_file_into_place_and_keeps_the_old_on_failure(tmp_path):
    from splitbase.files import atomic_save

    path = tmp_path / "mesh.vtr"
    atomic_save(path, lambda p: p.write_text("one"))
    assert path.read_text() == "one" and sorted(tmp_path.iterdir()) == [path]

    def broken(p):
        p.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_save(path, broken)
    assert path.read_text() == "one" and sorted(tmp_path.iterdir()) == [path]
