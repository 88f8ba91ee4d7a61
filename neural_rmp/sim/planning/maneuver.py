"""Manoeuvres planned for a car that is stuck: a search over the car's own motions (forwards
or backwards, at full lock either way or straight, a few control steps each) for a sequence
that takes it, without touching anything, from where it stands to a pose on its path a little
further on, headed along the path. It is how a driver takes a bend too tight for one sweep: a
three-point turn, or as many legs as the room asks for (a small Hybrid-A* over the same
integrator and footprint test the closed loop uses, so the controls found replay exactly).
Used by ``rollout.recovery=maneuver``. World frame, metres, seconds, radians."""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.sim.maps.floorplan import FREE

# (direction: +1 forwards / −1 backwards, steering: −1 right lock / 0 straight / +1 left lock)
MOVES = tuple((d, s) for d in (1, -1) for s in (-1, 0, 1))


@dataclass(frozen=True)
class ManeuverParams:
    """speed m/s of every move; move_steps control steps per move; ahead m of path past the
    car's nearest path point where the manoeuvre ends; position_tolerance m and
    heading_tolerance deg of that end pose; reverse_cost per m backwards (forwards: 1 per m);
    switch_cost m-equivalent per change of direction; max_expansions: the search's budget."""

    speed: float = 0.25
    move_steps: int = 3
    ahead: float = 1.0
    position_tolerance: float = 0.1
    heading_tolerance: float = 10.0
    reverse_cost: float = 1.5
    switch_cost: float = 0.3
    max_expansions: int = 3000


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Angles in [−π, π) rad."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def path_pose_ahead(path: np.ndarray, xy: np.ndarray, ahead: float, span: float = 0.2,
                    near_index: int = 0, within: float = math.inf) -> np.ndarray:
    """(x, y, heading) on ``path`` (N, 2) ``ahead`` m along it past the path point nearest to
    ``xy`` (its end when the path is shorter), headed along the path there (the direction
    over ``span`` m of path centred on it). The nearest point is sought within ``within`` m of
    path either side of point ``near_index`` (the car's progress along it), so a path that
    passes the car again further on is not taken for where the car is."""
    path = np.asarray(path, dtype=float)
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))))
    centre = along[min(max(int(near_index), 0), len(path) - 1)]
    window = np.flatnonzero(np.abs(along - centre) <= within)
    gap = np.hypot(*(path[window] - np.asarray(xy, dtype=float)).T)
    here = along[window[int(np.argmin(gap))]]
    s = min(here + ahead, along[-1])
    point = np.array([np.interp(s, along, path[:, 0]), np.interp(s, along, path[:, 1])])
    lo, hi = max(s - span / 2, 0.0), min(s + span / 2, along[-1])
    if hi - lo < 1e-9:
        return np.array([*point, 0.0])
    d = np.array([np.interp(hi, along, path[:, 0]) - np.interp(lo, along, path[:, 0]),
                  np.interp(hi, along, path[:, 1]) - np.interp(lo, along, path[:, 1])])
    return np.array([*point, math.atan2(d[1], d[0])])


def speed_steering_controls(cars: CarState, speed: np.ndarray | float,
                            steering: np.ndarray | float, steering_rate_limit: float, dt: float,
                            accel_limit: float = 2.0) -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) that take the cars' speed toward ``speed`` m/s (signed,
    scalar or (B,)) within ``accel_limit`` and their steering angle toward ``steering`` rad
    within ``steering_rate_limit``."""
    accel = np.clip((speed - cars.speed) / dt, -accel_limit, accel_limit)
    steer = np.clip((steering - cars.steering) / dt, -steering_rate_limit, steering_rate_limit)
    return np.stack((accel, steer), -1)


class ManeuverPlanner:
    """Plans manoeuvres for one vehicle in one world: ``blocked(cars)`` (B,) bool says which
    poses touch an obstacle or leave the known free space (the planner's test, with its
    margin)."""

    def __init__(self, blocked: Callable[[CarState], np.ndarray], vehicle: Vehicle, dt: float,
                 params: ManeuverParams | None = None) -> None:
        self.blocked = blocked
        self.vehicle = vehicle
        self.dt = dt
        self.params = params or ManeuverParams()
        self.turn_radius = vehicle.wheelbase / math.tan(vehicle.steering_limit)

    def _cost_to_go(self, x: np.ndarray, y: np.ndarray, theta: np.ndarray,
                    target: np.ndarray) -> np.ndarray:
        """Distance to the target plus the arc the heading error asks for (m)."""
        return np.hypot(x - target[0], y - target[1]) + \
            0.5 * self.turn_radius * np.abs(wrap_angle(theta - target[2]))

    def plan(self, car: CarState, target: np.ndarray) -> np.ndarray | None:
        """Controls (T, 2) that take ``car`` (one car, batch shape (1,)) to within the
        tolerances of ``target`` (x, y, heading) touching nothing on the way (at least one
        move), or None when the search finds none within its budget."""
        p = self.params
        target = np.asarray(target, dtype=float)
        n_moves = len(MOVES)
        directions = np.array([m[0] for m in MOVES], dtype=float)
        steers = np.array([m[1] for m in MOVES], dtype=float)
        heading_tol = math.radians(p.heading_tolerance)
        cell, angle_bin = 0.05, math.radians(5.0)  # the search's grid: m, rad
        bins = round(2 * math.pi / angle_bin)
        # nodes: state fields, the move that reached them, the parent, its controls
        states = [tuple(float(np.asarray(v).reshape(-1)[0]) for v in
                        (car.x, car.y, car.theta, car.speed, car.steering, car.yaw_rate))]
        parents, controls, last_dir = [-1], [np.zeros((0, 2))], [0]
        x0, y0, th0 = states[0][:3]
        start_h = float(self._cost_to_go(np.array(x0), np.array(y0), np.array(th0), target))
        frontier = [(start_h, 0.0, 0)]
        seen: set[tuple[int, int, int, int]] = set()
        expansions = 0
        while frontier and expansions < p.max_expansions:
            _, g, node = heapq.heappop(frontier)
            x, y, th = states[node][:3]
            key = (round(x / cell), round(y / cell), round(th / angle_bin) % bins, last_dir[node])
            if key in seen:
                continue
            seen.add(key)
            expansions += 1
            batch = CarState(*(np.full(n_moves, v) for v in states[node]))
            hit = np.zeros(n_moves, dtype=bool)
            steps = []
            for _ in range(p.move_steps):
                u = speed_steering_controls(batch, directions * p.speed,
                                            steers * self.vehicle.steering_limit,
                                            self.vehicle.steering_rate_limit, self.dt)
                steps.append(u)
                batch = integrate(batch, u, self.vehicle, self.dt)
                hit |= self.blocked(batch)
            moved = np.hypot(batch.x - x, batch.y - y)
            switched = (last_dir[node] != 0) & (directions != last_dir[node])
            cost = moved * np.where(directions > 0, 1.0, p.reverse_cost) + \
                np.where(switched, p.switch_cost, 0.0)
            h = self._cost_to_go(batch.x, batch.y, batch.theta, target)
            arrived = (np.hypot(batch.x - target[0], batch.y - target[1])
                       <= p.position_tolerance) & \
                (np.abs(wrap_angle(batch.theta - target[2])) <= heading_tol)
            for k in np.flatnonzero(~hit):
                states.append((batch.x[k], batch.y[k], batch.theta[k], batch.speed[k],
                               batch.steering[k], batch.yaw_rate[k]))
                parents.append(node)
                controls.append(np.stack([u[k] for u in steps]))
                last_dir.append(int(directions[k]))
                child = len(states) - 1
                if arrived[k]:
                    return self._unwind(child, parents, controls)
                heapq.heappush(frontier, (g + cost[k] + h[k], g + cost[k], child))
        return None

    @staticmethod
    def _unwind(node: int, parents: list[int], controls: list[np.ndarray]) -> np.ndarray:
        """The controls from the start to ``node``, in order (T, 2)."""
        chain = []
        while node > 0:
            chain.append(controls[node])
            node = parents[node]
        return np.concatenate(chain[::-1])


def grown_outline(outline: np.ndarray, margin: float) -> np.ndarray:
    """The footprint ``outline`` (P, 2, robot frame, m) grown by ``margin`` m on every side of
    its bounding box: each point moved away from the box's centre in proportion, so a
    rectangular outline's sides move out by exactly ``margin``."""
    outline = np.asarray(outline, dtype=float)
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    centre, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-9)
    return centre + (outline - centre) * (half + margin) / half


class KnownFreeTest:
    """Which poses put a point of a car's ``outline`` (P, 2, robot frame, m) on a cell of
    ``floorplan`` that is not known free (occupied, unknown or off the grid): one compiled
    loop per call, the map's free cells taken once."""

    def __init__(self, floorplan, outline: np.ndarray) -> None:
        self.free = np.ascontiguousarray(floorplan.grid == FREE)
        self.outline = np.ascontiguousarray(outline, dtype=float)
        self.origin = tuple(float(v) for v in floorplan.origin)  # x m, y m, yaw rad
        self.resolution = float(floorplan.resolution)

    def __call__(self, cars: CarState) -> np.ndarray:
        """(B,) bool for the cars' poses."""
        x = np.atleast_1d(np.asarray(cars.x, dtype=float))
        out = np.zeros(len(x), dtype=bool)
        _outline_off_free(x, np.atleast_1d(np.asarray(cars.y, dtype=float)),
                          np.atleast_1d(np.asarray(cars.theta, dtype=float)), self.outline,
                          self.free, *self.origin, self.resolution, out)
        return out


@numba.njit(cache=True, nogil=True)
def _outline_off_free(xs, ys, thetas, outline, free, ox, oy, yaw, res,
                      out):  # pragma: no cover - compiled
    """:class:`KnownFreeTest` per car into out (B,): outline points to the world, then to the
    map's cells (its origin rotated by yaw), each looked up."""
    h, w = free.shape
    cy, sy = math.cos(yaw), math.sin(yaw)
    for b in range(xs.shape[0]):
        c, s = math.cos(thetas[b]), math.sin(thetas[b])
        for k in range(outline.shape[0]):
            dx = xs[b] + c * outline[k, 0] - s * outline[k, 1] - ox
            dy = ys[b] + s * outline[k, 0] + c * outline[k, 1] - oy
            col = math.floor((cy * dx + sy * dy) / res)
            row = math.floor((-sy * dx + cy * dy) / res)
            if row < 0 or row >= h or col < 0 or col >= w or not free[row, col]:
                out[b] = True
                break
