"""``bandmodel.run(checkpoint=...)``: a run interrupted between kernel calls (a real SIGINT,
deferred to the end of the call) and continued from its checkpoint is bit for bit the
uninterrupted run — inside a batch, at a batch boundary and in a later batch, with another
chunking on the rerun; a checkpoint of another seed is not continued from."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

import bandmodel
from bandmodel import model

#: two batches (BATCH = 256); zone fields, snapshots and bulk histograms on
PARAMS = {"H": 6, "R": 300, "T": 24, "zone_stats": True, "snapshot_events": [0, 5, 24],
          "bulk_every": 4}
FIELDS = ("surface_hist", "bulk_hist", "path_cost", "mu_final", "gamma_loc_final")


def _same(a, b) -> None:
    for f in FIELDS:
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    assert a.snapshots.keys() == b.snapshots.keys()
    assert all(a.snapshots[k].tobytes() == b.snapshots[k].tobytes() for k in a.snapshots)


def _interrupt_at(call: int):
    """A progress callback that sends this process SIGINT in the ``call``-th report."""
    n = [0]

    def progress(_done):
        n[0] += 1
        if n[0] == call:
            os.kill(os.getpid(), signal.SIGINT)

    return progress


@pytest.fixture(scope="module")
def ref():
    assert model.BATCH == 256
    return bandmodel.run(bandmodel.BandParams.from_dict(PARAMS), seed=4, chunk=3)


# calls of 3 events: 8 per batch; call 8 ends batch 0 (the boundary), 11 is inside batch 1
@pytest.mark.parametrize("call", [1, 5, 8, 11])
def test_an_interrupted_run_continues_bit_for_bit(ref, tmp_path, call):
    p = bandmodel.BandParams.from_dict(PARAMS)
    ck = tmp_path / "ck.npz"
    handler = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt, match="SIGINT"):
        bandmodel.run(p, seed=4, chunk=3, checkpoint=ck, progress=_interrupt_at(call))
    assert signal.getsignal(signal.SIGINT) is handler  # restored
    with np.load(ck) as z:
        assert (int(z["r0"]), int(z["n_done"])) == ((0, 3 * call) if call < 8 else
                                                    (256, 3 * (call - 8)))
        assert int(z["done_events"]) == min(call, 8) * 3 * 256 + max(0, call - 8) * 3 * 44
    done = []
    res = bandmodel.run(p, seed=4, chunk=5, checkpoint=ck, progress=done.append)
    _same(res, ref)
    assert done[0] > 5 * (256 if call < 8 else 44) and done[-1] == 300 * 24  # continued
    assert ck.is_file()  # the caller removes it once the results are written


def test_a_checkpoint_of_another_seed_is_not_continued_from(ref, tmp_path):
    p = bandmodel.BandParams.from_dict(PARAMS)
    ck = tmp_path / "ck.npz"
    with pytest.raises(KeyboardInterrupt):
        bandmodel.run(p, seed=5, chunk=3, checkpoint=ck, progress=_interrupt_at(3))
    done = []
    _same(bandmodel.run(p, seed=4, chunk=3, checkpoint=ck, progress=done.append), ref)
    assert done[0] == 3 * 256  # from the start


def test_without_a_checkpoint_sigint_is_not_deferred(tmp_path):
    # Python's own handler, as in a command-line run (a pytest-xdist worker ignores SIGINT)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            bandmodel.run(bandmodel.BandParams.from_dict(PARAMS), seed=4, chunk=3,
                          progress=_interrupt_at(2))
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
    assert not list(tmp_path.iterdir())


def test_the_periodic_checkpoint_survives_a_hard_stop(ref, tmp_path, monkeypatch):
    """With saves due at every call (the interval and the save-cost bound set to 0), a run
    stopped by an error in call 6 (standing in for a SIGKILL: nothing runs after it) left the
    checkpoint of call 5, and continues from it bit for bit."""
    from bandmodel import _checkpoint

    monkeypatch.setattr(_checkpoint, "CHECKPOINT_SECONDS", 0.0)
    monkeypatch.setattr(_checkpoint, "MAX_SAVE_FRACTION", float("inf"))
    p = bandmodel.BandParams.from_dict(PARAMS)
    ck, n = tmp_path / "ck.npz", [0]

    def die(_done):
        n[0] += 1
        if n[0] == 6:
            raise RuntimeError("hard stop")

    with pytest.raises(RuntimeError, match="hard stop"):
        bandmodel.run(p, seed=4, chunk=3, checkpoint=ck, progress=die)
    with np.load(ck) as z:
        assert (int(z["r0"]), int(z["n_done"])) == (0, 15)
    assert not [q for q in tmp_path.iterdir() if q.name != "ck.npz"]  # no temporary left
    _same(bandmodel.run(p, seed=4, chunk=4, checkpoint=ck), ref)
