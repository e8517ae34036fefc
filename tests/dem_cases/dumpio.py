"""Plain-numpy helpers for the DEM regression tests: read a LIGGGHTS ``dump custom`` text
frame, a thermo table, displacement profiles and the nematic order parameter S."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np


def read_frame(path: str | Path) -> dict[str, np.ndarray]:
    """One ``dump custom`` frame as a dict of columns (plus ``step`` and ``box``)."""
    lines = Path(path).read_text().splitlines()
    step = int(lines[lines.index("ITEM: TIMESTEP") + 1])
    ib = next(i for i, line in enumerate(lines) if line.startswith("ITEM: BOX BOUNDS"))
    box = np.array([[float(v) for v in lines[ib + k].split()[:2]] for k in (1, 2, 3)])
    ia = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    cols = lines[ia].split()[2:]
    data = np.loadtxt(lines[ia + 1:], ndmin=2) if len(lines) > ia + 1 else np.empty((0, len(cols)))
    out = {c: data[:, k] for k, c in enumerate(cols)}
    out["step"] = step
    out["box"] = box
    return out


def frames(run_dir: str | Path, kind: str) -> list[Path]:
    """Frame files ``dumps/<kind>.<step>.txt`` sorted by step."""
    files = list(Path(run_dir, "dumps").glob(f"{kind}.*.txt"))
    return sorted(files, key=lambda p: int(p.name.rsplit(".", 2)[1]))


def thermo(log: str | Path) -> dict[str, np.ndarray]:
    """All thermo rows of a LIGGGHTS log (header ``Step Atoms ...``), concatenated."""
    rows, header = [], None
    for line in Path(log).read_text(errors="replace").splitlines():
        parts = line.split()
        if parts[:2] == ["Step", "Atoms"]:
            header = parts
            continue
        if header and len(parts) == len(header) and re.fullmatch(r"\d+", parts[0]):
            try:
                rows.append([float(v) for v in parts])
            except ValueError:
                header = None
        elif header and parts and not re.fullmatch(r"\d+", parts[0]):
            header = None
    a = np.array(rows)
    names = ["Step", "Atoms", "ngrain", "kegrain", "vmax", "disp"]
    return {n: a[:, k] for k, n in enumerate(names[: a.shape[1]])}


def nematic_order(axes: np.ndarray) -> float:
    """Largest eigenvalue of Q = <(3 u u - I) / 2> over unit vectors ``axes`` (n, 3)."""
    u = axes / np.linalg.norm(axes, axis=1)[:, None]
    q = 1.5 * np.einsum("ni,nj->ij", u, u) / len(u) - 0.5 * np.eye(3)
    return float(np.linalg.eigvalsh(q)[-1])


def body_axes(frame: dict) -> np.ndarray:
    """Rod axes (first to last sphere of each body, by atom id) from a per-sphere frame."""
    mol = frame["mol"].astype(int)
    order = np.lexsort((frame["id"], mol))
    mol = mol[order]
    pos = np.column_stack([frame["x"], frame["y"], frame["z"]])[order]
    first = np.r_[0, np.flatnonzero(np.diff(mol)) + 1]
    last = np.r_[first[1:] - 1, len(mol) - 1]
    return pos[last] - pos[first]


def accumulated_dx(frame_list: list[dict], periodic_length: float):
    """Ids, first-frame y and x displacement summed over consecutive frames (minimum image).

    Image flags are not reliable for multisphere atoms, so the displacement is unwrapped frame
    by frame (frames are far less than half the periodic length apart).
    """
    ids = frame_list[0]["id"]
    for f in frame_list[1:]:
        ids = np.intersect1d(ids, f["id"])
    total = np.zeros(len(ids))
    prev = None
    for f in frame_list:
        x = f["x"][np.searchsorted(f["id"], ids)]
        if prev is not None:
            step = x - prev
            total += step - periodic_length * np.round(step / periodic_length)
        prev = x
    first = frame_list[0]
    y = first["y"][np.searchsorted(first["id"], ids)]
    return ids, y, total


def displacement_profile(frame_list: list[dict], *, periodic_length: float, bins: np.ndarray):
    """Mean x displacement since the first frame of the grains in all frames, binned in y."""
    _, pos, dx = accumulated_dx(frame_list, periodic_length)
    idx = np.digitize(pos, bins) - 1
    prof = np.array([dx[idx == k].mean() if np.any(idx == k) else np.nan
                     for k in range(len(bins) - 1)])
    return prof


def azimuthal_profile(a: dict, b: dict, *, bins: np.ndarray):
    """Mean azimuthal arc displacement r·Δφ, binned by the radius in frame ``a``."""
    ids, ia, ib = np.intersect1d(a["id"], b["id"], return_indices=True)
    pa = np.arctan2(a["y"][ia], a["x"][ia])
    pb = np.arctan2(b["y"][ib], b["x"][ib])
    ra = np.hypot(a["x"][ia], a["y"][ia])
    dphi = np.angle(np.exp(1j * (pb - pa)))
    idx = np.digitize(ra, bins) - 1
    return np.array([(ra * dphi)[idx == k].mean() / 1.0 if np.any(idx == k) else np.nan
                     for k in range(len(bins) - 1)])
