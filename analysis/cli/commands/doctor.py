"""``splitbottom doctor``: what this machine offers the suite."""

from __future__ import annotations

import os

from splitbase.environment import liggghts_info, mpi_info


def _doctor(args) -> int:
    # imported here, not through analysis.cli._lazy: a proxy would put "numba" in sys.modules
    # when the parser is built, and splitbase.numbacache.ensure_cache_dir (and the engine's
    # workers) read that as "numba is imported already"
    import numba

    lig = liggghts_info()
    mpi = mpi_info()
    threads = os.environ.get("NUMBA_NUM_THREADS", "unset")
    rows = [
        ("liggghts", lig["path"] or "MISSING (make bootstrap, or: apt-get install liggghts)"),
        ("liggghts version", lig["version"] or "-"),
        ("mpirun", mpi["path"] or "missing"),
        ("mpi version", mpi["version"] or "-"),
        ("numba", numba.__version__),
        ("numba threads",
         f"{numba.get_num_threads()} (NUMBA_NUM_THREADS={threads}, cores {os.cpu_count()})"),
        ("numba threading layer", str(numba.config.THREADING_LAYER)),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return 0 if lig["path"] else 1


def register(sub) -> None:
    p = sub.add_parser("doctor", help="report LIGGGHTS, MPI and numba on this machine")
    p.set_defaults(func=_doctor)
