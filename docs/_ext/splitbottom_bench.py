"""``.. splitbottom-bench-results::``: the newest result of every benchmark, as tables.

Reads the JSON files that ``benchmarks/_results.py`` writes (directory: the config value
``splitbottom_bench_results``, default ``benchmarks/results/``).  Per benchmark the newest full
run is shown (a ``--quick`` smoke run only when there is no full one), with the commit,
machine, CPU count and load it ran with, and every figure: a mapping of scalars becomes a
two-column table, a list of mappings a table with one row per entry.
"""

from __future__ import annotations

import json
from pathlib import Path

from _rstgen import GeneratedRST, escape, list_table, literal

TITLES = {
    "band": "Band model (``splitbottom bench band``)",
    "band_scaling": "Band model, time per event for chosen heights (``bench band --H ...``)",
    "band_window": "Exact solver's pruning window (``splitbottom bench band_window``)",
    "read": "Dump reader (``splitbottom bench read``)",
    "dem": "DEM runner (``splitbottom bench dem``)",
    "dem_inputs": "LIGGGHTS inputs and the timestep margin (``bench dem --sections 4,5,6``)",
    "regress_power": "Regression checks, the power part for chosen changes "
                     "(``bench regress --power-only --changes ...``)",
    "regress_power_table": "Regression checks, the stated power of the statistical mode "
                           "(``splitbottom bench regress_power``)",
}


def load_results(directory: Path) -> dict[str, dict]:
    """The newest record per benchmark name (full runs before quick ones)."""
    best: dict[str, tuple] = {}
    for path in sorted(directory.glob("*.json")):
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if not isinstance(rec, dict) or "bench" not in rec or "figures" not in rec:
            continue
        key = (not rec.get("quick", False), rec.get("timestamp", ""))
        name = rec["bench"]
        if name not in best or key > best[name][0]:
            best[name] = (key, rec, path)
    return {name: {**rec, "_path": path} for name, (_, rec, path) in best.items()}


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        if v == 0 or 1e-3 <= abs(v) < 1e6:
            return f"{v:.4g}" if abs(v) < 1e4 else f"{v:,.0f}"
        return f"{v:.3e}"
    if isinstance(v, int):
        return f"{v:,}" if abs(v) >= 10000 else str(v)
    if isinstance(v, list | tuple):
        return ", ".join(_fmt(x) for x in v)
    return escape(v)


def _figure_lines(name: str, value) -> list[str]:
    title = escape(name.replace("_", " "))
    out = [title, "~" * len(title), ""]
    if isinstance(value, dict):
        scalars = {k: v for k, v in value.items() if not _is_table(v)}
        if scalars:
            rows = [[literal(k), _fmt(v)] for k, v in scalars.items()]
            out += list_table(["figure", "value"], rows, widths=[40, 60])
        for k, v in value.items():
            if _is_table(v):
                out += [f"**{escape(k.replace('_', ' '))}**", ""]
                out += _table(v)
    elif _is_table(value):
        out += _table(value)
    else:
        out += [_fmt(value), ""]
    return out


def _is_table(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _table(rows: list[dict]) -> list[str]:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    return list_table([literal(k) for k in keys], [[_fmt(r.get(k)) for k in keys] for r in rows])


def record_lines(name: str, rec: dict) -> list[str]:
    title = TITLES.get(name, f"``{name}``")
    out = [title, "-" * len(title), ""]
    load = rec.get("load_average")
    meta = [
        ("run", f"{rec.get('timestamp', '?')} ({_fmt(rec.get('wall_s'))} s)"),
        ("command", literal(" ".join(rec.get("command", [])))),
        ("commit", literal(rec.get("commit_short", "?"))
         + (" (with local changes)" if rec.get("dirty") else "")),
        ("machine", escape(f"{rec.get('hostname', '?')}, {rec.get('platform', '?')}, "
                           f"Python {rec.get('python', '?')}")),
        ("CPUs", _fmt(rec.get("cpu_count"))),
        ("load average (1, 5, 15 min)", _fmt(load) if load else "—"),
        ("file", literal(Path(rec["_path"]).name)),
    ]
    if rec.get("quick"):
        out += [".. note::", "", "   A ``--quick`` smoke run: its figures are not "
                "measurements (no full run is stored yet).", ""]
    out += list_table(None, [[k, v] for k, v in meta], widths=[25, 75])
    for key, value in rec.get("figures", {}).items():
        out += _figure_lines(key, value)
    return out


class BenchResults(GeneratedRST):
    def lines(self) -> list[str]:
        directory = Path(self.config.splitbottom_bench_results)
        self.env.note_dependency(str(directory))
        results = load_results(directory) if directory.is_dir() else {}
        for rec in results.values():
            self.env.note_dependency(str(rec["_path"]))
        if not results:
            return ["No benchmark results are stored yet.  ``make bench`` (or "
                    "``splitbottom bench NAME``) writes them to ``benchmarks/results/``; "
                    "rebuild the documentation to see them here.", ""]
        order = [n for n in TITLES if n in results] + sorted(set(results) - set(TITLES))
        out: list[str] = []
        for name in order:
            out += record_lines(name, results[name])
        return out


def setup(app):
    app.add_config_value("splitbottom_bench_results", "benchmarks/results", "env")
    app.add_directive("splitbottom-bench-results", BenchResults)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
