"""The ``run.json`` of a run directory: the one parser of its layout.

A run directory holds the dumps of one DEM run and a ``run.json`` that says what the dumps do
not carry (geometry, grain diameter, timestep, drive).  Two layouts are understood: flat keys
(:data:`RUN_JSON_KEYS`, for run directories written by hand), and the layout the ``dem_cases``
runner writes (``timestep``; ``geometry: {kind, d, ...}``; ``dumps: {kind: pattern}``).
:func:`flatten_run_json` maps both onto the flat keys; the observables
(:meth:`analysis.observables.series.CellParams.from_mapping`) and the calibration
(:func:`analysis.calibration.load_curve`) read them from there.
"""

from __future__ import annotations

import glob
import re
from pathlib import Path

# read_run_json: dem_cases' reader (the present names of older run.json files), re-exported
from dem_cases.rundir import RunDir, present_names, read_run_json

__all__ = ["BRANCHES", "DEFAULT_DUMP_PATTERNS", "DUMP_PREFERENCE", "OLD_FLAT_KEYS",
           "REVERSE_ACCUMULATION", "RUN_JSON_KEYS", "branch_inputs", "default_dump_output",
           "find_inputs", "flatten_run_json", "is_run_dir", "is_surface_dump_name",
           "is_surface_kind", "read_run_json"]

#: Keys of a run directory's ``run.json`` that :meth:`CellParams.from_mapping` reads.
RUN_JSON_KEYS = {
    "geometry": "'straight' or 'cylinder'",
    "d": "grain diameter [m] (sphere diameter, or rod diameter for multisphere rods)",
    "timestep": "DEM timestep [s]",
    "speed": "straight cell: speed of the moving slider relative to the fixed one [m/s] "
             "(was 'slider_speed', still read)",
    "fixed_speed": "straight cell: speed of the 'fixed' side along x [m/s] (default 0)",
    "angular_velocity": "cylindrical cell: angular velocity of the bottom disk [rad/s] "
                        "(sign = sense; was 'omega', still read)",
    "axis": "cylindrical cell: [x, y] of the vertical axis [m] (default: box centre)",
    "z_bottom": "height of the cell bottom [m] (default: lowest grain bottom of frame 0)",
    "dumps": "dump file or glob pattern, relative to the run directory",
    "shear_start": "timestep at which the drive started, γ = 0 (default: the first frame)",
    "types": "LIGGGHTS atom types of the flowing grains, e.g. [1] (default [1]; null: all)",
    "complete_dump": "whether the dumps hold every flowing grain (default true; false for a "
                     "surface dump: then no packing fraction is computed)",
}

#: dump kinds of a dem_cases run.json "dumps" mapping, in order of preference
DUMP_PREFERENCE = ("shear_grains", "bulk", "grains", "shear_surface", "surface")

#: dem_cases ``geometry`` keys read as flat keys (lengths in m, speeds in m/s, the angular
#: velocity in rad/s); older run.json files' names (``d_m``, ``speed_m_s`` ...) are renamed on
#: reading (:func:`dem_cases.rundir.present_names`)
_GEOMETRY_KEYS = ("d", "speed", "angular_velocity", "z_bottom", "fill_height", "split_radius")

#: flat keys of older run.json files (and analysis outputs) -> their present name; like the
#: other flat keys they win over the nested ones, and the present name wins over the old one
OLD_FLAT_KEYS = {"slider_speed": "speed", "omega": "angular_velocity"}


def is_run_dir(path) -> bool:
    """Whether ``path`` is a directory with a ``run.json``."""
    return (Path(path) / "run.json").exists()


def flatten_run_json(meta: dict) -> dict:
    """Map a run.json onto :data:`RUN_JSON_KEYS`.

    Accepts the flat keys above, and the layout written by ``dem_cases`` (``timestep``;
    ``geometry: {kind, d, speed | angular_velocity, z_bottom, axis}`` with the cylinder axis
    at the origin unless ``axis`` is given; ``dumps: {kind: pattern}``, of which the first of
    :data:`DUMP_PREFERENCE` present is used; a surface kind, :func:`is_surface_kind`, gives
    ``complete_dump = False``).  Flat keys win over nested ones.  The dem_cases
    layout also gives ``fill_height`` and ``split_radius`` [m] when present, and
    ``shear_start`` from ``shear_start_step`` (or, in run directories written before that key,
    from ``stages.shear.first_step``).  The names of older run.json files are still read: the
    unit-suffixed keys (``timestep_s``, ``geometry.d_m``, ``geometry.speed_m_s``,
    ``geometry.angular_velocity_rad_s``, ...: :func:`dem_cases.rundir.present_names`), the
    flat keys of :data:`OLD_FLAT_KEYS` (``slider_speed`` for ``speed``, ``omega`` for
    ``angular_velocity``), and ``grain_diameter`` for ``d`` when nothing else gives it.

    Parameters
    ----------
    meta : dict
        A run.json mapping.

    Returns
    -------
    dict
        The flat keys found.
    """
    meta = present_names(meta)
    flat = {}
    geo = meta.get("geometry")
    if isinstance(geo, dict):
        if "kind" in geo:
            flat["geometry"] = geo["kind"]
        flat.update({k: geo[k] for k in _GEOMETRY_KEYS if k in geo})
        if geo.get("kind") == "cylinder":
            flat["axis"] = tuple(geo.get("axis", (0.0, 0.0)))
    dumps = meta.get("dumps")
    if isinstance(dumps, dict) and dumps:
        kind = _dump_kind(dumps)
        flat["dumps"] = dumps[kind]
        if is_surface_kind(kind):
            flat["complete_dump"] = False
    for key, value in meta.items():
        if key in RUN_JSON_KEYS and not isinstance(value, dict) and key not in (
                "geometry", "dumps") or key in ("geometry", "dumps") and isinstance(value, str):
            flat[key] = value
    start = meta.get("shear_start_step")
    shear = meta.get("stages", {}).get("shear") if isinstance(meta.get("stages"), dict) else None
    if start is None and isinstance(shear, dict):
        start = shear.get("first_step")
    if start is not None and "shear_start" not in flat:
        flat["shear_start"] = int(start)
    for old, new in OLD_FLAT_KEYS.items():
        if old in meta and new not in meta and not isinstance(meta[old], dict):
            flat[new] = meta[old]
    if "d" not in flat and "grain_diameter" in meta:
        flat["d"] = meta["grain_diameter"]
    return flat


def is_surface_kind(kind: str) -> bool:
    """Whether a dem_cases dump kind is a surface dump (``surface``, ``shear_surface``,
    ``reverse_surface``): its frames hold only the grains within ``output.surface_depth`` of
    the top (``dump_modify thresh``), not the whole packing."""
    return str(kind).endswith("surface")


def is_surface_dump_name(pattern) -> bool:
    """Whether a dump file or pattern is named as the dem_cases surface dumps are
    (``<stage>_surface.<step>.txt``; the word ``surface`` between ``_ . -`` or the ends)."""
    return re.search(r"(^|[_.-])surface([_.-]|$)", Path(str(pattern)).name) is not None


def _dump_kind(dumps: dict) -> str:
    """The dump kind analysed: the first of :data:`DUMP_PREFERENCE`, else the first kind that
    is not of the reversed branch (``reverse_*``, read only by :func:`branch_inputs`)."""
    forward = [k for k in dumps if not str(k).startswith("reverse_")] or list(dumps)
    return next((k for k in DUMP_PREFERENCE if k in dumps), forward[0])


#: the branches of a run: the forward shear and, with ``protocol.reverse``, the reversed one
BRANCHES = ("forward", "reverse")
#: γ of the reversed branch: the strain path length ``Σ_k |Δγ_k|``
#: (CellParams.gamma_accumulation).
#: After the reversal the surface zone can keep shearing the old way for some pairs (the
#: calibration beads' ensemble at H = 15.6 d, run with the bottom's jump at the reversal: its
#: first four pooled reversed pairs, Δγ = -0.052 ... -0.016, docs/science/claims.rst), and the
#: net ``|Σ Δγ|`` then first grows, falls back to 0 and grows again; the path length counts
#: the strain the zone underwent since the reversal.
REVERSE_ACCUMULATION = "path"


def branch_inputs(run_dir, branch: str = "forward") -> tuple[str, dict]:
    """The dumps and the run.json mapping of one branch of a dem_cases run.

    ``forward`` is what :func:`find_inputs` gives.  ``reverse`` is the stage after the
    reversal of the drive: its frames (the forward kind with ``shear_`` replaced by
    ``reverse_``), γ counted from the reversal (``shear_start_step`` = the reverse stage's
    first step) and the drive's sign flipped (``geometry.speed`` or
    ``geometry.angular_velocity``), so that the normalised profiles D = u / drive rise from 0
    to 1 as the forward ones do; γ is the strain path length (``gamma_accumulation =
    "path"``, :data:`REVERSE_ACCUMULATION`: ``Σ_k |Δγ_k|`` of the pairs, never decreasing).

    Parameters
    ----------
    run_dir : path-like
        A dem_cases run directory.
    branch : {"forward", "reverse"}

    Returns
    -------
    (str, dict)
        The dump pattern and the run.json mapping to give :meth:`CellParams.from_mapping`.

    Raises
    ------
    ValueError
        An unknown branch, or a run without a completed reverse stage (the message names
        run.json and the stage).
    """
    if branch not in BRANCHES:
        raise ValueError(f"branch: expected one of {list(BRANCHES)}, got {branch!r}")
    dumps, meta, _ = find_inputs(run_dir)
    if branch == "forward":
        return dumps, meta
    path = Path(run_dir)
    st = (meta.get("stages") or {}).get("reverse") if isinstance(meta.get("stages"), dict) \
        else None
    if not isinstance(st, dict):
        raise ValueError(f"{path / 'run.json'}: stages has no 'reverse' (the case has no "
                         f"protocol.reverse = true)")
    if st.get("status") != "completed":
        raise ValueError(f"{path / 'run.json'}: stages.reverse is {st.get('status')!r}, "
                         f"expected 'completed' (resume it with `splitbottom dem run {path}`)")
    kinds = meta.get("dumps") if isinstance(meta.get("dumps"), dict) else {}
    fwd = _dump_kind(kinds) if kinds else ""
    kind = "reverse_" + fwd.removeprefix("shear_")
    if kind not in kinds:
        raise ValueError(f"{path / 'run.json'}: dumps has no {kind!r} (the reversed branch of "
                         f"the analysed kind {fwd!r}); have {sorted(kinds)}")
    out = dict(meta)
    out["dumps"] = {kind: kinds[kind]}
    out["shear_start_step"] = int(st["first_step"])
    geo = dict(present_names(meta).get("geometry") or {})
    for key in ("speed", "angular_velocity", "drive_speed"):
        if key in geo and geo[key] is not None:
            geo[key] = -float(geo[key])
    out["geometry"] = geo
    for key in ("speed", "angular_velocity", "slider_speed", "omega"):
        if isinstance(out.get(key), (int, float)):
            out[key] = -float(out[key])
    out["gamma_accumulation"] = REVERSE_ACCUMULATION
    return str(path / kinds[kind]), out


#: Dump names tried in a run directory when run.json has no "dumps" key.
DEFAULT_DUMP_PATTERNS = ("dump*.gz", "dump.*", "dump*", "post/dump*")


def _not_sheared(path: Path, meta: dict) -> str | None:
    """Why a splitbottom run directory has no frames yet (its status and stage, and what to
    do), or None when run.json says nothing of stages."""
    stages = meta.get("stages")
    if not isinstance(stages, dict) or not stages:
        return None
    status = meta.get("status")
    stage = next((n for n, s in stages.items() if isinstance(s, dict)
                  and s.get("status") != "completed"), None)
    if status == "completed" or stage is None:
        return None
    at = f" at stage {stage!r} ({stages[stage].get('status')})"
    todo = (f"wait for it to finish (`splitbottom dem status {path}`)" if status == "running"
            else f"resume it with `splitbottom dem run {path}`")
    return (f"{path}: the run is {status}{at} and has written no frame yet (frames are "
            f"written from the shear stage on); {todo}")


def _dumps_in_dir(path: Path, meta: dict) -> str:
    pattern = flatten_run_json(meta).get("dumps")
    if pattern is not None:
        dumps = str(path / pattern)
        if not glob.glob(dumps):
            why = _not_sheared(path, meta)
            raise FileNotFoundError(why or f"run.json 'dumps' = {pattern!r} matches no file "
                                    f"in {path}")
        return dumps
    for pattern in DEFAULT_DUMP_PATTERNS:
        hits = sorted(p for p in glob.glob(str(path / pattern))
                      if Path(p).is_file() and "local" not in Path(p).name)
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            return str(path / pattern)
    raise FileNotFoundError(_not_sheared(path, meta) or (
        f"no dump file in {path} (tried {', '.join(DEFAULT_DUMP_PATTERNS)}); give run.json "
        f"'dumps' or the dump path"))


def find_inputs(target: str | Path) -> tuple[str, dict, Path]:
    """The inputs of a dump, dump pattern or run directory.

    Parameters
    ----------
    target : str or path-like
        A dump file, a glob pattern of dump files, or a run directory.

    Returns
    -------
    dumps : str
        The dump path or pattern to read.
    meta : dict
        The ``run.json`` beside the dumps (empty when there is none).
    default_out : pathlib.Path
        Where the analysis goes by default: ``<run dir>/analysis`` for a directory,
        :func:`default_dump_output` (under the working directory) for dumps.
    """
    path = Path(target)
    if path.is_dir():
        meta = read_run_json(path) if is_run_dir(path) else {}
        if meta and meta.get("status") not in (None, "running"):
            missing = RunDir(path).missing_frames()
            if missing:
                raise FileNotFoundError(f"{path}: frames its run.json records are gone "
                                        f"({missing}); restore them, or rerun the run "
                                        f"(`splitbottom dem run --fresh`)")
        return _dumps_in_dir(path, meta), meta, path / "analysis"
    first = sorted(glob.glob(str(target)))
    if not first:
        raise FileNotFoundError(f"{target}: no such file or pattern")
    parent = Path(first[0]).parent
    meta = read_run_json(parent) if is_run_dir(parent) else {}
    return str(target), meta, default_dump_output(target)


def default_dump_output(target: str | Path) -> Path:
    """Where the analysis of a dump or dump pattern goes by default: ``analysis-<name>``
    under the working directory (``<name>``: the file name up to its first glob character),
    never beside the dumps, which may be another's or read-only."""
    name = re.split(r"[*?\[]", Path(target).name, maxsplit=1)[0].strip("._-") or "dumps"
    return Path.cwd() / f"analysis-{name}"
