"""Recovery when a car makes no progress (rollout.recovery=backup_replan): a scripted dead end
triggers a recovery that backs up, re-plans around the place and succeeds; recovery=none keeps
the paper's rule; a car with no way out uses its attempts and is stuck; no backing into walls.
backup_turn: backing up with the wheels turned swings the nose toward the waypoint, so a car
nose-on to a wall beside a turn takes it after one recovery where straight back does not."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.rollout import Observation, RolloutParams
from neural_rmp.scene import Scene
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan
from neural_rmp.sim.maps.rosmap import write_ros_map
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.planning.recovery import backup_controls, turning_backup_steering
from neural_rmp.sim.spaces import resolve_spaces

RES = 0.05
START, GOAL = (1.0, 1.0, 0.0), (7.0, 1.0)
BLOCKED = (3.8, 4.6, 0.0, 2.0)  # x0, x1, y0, y1 m: the short way, where the agent will not go


def two_ways(tmp_path):
    """8 m × 8 m split by a wall at x = 4 m: a short way through an opening at y = 1 m and a
    long one through a door at y = 7.3 m."""
    n = lambda metres: round(metres / RES)  # noqa: E731
    grid = np.full((n(8.0), n(8.0)), OCCUPIED, np.int8)
    grid[n(0.1):n(7.9), n(0.1):n(7.9)] = FREE
    grid[:, n(3.95):n(4.05)] = OCCUPIED
    grid[n(0.5):n(1.5), n(3.9):n(4.1)] = FREE
    grid[n(6.8):n(7.8), n(3.9):n(4.1)] = FREE
    path = write_ros_map(Floorplan(grid, RES, name="two_ways"), tmp_path / "two_ways.yaml")
    [space] = resolve_spaces([str(path)])
    return space


class Pursuit:
    """Steers toward the planner's waypoint (0.5 m/s, slow while turning) — except that it
    stops when it is in the ``BLOCKED`` box (a way it cannot take: a dead end the map does not
    show)."""

    needs_images = False

    def __init__(self, wheelbase: float, rate_limit: float, dt: float) -> None:
        self.wheelbase, self.rate_limit, self.dt = wheelbase, rate_limit, dt

    def reset(self, cars: int) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        s = obs.state
        x0, x1, y0, y1 = BLOCKED
        refuse = (s.x > x0) & (s.x < x1) & (s.y > y0) & (s.y < y1)
        bearing = np.arctan2(obs.waypoint[:, 1], obs.waypoint[:, 0])
        steer = np.clip(1.5 * bearing, -0.4, 0.4)  # turn hard toward the waypoint ...
        speed = np.where(refuse, 0.0, np.where(np.abs(bearing) < 0.5, 0.5, 0.1))  # ... slowly
        return np.stack((np.clip((speed - s.speed) / self.dt, -2.0, 2.0),
                         np.clip((steer - s.steering) / self.dt, -self.rate_limit,
                                 self.rate_limit)), -1)


def drive(space, agent_factory, *overrides: str):
    cfg = compose("evaluate", ["rollout.max_steps=2500", "rollout.stuck_time=6.0",
                               "planner.visibility_clearance=0.3", *overrides])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(START[:2]), np.array(GOAL))
    with scene.open() as world:
        v = scene.expert.vehicle
        agent = agent_factory(v.wheelbase, v.steering_rate_limit, scene.rollout_params.dt)
        [result] = world.rollout.run(agent, [EpisodeSpec(START, GOAL, path)])
    return result, path


def test_a_dead_end_triggers_a_recovery_that_succeeds(tmp_path):
    space = two_ways(tmp_path)
    stuck, path = drive(space, Pursuit, "rollout.recovery=none")
    assert path[:, 1].max() < 2.0  # the plan takes the short way
    assert stuck.outcome == "stuck" and stuck.recoveries == 0
    saved, _ = drive(space, Pursuit, "rollout.recovery=backup_replan", "rollout.backup_time=4.0")
    assert saved.outcome == "reached" and saved.recoveries >= 1
    assert saved.poses[:, 1].max() > 6.5  # it went the long way, through the far door


def test_a_car_with_no_way_out_uses_its_attempts_and_backs_up(tmp_path):
    space = two_ways(tmp_path)

    class StandStill(Pursuit):
        def act(self, obs):
            return np.zeros((len(obs.car_index), 2))

    result, _ = drive(space, StandStill, "rollout.recovery=backup_replan",
                      "rollout.recovery_attempts=2")
    assert result.outcome == "stuck" and result.recoveries == 2
    # each recovery backed it up (straight back from its start, heading 0: x decreases)
    assert result.poses[:, 0].min() < START[0] - 0.3
    assert np.abs(result.poses[:, 1] - START[1]).max() < 0.05
    plain, _ = drive(space, StandStill, "rollout.recovery=none")
    assert result.steps > 2 * plain.steps  # each attempt gave it a new stuck window


def test_backing_up_stops_before_a_wall(tmp_path):
    space = two_ways(tmp_path)
    near_wall = (0.45, 4.0, 0.0)  # 0.13 m of rear overhang: about 0.2 m of room behind

    class StandStill(Pursuit):
        def act(self, obs):
            return np.zeros((len(obs.car_index), 2))

    cfg = compose("evaluate", ["rollout.stuck_time=2.0", "rollout.recovery=backup_replan",
                               "rollout.max_steps=300"])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array([0.6, 4.0]), np.array(GOAL))
    with scene.open() as world:
        [result] = world.rollout.run(StandStill(0.3, 1.0, 0.1),
                                     [EpisodeSpec(near_wall, GOAL, path)])
    assert result.outcome == "stuck" and result.recoveries == 3  # never a collision


def test_backup_controls_drive_straight_back_within_limits():
    cars = CarState(np.zeros(3), np.zeros(3), np.zeros(3), np.array([0.5, 0.0, -0.25]),
                    np.array([0.2, 0.0, -0.3]), np.zeros(3))
    u = backup_controls(cars, speed=0.25, steering_rate_limit=1.0, dt=0.1, accel_limit=2.0)
    assert u[:, 0] == pytest.approx([-2.0, -2.0, 0.0])
    assert u[:, 1] == pytest.approx([-1.0, 0.0, 1.0])


def test_backing_up_with_turned_wheels_swings_the_nose_toward_the_waypoint():
    vehicle = Vehicle.from_config(compose("evaluate", ["vehicle=minirccar"]).vehicle)
    bearings = np.radians([60.0, -60.0, 120.0, -150.0, 10.0])
    waypoints = 2.0 * np.stack((np.cos(bearings), np.sin(bearings)), -1)  # robot frame, m
    steering = turning_backup_steering(waypoints, vehicle.steering_limit, np.radians(15.0))
    assert steering[-1] == 0.0  # nearly dead ahead: straight back
    cars = CarState.at_rest(np.zeros(5), np.zeros(5), np.zeros(5))
    for _ in range(15):  # 1.5 s at 0.25 m/s
        cars = integrate(cars, backup_controls(cars, 0.25, vehicle.steering_rate_limit, 0.1,
                                               steering=steering), vehicle, 0.1)
    assert np.all(cars.speed < 0)
    to_goal = waypoints - cars.position  # the waypoints are fixed in the world (start frame)
    after = np.arctan2(to_goal[:, 1], to_goal[:, 0]) - cars.theta
    after = np.abs((after + np.pi) % (2 * np.pi) - np.pi)
    assert np.all(after[:4] < np.abs(bearings[:4]) - np.radians(20.0))  # the nose swung round
    assert abs(cars.theta[-1]) < 1e-9


def nose_to_wall(tmp_path):
    """A 0.7 m bay, closed at x = 3 m, with a 0.7 m corridor leaving it to the north at its
    closed end; the car starts in the bay facing the end wall, its nose 5 cm from it."""
    n = lambda metres: round(metres / RES)  # noqa: E731
    grid = np.full((n(6.0), n(4.0)), OCCUPIED, np.int8)
    grid[n(0.5):n(1.2), n(2.0):n(3.0)] = FREE
    grid[n(0.5):n(5.5), n(2.3):n(3.0)] = FREE
    path = write_ros_map(Floorplan(grid, RES, name="nose_to_wall"), tmp_path / "bay.yaml")
    [space] = resolve_spaces([str(path)])
    return space


class GuardedPursuit(Pursuit):
    """:class:`Pursuit` without the dead end, that brakes when its controls held for 0.5 s
    would touch a wall (it never reverses by itself)."""

    collides = None

    def act(self, obs: Observation) -> np.ndarray:
        s = obs.state
        bearing = np.arctan2(obs.waypoint[:, 1], obs.waypoint[:, 0])
        steer = np.clip(1.5 * bearing, -0.36, 0.36)
        speed = np.where(np.abs(bearing) < 0.5, 0.5, 0.2)
        u = np.stack((np.clip((speed - s.speed) / self.dt, -2.0, 2.0),
                      np.clip((steer - s.steering) / self.dt, -self.rate_limit,
                              self.rate_limit)), -1)
        ahead, hit = s, np.zeros(len(bearing), dtype=bool)
        for _ in range(5):
            ahead = integrate(ahead, u, self.vehicle, self.dt)
            hit |= self.collides(ahead)
        u[hit, 0] = np.clip(-s.speed[hit] / self.dt, -4.0, 4.0)
        return u


@pytest.mark.parametrize("recovery, outcome", [("none", "stuck"), ("backup_replan", "stuck"),
                                               ("backup_turn", "reached")])
def test_a_turn_too_tight_is_taken_after_backing_up_turning(tmp_path, recovery, outcome):
    space = nose_to_wall(tmp_path)
    start, goal = (2.77, 0.85, 0.0), (2.65, 5.0)
    cfg = compose("evaluate", ["vehicle=minirccar", "rollout.max_steps=1000",
                               "rollout.stuck_time=4.0", f"rollout.recovery={recovery}",
                               "rollout.recovery_attempts=1"])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(start[:2]), np.array(goal))
    with scene.open() as world:
        v = scene.expert.vehicle
        agent = GuardedPursuit(v.wheelbase, v.steering_rate_limit, scene.rollout_params.dt)
        agent.vehicle, agent.collides = v, world.rollout.collision.collides
        [result] = world.rollout.run(agent, [EpisodeSpec(start, goal, path)])
    assert result.outcome == outcome
    assert result.recoveries == (0 if recovery == "none" else 1)


@pytest.mark.parametrize("direction", ["back", "away"])
def test_a_car_stuck_reversing_toward_a_waypoint_behind_it_pulls_forwards_with_away(
        tmp_path, direction):
    """recovery_direction=away: a car whose waypoint lies behind it (it got stuck reversing
    toward it) recovers by pulling forwards, straight; with ``back`` it backs up toward the
    wall behind it and stops before it."""
    space = two_ways(tmp_path)
    start = (0.75, 1.0, np.pi)  # facing the west wall, 0.65 m off; the goal and path behind

    class StandStill(Pursuit):
        def act(self, obs):
            return np.zeros((len(obs.car_index), 2))

    cfg = compose("evaluate", ["rollout.stuck_time=2.0", "rollout.recovery=backup_replan",
                               f"rollout.recovery_direction={direction}",
                               "rollout.recovery_attempts=1", "rollout.max_steps=400"])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(start[:2]), np.array(GOAL))
    with scene.open() as world:
        [result] = world.rollout.run(StandStill(0.3, 1.0, 0.1),
                                     [EpisodeSpec(start, GOAL, path)])
    assert result.outcome == "stuck" and result.recoveries == 1
    x = result.poses[:, 0]
    assert np.abs(result.poses[:, 1] - start[1]).max() < 0.05  # straight
    if direction == "away":  # forwards is toward the west wall: x decreases, never touching it
        assert x.min() < start[0] - 0.2 and x.max() <= start[0] + 1e-9
    else:  # backwards is toward the goal
        assert x.max() > start[0] + 0.2 and x.min() >= start[0] - 1e-9


def test_recovery_direction_is_checked():
    with pytest.raises(ValueError, match="recovery_direction"):
        RolloutParams(recovery="backup_replan", recovery_direction="sideways")


@pytest.mark.parametrize("name", ["record", "maneuver_hold_check"])
def test_a_switch_that_is_not_true_or_false_is_one_config_error(name):
    with pytest.raises(ConfigError, match=rf"rollout\.{name} must be true or false, got 'maybe'"):
        RolloutParams.from_config(compose("evaluate").rollout, **{name: "maybe"})
    assert getattr(RolloutParams.from_config(compose("evaluate").rollout, **{name: True}), name)
