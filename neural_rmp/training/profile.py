"""Where a training run's time goes (``train.py profile=true``): Lightning's SimpleProfiler
records every hook and loop step; :func:`phase_seconds` sums them into the pipeline's phases.

Actions named by this package (no Lightning hook covers them alone): ``prepare_shards`` (data
generation before the first epoch), ``shard_index`` (re-reading the manifest and shards before
an epoch), ``dagger_collection`` (the learner driving a DAgger round). Everything the profiler
did not see (Lightning's own bookkeeping between hooks, logging) is ``other``: the fit's wall
time less the phases.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence

# phase -> profiler action patterns (fnmatch; the strategy's class name varies); none nests in
# another of the list
PHASES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("data generation", ("prepare_shards",)),
    ("optimiser steps", ("run_training_batch",)),
    ("data loading", ("[[]_TrainingEpochLoop].train_dataloader_next",)),
    ("DAgger collection", ("dagger_collection",)),
    ("shard reading", ("shard_index",)),
    ("normalisation statistics", ("[[]LightningModule]*.setup",)),
    ("validation", ("[[]Strategy]*.validation_step", "[[]_EvaluationLoop].val_next")),
    ("driving check", ("[[]Callback]ClosedLoopCallback.on_validation_epoch_end",)),
    ("checkpointing", ("save_checkpoint",)),
)


def phase_seconds(durations: Mapping[str, Sequence[float]], wall: float) -> dict[str, float]:
    """Seconds per phase from a profiler's ``recorded_durations`` (action -> seconds of each
    call) and the fit's wall time ``wall`` (s); ``other`` is the rest, never negative."""
    out: dict[str, float] = {}
    for phase, patterns in PHASES:
        out[phase] = float(sum(sum(times) for action, times in durations.items()
                               if any(fnmatch.fnmatchcase(action, p) for p in patterns)))
    out["other"] = max(0.0, float(wall) - sum(out.values()))
    return out


def phase_table(seconds: Mapping[str, float]) -> list[tuple[str, str, str]]:
    """Rows (phase, seconds, share of the total) for printing."""
    total = max(sum(seconds.values()), 1e-9)
    return [(phase, f"{value:.1f}", f"{100 * value / total:.1f} %")
            for phase, value in seconds.items()]
