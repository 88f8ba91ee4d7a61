"""DAgger (Ross et al. 2011; the paper: from the second epoch, a growing share of DAgger samples).

Before epoch e ≥ ``start_epoch`` the current learner drives in the DAgger spaces, mixed per
step with the expert (expert probability β of round k = e − start_epoch, by ``beta``'s
schedule; optional expert takeover near obstacles); the expert labels every visited state;
round k + 1's shards (one per space) are written atomically and join the manifest. Epoch e then
draws ``share`` (by its schedule) of its samples from the DAgger rounds, newest first within
``cap_frames``. Rounds are files named by their round, and collection skips complete shards,
so a resumed run continues with exactly the same DAgger state.

Schedules over k = 0, 1, 2, ... (``start``, ``end``, ``rounds``, ``decay``):
constant: start; linear: start → end over ``rounds``; exponential: end + (start − end) decayᵏ;
growing (the paper's growing share): start + (end − start) (k + 1) / (k + 2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from lightning.pytorch.profilers import PassThroughProfiler
from omegaconf import DictConfig, OmegaConf

from neural_rmp.agents.learned import MixedAgent
from neural_rmp.config import Checker, ConfigError, group_file
from neural_rmp.data.generate import generate_shard
from neural_rmp.data.shards import ShardRecord, read_manifest
from neural_rmp.models.driver import learned_driver, open_network
from neural_rmp.scene import OpenWorld
from neural_rmp.sim.planning.episodes import HEADINGS
from neural_rmp.sim.spaces import Space, map_conditioning, resolve_spaces
from neural_rmp.threads import job_count
from neural_rmp.training.driving import dagger_round_scalars
from neural_rmp.training.pool import map_with_network

SCHEDULES = ("constant", "linear", "exponential", "growing")

# dagger.turn_round (with data.turn_round=maneuver): the planned manoeuvre drives the learner's
# turn-round states, as in the expert data | the learner drives them, each labelled by a plan
TURN_ROUND_LABELS = ("drive", "label")


@dataclass(frozen=True)
class Schedule:
    kind: str = "constant"
    start: float = 0.0
    end: float = 0.0
    rounds: int = 1
    decay: float = 0.5

    def __call__(self, k: int) -> float:
        if self.kind == "constant":
            return self.start
        if self.kind == "linear":
            return self.start + (self.end - self.start) * min(k / max(self.rounds - 1, 1), 1.0)
        if self.kind == "exponential":
            return self.end + (self.start - self.end) * self.decay ** k
        return self.start + (self.end - self.start) * (k + 1) / (k + 2)

    @classmethod
    def from_config(cls, node: Mapping[str, Any], prefix: str, origin: str) -> Schedule:
        check = Checker(node, prefix, origin)
        value = cls(check.choice("kind", SCHEDULES), check.number("start", nonnegative=True),
                    check.number("end", nonnegative=True),
                    int(check.number("rounds", positive=True)),
                    check.number("decay", nonnegative=True))
        if max(value.start, value.end) > 1:
            raise check.fail("start", "and end must be fractions in [0, 1]")
        return value


@dataclass(frozen=True)
class DaggerParams:
    enabled: bool
    start_epoch: int
    spaces: Any
    episodes_per_space: int
    cars: int
    max_steps: int
    min_steps: int
    beta: Schedule
    share: Schedule
    cap_frames: int | None
    takeover_distance: float | None
    seed: int
    run: str = ""
    start_heading: str = "uniform"  # the learner's starts: uniform | path | behind
    n_jobs: int = 1  # processes collecting a round's spaces
    failure_weight: int = 1  # draws of a failed episode's frame per draw of another's
    turn_round: str = "drive"  # with data.turn_round: the plan drives | labels the learner's

    @classmethod
    def from_config(cls, node: Mapping[str, Any]) -> DaggerParams:
        origin = group_file("dagger", str(node.get("name", "?")))
        check = Checker(node, "dagger", origin)
        cap = check.get("cap_frames")
        spaces = check.get("spaces")
        return cls(bool(check.get("enabled")), int(check.number("start_epoch", nonnegative=True)),
                   OmegaConf.to_object(spaces) if not isinstance(spaces, str) else spaces,
                   int(check.number("episodes_per_space", positive=True)),
                   int(check.number("cars", positive=True)),
                   int(check.number("max_steps", positive=True)),
                   int(check.number("min_steps", nonnegative=True)),
                   Schedule.from_config(check.get("beta"), "dagger.beta", origin),
                   Schedule.from_config(check.get("share"), "dagger.share", origin),
                   None if cap is None else int(check.number("cap_frames", positive=True)),
                   check.optional_number("takeover_distance", positive=True),
                   int(check.number("seed", nonnegative=True)), str(node.get("run", "") or ""),
                   check.choice("start_heading", HEADINGS) if "start_heading" in node
                   else "uniform", job_count(check.jobs("n_jobs")) if "n_jobs" in node else 1,
                   int(check.number("failure_weight", positive=True))
                   if "failure_weight" in node else 1,
                   check.choice("turn_round", TURN_ROUND_LABELS) if "turn_round" in node
                   else "drive")

    def round_for_epoch(self, epoch: int) -> int:
        """The DAgger round collected before ``epoch`` (0: none)."""
        return 0 if not self.enabled or epoch < self.start_epoch else epoch - self.start_epoch + 1

    def share_for_epoch(self, epoch: int) -> float:
        r = self.round_for_epoch(epoch)
        return 0.0 if r == 0 else self.share(r - 1)


def rounds_within_cap(manifest: dict[str, ShardRecord], cap: int | None, upto: int,
                      run: str = "") -> list[int]:
    """DAgger rounds 1..upto of ``run`` to train on: the newest whose frames fit in ``cap``."""
    frames: dict[int, int] = {}
    for r in manifest.values():
        if 1 <= r.round <= upto and getattr(r, "run", "") == run:
            frames[r.round] = frames.get(r.round, 0) + r.frames
    chosen, total = [], 0
    for round_ in sorted(frames, reverse=True):
        if cap is not None and chosen and total + frames[round_] > cap:
            break
        chosen.append(round_)
        total += frames[round_]
    return sorted(chosen)


def dagger_spaces(params: DaggerParams, conditioning_node=None) -> list[Space]:
    """The spaces DAgger drives in (``dagger.spaces``, resolved); a reporting space (holdout,
    novel, drawn, or a map drawn from one) is a ConfigError."""
    spaces = resolve_spaces(params.spaces, map_conditioning(conditioning_node))
    held = [s.name for s in spaces if s.reporting_only]
    if held:
        raise ConfigError(f"config key dagger.spaces: {', '.join(held)} are for reporting "
                          "only (holdout, novel or drawn spaces, or maps drawn from them): "
                          "never driven during training")
    return spaces


def collect_round(cfg: DictConfig, params: DaggerParams, net, round_: int,
                  show_progress: bool = False) -> list[tuple[str, ShardRecord | None]]:
    """Round ``round_``'s shards: the learner ``net`` mixed with the expert, expert labels;
    one shard per space, the spaces over ``params.n_jobs`` processes."""
    part = cfg.copy()
    OmegaConf.set_struct(part, False)
    part.data.update(round=round_, episodes_per_space=params.episodes_per_space, workers=1,
                     worker=0, cars=params.cars, max_steps=params.max_steps,
                     min_steps=params.min_steps, seed=params.seed, run=params.run,
                     drop_outcomes=[], start_heading=params.start_heading,
                     turn_round_drive=params.turn_round == "drive")
    was_training = net.training
    try:
        spaces = dagger_spaces(params, part.get("map_conditioning"))
        tasks = [RoundTask(s, part, params, round_, show_progress) for s in spaces]
        records = map_with_network(collect_space, tasks, net, part, params.n_jobs)
    finally:
        net.train(was_training)
    return [(s.name, r) for s, r in zip(spaces, records, strict=True)]


@dataclass(frozen=True)
class RoundTask:
    """One space's share of a DAgger round."""

    space: Space
    cfg: DictConfig
    params: DaggerParams
    round: int
    show_progress: bool = False


def collect_space(task: RoundTask, net) -> ShardRecord | None:
    """The learner ``net`` mixed with the expert (expert probability β of the round) drives
    the task's episodes in its space; its shard, expert-labelled (None: complete already)."""
    params, round_ = task.params, task.round
    beta = params.beta(round_ - 1)
    device = next(net.parameters()).device

    def driver(world: OpenWorld) -> MixedAgent:
        rng = np.random.default_rng([params.seed, round_, 17])
        learner = learned_driver(open_network(net, task.cfg, device), world.expert,
                                 world.rollout.params.dt)
        return MixedAgent(learner, world.expert_agent(), beta, rng, params.takeover_distance)

    return generate_shard(task.space, task.cfg, task.show_progress, driver)


def dagger_rounds(directory, params: DaggerParams, epoch: int) -> list[int]:
    """Rounds an epoch trains on, per the cap."""
    return rounds_within_cap(read_manifest(directory), params.cap_frames,
                             params.round_for_epoch(epoch), params.run)


class DaggerPlan:
    """The DataModule's epoch plan under DAgger: before each epoch that DAgger covers, rank 0
    lets the trainer's current network drive that epoch's round (complete shards are
    skipped), then every rank reads the rounds within the cap."""

    def __init__(self, cfg: DictConfig, params: DaggerParams) -> None:
        self.cfg = cfg
        self.params = params
        self.run = params.run
        self.failure_weight = params.failure_weight

    def rounds(self, directory, epoch: int) -> list[int]:
        return dagger_rounds(directory, self.params, epoch)

    def share(self, epoch: int) -> float:
        return self.params.share_for_epoch(epoch)

    def before_epoch(self, epoch: int, trainer) -> None:
        round_ = self.params.round_for_epoch(epoch)
        if round_ == 0:
            return
        if trainer is None or trainer.is_global_zero:
            net = trainer.lightning_module.net if trainer is not None else None
            if net is None:
                raise RuntimeError("DAgger needs the trainer's network")
            profiler = trainer.profiler if trainer is not None else PassThroughProfiler()
            with profiler.profile("dagger_collection"):
                collect_round(self.cfg, self.params, net, round_)
            if trainer is not None and trainer.logger:
                scalars = dagger_round_scalars(str(self.cfg.data.dir), self.run, round_,
                                               self.params.beta(round_ - 1), self.share(epoch))
                trainer.logger.log_metrics(scalars, step=trainer.global_step)
        if trainer is not None:
            trainer.strategy.barrier("dagger")


def check_dagger(node) -> DaggerParams:
    try:
        return DaggerParams.from_config(node)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"config group dagger: {exc}") from None
