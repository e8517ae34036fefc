"""Which input a claims ensemble's reversed branch was made with (no LIGGGHTS)."""

from __future__ import annotations

import json

from analysis.pipelines.claims import OLD_REVERSAL, reversal_input
from dem_cases.case import Case
from dem_cases.case.hashing import case_hash
from dem_cases.ensemble import EnsembleDir, realization_cases


def test_a_reversal_ensemble_of_the_old_input_is_named(tmp_path):
    """An ensemble whose recorded case hash is the one of before REVERSE_VERSION 2 (the
    reverse stage re-used the shear stage's drive fix, and the bottom jumped) is said so."""
    case = Case.from_preset("tiny_spheres_straight_reversal")
    ed = EnsembleDir(tmp_path / "ens")
    ed.save(ed.prepare(case, realization_cases(case, 2)))
    assert reversal_input(ed) == "current"
    m = json.loads(ed.manifest.read_text())
    m["case"]["hash"] = case_hash(case.to_dict(), case.timestep, reverse_version=None)
    ed.manifest.write_text(json.dumps(m))
    assert m["case"]["hash"] != case.hash() and reversal_input(ed) == OLD_REVERSAL
    m["case"]["hash"] = "0123456789ab"
    ed.manifest.write_text(json.dumps(m))
    assert reversal_input(ed).startswith("case hash 0123456789ab recorded")
