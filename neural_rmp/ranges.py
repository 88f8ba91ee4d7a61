"""The allowed range of every numeric config key, checked when an entry point starts.

Each entry point (train, evaluate, generate, export, the main pipeline) calls
:func:`check_ranges` on its composed config before any work, so ``episodes=0``, a negative
learning rate or a probability of 1.5 is one :class:`~neural_rmp.config.ConfigError` naming the
key and the YAML file that sets it, never a result that looks real. Keys are matched by
dotted path (a rule applies to whatever value the key holds, null and strings included; a
``*`` pattern only delegates a subtree to its consumer); a numeric key without a rule must still
be finite, and a test holds every numeric key of the shipped configs to having a rule.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from neural_rmp.config import ConfigError, chosen_option, config_dir, group_file, human

GROUPS = ("callbacks", "dagger", "data", "debug", "expert", "laser", "logger", "model", "paths",
          "planner", "rollout", "trainer", "vehicle")


@dataclass(frozen=True)
class Range:
    """Allowed values of one key: a number in [low, high] (open ends where stated), an
    integer, null (``optional``), one of ``words``, or a list (``items``: each element; ``pair``:
    two elements, the first not above the second)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    optional: bool = False
    words: tuple[str, ...] = ()
    items: bool = False
    pair: bool = False

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a number"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {human(self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {human(self.high)}")
        text = f"{kind} {' and '.join(parts)}" if parts else f"a finite {kind.split()[-1]}"
        if self.words:
            text += " or " + " or ".join(self.words)
        if self.optional:
            text += " or null"
        return text

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not allowed (to follow "config key K "), or None."""
        if self.items or self.pair:
            if not isinstance(value, list | tuple | ListConfig):
                return f"must be a list of numbers, got {human(value)}"
            values = list(value)
            if self.pair and len(values) != 2:
                return f"must be a pair [low, high], got {len(values)} numbers"
            for v in values:
                why = self._scalar(v)
                if why is not None:
                    return f"must hold only {self.describe()}, got {human(v)}"
            if self.pair and values[0] > values[1]:
                return (f"must be a pair [low, high] with low <= high, got "
                        f"[{human(values[0])}, {human(values[1])}]")
            return None
        if value is None:
            return None if self.optional else f"must be {self.describe()}, got null"
        if isinstance(value, str) and value in self.words:
            return None
        why = self._scalar(value)
        return None if why is None else f"must be {self.describe()}, got {human(value)}"

    def _scalar(self, value: Any) -> str | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return "not a number"
        if not math.isfinite(value):
            return "not finite"
        if self.integer and value != int(value):
            return "not an integer"
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return "too small"
        if self.high is not None and (value > self.high
                                      or (self.high_open and value == self.high)):
            return "too large"
        return None


def count(minimum: int = 1, optional: bool = False) -> Range:
    return Range(low=minimum, integer=True, optional=optional)


POSITIVE = Range(low=0, low_open=True)
NONNEGATIVE = Range(low=0)
PROBABILITY = Range(low=0, high=1)
REAL = Range()
JOBS = Range(low=1, integer=True, words=("auto",))  # processes: auto = every usable core
DELEGATED = None  # validated as a whole by its consumer (e.g. the vehicle's control-point table)

RULES: tuple[tuple[str, Range | None], ...] = (
    # top level of the entry configs
    ("episodes", count(1)),
    ("seed", count(0)),
    ("n_jobs", JOBS),
    ("torch_threads", count(1)),
    ("plot_episodes", count(0)),
    ("learned_brake_guard", Range(low=0, low_open=True, optional=True)),
    ("learned_obstacle_rmps", Range(low=0, low_open=True, optional=True)),
    ("video_episodes", count(0)),
    ("min_path_length", NONNEGATIVE),
    ("start_clearance", Range(low=0, low_open=True, optional=True)),
    ("dt", POSITIVE),
    ("max_steps", count(1)),
    ("resolution", POSITIVE),
    ("min_passage", POSITIVE),
    ("slam.resolutions", Range(low=0.005, high=1.0, items=True)),
    ("train_wide.per_style", count(0)),
    ("train_wide.slam_every", count(0)),
    ("train_wide.slam_resolutions", Range(low=0.005, high=1.0, items=True)),
    ("map_conditioning.speck_area", NONNEGATIVE),
    ("map_conditioning.occupied_speck_area", NONNEGATIVE),
    ("map_conditioning.occupied_speck_isolation", NONNEGATIVE),
    ("map_conditioning.close_gaps", NONNEGATIVE),
    ("map_conditioning.min_obstacle", NONNEGATIVE),
    ("map_conditioning.min_passage", Range(low=0, low_open=True, optional=True)),
    ("opset", Range(low=11, high=30, integer=True)),
    ("evaluation.episodes", count(1)),
    ("evaluation.n_jobs", JOBS),
    # export
    ("parity.atol", NONNEGATIVE),
    ("parity.rtol", NONNEGATIVE),
    ("parity.controls_atol", NONNEGATIVE),
    ("parity.frames", count(0)),
    ("tensorrt.min_batch", count(1)),
    ("tensorrt.opt_batch", count(1)),
    ("tensorrt.max_batch", count(1)),
    ("tensorrt.workspace_mb", count(1)),
    # training loop
    ("callbacks.model_checkpoint.save_top_k", Range(low=-1, integer=True)),
    ("callbacks.last_checkpoint.save_top_k", Range(low=-1, integer=True)),
    ("callbacks.epoch_checkpoints.save_top_k", Range(low=-1, integer=True)),
    ("callbacks.epoch_checkpoints.every_n_epochs", count(0)),
    ("callbacks.progress_bar.refresh_rate", count(0)),
    ("callbacks.closed_loop.episodes_per_space", count(1)),
    ("callbacks.closed_loop.every_n_epochs", count(1)),
    ("callbacks.closed_loop.seed", count(0)),
    ("callbacks.closed_loop.max_steps", count(1, optional=True)),
    ("callbacks.closed_loop.n_jobs", JOBS),
    ("trainer.devices", Range(low=1, integer=True, words=("auto",))),
    ("trainer.max_epochs", count(1)),
    ("trainer.log_every_n_steps", count(1)),
    ("trainer.num_sanity_val_steps", Range(low=-1, integer=True)),
    ("trainer.limit_train_batches", Range(low=0, low_open=True, optional=True)),
    ("trainer.limit_val_batches", Range(low=0, optional=True)),
    ("trainer.gradient_clip_val", Range(low=0, optional=True)),
    ("trainer.overfit_batches", Range(low=0)),
    ("model.module.lr", POSITIVE),
    ("model.module.weight_decay", NONNEGATIVE),
    ("model.module.gamma", Range(low=0, high=1, low_open=True)),
    ("model.module.step_size", count(1)),
    ("model.module.warmup", Range(low=0, high=1, low_open=True, high_open=True)),
    ("model.module.log_images_every", count(0)),
    ("model.net.encoder", count(1)),
    ("model.net.hidden", count(1)),
    ("model.net.image_features", count(1)),
    ("model.net.widths", Range(low=1, integer=True, items=True)),
    # DAgger
    ("dagger.beta.start", PROBABILITY),
    ("dagger.beta.end", PROBABILITY),
    ("dagger.beta.decay", Range(low=0, high=1, low_open=True)),
    ("dagger.beta.rounds", count(0)),
    ("dagger.share.start", PROBABILITY),
    ("dagger.share.end", PROBABILITY),
    ("dagger.share.decay", Range(low=0, high=1, low_open=True)),
    ("dagger.share.rounds", count(0)),
    ("dagger.cap_frames", count(1, optional=True)),
    ("dagger.failure_weight", count(1)),
    ("dagger.cars", count(1)),
    ("dagger.episodes_per_space", count(1)),
    ("dagger.max_steps", count(1)),
    ("dagger.min_steps", count(0)),
    ("dagger.seed", count(0)),
    ("dagger.start_epoch", count(0)),
    ("dagger.n_jobs", JOBS),
    ("dagger.takeover_distance", Range(low=0, optional=True)),
    # data: generation, reading, augmentation
    ("data.episodes_per_space", count(1)),
    ("data.workers", count(1)),
    ("data.worker", count(0)),
    ("data.round", count(0)),
    ("data.rounds", count(0, optional=True)),
    ("data.seed", count(0)),
    ("data.cars", count(1)),
    ("data.max_steps", count(1)),
    ("data.min_steps", count(0)),
    ("data.min_path_length", NONNEGATIVE),
    ("data.n_jobs", JOBS),
    ("data.looks", count(1)),
    ("data.camera.width", count(1)),
    ("data.camera.height", count(1)),
    ("data.camera.fov_horizontal", Range(low=0, high=180, low_open=True, high_open=True)),
    ("data.camera.fov_vertical", Range(low=0, high=180, low_open=True, high_open=True)),
    ("data.camera.mount_x", REAL),
    ("data.camera.mount_z", POSITIVE),
    ("data.lighting.ambient", Range(low=0, pair=True)),
    ("data.lighting.diffuse", Range(low=0, pair=True)),
    ("data.lighting.tint", PROBABILITY),
    ("data.loader.batch_size", count(1)),
    ("data.loader.num_workers", count(0)),
    ("data.loader.val_fraction", Range(low=0, high=1, high_open=True)),
    ("data.loader.samples_per_epoch", count(1, optional=True)),
    ("data.loader.val_frames", count(1, optional=True)),
    ("data.augment.image_probability", PROBABILITY),
    ("data.augment.velocity_probability", PROBABILITY),
    ("data.augment.waypoint_probability", PROBABILITY),
    ("data.augment.velocity_scale", Range(low=0, pair=True)),
    ("data.augment.velocity_rotation", Range(pair=True)),
    ("data.augment.waypoint_rotation", Range(pair=True)),
    ("data.augment.contrast", Range(low=0, pair=True)),
    ("data.augment.brightness", Range(low=-1, high=1, pair=True)),
    # the expert
    ("expert.rcond", Range(low=0, high=1, low_open=True)),
    ("expert.rear_beams", count(1)),
    ("expert.obstacle_metric_offset", REAL),
    ("expert.obstacle_cutoff", Range(low=0, low_open=True, optional=True)),
    ("expert.obstacle_closing_floor", PROBABILITY),
    ("expert.obstacle_closing_speed", POSITIVE),
    ("expert.obstacle_surface_jump", POSITIVE),
    ("expert.obstacle_surface_length", POSITIVE),
    ("expert.head_damping", Range(low=0, low_open=True, optional=True)),
    ("expert.reverse_speed_limit", Range(low=0, low_open=True, optional=True)),
    ("expert.brake_guard", Range(low=0, low_open=True, optional=True)),
    ("expert.goal_epsilon", POSITIVE),
    ("expert.obstacle_epsilon", POSITIVE),
    ("expert.memory_time", POSITIVE),
    ("expert.seen_fov", Range(low=0, high=360, low_open=True)),
    ("expert.seen_range", POSITIVE),
    ("expert.seen_margin", NONNEGATIVE),
    ("expert.escape_time", POSITIVE),
    ("expert.escape_speed", POSITIVE),
    ("expert.forward_turn", Range(low=0, high=180, low_open=True, optional=True)),
    ("expert.forward_turn_clearance", NONNEGATIVE),
    ("expert.reverse_limit_time", POSITIVE),
    ("expert.extra_rmps.*", DELEGATED),
    ("expert.escape_after", NONNEGATIVE),
    ("expert.goal_attraction_gain", NONNEGATIVE),
    ("expert.goal_damping", NONNEGATIVE),
    ("expert.obstacle_damping", NONNEGATIVE),
    ("expert.obstacle_metric_decay", NONNEGATIVE),
    ("expert.obstacle_metric_scale", NONNEGATIVE),
    ("expert.obstacle_offset", NONNEGATIVE),
    ("expert.rear_obstacle_gain", NONNEGATIVE),
    # the laser, planner and rollout
    ("laser.beams", count(1)),
    ("laser.dropout", PROBABILITY),
    ("laser.fov_min", Range(low=-360, high=360)),
    ("laser.fov_step", POSITIVE),
    ("laser.height", POSITIVE),
    ("laser.max_range", POSITIVE),
    ("laser.noise_std", NONNEGATIVE),
    ("planner.waypoint_stride", count(1)),
    ("planner.lookahead", POSITIVE),
    ("planner.inflation_radius", NONNEGATIVE),
    ("planner.soft_radius", NONNEGATIVE),
    ("planner.soft_weight", NONNEGATIVE),
    ("planner.visibility_clearance", NONNEGATIVE),
    ("rollout.dt", POSITIVE),
    ("rollout.max_steps", count(1)),
    ("rollout.goal_tolerance", POSITIVE),
    ("rollout.stuck_time", POSITIVE),
    ("rollout.progress_step", POSITIVE),
    ("rollout.collision_margin", NONNEGATIVE),
    ("rollout.threads", count(1)),
    ("rollout.recovery_attempts", count(0)),
    ("rollout.turn_round_angle", Range(low=0, high=180)),
    ("rollout.turn_round_speed", NONNEGATIVE),
    ("rollout.turn_round_attempts", count(0)),
    ("rollout.backup_time", POSITIVE),
    ("rollout.backup_speed", POSITIVE),
    ("rollout.backup_turn_within", Range(low=0, high=180)),
    ("rollout.maneuver_ahead", POSITIVE),
    ("rollout.maneuver_margin", NONNEGATIVE),
    ("rollout.maneuver_expansions", count(1)),
    ("rollout.replan_radius", POSITIVE),
    ("rollout.replan_penalty", NONNEGATIVE),
    # the vehicle
    ("vehicle.control_points", DELEGATED),
    ("vehicle.wheelbase", POSITIVE),
    ("vehicle.steering_limit", Range(low=0, high=math.pi / 2, low_open=True, high_open=True)),
    ("vehicle.steering_rate_limit", POSITIVE),
    ("vehicle.speed_cap", Range(low=0, low_open=True, optional=True)),
    ("vehicle.head_index", count(0)),
    ("vehicle.laser_mount", Range(items=True)),
    ("vehicle.gains.head_damping", NONNEGATIVE),
    ("vehicle.gains.head_gain", NONNEGATIVE),
    ("vehicle.gains.obstacle_repel_gain", NONNEGATIVE),
)


def rule_for(key: str) -> tuple[str | None, Range | None]:
    """(the pattern that matches ``key`` or None, its rule; None for a delegated key)."""
    for pattern, rule in RULES:
        if fnmatch.fnmatchcase(key, pattern) or key.startswith(pattern + "."):
            return pattern, rule
    return None, None


def _named(pattern: str | None) -> bool:
    """Whether ``pattern`` names one key (its rule applies to any value, a string included);
    a wildcard pattern's rule applies to the numbers it matches."""
    return pattern is not None and not any(c in pattern for c in "*?[")


def numeric_leaves(cfg: Mapping[str, Any]) -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every leaf that is, or is ruled as, a number or list of numbers;
    interpolations are skipped (their source is checked). The ``hydra`` node is not walked."""
    container = (OmegaConf.to_container(cfg, resolve=False)
                 if isinstance(cfg, DictConfig) else cfg)

    def walk(node: Any, prefix: str) -> Iterator[tuple[str, Any]]:
        if isinstance(node, dict):
            for k, v in node.items():
                if prefix == "" and k == "hydra":
                    continue
                yield from walk(v, f"{prefix}.{k}" if prefix else str(k))
            return
        if isinstance(node, str) and "${" in node:
            return
        pattern, _ = rule_for(prefix)
        named = _named(pattern)
        if isinstance(node, list) and not named:
            if node and all(_is_number(v) for v in node):
                yield prefix, node
            else:
                for v in node:
                    if isinstance(v, dict):
                        yield from walk(v, prefix)
            return
        if named or _is_number(node):
            yield prefix, node

    yield from walk(container, "")


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def origin_of(key: str, cfg: Mapping[str, Any], entry: str) -> str:
    """The YAML file that sets ``key`` (a config group's option file, or the entry's file)."""
    head = key.split(".", 1)[0]
    if "." in key and head in GROUPS:
        node = cfg.get(head)
        name = node.get("name") if isinstance(node, Mapping | DictConfig) else None
        name = chosen_option(head) or name
        if name:
            return group_file(head, str(name))
        default = config_dir() / head / "default.yaml"
        return str(default) if default.is_file() else str(config_dir() / head)
    return str(config_dir() / f"{entry}.yaml")


def check_ranges(cfg: Mapping[str, Any], entry: str) -> None:
    """Raise one ConfigError for the first numeric key of ``cfg`` outside its range (``entry``:
    the config name the entry point composes, e.g. ``evaluate``)."""
    for key, value in numeric_leaves(cfg):
        pattern, rule = rule_for(key)
        if pattern is not None and rule is None:
            continue
        if pattern is None:
            rule = REAL
        why = rule.problem(value)
        if why is not None:
            raise ConfigError(f"config key {key} {why} (in {origin_of(key, cfg, entry)} or "
                              "its overrides)")
