"""The RMP heads: per control point the combined RMP (``rmp``, the paper's head) or the
obstacle RMPs alone (``rmp_obstacle``, the structured head), each as (P, 5) = (ẍ, ÿ) m/s² and
the metric's upper triangle (m11, m12, m22), robot frame.

``rmp``'s prediction, with the expert config's extra RMPs combined in at run time, goes
through the expert's pull-back and resolve. ``rmp_obstacle``'s prediction is combined with the
goal and heading RMPs computed in closed form from the waypoint and odometry, per point, before
the pull-back, exactly as the expert does.

Both combine, when asked (``CommandInputs.obstacle_weight`` w > 0), the expert's obstacle RMPs
of the points the car senses, scaled by w, with the predicted ones per point before the solve:
RMPs add in natural form (M a + w f, M + w M_obs), so a learned policy takes on a hand-written
one without retraining (the paper's argument for predicting RMPs).
"""

from __future__ import annotations

import numpy as np

from neural_rmp.heads.spec import CommandInputs, Component, HeadSpec, LabelInputs
from neural_rmp.rmp.algebra import project_psd, solve_sym2
from neural_rmp.rmp.packed import RMP_FIELDS, pack_rmp, unpack_rmp

COMPONENTS = (Component("accel", 0, 2), Component("metric", 2, 5))


def label_shape(points: int, beams: int) -> tuple[int, ...]:
    return (points, 5)


def branch_sizes(points: int, beams: int) -> tuple[int, int]:
    """The accelerations' branch and the metrics' branch."""
    return 2 * points, 3 * points


def point_rmps(inputs: CommandInputs, predicted: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations (B, P, 2) and metrics (B, P, 2, 2) of a prediction (B, P, 5), the metrics
    PSD-projected under ``metric=psd``."""
    accel, metrics = unpack_rmp(predicted)
    if inputs.metric == "psd":
        metrics = project_psd(metrics)
    return accel, metrics


def with_sensed_obstacles(inputs: CommandInputs, accel: np.ndarray, metrics: np.ndarray,
                          gain: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Per-point RMPs (accel (B, P, 2) m/s², metric (B, P, 2, 2)) with the sensed obstacles'
    RMPs combined in at ``inputs.obstacle_weight`` w: the natural forms M a / gain + w f_obs and
    M + w M_obs, resolved again and times ``gain`` (each point's acceleration gain where the
    accelerations carry it). Unchanged at w = 0 or without obstacles."""
    i = inputs
    if not i.obstacle_weight > 0.0 or i.obstacles is None:
        return accel, metrics
    f_obs, m_obs = i.expert.obstacle_forms(i.yaw_rate, i.local_velocity, i.obstacles,
                                           i.obstacle_mask)
    force = np.einsum("...ij,...j->...i", metrics, accel / gain) + i.obstacle_weight * f_obs
    combined = metrics + i.obstacle_weight * m_obs
    return solve_sym2(combined, force, i.expert.params.rcond) * gain, combined


def combined_label(inputs: LabelInputs) -> np.ndarray:
    return pack_rmp(inputs.decision.accel, inputs.decision.metric)


def combined_command(inputs: CommandInputs, predicted: np.ndarray) -> np.ndarray:
    i = inputs
    accel, metrics = point_rmps(i, predicted)
    accel, metrics = with_sensed_obstacles(i, accel, metrics,
                                           i.expert.vehicle.accel_gain[:, None])
    accel, metrics = i.expert.add_extra_rmps(accel, metrics, i.yaw_rate, i.local_velocity,
                                             i.waypoint)
    return i.expert.controls_from_rmps(accel, metrics, i.steering, i.yaw_rate,
                                       i.local_velocity)[0]


def obstacle_label(inputs: LabelInputs) -> np.ndarray:
    b = inputs.batch
    return pack_rmp(*inputs.expert.obstacle_rmps(b["yaw_rate"], b["local_velocity"],
                                                 inputs.obstacles, inputs.mask))


def obstacle_command(inputs: CommandInputs, predicted: np.ndarray) -> np.ndarray:
    i = inputs
    accel, metrics = with_sensed_obstacles(i, *point_rmps(i, predicted), 1.0)
    return i.expert.controls_from_obstacle_rmps(accel, metrics, i.steering, i.yaw_rate,
                                                i.local_velocity, i.waypoint)


RMP = HeadSpec(
    name="rmp", agent="rmp", label_shape=label_shape, branch_sizes=branch_sizes,
    make_label=combined_label, command=combined_command, components=COMPONENTS,
    figure="point_rmps", fit_names=RMP_FIELDS, point_rmps=True, combines_obstacles=True,
    description="per control point the combined RMP (the paper's head)")

RMP_OBSTACLE = HeadSpec(
    name="rmp_obstacle", agent="rmp", label_shape=label_shape, branch_sizes=branch_sizes,
    make_label=obstacle_label, command=obstacle_command, components=COMPONENTS,
    figure="point_rmps", fit_names=RMP_FIELDS, point_rmps=True, combines_obstacles=True,
    description="per control point the obstacle RMPs alone; goal and heading in closed form")
