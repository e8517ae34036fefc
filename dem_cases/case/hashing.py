"""The two hashes of a case: the run directory's key and the settled packing's key.

Both are :func:`splitbase.files.canonical_digest` (12 hex digits) of canonical parameter
mappings; bump :data:`MODEL_VERSION` when a change of the schema or of the rendered inputs
changes what a case simulates.
"""

from __future__ import annotations

import copy

from splitbase.files import canonical_digest

__all__ = ["MODEL_VERSION", "case_hash", "packing_hash"]

#: enters both hashes: bump it when a change of the schema or of the rendered inputs changes
#: what a case simulates, so that stale run directories and cached packings are not reused
MODEL_VERSION = 2
#: enters the packing hash of multisphere cases only: 2 = the settled restart is written after
#: a ``run 0`` (version 1 restarts could hold a body whose centre had crossed the periodic
#: boundary since the last reneighbouring; LIGGGHTS deletes such a body when it reads them)
MULTISPHERE_PACKING_VERSION = 2
#: enters the case hash of cases with ``protocol.reverse`` only: 2 = the reverse stage drives
#: the bottom with a fix of its own ID (``drive_reverse``).  Version 1 re-declared the shear
#: stage's ``fix drive ... move``, whose original coordinates and time origin LIGGGHTS restores
#: from the restart, so the driven bottom jumped by about a grain diameter (2.4 mm in
#: ``tiny_spheres_straight_reversal``) in the first step after the reversal and kicked the
#: packing (kinetic energy per grain ×60).  Forward cases keep their hashes.
REVERSE_VERSION = 2


def case_hash(params: dict, timestep: float, reverse_version: int | None = REVERSE_VERSION
              ) -> str:
    """12 hex digits of the canonical parameters (name, description, realizations excluded).

    Parameters
    ----------
    params : dict
        :meth:`Case.to_dict` (defaults filled, lengths in metres, None fields omitted).
    timestep : float
        The case's timestep (s).
    reverse_version : int or None
        :data:`REVERSE_VERSION` (None: the hash a reversal case had before it, version 1).

    Returns
    -------
    str
        The hash of the case.
    """
    d = copy.deepcopy(params)
    d.pop("name")
    d.pop("description")
    # the number of realizations does not change what one run simulates: an ensemble's hash
    # (dem_cases.ensemble.ensemble_hash) adds it to this one
    d.pop("realizations", None)
    d["timestep"] = timestep
    d["model_version"] = MODEL_VERSION
    if d.get("protocol", {}).get("reverse") and reverse_version is not None:
        d["reverse_version"] = reverse_version
    return canonical_digest(d)


def packing_hash(params: dict, timestep: float) -> str:
    """12 hex digits of what determines the settled packing.

    Geometry (without the split radius: the cylinder's split only matters once it rotates),
    grains, material, fill/settle parameters, seed and the timestep.  The drive, shear targets
    and output do not enter.

    Parameters
    ----------
    params : dict
        The canonical parameters (the validated case's dict, None fields kept).
    timestep : float
        The case's timestep (s).

    Returns
    -------
    str
        The packing hash.
    """
    g = dict(params["geometry"])
    g.pop("split_radius", None)
    p = params["protocol"]
    fill = {k: p[k] for k in ("fill_fraction", "insert_fraction", "settle_ke",
                              "settle_check", "settle_max_time")}
    # a field added later enters only when set, so the packings cached before keep their hash
    gr = {k: v for k, v in params["grains"].items() if not (k == "clump_seed" and v is None)}
    return canonical_digest({
        "geometry": g, "grains": gr, "material": params["material"],
        "fill": fill, "seed": params["seed"], "timestep": timestep,
        "model_version": MODEL_VERSION,
        **({"multisphere_packing_version": MULTISPHERE_PACKING_VERSION}
           if params["grains"]["shape"] != "sphere" else {}),
    })
