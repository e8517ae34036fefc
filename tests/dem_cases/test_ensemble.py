"""Ensembles of realizations without LIGGGHTS: seeds, realization cases, hashes, the manifest,
skipping finished realizations and recording failed ones (sequentially and on an executor).

The runs here fail at once (a LIGGGHTS binary that does not exist), which is the failure path
the claims are about; the real runs are in ``test_ensemble_dem.py``.
"""

from __future__ import annotations

import json
import pickle
from concurrent.futures import ThreadPoolExecutor

import pytest
from case_helpers import BASE, with_

from dem_cases import ensemble as ens
from dem_cases.case import Case, CaseError
from dem_cases.errors import RunDirError
from dem_cases.render import liggghts_seed
from dem_cases.rundir import RunDir

MISSING = "/nonexistent/liggghts-for-a-test"


def test_realization_seed_index_zero_is_the_seed_and_others_are_distinct_and_valid():
    for seed in (1, 2, 1001, 12345, 2**31 - 2, 2**31 - 1):
        seeds = [ens.realization_seed(seed, i) for i in range(500)]
        assert seeds[0] == seed
        assert len(set(seeds)) == 500
        assert all(isinstance(s, int) and 1 <= s <= 2**31 - 1 for s in seeds)
        # deterministic
        assert seeds == [ens.realization_seed(seed, i) for i in range(500)]
        # LIGGGHTS seeds derived from them are primes > 10000 and distinct too
        ins = [liggghts_seed(s, "insert") for s in seeds[:50]]
        assert len(set(ins)) == 50 and min(ins) > 10000


def test_neighbouring_seeds_do_not_share_their_realizations():
    a = {ens.realization_seed(1000, i) for i in range(1, 200)}
    b = {ens.realization_seed(1001, i) for i in range(1, 200)}
    assert not a & b


@pytest.mark.parametrize(("seed", "index"), [(0, 1), (2**31, 1), (1.5, 1), (5, -1), (5, True)])
def test_realization_seed_refuses_bad_input(seed, index):
    with pytest.raises(ValueError, match="expected an integer"):
        ens.realization_seed(seed, index)


def test_realizations_field_default_hash_and_validation():
    c1 = Case.from_dict(BASE)
    assert c1.realizations == 1
    c4 = Case.from_dict(with_(BASE, "realizations", 4))
    assert c4.realizations == 4 and c4.to_dict()["realizations"] == 4
    # N does not change what one run simulates: not in the case hash, but in the ensemble's
    assert c4.hash() == c1.hash() and c4 != c1
    assert ens.ensemble_hash(c4) != ens.ensemble_hash(c1)
    with pytest.raises(CaseError, match=r"realizations: expected an integer in \[1, 10000\], "
                                        r"got 0"):
        Case.from_dict(with_(BASE, "realizations", 0))


def test_realizations_in_the_schema_reference():
    from dem_cases.case.schema import reference_rst

    assert "``realizations``" in reference_rst()


def test_realization_cases_have_own_seed_hash_and_one_realization():
    case = Case.from_dict(with_(BASE, "realizations", 3))
    cases = ens.realization_cases(case)
    assert [c.seed for c in cases] == [ens.realization_seed(case.seed, i) for i in range(3)]
    assert all(c.realizations == 1 for c in cases)
    assert cases[0].hash() == case.hash()
    assert len({c.hash() for c in cases}) == 3
    assert len({c.packing_hash() for c in cases}) == 3
    # everything but the seed and N is the case
    for c in cases:
        d, ref = c.to_dict(), case.to_dict()
        assert {k for k in d if d[k] != ref[k]} <= {"seed", "realizations"}
    assert len(ens.realization_cases(case, 5)) == 5
    with pytest.raises(CaseError, match="realizations"):
        ens.realization_cases(case, 0)


def test_clump_realizations_share_the_case_shapes_and_timestep_but_not_the_packing():
    # the shapes set the timestep (smallest clump sphere), hence the steps of a stage and the
    # strains of its frames: realizations with their own shapes could not be pooled frame by
    # frame (calib_corundum_straight: dt 6.89e-6 / 7.36e-6 / 7.16e-6 / 6.95e-6 s before)
    case = Case.from_preset("calib_corundum_straight")
    cases = ens.realization_cases(case)
    assert len({c.seed for c in cases}) == len(cases) == 4
    ref = [(t.radii.tolist(), t.centers.tolist()) for t in case.templates]
    for c in cases:
        assert [(t.radii.tolist(), t.centers.tolist()) for t in c.templates] == ref
        assert c.timestep == case.timestep
    assert cases[0].hash() == case.hash() and "clump_seed" not in cases[0].to_dict()["grains"]
    assert len({c.hash() for c in cases}) == len({c.packing_hash() for c in cases}) == 4
    # a case seed of its own draws other shapes, unless the clump seed is given
    other = Case.from_dict(dict(case.to_dict(), seed=cases[1].seed))
    assert [t.radii.tolist() for t in other.templates] != [r for r, _ in ref]
    assert cases[1].templates[0].radii.tolist() == ref[0][0]
    with pytest.raises(CaseError, match="clump_seed"):
        Case.from_dict(with_(BASE, "grains.clump_seed", 7))  # BASE has spheres


def _assert_manifest(path, n):
    m = json.loads((path / ens.MANIFEST).read_text())
    assert m["n_realizations"] == n and len(m["realizations"]) == n
    assert [r["index"] for r in m["realizations"]] == list(range(n))
    for r in m["realizations"]:
        assert r["run_dir"] == f"realizations/r{r['index']:03d}-{r['hash']}"
    return m


def test_failed_realizations_are_recorded_and_do_not_stop_the_others(tmp_path):
    case = Case.from_dict(with_(BASE, "realizations", 3))
    seen = []
    res = ens.run_ensemble(case, tmp_path / "e", binary=MISSING,
                           progress=lambda d, t: seen.append((d, t)))
    assert res.status == "failed" and sorted(res.failed) == [0, 1, 2]
    assert set(res.failed.values()) == {"liggghts-missing"}
    assert res.ran == [0, 1, 2]
    assert seen == [(0, 3), (1, 3), (2, 3), (3, 3)]
    m = _assert_manifest(tmp_path / "e", 3)
    assert m["status"] == "failed"
    assert all(r["status"] == "failed" and r["reason"] == "liggghts-missing"
               and "message" in r["error"] for r in m["realizations"])
    assert ens.is_ensemble_dir(tmp_path / "e")
    assert not ens.is_ensemble_dir(tmp_path)
    back = Case.from_toml(tmp_path / "e" / "case.toml")
    assert back == case and back.realizations == 3


def test_finished_realization_is_skipped_on_an_executor(tmp_path):
    case = Case.from_dict(with_(BASE, "realizations", 3))
    cases = ens.realization_cases(case)
    path = tmp_path / "e"
    # realization 1 finished earlier (its run.json says so)
    done = RunDir(path / f"realizations/r001-{cases[1].hash()}").create()
    done.save({"status": "completed", "case": {"hash": cases[1].hash()}})
    with ThreadPoolExecutor(max_workers=2) as pool:
        res = ens.run_ensemble(case, path, executor=pool, binary=MISSING)
    assert res.ran == [0, 2] and sorted(res.failed) == [0, 2]
    assert res.completed == [1]
    m = _assert_manifest(path, 3)
    assert [r["status"] for r in m["realizations"]] == ["failed", "completed", "failed"]
    assert res.run_dirs[1] == done.path
    lines = "\n".join(res.summary_lines())
    assert "1/3 realizations completed" in lines and "liggghts-missing" in lines


def test_directory_of_another_ensemble_is_refused(tmp_path):
    case = Case.from_dict(with_(BASE, "realizations", 2))
    ens.run_ensemble(case, tmp_path / "e", binary=MISSING)
    other = Case.from_dict(with_(BASE, "realizations", 3))
    with pytest.raises(RunDirError, match="holds ensemble"):
        ens.run_ensemble(other, tmp_path / "e", binary=MISSING)


def test_default_directory_and_status_records(tmp_path):
    case = Case.from_dict(with_(BASE, "realizations", 2))
    res = ens.run_ensemble(case, runs_root=tmp_path, binary=MISSING, n=2)
    assert res.ensemble_dir == ens.default_ensemble_dir(case, tmp_path)
    assert res.ensemble_dir.name == f"{case.name}-x2-{ens.ensemble_hash(case)}"
    recs = ens.EnsembleDir(res.ensemble_dir).records()
    assert [r["status"] for r in recs] == ["failed", "failed"]
    assert len(ens.status_lines(recs)) == 2


def test_run_realization_arguments_pickle(tmp_path):
    case = ens.realization_cases(Case.from_dict(BASE), 2)[1]
    args = pickle.loads(pickle.dumps((ens.run_realization, case.to_dict(), str(tmp_path))))
    out = args[0](args[1], args[2], binary=MISSING)
    assert out["status"] == "failed" and out["reason"] == "liggghts-missing"
    import tomli_w

    out = ens.run_realization(tomli_w.dumps(case.to_dict()), tmp_path / "r", binary=MISSING)
    assert out["reason"] == "liggghts-missing"


def test_bad_np_before_any_file(tmp_path):
    with pytest.raises(ValueError, match="np: expected"):
        ens.run_ensemble(Case.from_dict(BASE), tmp_path / "e", np=0)
    assert not (tmp_path / "e").exists()


def test_the_task_pickles_to_another_process(tmp_path):
    """The executor path with a process pool: run_realization and its arguments go to another
    Python process (as to a dask worker) and its record comes back into the manifest."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    case = Case.from_dict(with_(BASE, "realizations", 2))
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        res = ens.run_ensemble(case, tmp_path / "e", executor=pool, binary=MISSING)
    assert res.failed == {0: "liggghts-missing", 1: "liggghts-missing"}
    m = _assert_manifest(tmp_path / "e", 2)
    assert all("not found" in r["error"]["message"] for r in m["realizations"])


def test_an_ensemble_into_a_single_run_directory_is_refused_and_changes_nothing(tmp_path):
    """Found by hand: `dem run CASE --realizations 4 -o DIR` where DIR holds a completed single
    run wrote ensemble.json and realizations/ beside its run.json."""
    case = Case.from_dict(with_(BASE, "realizations", 4))
    single = RunDir(tmp_path / "run").create()
    single.save({"status": "completed", "case": {"hash": case.hash()}})
    before = sorted(p.name for p in single.path.iterdir())
    with pytest.raises(RunDirError, match="run directory of a single run"):
        ens.run_ensemble(case, single.path, binary=MISSING)
    assert sorted(p.name for p in single.path.iterdir()) == before


def test_a_single_run_into_an_ensemble_directory_is_refused(tmp_path):
    from dem_cases.runner import run_case

    case = Case.from_dict(with_(BASE, "realizations", 2))
    ens.run_ensemble(case, tmp_path / "e", binary=MISSING)
    before = sorted(p.name for p in (tmp_path / "e").iterdir())
    one = Case.from_dict(with_(BASE, "realizations", 1))
    with pytest.raises(RunDirError, match="is an ensemble directory"):
        run_case(one, tmp_path / "e", binary="/bin/true")  # found; refused before it runs
    assert sorted(p.name for p in (tmp_path / "e").iterdir()) == before
