"""The expert RMP controller: obstacle points + waypoint + odometry → per-point RMPs → controls.

Pipeline (the paper's section III, docs/reference.md, "The RMPs and their combination" and
"Ackermann kinematics and the Jacobian"), vectorised over cars (...):
1. leaf RMPs on the 12 control points (goal, obstacle, heading, plus any extra RMPs);
2. combine per point: A_i = Σ M_j, ẍ_i = A_i⁺ Σ M_j a_j, times the point's combined gain —
   these (ẍ_i, A_i) are the labels of the network's RMP head;
3. pull back through the Ackermann Jacobians and resolve u = [v̇, ψ̇] = (Σ JᵀAJ)⁺ Σ JᵀA(ẍ − b).

Step 3 is :meth:`Expert.controls_from_rmps`, shared with the learned RMP agent.
All quantities are in the robot frame: x forward, y left, metres, seconds, radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import neural_rmp.rmp.algebra as algebra
from neural_rmp.config import ConfigError
from neural_rmp.rmp.ackermann import (
    CarState,
    point_jacobians,
    point_velocities,
    velocity_bias,
)
from neural_rmp.rmp.brake_guard import nearest_in_strip
from neural_rmp.rmp.decision import decide, pack_decision
from neural_rmp.rmp.expert_params import ExpertParams
from neural_rmp.rmp.leaves import LeafInputs, ObstacleParams, goal_rmp, heading_rmp
from neural_rmp.rmp.obstacle_sums import Workspace, obstacle_sums_buffered, obstacle_sums_compiled
from neural_rmp.rmp.scan_surfaces import scan_surfaces
from neural_rmp.rmp.vehicle import Vehicle

TURN_TARGET = (0.8, 0.8)  # m, robot frame: where a forward turn-round steers (side mirrored)

@dataclass(frozen=True)
class ExpertOutput:
    """One expert decision for a batch of cars.

    accel (..., P, 2): combined per-point accelerations ẍ_i (with the combined gain), m/s².
    metric (..., P, 2, 2): per-point metrics A_i. (accel, metric) are the RMP head's labels.
    controls (..., 2): [v̇ m/s², ψ̇ rad/s] with ψ̇ clipped to the steering-rate limit.
    controls_unclipped (..., 2): the solve's raw result.
    """

    accel: np.ndarray
    metric: np.ndarray
    controls: np.ndarray
    controls_unclipped: np.ndarray


class Expert:
    """The expert RMP controller for one vehicle.

    Keeps scratch buffers between calls for speed: use one Expert per thread.
    """

    def __init__(self, vehicle: Vehicle, params: ExpertParams | None = None) -> None:
        self.vehicle = vehicle
        self.params = params or ExpertParams()
        for name, leaf in self.params.extra_rmps:
            if leaf.points.max() >= vehicle.num_points or leaf.points.min() < 0:
                raise ConfigError(f"config key expert.extra_rmps.{name}.points must be indices "
                                  f"in [0, {vehicle.num_points}) for vehicle {vehicle.name}")
        self._goal_weight = vehicle.goal_mask.astype(float)
        avoid = np.ones(vehicle.num_points, bool) if self.params.all_points_avoid \
            else vehicle.obstacle_mask
        self._obstacle_index = np.flatnonzero(avoid)
        self._obstacle_points = vehicle.points[self._obstacle_index]
        gain = np.where(vehicle.obstacle_mask, vehicle.obstacle_gain,
                        self.params.rear_obstacle_gain)
        self._obstacle_gain = gain[self._obstacle_index]
        self._workspace = Workspace()
        self._head_damping = (vehicle.head_damping if self.params.head_damping is None
                              else self.params.head_damping)
        p = self.params
        self._obstacle_params = ObstacleParams(
            vehicle.obstacle_repel_gain, p.obstacle_damping, p.obstacle_offset, p.obstacle_epsilon,
            p.obstacle_metric_scale, p.obstacle_metric_decay, p.obstacle_metric_offset,
            math.inf if p.obstacle_cutoff is None else float(p.obstacle_cutoff),
            p.obstacle_closing_floor, p.obstacle_closing_speed)
        self._decision = pack_decision(vehicle, p, self._obstacle_params, self._head_damping,
                                       self._goal_weight, avoid,
                                       np.where(avoid, gain, 0.0).astype(np.float64))

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], origin: str | None = None) -> Expert:
        """Build from a composed config with ``vehicle`` and ``expert`` nodes (any mapping);
        ``origin``: the file errors name (default: each group's YAML)."""
        vehicle = Vehicle.from_config(cfg["vehicle"], origin)
        return cls(vehicle, ExpertParams.from_config(cfg["expert"], vehicle.num_points, origin))

    def point_rmps(
        self,
        steering: np.ndarray,
        yaw_rate: np.ndarray,
        local_velocity: np.ndarray,
        obstacles: np.ndarray | None,
        waypoint: np.ndarray | None,
        obstacle_mask: np.ndarray | None = None,
        has_goal: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Combined per-point RMPs (accel (..., P, 2), metric (..., P, 2, 2)); see :meth:`solve`."""
        force, metric = self.task_forms(yaw_rate, local_velocity, waypoint, has_goal)
        f_obs, m_obs = self.obstacle_forms(yaw_rate, local_velocity, obstacles, obstacle_mask)
        return self.resolve_points(force + f_obs, metric + m_obs)

    def task_forms(self, yaw_rate: np.ndarray, local_velocity: np.ndarray,
                   waypoint: np.ndarray | None, has_goal: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """The natural forms (force (..., P, 2), metric (..., P, 2, 2)) of the RMPs that need no
        obstacles — goal, heading and the extra leaves — at every control point: closed-form
        functions of the waypoint and odometry (robot frame)."""
        v, p = self.vehicle, self.params
        points = v.points
        yaw_rate = np.asarray(yaw_rate, dtype=float)
        velocities = point_velocities(points, local_velocity, yaw_rate)
        goal, goal_on = _goal(waypoint, has_goal, yaw_rate.shape)
        force, metric = goal_rmp(points, velocities, goal, goal_on[..., None] * self._goal_weight,
                                 p.goal_attraction_gain, p.goal_damping, p.goal_epsilon)
        head_accel, head_weight = heading_rmp(goal[..., 1], yaw_rate, goal_on, v.head_gain,
                                              self._head_damping, v.head_distance)
        force[..., v.head_index, 1] += head_accel  # metric I: the natural force is a
        metric[..., v.head_index, 0, 0] += head_weight
        metric[..., v.head_index, 1, 1] += head_weight
        if p.extra_rmps:
            inputs = LeafInputs(points, velocities, goal, goal_on, yaw_rate, local_velocity)
            for _, leaf in p.extra_rmps:
                f_x, m_x = leaf(inputs)
                force[..., leaf.points, :] += f_x
                metric[..., leaf.points, :, :] += m_x
        return force, metric

    def obstacle_forms(self, yaw_rate: np.ndarray, local_velocity: np.ndarray,
                       obstacles: np.ndarray | None, obstacle_mask: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
        """The natural forms (force (..., P, 2), metric (..., P, 2, 2)) of the obstacle RMPs,
        summed over the obstacle points, at every control point (zero at points without
        obstacle RMPs): the part of the expert's decision that needs to see the obstacles.
        With ``obstacle_surface=scan`` the points are in beam order and read as surfaces
        (:meth:`obstacle_weights`)."""
        v, p = self.vehicle, self.params
        yaw_rate = np.asarray(yaw_rate, dtype=float)
        velocities = point_velocities(v.points, local_velocity, yaw_rate)
        force = np.zeros((*yaw_rate.shape, v.num_points, 2))
        metric = np.zeros((*yaw_rate.shape, v.num_points, 2, 2))
        if obstacles is not None and obstacles.shape[-2] > 0 and self._obstacle_index.size:
            idx = self._obstacle_index
            obstacles = np.asarray(obstacles, dtype=float)
            weight, normals = self.obstacle_weights(obstacles, obstacle_mask)
            args = (self._obstacle_points, velocities[..., idx, :], obstacles,
                    self._obstacle_gain, weight, self._obstacle_params)
            if p.backend == "numpy":
                f_obs, m_obs = obstacle_sums_buffered(*args, self._workspace, normals)
            else:
                f_obs, m_obs = obstacle_sums_compiled(*args, normals)
            force[..., idx, :] = f_obs
            metric[..., idx, :, :] = m_obs
        return force, metric

    def obstacle_weights(self, obstacles: np.ndarray, mask: np.ndarray | None
                         ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(weight (..., M) or the mask, surface normals (..., M, 2) or None) of obstacle
        points (..., M, 2): with ``obstacle_surface=scan`` from :func:`scan_surfaces`, else the
        mask as it is and no normals (each point on its own)."""
        p = self.params
        if p.obstacle_surface != "scan":
            return mask, None
        return scan_surfaces(obstacles, mask, p.obstacle_surface_jump, p.obstacle_surface_length)

    def obstacle_rmps(self, yaw_rate: np.ndarray, local_velocity: np.ndarray,
                      obstacles: np.ndarray | None, obstacle_mask: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle RMPs in resolved form (accel a = M⁺ f (..., P, 2), metric M
        (..., P, 2, 2)): the labels of a head that predicts only what needs vision."""
        force, metric = self.obstacle_forms(yaw_rate, local_velocity, obstacles, obstacle_mask)
        return algebra.solve_sym2(metric, force, self.params.rcond), metric

    def resolve_points(self, force: np.ndarray, metric: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Per-point RMPs (accel (..., P, 2) = M⁺ f times the point's acceleration gain,
        metric) from summed natural forms."""
        accel = algebra.solve_sym2(metric, force, self.params.rcond)
        return accel * self.vehicle.accel_gain[:, None], metric

    def controls_from_obstacle_rmps(self, obstacle_accel: np.ndarray,
                                    obstacle_metric: np.ndarray, steering: np.ndarray,
                                    yaw_rate: np.ndarray, local_velocity: np.ndarray,
                                    waypoint: np.ndarray | None,
                                    has_goal: np.ndarray | None = None) -> np.ndarray:
        """[v̇, ψ̇] (..., 2) from per-point obstacle RMPs in resolved form (accel a = M⁺ f
        (..., P, 2), metric M (..., P, 2, 2); e.g. a network's): their natural forms M a plus
        the closed-form task RMPs (:meth:`task_forms`), resolved per point and pulled back
        exactly as :meth:`solve` does."""
        force, metric = self.task_forms(yaw_rate, local_velocity, waypoint, has_goal)
        f_obs = np.einsum("...ij,...j->...i", obstacle_metric, obstacle_accel)
        accel, combined = self.resolve_points(force + f_obs, metric + obstacle_metric)
        return self.controls_from_rmps(accel, combined, steering, yaw_rate, local_velocity)[0]

    def add_extra_rmps(
        self,
        accel: np.ndarray,
        metric: np.ndarray,
        yaw_rate: np.ndarray,
        local_velocity: np.ndarray,
        waypoint: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-point RMPs (accel (..., P, 2), metric (..., P, 2, 2), e.g. a network's) with this
        expert's extra leaf RMPs (``expert.extra_rmps``) combined in: each point's natural form
        M a / gain plus the leaves' forces and metrics, resolved again (the paper's "adjust the
        behaviour without retraining"). Unchanged when there are no extra RMPs."""
        p, v = self.params, self.vehicle
        if not p.extra_rmps:
            return accel, metric
        points = v.points
        yaw_rate = np.asarray(yaw_rate, dtype=float)
        velocities = point_velocities(points, local_velocity, yaw_rate)
        goal, goal_on = _goal(waypoint, None, yaw_rate.shape)
        force = np.einsum("...ij,...j->...i", metric, accel / v.accel_gain[:, None])
        metric = metric.copy()
        inputs = LeafInputs(points, velocities, goal, goal_on, yaw_rate, local_velocity)
        for _, leaf in p.extra_rmps:
            f_x, m_x = leaf(inputs)
            force[..., leaf.points, :] += f_x
            metric[..., leaf.points, :, :] += m_x
        return algebra.solve_sym2(metric, force, p.rcond) * v.accel_gain[:, None], metric

    def controls_from_rmps(
        self,
        accel: np.ndarray,
        metric: np.ndarray,
        steering: np.ndarray,
        yaw_rate: np.ndarray,
        local_velocity: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pull per-point RMPs back through the Ackermann Jacobians and solve for [v̇, ψ̇].

        Returns (clipped controls, unclipped controls), each (..., 2). In ``exact`` mode the
        velocity-product terms are subtracted from the desired accelerations first.
        """
        v, p = self.vehicle, self.params
        speed = local_velocity[..., 0]
        jac = point_jacobians(v.points, speed, steering, v.wheelbase, p.jacobian)
        bias = None
        if p.jacobian == "exact":
            bias = velocity_bias(v.points, local_velocity, np.asarray(yaw_rate, dtype=float))
        force, config_metric = algebra.pullback(accel, metric, jac, bias)
        raw = algebra.resolve(force, config_metric, p.rcond)
        clipped = raw.copy()
        np.clip(raw[..., 1], -v.steering_rate_limit, v.steering_rate_limit, out=clipped[..., 1])
        return self.limit_controls(clipped, local_velocity[..., 0], yaw_rate), raw

    def limit_controls(self, controls: np.ndarray, speed: np.ndarray,
                       yaw_rate: np.ndarray) -> np.ndarray:
        """Controls (..., 2) with ``reverse_speed_limit`` applied (unchanged without one)."""
        limit = self.params.reverse_speed_limit
        if limit is None:
            return controls
        return limit_reverse_speed(controls, speed, yaw_rate, limit,
                                   self.params.reverse_limit_time)

    def solve(
        self,
        steering: np.ndarray,
        yaw_rate: np.ndarray,
        local_velocity: np.ndarray,
        obstacles: np.ndarray | None,
        waypoint: np.ndarray | None,
        obstacle_mask: np.ndarray | None = None,
        has_goal: np.ndarray | None = None,
    ) -> ExpertOutput:
        """Expert decision from odometry, obstacle points and a waypoint, all robot frame.

        steering ψ (...,) rad; yaw_rate ω (...,) rad/s; local_velocity (..., 2) m/s (its x is
        the signed speed); obstacles (..., M, 2) m or None; waypoint (..., 2) m or None (no
        goal); obstacle_mask (..., M) bool of valid obstacle points; has_goal (...,) bool.
        Cars whose waypoint is not finite get no goal or heading RMP.
        """
        steering = np.asarray(steering, dtype=float)
        local_velocity = np.asarray(local_velocity, dtype=float)
        if self.params.forward_turn is not None and obstacles is not None \
                and waypoint is not None:
            waypoint = self.turn_round(waypoint, obstacles, obstacle_mask)
        if self.params.backend == "fused" and not self.params.extra_rmps:
            goal, goal_on = _goal(waypoint, has_goal, np.shape(yaw_rate))
            weight, normals = (obstacle_mask, None) if obstacles is None else \
                self.obstacle_weights(np.asarray(obstacles, dtype=float), obstacle_mask)
            accel, metric, controls, raw = decide(*self._decision, steering, yaw_rate,
                                                  local_velocity, obstacles, goal, goal_on,
                                                  weight, normals)
            controls = self.limit_controls(controls, local_velocity[..., 0], yaw_rate)
            return ExpertOutput(accel, metric, controls, raw)
        accel, metric = self.point_rmps(steering, yaw_rate, local_velocity, obstacles, waypoint,
                                        obstacle_mask, has_goal)
        controls, raw = self.controls_from_rmps(accel, metric, steering, yaw_rate,
                                                local_velocity)
        return ExpertOutput(accel, metric, controls, raw)

    def turn_round(self, waypoint: np.ndarray, obstacles: np.ndarray,
                   mask: np.ndarray | None) -> np.ndarray:
        """``forward_turn``: the waypoint (..., 2), robot frame, of a car whose waypoint lies
        further round than forward_turn degrees from straight ahead and which has less than
        forward_turn_clearance m free straight behind it (obstacles (..., M, 2), validity
        ``mask``) becomes ``TURN_TARGET`` on the waypoint's side: the car turns round forwards
        instead of reversing. A copy; the other waypoints unchanged."""
        p = self.params
        waypoint = np.asarray(waypoint, dtype=float)
        free_behind = (nearest_in_strip(obstacles, mask, self.vehicle.half_width, behind=True)
                       - self.vehicle.rear)
        bearing = np.abs(np.arctan2(waypoint[..., 1], waypoint[..., 0]))
        turn = (bearing > np.deg2rad(p.forward_turn)) & (free_behind < p.forward_turn_clearance)
        side = np.where(waypoint[..., 1] >= 0.0, 1.0, -1.0)
        target = np.stack((np.full(side.shape, TURN_TARGET[0]), side * TURN_TARGET[1]), -1)
        return np.where(turn[..., None], target, waypoint)

    def solve_state(
        self,
        state: CarState,
        obstacles: np.ndarray | None,
        waypoint: np.ndarray | None,
        obstacle_mask: np.ndarray | None = None,
        has_goal: np.ndarray | None = None,
    ) -> ExpertOutput:
        """:meth:`solve` for cars described by a :class:`CarState` (velocity along heading)."""
        return self.solve(state.steering, state.yaw_rate, state.local_velocity, obstacles,
                          waypoint, obstacle_mask, has_goal)


def _goal(
    waypoint: np.ndarray | None, has_goal: np.ndarray | None, batch: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """(goal (..., 2) with non-finite entries zeroed, goal_on (...,) as float 0/1)."""
    if waypoint is None:
        return np.zeros((*batch, 2)), np.zeros(batch)
    goal = np.asarray(waypoint, dtype=float)
    if goal.shape[:-1] != batch:
        goal = np.broadcast_to(goal, (*batch, 2))
    finite = np.isfinite(goal).all(axis=-1)
    on = finite if has_goal is None else finite & np.asarray(has_goal, dtype=bool)
    if not finite.all():
        goal = np.where(finite[..., None], goal, 0.0)
    return goal, on.astype(float)


def limit_reverse_speed(controls: np.ndarray, speed: np.ndarray, yaw_rate: np.ndarray,
                        limit: float, period: float) -> np.ndarray:
    """Controls (..., 2) [v̇ m/s², ψ̇ rad/s] with v̇ raised where the speed after ``period`` s
    — the integrator's: the speed along the new heading, s·cos(ω·period), plus v̇·period
    (``ackermann.integrate``) — would be faster backwards than ``limit`` m/s; a copy.
    speed (...,) m/s signed, yaw_rate (...,) rad/s."""
    projected = np.asarray(speed, dtype=float) * np.cos(np.asarray(yaw_rate) * period)
    out = np.array(controls, dtype=float, copy=True)
    out[..., 0] = np.maximum(out[..., 0], (-limit - projected) / period)
    return out
