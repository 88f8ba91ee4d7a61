"""The default expert's improvements: rear sensing on the map, rear obstacle RMPs, escape."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.rmp import CarState
from neural_rmp.rollout import Observation
from neural_rmp.sim.maps.floorplan import Floorplan
from neural_rmp.sim.maps.layout import Box
from neural_rmp.sim.world.sensors import Laser
from neural_rmp.sim.world.world import World
from tests.conftest import make_behaviour, make_expert


def wall_behind() -> World:
    """A single wall 0.5 m behind a car at the origin facing +x."""
    plan = Floorplan(np.zeros((80, 80)), 0.05, (-2.0, -2.0, 0.0), name="behind")
    return World(plan, [Box(-0.55, 0.0, 0.1, 3.0)], [])


def observe(world, expert, state, waypoint) -> Observation:
    laser = Laser(world, expert.vehicle.laser_mount)
    ranges = laser.ranges(state)
    return Observation(state, ranges, laser.points(ranges), waypoint, None,
                       np.arange(np.size(state.x)))


def test_default_config_turns_the_improvements_on():
    p = make_expert("expert=default").params
    assert p.rear_sensing == "map" and p.all_points_avoid and p.rear_obstacle_gain == 3.0
    assert make_behaviour("expert=default").escape_after > 0
    r = make_expert("expert=reference").params
    assert r.rear_sensing == "none" and not r.all_points_avoid
    assert make_behaviour("expert=reference").escape_after == 0


def test_map_rear_sensing_sees_the_wall_behind_and_the_reference_does_not():
    state = CarState.at_rest(np.zeros(1), np.zeros(1), np.zeros(1))
    with wall_behind() as world:
        default = make_expert("expert=default")
        obs = observe(world, default, state, np.array([[-2.0, 0.3]]))
        points, mask = ExpertAgent(default, world).obstacles(obs)
        assert mask is None and points.shape == (1, 75, 2)
        behind = np.argmin(np.abs(np.arctan2(points[0, 50:, 1], points[0, 50:, 0] - 0.08)
                                  - np.pi))
        assert points[0, 50 + behind, 0] == pytest.approx(-0.5, abs=0.01)
        laser_behind = obs.obstacles[0][obs.obstacles[0, :, 0] < 0]
        assert np.abs(laser_behind[:, 1]).min() > 0.5  # the laser alone sees only the sides
        # Goal behind: the reference backs into the wall region at full pull, the default brakes.
        reference = make_expert("expert=reference")
        moving = CarState(*(np.array([v]) for v in (0.0, 0.0, 0.0, -0.3, 0.0, 0.0)))
        obs = observe(world, default, moving, np.array([[-2.0, 0.0]]))
        ref_u = ExpertAgent(reference, world).act(obs)
        def_u = ExpertAgent(default, world).act(obs)
        assert def_u[0, 0] > ref_u[0, 0] + 0.1  # decelerates its reversing


@pytest.mark.parametrize("wall_x,expect_forward", [(-0.55, True), (0.6, False)])
def test_escape_after_standing_still_goes_the_freer_way(wall_x, expect_forward):
    settings = ("expert=default", "expert.escape_after=1.0", "expert.escape_time=2.0")
    expert = make_expert(*settings)
    plan = Floorplan(np.zeros((80, 80)), 0.05, (-2.0, -2.0, 0.0), name="wall")
    with World(plan, [Box(wall_x, 0.0, 0.1, 3.0)], []) as world:
        agent = ExpertAgent(expert, world, behaviour=make_behaviour(*settings))
        agent.reset(1)
        state = CarState.at_rest(np.zeros(1), np.zeros(1), np.zeros(1))
        waypoint = np.array([[0.5, 1.5]])  # to the left; the car does not move
        used = []
        for _ in range(12):
            obs = observe(world, expert, state, waypoint)
            used.append(agent.waypoints(obs, agent.obstacles(obs)[0]))
        assert np.allclose(used[0], waypoint)
        x, y = used[-1][0]
        if expect_forward:  # the wall is behind: escape ahead, toward the waypoint's side
            assert x > 0 and y > 0
        else:  # the wall is ahead: back out on the side away from the waypoint
            assert x < 0 and y < 0


@pytest.mark.parametrize("escape_speed,escapes", [(0.05, True), (0.02, False)])
def test_creeping_back_and_forth_counts_as_standstill_below_escape_speed(escape_speed, escapes):
    """A car oscillating at ±3 cm/s (the slow K-turn deadlock) escapes only when that is
    below ``escape_speed`` (default 0.05 m/s; the first version's 0.02 never fired)."""
    settings = ("expert=default", "expert.escape_after=1.0",
                f"expert.escape_speed={escape_speed}")
    expert = make_expert(*settings)
    plan = Floorplan(np.zeros((80, 80)), 0.05, (-2.0, -2.0, 0.0), name="open")
    with World(plan, [Box(1.5, 0.0, 0.1, 3.0)], []) as world:
        agent = ExpertAgent(expert, world, behaviour=make_behaviour(*settings))
        agent.reset(1)
        waypoint = np.array([[-0.8, -0.6]])  # behind, to the right
        used = []
        for step in range(15):
            speed = 0.03 * np.sign(np.sin(step))  # creeping forward and back
            state = CarState(*(np.array([v]) for v in (0.0, 0.0, 0.0, speed, 0.0, 0.0)))
            obs = observe(world, expert, state, waypoint)
            used.append(agent.waypoints(obs, agent.obstacles(obs)[0]))
        assert np.allclose(used[0], waypoint)
        assert (not np.allclose(used[-1], waypoint)) == escapes


def test_brake_guard_caps_the_speed_at_what_the_free_distance_ahead_can_shed():
    from neural_rmp.rmp.brake_guard import brake_guard_controls

    controls = np.array([[1.0, 0.2], [1.0, 0.0], [5.0, 0.0], [-1.0, 0.0]])
    speed = np.array([2.0, 2.0, 0.5, -0.3])
    points = np.array([[[1.0, 0.0]], [[1.0, 0.5]], [[0.6, 0.05]], [[0.4, 0.0]]])
    out = brake_guard_controls(controls, speed, points, None, front=0.18, half_width=0.08,
                               decel=1.0, dt=0.1)
    after = speed + 0.1 * out[:, 0]
    assert after[0] <= np.sqrt(2.0 * (1.0 - 0.18 - 0.05)) + 1e-9 and out[0, 1] == 0.2
    assert out[1, 0] == 1.0                       # beside the strip: no cap
    assert after[2] == pytest.approx(np.sqrt(2.0 * (0.6 - 0.18 - 0.05)))
    assert out[3, 0] == -1.0                      # backing up: not this guard's business


def test_the_brake_guard_stops_the_expert_before_a_closed_door_the_map_shows_open(tmp_path):
    from neural_rmp.config import compose
    from neural_rmp.rollout import Rollout
    from neural_rmp.scene import Scene
    from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED
    from neural_rmp.sim.maps.rosmap import write_ros_map
    from neural_rmp.sim.planning.episodes import EpisodeSpec
    from neural_rmp.sim.spaces import resolve_spaces

    res = 0.05
    n = lambda m: round(m / res)  # noqa: E731

    def room(door_open: bool) -> np.ndarray:
        grid = np.full((n(4.0), n(10.0)), OCCUPIED, np.int8)
        grid[n(0.1):n(3.9), n(0.1):n(9.9)] = FREE
        grid[:, n(4.95):n(5.05)] = OCCUPIED
        if door_open:
            grid[n(1.5):n(2.5), n(4.9):n(5.1)] = FREE
        return grid

    path = write_ros_map(Floorplan(room(True), res, name="open"), tmp_path / "open.yaml")
    [space] = resolve_spaces([str(path)])
    outcomes = {}
    for guard in ("null", "1.0"):
        cfg = compose("evaluate", [f"expert.brake_guard={guard}"])
        scene = Scene.from_config(cfg, space)
        plan = scene.planner.plan(np.array([1.0, 2.0]), np.array([9.0, 2.0]))
        with World(Floorplan(room(False), res, name="closed"), name="closed") as world:
            lp = scene.laser_params
            rollout = Rollout(world, scene.planner, scene.expert.vehicle,
                              Laser(world, scene.expert.vehicle.laser_mount, lp),
                              scene.rollout_params)
            agent = ExpertAgent(scene.expert, world, rollout.params.dt, lp.fov_min,
                                lp.fov_step, lp.beams, scene.behaviour)
            [result] = rollout.run(agent, [EpisodeSpec((1.0, 2.0, 0.0), (9.0, 2.0), plan)])
        outcomes[guard] = result.outcome
    assert outcomes == {"null": "collision", "1.0": "stuck"}


@pytest.mark.parametrize("curvature", [2.0, -2.0, 0.6, 1e-4])
def test_the_arc_guard_finds_where_the_car_driving_its_circle_first_reaches_a_point(curvature):
    """Brute force: move the car's front part (x in [0, front], |y| <= w, robot frame) along the
    circle in 1 mm steps; the first step at which a point lies inside it is the free distance
    (within 5 mm; inf for points not reached within half a turn)."""
    from neural_rmp.rmp.brake_guard import free_on_arc

    rng = np.random.default_rng(4)
    front, w = 0.18, 0.13
    points = rng.uniform([-1.0, -2.0], [3.0, 2.0], size=(400, 2))
    if abs(curvature) > 1e-3:  # and 400 more about the circle, inside and outside the band
        r = 1 / abs(curvature) + rng.uniform(-w - 0.1, w + 0.15, 400)
        turn = rng.uniform(-0.5, np.pi + 0.5, 400)
        sign = np.sign(curvature)
        around = np.stack((r * np.sin(turn), sign * (1 / abs(curvature) - r * np.cos(turn))), -1)
        points = np.concatenate((points, around))
    got = np.array([free_on_arc(p[None, None], None, np.array([curvature]), w, front)[0]
                    for p in points])
    s = np.arange(0.0, np.pi / abs(curvature) if abs(curvature) > 1e-3 else 4.0, 0.001)
    if abs(curvature) > 1e-3:
        heading = curvature * s
        x = np.sin(heading) / curvature
        y = (1 - np.cos(heading)) / curvature
    else:
        heading, x, y = np.zeros_like(s), s, np.zeros_like(s)
    hits = []
    for p in points:
        dx, dy = p[0] - x, p[1] - y
        local_x = np.cos(heading) * dx + np.sin(heading) * dy
        local_y = -np.sin(heading) * dx + np.cos(heading) * dy
        inside = (local_x >= 0) & (local_x <= front) & (np.abs(local_y) <= w)
        hits.append(s[np.argmax(inside)] if inside.any() else np.inf)
    hits = np.array(hits)
    half_turn = np.pi / abs(curvature) if abs(curvature) > 1e-3 else np.inf
    reached = np.isfinite(hits) & (hits > 0) & (hits < half_turn - 0.4)
    assert reached.sum() > (100 if abs(curvature) > 1e-3 else 15)
    np.testing.assert_allclose(got[reached], hits[reached], atol=0.005)
    never = ~np.isfinite(hits)
    assert never.sum() > 100 and np.all(~np.isfinite(got[never]) | (got[never] > half_turn - 0.4))


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("behind", [False, True])
def test_nearest_in_strip_is_the_nearest_masked_point_in_the_strip(behind, compiled,
                                                                   monkeypatch):
    """The strip search (compiled, and the numpy form of an install without numba) against a
    brute-force pass over every point (random points, a random validity mask, 2 × 3 cars)."""
    from neural_rmp.rmp import brake_guard
    from neural_rmp.rmp.brake_guard import nearest_in_strip

    monkeypatch.setattr(brake_guard, "HAVE_NUMBA", compiled and brake_guard.HAVE_NUMBA)

    rng = np.random.default_rng(3)
    pts = rng.uniform(-3.0, 3.0, (2, 3, 40, 2))
    valid = rng.random((2, 3, 40)) < 0.7
    got = nearest_in_strip(pts, valid, 0.4, behind=behind)
    unmasked = nearest_in_strip(pts, None, 0.4, behind=behind)
    for index in np.ndindex(2, 3):
        along = -pts[index][:, 0] if behind else pts[index][:, 0]
        inside = (along > 0) & (np.abs(pts[index][:, 1]) <= 0.4)
        assert got[index] == min(along[inside & valid[index]], default=np.inf)
        assert unmasked[index] == min(along[inside], default=np.inf)
    assert nearest_in_strip(np.zeros((1, 0, 2)), None, 0.4)[0] == np.inf
