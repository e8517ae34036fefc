"""Sizes, parts and the report of :func:`analysis.band.reproduce.reproduce`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

__all__ = ["FULL", "FULL_NEIGHBOURS", "G_PREP", "G_REFR", "PAPER", "PARTS", "QUICK",
           "QUICK_NEIGHBOURS", "REFRESH_DIRS", "Report", "SCALES", "Scale", "TRANSIENT_EXCESS"]

#: What the paper reports for the model (for the comparison table only).
PAPER = {
    "alpha": 0.6,
    "beta": 1.0,
    "mu_mean": 0.83,
    "mu_std": 0.058,
}

PARTS = ("size", "same", "ratio", "mr", "snapshots", "mu", "bulk")

#: A curve has settled once its smoothed w/w_s is within this of 1 (collapse fits stop there).
TRANSIENT_EXCESS = 0.03

G_PREP = {"m_p": 1.5, "sigma_p": 0.85}
G_REFR = {"m_r": 0.8, "sigma_r": 0.2}


@dataclass(frozen=True)
class Scale:
    """Sizes of the reproduce runs.

    ``T`` of a case at height ``H`` is ``round(T_ref * (H / H_ref) ** T_exp)``.
    """

    sizes: tuple[int, ...]
    same_sizes: tuple[int, ...]
    H_cases: int
    H_big: int
    R: int
    K: int
    T_ref: int
    H_ref: int
    T_exp: float
    T_big: int
    R_big: int
    n_bins: int
    ratio_mr: tuple[float, ...] = (0.4, 0.8, 1.2)
    mr_series: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2)
    refresh: str = "path+neighbours"

    def T(self, H: int) -> int:
        return max(20, int(round(self.T_ref * (H / self.H_ref) ** self.T_exp)))


FULL = Scale(sizes=(10, 14, 20, 28, 40), same_sizes=(10, 20), H_cases=16, H_big=100, R=128,
             K=4, T_ref=3000, H_ref=20, T_exp=1.6, T_big=8000, R_big=16, n_bins=45,
             refresh="path")
QUICK = Scale(sizes=(6, 8, 10), same_sizes=(8,), H_cases=8, H_big=12, R=16, K=4,
              T_ref=150, H_ref=8, T_exp=1.6, T_big=200, R_big=8, n_bins=20,
              ratio_mr=(0.4, 0.8), mr_series=(0.8, 0.2), refresh="path")
#: With the path's neighbours refreshed the transient is over by γ ≈ 10 (not ≈ 200): shorter.
FULL_NEIGHBOURS = replace(FULL, refresh="path+neighbours", T_ref=600, T_big=2000)
QUICK_NEIGHBOURS = replace(QUICK, refresh="path+neighbours", T_ref=60, T_big=80)
SCALES = {("path", False): FULL, ("path", True): QUICK,
          ("path+neighbours", False): FULL_NEIGHBOURS, ("path+neighbours", True): QUICK_NEIGHBOURS}
REFRESH_DIRS = {"path": "refresh_path", "path+neighbours": "refresh_neighbours"}


@dataclass
class Report:
    """What :func:`reproduce` measured and wrote."""

    outdir: Path
    quick: bool
    refresh: str = "path+neighbours"
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    numbers: dict[str, float | str | bool] = field(default_factory=dict)
    run_time_s: float = 0.0

    def text(self) -> str:
        """A plain-text summary of the measured numbers and the files written."""
        lines = [f"band reproduce ({'quick' if self.quick else 'full'}) in "
                 f"{self.run_time_s:.0f} s -> {self.outdir}"]
        for k, v in self.numbers.items():
            lines.append(f"  {k:34s} {v:.4g}" if isinstance(v, float) else f"  {k:34s} {v}")
        if "comparison" in self.tables:
            lines.append("")
            lines.append(self.tables["comparison"].to_string(index=False))
        lines.append("")
        lines += [f"  wrote {p.name}" for p in self.files]
        return "\n".join(lines)
