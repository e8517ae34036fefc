"""Files in output directories as splitbottom owns them: planted recorded or foreign files."""

from __future__ import annotations

import json
from pathlib import Path

from splitbase.provenance import MANIFEST, file_digest


def plant_recorded(out: Path, rel: str, text: str = "old") -> Path:
    """Write ``out/rel`` and record it in ``out/manifest.json``'s ``files`` as if the command
    that made the directory had written it (a stale result of an earlier version)."""
    p = Path(out) / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    m = json.loads((Path(out) / MANIFEST).read_text())
    m.setdefault("files", {})[rel] = {"size": p.stat().st_size, "sha256": file_digest(p)}
    (Path(out) / MANIFEST).write_text(json.dumps(m))
    return p


def plant_foreign(directory: Path, tag: str = "user") -> dict[Path, bytes]:
    """A user's file, a user's folder with a file, and an empty folder of theirs in
    ``directory``; returns ``{path: bytes}`` of the files (to check they survive)."""
    d = Path(directory)
    files = {d / f"{tag}_notes.txt": b"my notes\n",
             d / f"{tag}_keep" / "data.dat": b"\x00\x01 experiment 2019\n"}
    for p, data in files.items():
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    (d / f"{tag}_empty").mkdir(parents=True, exist_ok=True)
    return files


def check_foreign(planted: dict[Path, bytes]) -> None:
    """Every planted file is still there, byte-identical (and its folder)."""
    for p, data in planted.items():
        assert p.is_file(), f"{p} was removed"
        assert p.read_bytes() == data, f"{p} was changed"
