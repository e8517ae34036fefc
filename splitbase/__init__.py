"""The neutral base of splitbottom: what every package may import and that imports none of them.

- :mod:`splitbase.files`: atomic writes, JSON and TOML I/O, canonical content digests;
- :mod:`splitbase.provenance`: the ``manifest.json`` of every output directory, versions,
  the git commit, :func:`~splitbase.provenance.utc_now`;
- :mod:`splitbase.environment`: what this machine offers (the LIGGGHTS binary, MPI);
- :mod:`splitbase.jit`: the numba flags of every kernel of the suite;
- :mod:`splitbase.numbacache`: the persistent numba cache directory of the command;
- :mod:`splitbase.stats`: the delete-one jackknife;
- :mod:`splitbase.validation`: :class:`~splitbase.validation.ConfigModel`, the one mechanism
  of validated configuration, and the reading of pydantic's errors;
- :mod:`splitbase.extras`: the optional dependencies (a missing one names its extra).

``tests/test_layout.py`` enforces that nothing here imports ``bandmodel``, ``dem_cases`` or
``analysis``.
"""
