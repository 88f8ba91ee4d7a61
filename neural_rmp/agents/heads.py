"""Each head's prediction turned into a command [v̇ m/s², ψ̇ rad/s] through the expert's own
solver, shared by the learned agents, the export parity check and the car's controller:

- ``rmp``: predicted per-point RMPs (+ the expert config's extra RMPs, if any, added at run
  time) → the expert's pull-back and resolve; with ``rmp_form="obstacle"`` the prediction is
  the obstacle RMPs alone, combined with the goal and heading RMPs computed in closed form from
  the waypoint and odometry, as the expert does;
- ``depth``: the predicted scan → the expert (its obstacle points), waypoint from the planner;
- ``controls``: the prediction is the command (ψ̇ clipped to the limit).
"""

from __future__ import annotations

import numpy as np

from neural_rmp.geometry2d import beam_end_points
from neural_rmp.rmp.algebra import project_psd
from neural_rmp.rmp.expert import Expert
from neural_rmp.rmp.packed import unpack_rmp

METRIC_MODES = ("raw", "psd")  # the rmp head's predicted metrics: as they are | PSD-projected


def controls_from_prediction(head: str, expert: Expert, predicted: np.ndarray,
                             steering: np.ndarray, yaw_rate: np.ndarray,
                             local_velocity: np.ndarray, waypoint: np.ndarray,
                             laser: tuple[np.ndarray, np.ndarray, np.ndarray],
                             metric: str = "raw", rmp_form: str = "full") -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) from a head's prediction in label units (B, ...); robot frame
    odometry; ``laser`` = (cos, sin of the beam angles, mount (x, y) m) for the depth head.
    ``metric`` (rmp head): ``raw`` uses the predicted metrics as they are (the paper),
    ``psd`` projects each onto the positive semi-definite cone first.
    The one place where each head's output becomes a command (agents, export parity)."""
    if head == "rmp":
        accel, metrics = unpack_rmp(predicted)
        if metric == "psd":
            metrics = project_psd(metrics)
        if rmp_form == "obstacle":
            return expert.controls_from_obstacle_rmps(accel, metrics, steering, yaw_rate,
                                                      local_velocity, waypoint)
        accel, metrics = expert.add_extra_rmps(accel, metrics, yaw_rate, local_velocity,
                                               waypoint)
        return expert.controls_from_rmps(accel, metrics, steering, yaw_rate, local_velocity)[0]
    if head == "depth":
        cos, sin, mount = laser
        points = beam_end_points(np.clip(predicted, 0.0, None), cos, sin, mount)
        return expert.solve(steering, yaw_rate, local_velocity, points, waypoint).controls
    limit = expert.vehicle.steering_rate_limit
    controls = np.stack((predicted[:, 0], np.clip(predicted[:, 1], -limit, limit)), -1)
    return expert.limit_controls(controls, local_velocity[..., 0], yaw_rate)
