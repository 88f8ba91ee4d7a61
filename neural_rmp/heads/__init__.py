"""Heads: what a network predicts, how its label is made and how its prediction becomes a
command, one :class:`HeadSpec` per head, in one registry.

Built in: ``rmp`` (per control point the combined RMP, the paper's), ``rmp_obstacle`` (the
obstacle RMPs alone), ``depth`` (the laser's scan), ``depth_all`` (the full circle) and
``controls`` (the command). A head of your own is a :class:`HeadSpec` given to
:func:`register`; :func:`solve` is the one place a prediction becomes a command.
numpy only (the car's runtime imports this room).
"""

from __future__ import annotations

import numpy as np

from neural_rmp.heads.controls import CONTROLS
from neural_rmp.heads.depth import DEPTH, DEPTH_ALL
from neural_rmp.heads.registry import (
    ALWAYS_LABELLED,
    agents,
    from_config,
    from_file,
    get,
    names,
    register,
    resolve,
    unregister,
)
from neural_rmp.heads.rmp import RMP, RMP_OBSTACLE
from neural_rmp.heads.spec import (
    FIGURES,
    METRIC_MODES,
    CommandInputs,
    Component,
    HeadSpec,
    LabelInputs,
)

for _spec in (RMP, RMP_OBSTACLE, DEPTH, DEPTH_ALL, CONTROLS):
    register(_spec)


def check_obstacle_weight(spec: HeadSpec, weight: float | None) -> float | None:
    """``weight`` as a float (None stays None: no sensed obstacle RMPs); ValueError unless it is
    a finite weight > 0 and ``spec`` ``combines_obstacles``."""
    if weight is None:
        return None
    if not (np.isfinite(weight) and weight > 0):
        raise ValueError(f"obstacle_rmps must be a finite weight > 0, got {weight!r}")
    if not spec.combines_obstacles:
        raise ValueError(f"obstacle_rmps: the {spec.name} head's command combines no obstacle "
                         "RMPs (the rmp heads' do)")
    return float(weight)


def solve(spec: HeadSpec, expert, predicted: np.ndarray, steering: np.ndarray,
          yaw_rate: np.ndarray, local_velocity: np.ndarray, waypoint: np.ndarray,
          laser, metric: str = "raw", obstacles: np.ndarray | None = None,
          obstacle_mask: np.ndarray | None = None, obstacle_weight: float = 0.0) -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) from a head's prediction in label units (B, ...); robot-frame
    odometry; ``laser`` = (cos, sin of the head's bearings, mount (x, y) m); ``metric``,
    ``obstacles`` (B, M, 2) m, ``obstacle_mask`` and ``obstacle_weight``: see
    :class:`CommandInputs` (w > 0 only for a head that ``combines_obstacles``). Shared by the
    learned agents, the export's parity check, the gym environment and the car's controller."""
    if metric not in METRIC_MODES:
        raise ValueError(f"metric must be one of {', '.join(METRIC_MODES)}; got {metric!r}")
    if obstacle_weight:
        check_obstacle_weight(spec, obstacle_weight)
    inputs = CommandInputs(expert, steering, yaw_rate, local_velocity, waypoint, laser, metric,
                           obstacles, obstacle_mask, float(obstacle_weight))
    return spec.command(inputs, predicted)


__all__ = ["ALWAYS_LABELLED", "FIGURES", "METRIC_MODES", "CommandInputs", "Component",
           "HeadSpec", "LabelInputs", "agents", "check_obstacle_weight", "from_config",
           "from_file", "get", "names",
           "register", "resolve", "solve", "unregister"]
