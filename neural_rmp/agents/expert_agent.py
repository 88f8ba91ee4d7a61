"""The expert RMP controller as a closed-loop agent, with the default expert's improvements.

The authors' expert sees only the 240° laser, and its rear control points ignore obstacles, so
it reverses blind (docs/reference.md, "Reported figures to compare with": all its collisions). Per
config (``conf/expert/*.yaml``):

- ``rear_sensing: map`` casts ``rear_beams`` more beams into the laser's blind sector against
  the known map (the car localises on that map to plan, as the paper's car does);
  ``rear_sensing: memory`` carries the scan points of the last ``memory_time`` s in the world
  frame and offers those behind the laser's field of view;
  ``rear_sensing: seen`` (the realizable-label expert) keeps only the beams inside the camera's
  field of view and, for every other bearing, the first place those beams have not swept free
  this episode (``agents.seen_space``): it never uses a point the camera has not shown;
- ``all_points_avoid`` lets every control point, the rear ones too, feel obstacles;
- ``escape_after`` > 0: a car standing still (|v| < ``escape_speed``) that long, away from its goal,
  drives for ``escape_time`` s toward a point 1 m behind it on the side away from its waypoint
  (which turns its heading toward the waypoint: the wall-facing deadlock), or, when its nearest
  obstacle is behind rather than ahead, 1 m ahead on the waypoint's side.

All of it prepares the expert's inputs (obstacle points, waypoint); the RMP solve is unchanged.
``brake_guard`` caps the solve's forward speed at what the car can shed within the free
distance ahead. (``reverse_speed_limit`` and ``forward_turn`` act inside the decision, on every
head's command too: ``rmp.expert``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.agents.seen_space import SeenSpace
from neural_rmp.geometry2d import beam_end_points, fan_angles
from neural_rmp.rmp.ackermann import yaw_rate
from neural_rmp.rmp.brake_guard import brake_guard_controls
from neural_rmp.rmp.expert import Expert
from neural_rmp.rollout import Observation

ESCAPE_TARGET = (-1.0, 0.6)  # m, robot frame at escape start: behind, away from the waypoint
SEEN_FAN = 4  # rays per gap between neighbouring beams in view that sweep the seen space


@dataclass(frozen=True)
class ExpertInputs:
    """The expert's inputs at one step, robot frame: obstacle points (B, M, 2) m — the laser's
    end points first, then any the default expert adds (rear beams, memory) — their validity
    (B, M) or None (all valid), and the waypoint (B, 2) m it steers to (the escape target
    while escaping)."""

    obstacles: np.ndarray
    mask: np.ndarray | None
    waypoint: np.ndarray


class ExpertAgent:
    """Expert agent for a batch of cars in one world (``world`` needed for rear_sensing=map)."""

    needs_images = False

    def __init__(self, expert: Expert, world=None, dt: float = 0.1, fov_min: float = -120.0,
                 fov_step: float = 4.8, beams: int = 50,
                 behaviour: ExpertBehaviour | None = None) -> None:
        """``behaviour``: the memory, seen space, escape and brake guard settings (None: the
        defaults, all off)."""
        self.expert = expert
        self.behaviour = ExpertBehaviour() if behaviour is None else behaviour
        self.world = world
        self.dt = dt
        p = expert.params
        if p.rear_sensing == "map" and world is None:
            raise ValueError("expert.rear_sensing=map needs the world (its map) in ExpertAgent")
        self.rear_angles = fan_angles(fov_min, fov_step, beams, p.rear_beams)  # blind sector
        self.rear_cos, self.rear_sin = np.cos(self.rear_angles), np.sin(self.rear_angles)
        self.half_fov = np.deg2rad(max(abs(fov_min), abs(fov_min + fov_step * (beams - 1))))
        self._seen_geometry(np.deg2rad(fov_min + fov_step * np.arange(beams)),
                            np.deg2rad(fov_step))
        self.reset(0)

    def _seen_geometry(self, angles: np.ndarray, step: float) -> None:
        """rear_sensing=seen: the beams in view, the fan of rays between them that sweeps the
        seen space (each with its two neighbouring beams), the bearings out of view (rad,
        robot frame, ``step`` apart) and the footprint grown by seen_margin (points, m)."""
        p = self.expert.params
        self.scan_in_view = p.scan_in_view(angles)
        if self.scan_in_view is None:
            self.out_of_view = np.zeros(0)
            return
        view = np.flatnonzero(self.scan_in_view)
        lo = np.repeat(view[:-1], SEEN_FAN)
        frac = np.tile(np.arange(SEEN_FAN) / SEEN_FAN, len(view) - 1)
        self.fan_lo = np.append(lo, view[-1])
        self.fan_hi = np.append(np.minimum(lo + 1, view[-1]), view[-1])
        self.fan_angles = np.append(angles[lo] + frac * step, angles[view[-1]])
        half = np.deg2rad(p.seen_fov) / 2
        self.out_of_view = np.arange(half + step / 2, 2 * np.pi - half, step)
        pts = self.expert.vehicle.points
        margin = self.behaviour.seen_margin
        (x0, y0), (x1, y1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
        spacing = 0.02
        gx, gy = np.meshgrid(np.arange(x0, x1 + spacing, spacing),
                             np.arange(y0, y1 + spacing, spacing))
        self.footprint = np.stack((gx.ravel(), gy.ravel()), -1)

    def reset(self, cars: int) -> None:
        p = self.behaviour
        self.still = np.zeros(cars)
        self.escape_left = np.zeros(cars)
        self.escape_goal = np.zeros((cars, 2))
        self.memory_steps = max(round(p.memory_time / self.dt), 1)
        self.memory: np.ndarray | None = None  # (cars, steps, beams, 2) world frame
        self.memory_valid: np.ndarray | None = None
        self.memory_head = 0
        self.seen = SeenSpace(max_range=p.seen_range)
        self.last: ExpertInputs | None = None
        self.last_controls: np.ndarray | None = None

    def reset_cars(self, cars: np.ndarray) -> None:
        """Forget what cars ``cars`` did: a new episode starts in their place (step-wise
        drivers such as the gymnasium vector environment)."""
        cars = np.asarray(cars, dtype=int)
        known = cars[cars < len(self.still)]  # the per-car arrays grow with the cars seen
        self.still[known] = 0.0
        self.escape_left[known] = 0.0
        if self.memory_valid is not None:
            self.memory_valid[cars[cars < len(self.memory_valid)]] = False
        self.seen.forget(cars)

    def obstacles(self, obs: Observation) -> tuple[np.ndarray, np.ndarray | None]:
        """Obstacle points (B, M, 2) robot frame and their validity mask (or None)."""
        p = self.expert.params
        points = obs.obstacles
        if p.rear_sensing == "map":
            state = obs.state
            mx, my = self.expert.vehicle.laser_mount
            origin = state.to_world_frame(np.array([[mx, my]]))[:, 0]
            ranges = self.world.raycaster.cast(origin, state.theta[:, None] + self.rear_angles,
                                               float(obs.ranges.max(initial=50.0)))
            rear = beam_end_points(ranges, self.rear_cos, self.rear_sin, (mx, my))
            return np.concatenate((points, rear), axis=1), None
        if p.rear_sensing == "memory":
            return self._remember(obs)
        if p.rear_sensing == "seen":
            return self._seen(obs)
        return points, None

    def _seen(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """The beams in view, then one point per bearing out of view where the space seen free
        ends (robot frame), with the mask that drops the beams out of view."""
        state = obs.state
        slots, new = self.seen.slots(obs.car_index, state.position)
        if new.any():
            cars = state.select(np.flatnonzero(new))
            self.seen.mark_points(slots[new], cars.to_world_frame(
                np.broadcast_to(self.footprint, (int(new.sum()), *self.footprint.shape))))
        mx, my = self.expert.vehicle.laser_mount
        origin = state.to_world_frame(np.array([[mx, my]]))[:, 0]
        fan_ranges = np.minimum(obs.ranges[:, self.fan_lo], obs.ranges[:, self.fan_hi])
        self.seen.mark(slots, origin, state.theta[:, None] + self.fan_angles, fan_ranges)
        free = self.seen.free_range(slots, origin, state.theta[:, None] + self.out_of_view,
                                    self.seen.max_range)
        rear = np.stack((mx + free * np.cos(self.out_of_view),
                         my + free * np.sin(self.out_of_view)), -1)
        points = np.concatenate((obs.obstacles, rear), axis=1)
        mask = np.concatenate((np.broadcast_to(self.scan_in_view, obs.ranges.shape),
                               np.ones(free.shape, bool)), axis=1)
        return points, mask

    def _remember(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        state = obs.state
        n_all = int(obs.car_index.max(initial=-1)) + 1
        beams = obs.obstacles.shape[1]
        if self.memory is None or self.memory.shape[0] < n_all:
            size = max(n_all, len(self.still))
            self.memory = np.zeros((size, self.memory_steps, beams, 2))
            self.memory_valid = np.zeros((size, self.memory_steps, beams), dtype=bool)
        idx = obs.car_index
        near = np.hypot(*obs.obstacles.transpose(2, 0, 1)) < 0.8 * obs.ranges.max(initial=50.0)
        self.memory[idx, self.memory_head] = state.to_world_frame(obs.obstacles)
        self.memory_valid[idx, self.memory_head] = near
        self.memory_head = (self.memory_head + 1) % self.memory_steps
        past = self.memory[idx].reshape(len(idx), -1, 2)
        local = state.to_robot_frame(past)
        mx, my = self.expert.vehicle.laser_mount
        bearing = np.arctan2(local[..., 1] - my, local[..., 0] - mx)
        blind = np.abs(bearing) > self.half_fov
        valid = self.memory_valid[idx].reshape(len(idx), -1) & blind
        points = np.concatenate((obs.obstacles, local), axis=1)
        mask = np.concatenate((np.ones(obs.obstacles.shape[:2], bool), valid), axis=1)
        return points, mask

    def waypoints(self, obs: Observation, obstacles: np.ndarray | None = None) -> np.ndarray:
        """The waypoint (B, 2), replaced by the escape target while a car escapes a deadlock.

        ``obstacles`` (B, M, 2), robot frame, choose the escape's direction (None: backwards).
        """
        p = self.behaviour
        waypoint = obs.waypoint
        if p.escape_after <= 0:
            return waypoint
        idx = obs.car_index
        if len(self.still) <= idx.max(initial=-1):
            grow = idx.max() + 1 - len(self.still)
            self.still = np.concatenate((self.still, np.zeros(grow)))
            self.escape_left = np.concatenate((self.escape_left, np.zeros(grow)))
            self.escape_goal = np.concatenate((self.escape_goal, np.zeros((grow, 2))))
        state = obs.state
        tolerance = 1.5 * self.expert.vehicle.radius
        still = (np.abs(state.speed) < p.escape_speed) & \
            (np.hypot(*waypoint.T) > tolerance)
        self.still[idx] = np.where(still, self.still[idx] + self.dt, 0.0)
        start = (self.still[idx] >= p.escape_after) & (self.escape_left[idx] <= 0)
        if start.any():
            side = -np.sign(waypoint[start, 1] + 1e-9)
            forward = np.zeros(side.shape, dtype=bool)
            if obstacles is not None:
                pts = obstacles[start]
                dist = np.hypot(pts[..., 0], pts[..., 1])
                ahead = np.where(pts[..., 0] > 0, dist, np.inf).min(axis=1)
                behind = np.where(pts[..., 0] < 0, dist, np.inf).min(axis=1)
                forward = behind < ahead
            along = np.where(forward, -ESCAPE_TARGET[0], ESCAPE_TARGET[0])
            target = np.stack((along, np.where(forward, -side, side) * ESCAPE_TARGET[1]), -1)
            self.escape_goal[idx[start]] = state.select(np.flatnonzero(start)).to_world_frame(
                target[:, None, :])[:, 0]
            self.escape_left[idx[start]] = p.escape_time
            self.still[idx[start]] = 0.0
        escaping = self.escape_left[idx] > 0
        self.escape_left[idx[escaping]] -= self.dt
        if escaping.any():
            waypoint = waypoint.copy()
            waypoint[escaping] = state.select(np.flatnonzero(escaping)).to_robot_frame(
                self.escape_goal[idx[escaping]][:, None, :])[:, 0]
        return waypoint

    def extra_points(self, beams: int) -> int:
        """How many obstacle points the expert adds to a ``beams``-beam scan's end points."""
        p = self.expert.params
        if p.rear_sensing == "map":
            return p.rear_beams
        if p.rear_sensing == "memory":
            return max(round(self.behaviour.memory_time / self.dt), 1) * beams
        if p.rear_sensing == "seen":
            return len(self.out_of_view)
        return 0

    def inputs(self, obs: Observation) -> ExpertInputs:
        """What the expert decides from this step (advances the memory and escape timers)."""
        obstacles, mask = self.obstacles(obs)
        return ExpertInputs(obstacles, mask, self.waypoints(obs, obstacles))

    def act(self, obs: Observation) -> np.ndarray:
        self.last = inputs = self.inputs(obs)
        controls = self.expert.solve_state(obs.state, inputs.obstacles, inputs.waypoint,
                                           inputs.mask).controls
        decel = self.behaviour.brake_guard
        if decel is not None:
            vehicle = self.expert.vehicle
            curvature = (yaw_rate(1.0, obs.state.steering, vehicle.wheelbase)
                         if self.behaviour.brake_guard_path == "arc" else None)
            controls = brake_guard_controls(
                controls, obs.state.speed, inputs.obstacles, inputs.mask, vehicle.front,
                vehicle.half_width, decel, self.dt, curvature=curvature)
        self.last_controls = controls
        return self.last_controls
