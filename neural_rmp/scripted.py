"""Scripted scenarios: small analytic worlds the expert drives through without a simulator.

Each scenario is a set of walls and discs (world frame, m), a start pose and a list of
waypoints. A laser is cast analytically (docs/reference.md, "Laser"; an expert with
``rear_sensing=map`` also sees its blind sector, the world being its own map), the expert
decides, the car is integrated at dt, and the footprint (the outline through the control
points) is tested for contact. Used by the main job's demo and by behaviour tests (the
paper's Fig. 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neural_rmp.geometry2d import Shapes2D, cast_rays, polygon_contacts
from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rmp.expert import Expert
from neural_rmp.sim.world.sensors import LaserParams


@dataclass(frozen=True)
class Scenario:
    """A scripted world: walls/discs, start pose (x, y, θ) and waypoints (K, 2), world frame."""

    name: str
    shapes: Shapes2D
    start: tuple[float, float, float]
    waypoints: np.ndarray
    switch_distance: float = 0.8  # m: move on to the next waypoint within this distance


def _room(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return Shapes2D.box(x0, y0, x1, y1)


def builtin_scenarios() -> dict[str, Scenario]:
    """The named scenarios of the demo; the open ones sit in a large room."""
    open_room = Shapes2D(_room(-8.0, -8.0, 14.0, 8.0))
    facing_wall = Shapes2D(
        np.concatenate((_room(-4.0, -3.0, 1.5, 4.0),
                        np.array([[[0.55, -3.0], [0.55, 4.0]]]),   # wall 0.37 m ahead of the head
                        Shapes2D.box(-0.8, 0.9, -0.3, 1.4))),      # obstacle hiding the goal
        np.zeros((0, 3)))
    corridor = Shapes2D(
        np.array([
            [[-1.0, -0.6], [6.6, -0.6]], [[6.6, -0.6], [6.6, 6.0]],   # outer wall of the L
            [[-1.0, 0.6], [5.4, 0.6]], [[5.4, 0.6], [5.4, 6.0]],      # inner wall of the L
            [[-1.0, -0.6], [-1.0, 0.6]], [[5.4, 6.0], [6.6, 6.0]],
        ]),
        np.array([[2.5, -0.3, 0.12]]))                               # a bin in the corridor
    return {
        "goal_ahead": Scenario("goal_ahead", open_room, (0.0, 0.0, 0.0), np.array([[10.0, 0.0]])),
        "goal_behind": Scenario("goal_behind", open_room, (0.0, 0.0, 0.0),
                                np.array([[-3.0, 0.5]])),
        "goal_side": Scenario("goal_side", open_room, (0.0, 0.0, 0.0), np.array([[0.0, 3.0]])),
        "facing_wall": Scenario("facing_wall", facing_wall, (0.0, 0.0, 0.0),
                                np.array([[-2.5, 2.0]])),
        "corridor": Scenario("corridor", corridor, (0.0, 0.0, 0.0),
                             np.array([[4.6, 0.0], [6.0, 1.6], [6.0, 5.2]])),
    }


@dataclass
class ScriptedRun:
    """What one scripted episode did. Arrays are per step (T + 1 poses, T decisions)."""

    scenario: Scenario
    poses: np.ndarray            # (T + 1, 3) x, y (m), θ (rad)
    speed: np.ndarray            # (T + 1,) m/s
    steering: np.ndarray         # (T + 1,) rad
    controls: np.ndarray         # (T, 2) [v̇ m/s², ψ̇ rad/s]
    outcome: str                 # reached | collision | timeout
    collision_at: np.ndarray | None = None  # (2,) world position of the first contact

    @property
    def duration(self) -> float:
        return float(len(self.controls))


def footprint(expert: Expert, state: CarState) -> np.ndarray:
    """The car outline through its control points in the world frame, (..., P, 2)."""
    pts = np.broadcast_to(expert.vehicle.points, (*state.x.shape, *expert.vehicle.points.shape))
    return state.to_world_frame(pts)


def scan_angles(expert: Expert, laser: LaserParams) -> np.ndarray:
    """Bearings of the beams the expert sees, robot frame, rad: the laser's, and with
    ``rear_sensing=map`` its ``rear_beams`` continuing them through the blind sector (a scripted
    world is its own map, as a building's map is for the closed loop)."""
    if expert.params.rear_sensing != "map":
        return laser.angles
    return laser.angles_with_blind_sector(expert.params.rear_beams)


def scan_obstacles(expert: Expert, state: CarState, shapes: Shapes2D,
                   laser: LaserParams) -> np.ndarray:
    """Beam end points in the robot frame (..., R, 2) for cars at ``state``, R the bearings of
    :func:`scan_angles`."""
    mx, my = expert.vehicle.laser_mount
    c, s = np.cos(state.theta), np.sin(state.theta)
    origin = np.stack((state.x + c * mx - s * my, state.y + s * mx + c * my), axis=-1)
    angles = scan_angles(expert, laser)
    ranges = cast_rays(origin, state.theta[..., None] + angles, shapes, laser.max_range)
    return np.stack((mx + ranges * np.cos(angles), my + ranges * np.sin(angles)), axis=-1)


def run_scenario(expert: Expert, scenario: Scenario, dt: float = 0.1, max_steps: int = 600,
                 laser: LaserParams | None = None, margin: float = 0.0) -> ScriptedRun:
    """Drive the expert through a scenario until it reaches the last waypoint, touches an
    obstacle (footprint within ``margin`` m) or runs out of steps."""
    laser = laser or LaserParams()
    state = CarState.at_rest(*scenario.start)
    target = 0
    goal_tolerance = 1.5 * expert.vehicle.radius
    poses, speed, steering, controls = [_pose(state)], [float(state.speed)], \
        [float(state.steering)], []
    outcome, contact = "timeout", None
    for _ in range(max_steps):
        here = state.position
        while (target < len(scenario.waypoints) - 1 and
               np.hypot(*(scenario.waypoints[target] - here)) < scenario.switch_distance):
            target += 1
        goal = scenario.waypoints[target]
        if target == len(scenario.waypoints) - 1 and np.hypot(*(goal - here)) < goal_tolerance:
            outcome = "reached"
            break
        obstacles = scan_obstacles(expert, state, scenario.shapes, laser)
        waypoint = state.to_robot_frame(goal[None])[0]
        decision = expert.solve_state(state, obstacles, waypoint)
        state = integrate(state, decision.controls, expert.vehicle, dt)
        controls.append(decision.controls.copy())
        poses.append(_pose(state))
        speed.append(float(state.speed))
        steering.append(float(state.steering))
        outline = footprint(expert, state)
        if polygon_contacts(outline, scenario.shapes, margin):
            outcome, contact = "collision", state.position.copy()
            break
    return ScriptedRun(scenario, np.array(poses), np.array(speed), np.array(steering),
                       np.array(controls).reshape(-1, 2), outcome, contact)


def _pose(state: CarState) -> np.ndarray:
    return np.array([float(state.x), float(state.y), float(state.theta)])
