"""Run the band model and write it: ``splitbottom band run``, the demo's reference run and
the band points of a sweep all go through :func:`write_band` (and :func:`run_band`)."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from analysis.band import BandRun, NotStationaryWarning, simulate
from analysis.band.config import BandConfig, check_time, load_config, parse_config
from analysis.band.output import write_run
from analysis.band.reproduce import reproduce
from analysis.outputs import open_output
from splitbase.files import canonical_digest
from splitbase.provenance import describe_input

#: reproduce: the paper's model results (``splitbottom band reproduce``), here so that the
#: command line finds every band-model pipeline in this module
__all__ = ["CHECKPOINT", "BandOutcome", "as_config", "reproduce", "run_band", "write_band"]

#: The checkpoint of an interrupted ``band run`` in its output directory (the command's own
#: file, recorded in the manifest; removed once the results are written)
CHECKPOINT = "band_checkpoint.npz"


@dataclass
class BandOutcome:
    """A band-model run and its files.

    Attributes
    ----------
    run : BandRun
    config : BandConfig
    files : dict
        File role -> path (:func:`analysis.band.output.write_run`).
    elapsed_s : float
        Wall time of the model run.
    warnings : list of str
        The stationarity warnings (the run did not reach its stationary state).
    """

    run: BandRun
    config: BandConfig
    files: dict
    elapsed_s: float
    warnings: list

    @property
    def stationary(self):
        """The stationary zone (:attr:`analysis.band.BandRun.stationary`)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotStationaryWarning)
            return self.run.stationary


def as_config(config, source: str = "config") -> BandConfig:
    """A :class:`~analysis.band.config.BandConfig` from itself, a configuration dict
    (``[model]``, ``[run]``, ``[analysis]`` tables) or a TOML file's path."""
    if isinstance(config, BandConfig):
        return config
    if isinstance(config, Mapping):
        return parse_config(dict(config), source=source)
    return load_config(config)


def write_band(brun: BandRun, cfg: BandConfig, out, elapsed_s: float) -> BandOutcome:
    """Write a band-model run into ``out`` (:func:`analysis.band.output.write_run`); the
    stationarity warnings are collected, not shown."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NotStationaryWarning)
        _ = brun.stationary
    files = write_run(brun, cfg, Path(out), elapsed_s=elapsed_s)
    return BandOutcome(brun, cfg, files, elapsed_s, [str(w.message) for w in caught])


def run_band(config, out, *, seed: int | None = None, progress: Callable | None = None,
             claim: bool = True, overwrite: bool = False, arguments: Mapping | None = None,
             source=None, force: bool = False,
             notify: Callable[[str], None] | None = None) -> BandOutcome:
    """Run the band model of ``config`` and write it into ``out``.

    Parameters
    ----------
    config : BandConfig, dict or path-like
        The configuration (validated before any work: :func:`as_config`).
    out : path-like
        Output directory.
    seed : int, optional
        Override the configuration's seed (>= 0).
    progress : callable, optional
        ``(done, total)`` over the events.
    claim : bool
        Claim ``out`` with its own ``manifest.json`` (False when a caller's manifest covers
        it, as the demo's does).
    overwrite : bool
        Replace another command's or another configuration's results in ``out``.
    arguments : mapping, optional
        The command's arguments, recorded in the manifest.
    source : path-like, optional
        The configuration's file, recorded in the manifest (default: ``config`` when it is a
        path).
    force : bool
        Run even when the estimated time exceeds the budget (:func:`~analysis.band.config.
        check_time`, checked before anything is written).
    notify : callable, optional
        Receives a line when the run continues from a checkpoint.

    Returns
    -------
    BandOutcome

    Notes
    -----
    The first Ctrl-C (SIGINT) or SIGTERM stops the run when the current kernel call returns
    (about :data:`bandmodel.model.CHUNK_SECONDS`), after saving the state into
    ``out/band_checkpoint.npz`` (:data:`CHECKPOINT`; also saved every
    :data:`bandmodel._checkpoint.CHECKPOINT_SECONDS`); the manifest then says ``interrupted``
    and lists the checkpoint.  A rerun of the same configuration and seed into ``out``
    continues from it, bit for bit the uninterrupted run, and removes it once the results are
    written.  (With ``claim=False`` nothing is checkpointed.)
    """
    cfg = as_config(config, source=str(config) if not isinstance(config, Mapping) else "config")
    if source is None and isinstance(config, (str, Path)):
        source = config
    digest = canonical_digest(cfg.to_toml_dict())  # of the configuration as given
    record = (describe_input(source, "config", content_hash=digest) if source is not None
              else {"role": "config", "kind": "band config", "key": digest})
    if seed is not None:
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        cfg = replace(cfg, seed=seed)
    check_time(cfg.params, str(source or "config"), force=force)
    out = Path(out)

    def go(checkpoint: Path | None = None) -> BandOutcome:
        if checkpoint is not None and checkpoint.is_file() and notify is not None:
            notify(f"continuing from {checkpoint} (an interrupted run of this configuration "
                   f"and seed)")
        t0 = time.perf_counter()
        brun = simulate(cfg.params, seed=cfg.seed, progress=progress,
                        stationary_fraction=cfg.analysis.stationary_fraction,
                        checkpoint=checkpoint)
        outcome = write_band(brun, cfg, out, time.perf_counter() - t0)
        if checkpoint is not None:
            checkpoint.unlink(missing_ok=True)  # the results are written: nothing to resume
        return outcome

    if not claim:
        return go()
    # the seed is part of what the results are of: another seed's are other results
    seed_record = {"role": "seed", "kind": "seed", "key": f"seed:{cfg.seed}"}
    with open_output(out, "band run", arguments, [record, seed_record], overwrite=overwrite,
                     keep=(CHECKPOINT,)):
        return go(out / CHECKPOINT)
