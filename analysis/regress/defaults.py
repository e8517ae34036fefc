"""Defaults of the regression workflow shared by :func:`analysis.regress.record`,
:func:`analysis.regress.check`, ``splitbottom regress`` and the pytest plugin (a light module:
the command line's parser and the plugin import it at start-up)."""

__all__ = ["DEFAULT_REALIZATIONS"]

#: realizations per case of a baseline (record) and of a check: the same count, so that the
#: default check's two samples are balanced (issue 25); an exact check reruns as many of the
#: baseline's seeds
DEFAULT_REALIZATIONS = 4
