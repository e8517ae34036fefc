"""The pipelines a user runs, in one place: plain functions with keyword arguments that the
command line (:mod:`analysis.cli`), the sweep tasks (:mod:`analysis.sweep.tasks`) and the
regression workflow (:mod:`analysis.regress.workflow`) call alike.  They never print: a caller
passes progress callbacks and ``notify`` (a callable receiving the lines to show).

:mod:`~analysis.pipelines.status`
    How complete a run or an ensemble is (:func:`~analysis.pipelines.status.run_status`).
:mod:`~analysis.pipelines.analyze`
    Analyse dumps, a run or an ensemble; load what a calibration fits.
:mod:`~analysis.pipelines.band`
    Run the band model and write it; the paper's model results (``reproduce``).
:mod:`~analysis.pipelines.calibrate`
    :class:`~analysis.pipelines.calibrate.FitOptions`; calibrate and compare.
:mod:`~analysis.pipelines.demo`
    The main job of ``make demo``.
:mod:`~analysis.pipelines.products`
    The coarse-grained fields and the HTML report of a target.

The modules are imported one by one (``from analysis.pipelines.analyze import analyze``), so
that a command pays only for the libraries of its own pipeline.
"""
