"""TensorBoard that shows driving: a few closed-loop episodes per epoch, DAgger's rounds, and
the whole run config as hparams with the final metrics.

- :class:`ClosedLoopCallback` (``callbacks.closed_loop``): after each ``every_n_epochs``-th
  validation, the network drives ``episodes_per_space`` episodes in each of ``spaces`` (train
  spaces only: holdout spaces are for reporting) from start/goal pairs drawn with its own
  ``seed`` — episodes that are in neither the expert data nor DAgger's — and logs
  ``closed_loop/{reached,collision,stuck,timeout}_pct`` (these are in ``metrics.json`` too, so
  ``optimized_metric`` may name one).
- :func:`dagger_round_scalars`: per DAgger round, β, the epoch's DAgger share, the car-steps
  the learner and the expert drove, frames, episodes and the episodes' outcomes (read back from
  the round's shards), logged as ``dagger/*`` at the epoch that trains on it.
- :func:`log_run_hparams`: the resolved config (flattened) with the final metrics.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import lightning as L
import numpy as np
from omegaconf import DictConfig, OmegaConf

from neural_rmp.config import ConfigError
from neural_rmp.data.shards import read_manifest
from neural_rmp.models.driver import learned_driver, open_network
from neural_rmp.rollout import OUTCOMES
from neural_rmp.scene import Scene
from neural_rmp.sim.spaces import Space, map_conditioning, resolve_spaces
from neural_rmp.sim.world.sensors import CameraParams
from neural_rmp.threads import job_count
from neural_rmp.training.pool import map_with_network


def outcome_percentages(outcomes: Sequence[str]) -> dict[str, float]:
    """Percent of episodes per outcome (``reached_pct``, ...); all four keys present."""
    n = max(len(outcomes), 1)
    return {f"{o}_pct": 100.0 * sum(1 for x in outcomes if x == o) / n for o in OUTCOMES}


class ClosedLoopCallback(L.Callback):
    """Drives the network in closed loop after validation and logs the outcomes."""

    def __init__(self, spaces: str | Sequence[str] = "train", episodes_per_space: int = 2,
                 every_n_epochs: int = 1, seed: int = 2718, max_steps: int | None = None,
                 start_heading: str = "uniform", enabled: bool = True,
                 n_jobs: int | str = 1) -> None:
        if int(episodes_per_space) < 1 or int(every_n_epochs) < 1:
            raise ConfigError("config keys callbacks.closed_loop.episodes_per_space and "
                              "every_n_epochs must be integers >= 1")
        self.spaces = spaces if isinstance(spaces, str) else list(spaces)
        self.episodes_per_space = int(episodes_per_space)
        self.every_n_epochs = int(every_n_epochs)
        self.seed = int(seed)
        self.max_steps = None if max_steps is None else int(max_steps)
        self.start_heading = str(start_heading)
        self.enabled = bool(enabled)
        try:
            self.n_jobs = job_count(n_jobs)
        except (TypeError, ValueError):
            raise ConfigError("config key callbacks.closed_loop.n_jobs must be auto or an "
                              f"integer >= 1, got {n_jobs!r}") from None
        self._spaces: list[Space] | None = None

    def spaces_of(self, cfg: DictConfig) -> list[Space]:
        """The spaces driven (resolved once per run); a holdout space is refused."""
        if self._spaces is None:
            spaces = resolve_spaces(self.spaces,
                                    map_conditioning(cfg.get("map_conditioning")))
            held = [s.name for s in spaces if s.reporting_only]
            if held:
                raise ConfigError(f"config key callbacks.closed_loop.spaces: {', '.join(held)} "
                                  "are holdout spaces (for reporting, never during training)")
            self._spaces = spaces
        return self._spaces

    def drive(self, cfg: DictConfig, net) -> dict[str, float]:
        """The network drives every space's held-out episodes (the spaces over ``n_jobs``
        processes); outcome percentages."""
        was_training = net.training
        tasks = [DrivingTask(s, cfg, self.episodes_per_space, self.seed, self.start_heading,
                             self.max_steps) for s in self.spaces_of(cfg)]
        try:
            per_space = map_with_network(drive_space, tasks, net, cfg, self.n_jobs)
        finally:
            net.train(was_training)
        outcomes = [o for space in per_space for o in space]
        return {**outcome_percentages(outcomes), "episodes": float(len(outcomes))}

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        epoch = trainer.current_epoch
        if (not self.enabled or trainer.sanity_checking or pl_module.run_config is None
                or (epoch + 1) % self.every_n_epochs):
            return
        if trainer.is_global_zero:
            cfg = OmegaConf.create(pl_module.run_config)
            values = self.drive(cfg, pl_module.net)
        else:
            values = dict.fromkeys([f"{o}_pct" for o in OUTCOMES] + ["episodes"], 0.0)
        pl_module.log_dict({f"closed_loop/{k}": v for k, v in values.items()},
                           rank_zero_only=True, on_epoch=True)


@dataclass(frozen=True)
class DrivingTask:
    """One space of the driving check."""

    space: Space
    cfg: DictConfig
    episodes: int
    seed: int
    start_heading: str
    max_steps: int | None


def drive_space(task: DrivingTask, net) -> list[str]:
    """The network drives the task's episodes in its space; their outcomes in order."""
    extra = {} if task.max_steps is None else {"max_steps": task.max_steps}
    scene = Scene.from_config(task.cfg, task.space, record=False, **extra)
    episodes = scene.episodes(task.episodes, task.seed, heading=task.start_heading)
    camera = CameraParams(**task.cfg.data.camera)
    device = next(net.parameters()).device
    with scene.open(camera=camera) as world:
        agent = learned_driver(open_network(net, task.cfg, device), world.expert,
                               world.rollout.params.dt)
        return [r.outcome for r in world.rollout.run(agent, episodes)]


def dagger_round_scalars(directory: str | Path, run: str, round_: int, beta: float,
                         share: float) -> dict[str, float]:
    """``dagger/*`` scalars of one round, from its shards' attributes: β, the epoch's share,
    learner and expert car-steps (and the learner's share of them), frames, episodes and the
    outcome percentages of the episodes driven."""
    directory = Path(directory)
    records = [r for r in read_manifest(directory).values()
               if r.round == round_ and getattr(r, "run", "") == run]
    outcomes: dict[str, int] = {}
    driven: dict[str, int] = {}
    for record in records:
        with h5py.File(directory / record.file, "r") as f:
            for key, value in json.loads(f.attrs.get("outcomes", "{}")).items():
                outcomes[key] = outcomes.get(key, 0) + int(value)
            for key, value in json.loads(f.attrs.get("driven", "{}")).items():
                driven[key] = driven.get(key, 0) + int(value)
    listed = [o for o, count in outcomes.items() for _ in range(count)]
    learner, expert = driven.get("learner", 0), driven.get("expert", 0)
    out = {"round": float(round_), "beta": float(beta), "share": float(share),
           "learner_steps": float(learner), "expert_steps": float(expert),
           "learner_step_share": learner / max(learner + expert, 1),
           "frames": float(sum(r.frames for r in records)),
           "episodes": float(len(listed))}
    out.update(outcome_percentages(listed))
    return {f"dagger/{k}": v for k, v in out.items()}


def flat_config(cfg: DictConfig) -> dict[str, object]:
    """The resolved config as dotted keys; lists as text (TensorBoard's hparams take scalars
    and strings)."""
    out: dict[str, object] = {}

    def walk(node, prefix: str) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}{key}." if prefix or key else "")
        else:
            key = prefix[:-1]
            if node is None or isinstance(node, list):
                out[key] = json.dumps(node)
            elif isinstance(node, (bool, int, float, str)):
                out[key] = node
            else:
                out[key] = str(node)

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    return out


def log_run_hparams(logger, cfg: DictConfig, metrics: dict[str, float]) -> None:
    """The whole resolved config as hparams, with the final metrics (``final/...``)."""
    if not logger or not hasattr(logger, "log_hyperparams"):
        return
    finals = {f"final/{k}": float(v) for k, v in metrics.items()
              if isinstance(v, (int, float)) and np.isfinite(v)}
    logger.log_hyperparams(flat_config(cfg), metrics=finals)
    logger.finalize("success")
