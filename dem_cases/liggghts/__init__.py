"""Driving the LIGGGHTS binary: logs, processes and MPI, restarts, dump checks.

``log``
    :class:`~dem_cases.liggghts.log.LogMonitor`, :func:`~dem_cases.liggghts.log.parse_log`.
``process``
    :func:`~dem_cases.liggghts.process.run_input` and the command line / MPI helpers.
``restart``
    :func:`~dem_cases.liggghts.restart.verify_restart`,
    :func:`~dem_cases.liggghts.restart.last_good_restart`.
``checks``
    :func:`~dem_cases.liggghts.checks.check_dump_frame`.

The machine's LIGGGHTS binary and MPI (``splitbottom doctor``) are found by
:mod:`splitbase.environment`.
"""
