"""``train(cfg) -> (metrics, objects)``: one Hydra-composed training run, callable from tests.

Instantiates the network, LightningModule, DataModule (with DAgger), callbacks, logger and
Trainer from their config groups (``_target_``), resolves ``ckpt_path=last`` to the newest
``runs/NAME/*/checkpoints/last.ckpt``, fits, and writes ``metrics.json`` into the run
directory (with ``profile=true`` also ``profile.json``: where the fit's time went,
:mod:`neural_rmp.training.profile`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.profilers import SimpleProfiler
from omegaconf import DictConfig, OmegaConf, open_dict

from neural_rmp.config import ConfigError
from neural_rmp.data.datamodule import ShardDataModule
from neural_rmp.data.generate import ensure_shards
from neural_rmp.data.logs import check_imported
from neural_rmp.io import write_json
from neural_rmp.models.build import build_net
from neural_rmp.models.checkpoint import CheckpointError, load_network, read_checkpoint
from neural_rmp.ranges import check_ranges
from neural_rmp.training.console import quiet_lightning_logging
from neural_rmp.training.dagger import DaggerPlan, check_dagger, dagger_spaces
from neural_rmp.training.driving import log_run_hparams
from neural_rmp.training.precision import choose_precision
from neural_rmp.training.profile import phase_seconds


def resolve_checkpoint(cfg: DictConfig) -> str | None:
    """``ckpt_path``: null, ``last`` (newest last.ckpt of runs/NAME) or a file that must exist."""
    value = cfg.ckpt_path
    if value is None:
        return None
    if str(value) == "last":
        root = Path(str(cfg.paths.runs_dir)) / str(cfg.name)
        here = Path(str(cfg.output_dir)).resolve()
        found = [p for p in root.glob("*/checkpoints/last.ckpt")
                 if p.parent.parent.resolve() != here]
        if not found:
            raise ConfigError(f"config key ckpt_path=last: no {root}/*/checkpoints/last.ckpt "
                              "to resume (train once first, or give a path)")
        return str(max(found, key=lambda p: p.stat().st_mtime))
    path = Path(str(value))
    if not path.is_file():
        raise ConfigError(f"config key ckpt_path: checkpoint {path} does not exist")
    return str(path)


def checked_resume(cfg: DictConfig) -> str | None:
    """:func:`resolve_checkpoint`, read once as data first (a file that is not plain data is
    a ConfigError before Lightning opens it; Lightning then reads it weights-only too)."""
    path = resolve_checkpoint(cfg)
    if path is not None:
        try:
            read_checkpoint(path)
        except CheckpointError as exc:
            raise ConfigError(f"config key ckpt_path: {exc}") from None
    return path


def prepare_shards(cfg: DictConfig) -> None:
    """Before training reads them: generate the configured data's missing shards, or check
    that recorded logs were imported (``data.source=logs``)."""
    if str(cfg.data.get("source", "expert")) == "logs":
        check_imported(cfg)
    else:
        ensure_shards(cfg)


def initial_network(cfg: DictConfig):
    """Fine-tuning: the network of checkpoint ``init_from`` (weights and normalisation kept);
    its model config replaces ``cfg.model.net`` (and ``model.name``) so the run records it."""
    try:
        loaded = load_network(str(cfg.init_from))
    except CheckpointError as exc:
        raise ConfigError(f"config key init_from: {exc}") from None
    with open_dict(cfg):
        cfg.model.net = loaded.cfg.model.net
        cfg.model.name = loaded.cfg.model.name
    return loaded.net.train()


def write_profile(path: Path, profiler: SimpleProfiler, wall: float, epochs: int) -> None:
    """The fit's phases (s) and every profiled action's calls and total seconds, as JSON."""
    actions = {name: {"calls": len(times), "total_s": float(sum(times))}
               for name, times in profiler.recorded_durations.items()}
    write_json(path, {"wall_s": wall, "epochs": epochs,
                      "phases_s": phase_seconds(profiler.recorded_durations, wall),
                      "actions": actions})


def train(cfg: DictConfig, extra_callbacks: Sequence[L.Callback] = ()) -> tuple[dict, dict]:
    """Fit one head; returns (final metrics, {trainer, module, datamodule, checkpoint dir})."""
    check_ranges(cfg, "train")
    quiet_lightning_logging()
    L.seed_everything(int(cfg.seed), workers=True)
    checkpoint = checked_resume(cfg)
    dagger = check_dagger(cfg.dagger)
    if dagger.enabled:
        dagger_spaces(dagger, cfg.get("map_conditioning"))  # a reporting space fails here
    plan = DaggerPlan(cfg, dagger) if dagger.enabled else None
    datamodule = ShardDataModule(cfg, plan, lambda: prepare_shards(cfg))
    if cfg.get("init_from"):
        net = initial_network(cfg)
    else:
        net = build_net(cfg)
    module = instantiate(cfg.model.module, net=net)
    module.run_config = OmegaConf.to_container(cfg, resolve=True)
    callbacks = [instantiate(node) for node in (cfg.callbacks or {}).values()]
    callbacks += list(extra_callbacks)
    logger = instantiate(cfg.logger) if cfg.get("logger") else False
    out = Path(str(cfg.output_dir))
    profiler = SimpleProfiler(dirpath=out, filename="profiler") if cfg.get("profile") else None
    precision = choose_precision(cfg, net)
    extra = {} if precision is None else {"precision": precision.lightning}
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=logger,
                                     reload_dataloaders_every_n_epochs=1,
                                     use_distributed_sampler=False, profiler=profiler, **extra)
    if precision is not None and precision.step_ms and trainer.is_global_zero:
        print(precision.describe(), flush=True)
    if trainer.is_global_zero:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    start = time.perf_counter()
    trainer.fit(module, datamodule=datamodule, ckpt_path=checkpoint, weights_only=True)
    wall = time.perf_counter() - start
    if profiler is not None and trainer.is_global_zero:
        write_profile(out / "profile.json", profiler, wall, int(trainer.current_epoch))
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if v.numel() == 1}
    metrics.update(epoch=int(trainer.current_epoch), global_step=int(trainer.global_step),
                   parameters=sum(p.numel() for p in net.parameters()))
    metrics["bf16"] = float(str(trainer.precision) == "bf16-mixed")
    if precision is not None:
        metrics.update({f"precision_probe_{k}_ms": v for k, v in precision.step_ms.items()})
    if trainer.is_global_zero:
        log_run_hparams(logger, cfg, metrics)
        write_json(out / "metrics.json", {"name": str(cfg.name), "head": str(cfg.model.name),
                                          "resumed_from": checkpoint, "metrics": metrics})
    return metrics, {"trainer": trainer, "module": module, "datamodule": datamodule,
                     "checkpoints": out / "checkpoints"}


def optimized_value(cfg: DictConfig, metrics: dict) -> float | None:
    """The final value of ``cfg.optimized_metric`` (None when that key is null); a name that is
    not among the run's metrics is a ConfigError listing those there are."""
    name = cfg.get("optimized_metric")
    if name is None:
        return None
    if str(name) not in metrics:
        raise ConfigError(f"config key optimized_metric={name} is not a metric of this run "
                          f"(there are: {', '.join(sorted(metrics))})")
    return float(metrics[str(name)])
