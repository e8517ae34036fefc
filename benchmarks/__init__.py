"""The benchmark scripts (``bench_<name>.py``), installed with the package so that
``splitbottom bench NAME`` runs them from a wheel as from a checkout.

Each script is a program of its own (``python benchmarks/bench_band.py`` in a checkout); the
command runs it by its file (:mod:`analysis.cli.commands.bench` finds this directory beside the
``analysis`` package, in the source tree or in site-packages, without importing it).  Nothing
in the suite's packages imports this one.
"""
