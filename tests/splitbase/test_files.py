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
