"""The closed loop's settings (the ``rollout`` config group, conf/rollout/default.yaml),
validated. Seconds, metres, degrees where named."""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig, OmegaConf

from neural_rmp.config import ConfigError
from neural_rmp.sim.planning.recovery import (
    RECOVERY_DIRECTIONS,
    RECOVERY_KINDS,
    TURN_ROUND_KINDS,
    TURN_ROUND_TOWARD,
)
from neural_rmp.sim.world.culling import CULLING_MODES


@dataclass(frozen=True)
class RolloutParams:
    """dt, stuck_time in s; progress_step in m; max_steps steps; goal_tolerance in units of the
    vehicle radius r; collision margin m; record trajectories; threads: numba threads the
    compiled batch loops (laser, waypoints, obstacle sums) split the cars over (the results do
    not depend on it)."""

    dt: float = 0.1
    max_steps: int = 2000
    goal_tolerance: float = 1.5
    stuck_time: float = 10.0
    progress_step: float = 0.05
    collision_margin: float = 0.0
    record: bool = True
    threads: int = 1
    recovery: str = "none"         # none (the paper: no progress ends it) | backup_replan |
                                   # backup_turn (backing up with the wheels turned) |
                                   # maneuver (a planned multi-point turn onto the path)
    recovery_attempts: int = 3     # recoveries per episode before it counts as stuck
    recovery_direction: str = "away"  # away (forwards when the waypoint is behind the car,
                                      # else backwards) | back (always backwards)
    backup_time: float = 1.5       # s of backing up per recovery
    backup_speed: float = 0.25     # m/s backwards
    backup_turn_within: float = 15.0  # deg: backup_turn backs up straight when the waypoint
                                      # lies within this of dead ahead
    maneuver_ahead: float = 1.0    # m of path past the car where a manoeuvre ends
    maneuver_margin: float = 0.02  # m a manoeuvre keeps from obstacles (beyond collision_margin)
    maneuver_expansions: int = 3000  # the manoeuvre search's budget (poses expanded)
    maneuver_hold_check: bool = False  # a planned step stops the manoeuvre only where the
                                       # step itself would touch (True: also where its
                                       # controls held for 4 steps would)
    turn_round: str = "none"       # none | maneuver: planned turn-rounds (RecoveryState)
    turn_round_angle: float = 90.0  # deg of waypoint off the nose ...
    turn_round_speed: float = 0.05  # ... below this speed (m/s): a turn-round state
    turn_round_attempts: int = 3    # turn-rounds tried per episode
    turn_round_toward: str = "waypoint"  # off the nose: the waypoint | path (the pose the
                                         # manoeuvre ends at, maneuver_ahead m along the path)
    turn_round_drive: bool = True   # false: the agent drives its own turn-rounds, each state
                                    # facing away labelled by a fresh plan (DAgger)
    replan_radius: float = 0.6     # m around the stuck place that the new plan avoids
    replan_penalty: float = 500.0  # extra cost per step there (the only way stays open)
    view_culling: str = "auto"     # the camera draws per view only what it can see: on (the
                                   # same images) | merged (also ≤ 16 boxes a body: images
                                   # equal to rounding) | off | auto (on for worlds of ≥ 200
                                   # bodies: SLAM and ROS maps; merged for ≥ 2,000 boxes)

    def __post_init__(self) -> None:
        for name in ("record", "maneuver_hold_check", "turn_round_drive"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"rollout.{name} must be true or false, "
                                 f"got {getattr(self, name)!r}")
        if int(self.threads) != self.threads or self.threads < 1:
            raise ValueError(f"rollout.threads must be an integer ≥ 1, got {self.threads!r}")
        for name, kinds in (("recovery", RECOVERY_KINDS), ("turn_round", TURN_ROUND_KINDS),
                            ("turn_round_toward", TURN_ROUND_TOWARD),
                            ("view_culling", CULLING_MODES),
                            ("recovery_direction", RECOVERY_DIRECTIONS)):
            if getattr(self, name) not in kinds:
                raise ValueError(f"rollout.{name} must be one of {', '.join(kinds)}, "
                                 f"got {getattr(self, name)!r}")

    @classmethod
    def from_config(cls, node, **overrides) -> RolloutParams:
        """From a ``rollout`` config node (with ``overrides``); a bad key is one ConfigError."""
        values = {**OmegaConf.to_container(node, resolve=True), **overrides} \
            if isinstance(node, DictConfig) else {**node, **overrides}
        try:
            return cls(**values)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config group rollout: {exc}") from None
