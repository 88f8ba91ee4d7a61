"""learned_obstacle_rmps: a per-point RMP head's prediction combined with the expert's obstacle
RMPs of what the car senses, before the solve. RMPs add in natural form, so a head that
predicts only the task RMPs plus the sensed obstacles' is the expert itself, and a head that
never learned the walls gets round them."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp import heads
from neural_rmp.agents.learned import LearnedAgent
from neural_rmp.config import ConfigError, compose
from neural_rmp.rmp.packed import pack_rmp
from neural_rmp.scene import Scene
from neural_rmp.sim.planning.episodes import EpisodeSpec
from tests.conftest import make_expert
from tests.test_recovery import two_ways


def _car_states(rng: np.random.Generator, cars: int):
    """Odometry (robot frame) of ``cars`` moving cars, their waypoints 1–3 m away, and 60
    obstacle points each 0.3–2 m from the car."""
    steering = rng.uniform(-0.3, 0.3, cars)
    yaw_rate = rng.uniform(-0.5, 0.5, cars)
    velocity = np.stack((rng.uniform(-0.3, 0.8, cars), np.zeros(cars)), -1)
    bearing = rng.uniform(-np.pi, np.pi, cars)
    waypoint = rng.uniform(1.0, 3.0, (cars, 1)) * np.stack((np.cos(bearing), np.sin(bearing)), -1)
    angles = rng.uniform(-np.pi, np.pi, (cars, 60))
    distance = rng.uniform(0.3, 2.0, (cars, 60))
    obstacles = distance[..., None] * np.stack((np.cos(angles), np.sin(angles)), -1)
    return steering, yaw_rate, velocity, waypoint, obstacles


@pytest.mark.parametrize("head", ["rmp", "rmp_obstacle"])
def test_a_head_that_predicts_the_obstacle_free_rmps_plus_the_sensed_obstacles_is_the_expert(
        head):
    """The rmp head predicting the expert's goal and heading RMPs alone (no obstacles), and
    the structured head predicting no obstacle RMP (zero metrics), each combined with the
    sensed points' obstacle RMPs at w = 1, command what the expert's own fused solve does
    from those points; without them, what the expert does in free space."""
    expert = make_expert()
    rng = np.random.default_rng(3)
    steering, yaw_rate, velocity, waypoint, obstacles = _car_states(rng, 16)
    spec = heads.get(head)
    if head == "rmp":
        predicted = pack_rmp(*expert.point_rmps(steering, yaw_rate, velocity, None, waypoint))
    else:
        predicted = np.zeros((16, expert.vehicle.num_points, 5))
    laser = (np.ones(1), np.zeros(1), np.zeros(2))

    def solve(weight, points):
        return heads.solve(spec, expert, predicted, steering, yaw_rate, velocity, waypoint,
                           laser, obstacles=points, obstacle_weight=weight)

    np.testing.assert_allclose(solve(1.0, obstacles), expert.solve(
        steering, yaw_rate, velocity, obstacles, waypoint).controls, rtol=1e-7, atol=1e-9)
    free = expert.solve(steering, yaw_rate, velocity, None, waypoint).controls
    np.testing.assert_allclose(solve(0.0, obstacles), free, rtol=1e-7, atol=1e-9)
    assert np.abs(solve(1.0, obstacles) - free).max() > 0.05  # the points change the command


def test_a_larger_weight_pushes_harder_from_a_wall_ahead():
    """A car at 0.6 m/s toward a wall 0.5 m ahead of its front, goal beyond it, its head blind
    to walls: the heavier the sensed obstacles' weight, the harder it brakes (from w = 1)."""
    expert = make_expert()
    cars = 1
    steering, yaw_rate = np.zeros(cars), np.zeros(cars)
    velocity = np.array([[0.6, 0.0]])
    waypoint = np.array([[3.0, 0.0]])
    wall = np.stack((np.full(41, 0.7), np.linspace(-1.0, 1.0, 41)), -1)[None]
    predicted = pack_rmp(*expert.point_rmps(steering, yaw_rate, velocity, None, waypoint))
    accel = [heads.solve(heads.get("rmp"), expert, predicted, steering, yaw_rate, velocity,
                         waypoint, (np.ones(1), np.zeros(1), np.zeros(2)), obstacles=wall,
                         obstacle_weight=w)[0, 0] for w in (0.0, 0.5, 1.0, 2.0)]
    assert accel[0] > 0.0  # blind to the wall, it speeds up toward its goal
    assert accel[1] > accel[2] > accel[3] and accel[3] < 0.0


class ObstacleBlind(LearnedAgent):
    """An rmp-head network that predicts the expert's goal and heading RMPs toward ``target``
    (x, y) world m and no obstacle RMP: it never learned the walls. It needs no camera."""

    needs_images = False
    target = (6.0, 3.0)

    def predict(self, obs):
        s = obs.state
        goal = s.to_robot_frame(np.tile(self.target, (len(s.speed), 1, 1)))[:, 0]
        return pack_rmp(*self.expert.point_rmps(s.steering, s.yaw_rate, s.local_velocity, None,
                                                goal))


def _drive_through_the_wall(tmp_path, start, weight: float | None, sensor: bool = True):
    """From ``start`` to a goal straight through two_ways' wall (x = 3.95–4.05 m), 2 m beyond
    it, for a head that heads for the goal itself."""
    space = two_ways(tmp_path)
    cfg = compose("evaluate", ["rollout.max_steps=300", "rollout.recovery=none",
                               "rollout.stuck_time=100"])
    scene = Scene.from_config(cfg, space)
    goal = (2.0, 3.0) if start[0] > 4.0 else (6.0, 3.0)
    path = np.array([start[:2], goal])
    with scene.open() as world:
        agent = ObstacleBlind(None, heads.get("rmp"), scene.expert, np.zeros(1),
                              scene.expert.vehicle.laser_mount, obstacle_rmps=weight,
                              sensor=world.expert_agent() if sensor else None)
        agent.target = goal
        [result] = world.rollout.run(agent, [EpisodeSpec(start, goal, path)])
    return scene, result


def test_a_head_blind_to_walls_meets_one_and_with_the_sensed_obstacles_stops_short(tmp_path):
    """Facing the wall 1.9 m ahead: blind, the car drives into it; with the laser's obstacle
    RMPs combined in it stops short of it and stands there."""
    start = (2.0, 3.0, 0.0)
    assert _drive_through_the_wall(tmp_path, start, None)[1].outcome == "collision"
    scene, result = _drive_through_the_wall(tmp_path, start, 1.0, sensor=False)
    assert result.outcome == "timeout"
    front = result.poses[-1][0] + scene.expert.vehicle.front
    assert 3.95 - 0.6 < front < 3.95
    assert abs(result.poses[-1][1] - start[1]) < 0.05


def test_backing_toward_a_wall_in_the_blind_sector_needs_the_sensor(tmp_path):
    """Its back to the wall 0.9 m away, the goal behind it: the blind head backs into the wall,
    and so it does with the laser's points alone (the wall is in the laser's blind sector);
    with the blind sector cast on the map (the sensor, ``expert.rear_sensing=map``) it stops."""
    start = (4.05 + 0.9 + 0.24, 3.0, 0.0)
    assert _drive_through_the_wall(tmp_path, start, None)[1].outcome == "collision"
    assert _drive_through_the_wall(tmp_path, start, 1.0, sensor=False)[1].outcome == "collision"
    assert _drive_through_the_wall(tmp_path, start, 1.0)[1].outcome != "collision"


def test_heads_that_cannot_combine_obstacle_rmps_and_weights_that_are_none_are_refused():
    with pytest.raises(ValueError, match="combines no"):
        LearnedAgent(None, heads.get("controls"), None, np.zeros(1), (0.0, 0.0),
                     obstacle_rmps=1.0)
    with pytest.raises(ValueError, match="weight > 0"):
        LearnedAgent(None, heads.get("rmp"), None, np.zeros(1), (0.0, 0.0), obstacle_rmps=0.0)
    with pytest.raises(ValueError, match="combines no"):
        heads.solve(heads.get("depth"), None, np.zeros((1, 3)), np.zeros(1), np.zeros(1),
                    np.zeros((1, 2)), np.zeros((1, 2)), None, obstacle_weight=0.5)


def test_the_evaluate_config_refuses_a_weight_that_is_not_positive():
    from neural_rmp.ranges import check_ranges

    with pytest.raises(ConfigError, match="learned_obstacle_rmps"):
        check_ranges(compose("evaluate", ["learned_obstacle_rmps=-1"]), "evaluate")


def test_the_cars_controller_combines_its_laser_returns_and_brakes_without_them(exported):
    """The car's controller with ``obstacle_rmps``: a wall of laser returns ahead slows the
    command below the prediction's own (the same solve ``evaluate.py`` uses); returns that are
    not finite are no returns; no returns at all, or malformed ones, give the safe command."""
    from neural_rmp.runtime.controller import Controller, Guard
    from neural_rmp.runtime.model_file import read_metadata
    from neural_rmp.runtime.predictors import OnnxPredictor

    def make(weight):
        return Controller(OnnxPredictor(exported), read_metadata(exported), rate_hz=10.0,
                          guard=Guard(deadline=5.0), obstacle_rmps=weight)

    plain, combined = make(None), make(1.0)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (plain.camera["height"], plain.camera["width"], 3),
                         dtype=np.uint8)
    args = (image, 0.6, 0.0, 0.0, [2.0, 0.0])
    wall = np.stack((np.full(41, 0.45), np.linspace(-1.0, 1.0, 41)), -1)
    alone = plain.step(*args)
    with_wall = combined.step(*args, obstacles=wall)
    assert alone.reason is None and with_wall.reason is None
    assert with_wall.speed < alone.speed - 0.01
    predicted = combined.predict_batch(image[None], 0.6, 0.0, 0.0, [2.0, 0.0])
    expected = heads.solve(combined.spec, combined.expert, predicted, np.zeros(1), np.zeros(1),
                           np.array([[0.6, 0.0]]), np.array([[2.0, 0.0]]), combined.laser,
                           obstacles=wall[None], obstacle_weight=1.0)[0, 0]
    assert with_wall.speed == pytest.approx(0.6 + expected * combined.period)
    no_return = np.vstack((wall, np.full((5, 2), np.inf)))
    assert combined.step(*args, obstacles=no_return).speed == pytest.approx(with_wall.speed)
    for bad, why in ((None, "no obstacle points"), (np.zeros((3, 3)), "shape"),
                     (np.zeros((5000, 2)), "shape"), ([["a", "b"]], "not numbers")):
        command = combined.step(*args, obstacles=bad)
        assert command.safe and why in command.reason
    with pytest.raises(ValueError, match="weight > 0"):
        make(0.0)
