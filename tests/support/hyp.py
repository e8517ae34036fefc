"""Hypothesis profiles: ``ci`` (the default, what ``make test`` runs) and ``thorough``.

Choose one with ``HYPOTHESIS_PROFILE=thorough make test`` (the variable, not hypothesis'
``--hypothesis-profile`` option, which would not scale the counts). Tests size their example
counts with :func:`examples`, so the profile scales every property test at once: ``ci`` runs
the counts written in the tests, ``thorough`` ten times as many.
"""

from __future__ import annotations

import os

from hypothesis import settings

#: Example counts of the profiles relative to the counts written in the tests.
SCALE = {"ci": 1, "thorough": 10}

settings.register_profile("ci", deadline=None, print_blob=True)
settings.register_profile("thorough", deadline=None, print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
if PROFILE not in SCALE:
    raise ValueError(f"HYPOTHESIS_PROFILE must be one of {sorted(SCALE)}, got {PROFILE!r}")
settings.load_profile(PROFILE)


def examples(n: int) -> int:
    """``n`` property-test examples under the ``ci`` profile, ``10 n`` under ``thorough``."""
    return n * SCALE[PROFILE]
