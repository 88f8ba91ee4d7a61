"""Planned manoeuvres (rollout.recovery=maneuver): the footprint grown by a margin, the target
pose on the path, a plan that replays without touching anything and ends on the path headed
along it, no plan for a car boxed in, and a bend too tight for one sweep that the default
recoveries never pass and the planned manoeuvre takes from every start, for the expert and for
a learned agent."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import compose
from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.scene import Scene
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan
from neural_rmp.sim.maps.rosmap import write_ros_map
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.planning.maneuver import (
    KnownFreeTest,
    grown_outline,
    path_pose_ahead,
    wrap_angle,
)
from neural_rmp.sim.spaces import resolve_spaces

RES = 0.05
CHANNEL = (2.85, 3.3)  # y m: a 0.45 m channel leaving the corridor's top to the east


def tight_bend(tmp_path):
    """A 0.8 m corridor running north (x 0.5-1.3 m) that ends in a right-angle turn east into
    a 0.45 m channel level with its top: the car (turning radius 0.43 m at its centre) cannot
    sweep into it in one go from anywhere in the corridor."""
    n = lambda metres: round(metres / RES)  # noqa: E731
    grid = np.full((n(4.0), n(5.0)), OCCUPIED, np.int8)
    grid[n(0.5):n(3.3), n(0.5):n(1.3)] = FREE
    grid[n(CHANNEL[0]):n(CHANNEL[1]), n(0.5):n(4.5)] = FREE
    path = write_ros_map(Floorplan(grid, RES, name="tight_bend"), tmp_path / "bend.yaml")
    [space] = resolve_spaces([str(path)])
    return space


def test_grown_outline_moves_every_side_of_a_rectangle_out_by_the_margin():
    box = np.array([[0.3, 0.1], [0.3, -0.1], [0.0, -0.1], [-0.1, -0.1], [-0.1, 0.1], [0.1, 0.1]])
    grown = grown_outline(box, 0.03)
    assert grown.min(axis=0) == pytest.approx([-0.13, -0.13])
    assert grown.max(axis=0) == pytest.approx([0.33, 0.13])
    # points on a side stay on that (moved) side
    assert grown[2, 1] == pytest.approx(-0.13) and grown[5, 1] == pytest.approx(0.13)


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_known_free_test_flags_a_pose_exactly_when_an_outline_point_is_off_free_cells(yaw):
    rng = np.random.default_rng(3)
    grid = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], np.int8), size=(40, 50),
                      p=[0.9, 0.05, 0.05])
    plan = Floorplan(grid, 0.05, origin=(-0.4, 0.3, yaw))
    outline = grown_outline(np.array([[0.3, 0.1], [0.3, -0.1], [-0.1, -0.1], [-0.1, 0.1]]), 0.02)
    centre = plan.cell_to_world(np.array([20, 25]))
    n = 400
    cars = CarState.at_rest(centre[0] + rng.uniform(-1.6, 1.6, n),
                            centre[1] + rng.uniform(-1.6, 1.6, n), rng.uniform(-np.pi, np.pi, n))
    points = cars.to_world_frame(np.broadcast_to(outline, (n, *outline.shape)))
    brute = ~plan.is_free(points).all(axis=-1)  # off the grid counts as not free
    assert 0.1 * n < brute.sum() < 0.9 * n  # both kinds of pose are tested
    assert np.array_equal(KnownFreeTest(plan, outline)(cars), brute)


def test_path_pose_ahead_walks_the_path_and_heads_along_it():
    path = np.array([[x, 0.0] for x in np.arange(0.0, 2.01, 0.1)] +
                    [[2.0, y] for y in np.arange(0.1, 2.01, 0.1)])
    pose = path_pose_ahead(path, np.array([0.52, 0.3]), ahead=2.0)  # nearest: (0.5, 0)
    assert pose[:2] == pytest.approx([2.0, 0.5], abs=1e-9)
    assert pose[2] == pytest.approx(np.pi / 2)
    assert path_pose_ahead(path, np.array([0.0, 0.0]), ahead=1.0)[2] == pytest.approx(0.0)
    end = path_pose_ahead(path, np.array([1.9, 1.9]), ahead=5.0)
    assert end[:2] == pytest.approx([2.0, 2.0]) and end[2] == pytest.approx(np.pi / 2)


def test_path_pose_ahead_keeps_to_the_pass_the_car_is_on_where_the_path_doubles_back():
    out = [[x, 0.0] for x in np.arange(0.0, 3.01, 0.1)]
    back = [[x, 0.3] for x in np.arange(3.0, -0.01, -0.1)]
    path = np.array([*out, [3.0, 0.1], [3.0, 0.2], *back])  # a hairpin 0.3 m wide
    car = np.array([0.5, 0.2])  # nearer the way back (0.1 m) than its own pass (0.2 m)
    whole = path_pose_ahead(path, car, ahead=1.0)
    assert whole[:2] == pytest.approx([0.0, 0.3], abs=1e-9)  # the way back, clipped at its end
    mine = path_pose_ahead(path, car, ahead=1.0, near_index=5, within=3.0)
    assert mine[:2] == pytest.approx([1.5, 0.0], abs=1e-9) and mine[2] == pytest.approx(0.0)


def _world(tmp_path, *overrides):
    cfg = compose("evaluate", ["agent=expert", "expert=building", "rollout.recovery=maneuver",
                               *overrides])
    return Scene.from_config(cfg, tight_bend(tmp_path))


def test_a_planned_maneuver_replays_without_contact_and_ends_headed_along_the_path(tmp_path):
    scene = _world(tmp_path)
    start = np.array([0.95, 2.95, 1.0])  # at the bend, nose toward the corridor's top wall
    goal = np.array([4.0, 3.075])
    path = scene.planner.plan(start[:2], goal)
    with scene.open() as world:
        planner = world.rollout.maneuver_planner()
        car = CarState.at_rest(*(np.array([v]) for v in start))
        target = path_pose_ahead(path, start[:2], planner.params.ahead)
        plan = planner.plan(car, target)
        assert plan is not None
        touched = False
        for u in plan:  # the closed loop's integrator and strict footprint test
            car = integrate(car, u[None], scene.expert.vehicle, scene.rollout_params.dt)
            touched |= bool(world.rollout.collision.collides(car)[0])
    assert not touched
    assert np.hypot(car.x[0] - target[0], car.y[0] - target[1]) <= planner.params.position_tolerance
    assert abs(wrap_angle(car.theta[0] - target[2])) <= np.radians(
        planner.params.heading_tolerance)
    speeds = np.cumsum(plan[:, 0]) * scene.rollout_params.dt
    assert speeds.min() < -0.05 and speeds.max() > 0.05  # both ways: a multi-point turn


def test_a_car_boxed_in_gets_no_plan(tmp_path):
    scene = _world(tmp_path)
    with scene.open() as world:
        planner = world.rollout.maneuver_planner()
        blocked = planner.blocked
        planner.blocked = lambda cars: blocked(cars) | (np.hypot(cars.x - 0.9, cars.y - 1.5)
                                                        > 0.05)
        car = CarState.at_rest(np.array([0.9]), np.array([1.5]), np.array([np.pi / 2]))
        assert planner.plan(car, np.array([0.9, 2.5, np.pi / 2])) is None


@pytest.mark.parametrize("recovery, reached", [("backup_replan", 0), ("maneuver", 3)])
def test_a_bend_too_tight_for_one_sweep_is_taken_with_a_planned_maneuver(tmp_path, recovery,
                                                                         reached):
    scene = _world(tmp_path, f"rollout.recovery={recovery}")
    goal = np.array([4.0, sum(CHANNEL) / 2])
    starts = [(0.8, 1.0, np.pi / 2 - 0.2), (0.9, 1.0, np.pi / 2), (1.0, 1.0, np.pi / 2 + 0.2)]
    specs = [EpisodeSpec(s, tuple(goal), scene.planner.plan(np.array(s[:2]), goal))
             for s in starts]
    with scene.open() as world:
        results = world.rollout.run(world.expert_agent(), specs)
    assert [r.outcome for r in results].count("reached") == reached
    assert all(r.outcome in ("reached", "stuck") for r in results)  # never a collision
    assert all(r.recoveries >= 1 for r in results)


def test_where_no_maneuver_is_found_the_car_backs_up_as_backup_replan_does(tmp_path,
                                                                            monkeypatch):
    from neural_rmp.sim.planning.maneuver import ManeuverPlanner

    monkeypatch.setattr(ManeuverPlanner, "plan", lambda self, car, target: None)
    scene = _world(tmp_path, "rollout.stuck_time=2.0", "rollout.recovery_attempts=2",
                   "rollout.max_steps=300")
    start, goal = (0.9, 2.0, np.pi / 2), np.array([4.0, 3.075])

    class StandStill:
        needs_images = False

        def reset(self, cars):
            pass

        def act(self, obs):
            return np.zeros((len(obs.car_index), 2))

    with scene.open() as world:
        [result] = world.rollout.run(StandStill(), [EpisodeSpec(
            start, tuple(goal), scene.planner.plan(np.array(start[:2]), goal))])
    assert result.outcome == "stuck" and result.recoveries == 2
    assert result.poses[:, 1].min() < start[1] - 0.3  # backed up (heading north: y falls)
    assert np.abs(result.poses[:, 0] - start[0]).max() < 0.05  # straight


@pytest.mark.parametrize("hold_check, cut_short", [(True, True), (False, False)])
def test_a_planned_step_is_cut_short_only_by_the_hold_check_when_the_step_itself_is_clear(
        tmp_path, hold_check, cut_short):
    """A car rolling north at 0.25 m/s with 0.04 m to the corridor's end wall: the planned
    step (coasting, 0.025 m) is clear, the same controls held for 4 steps (0.1 m) are not."""
    import dataclasses

    from neural_rmp.sim.planning.recovery import RecoveryState

    scene = _world(tmp_path)
    front = float(scene.expert.vehicle.points[:, 0].max())
    car = CarState(np.array([0.9]), np.array([3.3 - front - 0.04]), np.array([np.pi / 2]),
                   np.array([0.25]), np.array([0.0]), np.array([0.0]))
    plan = np.zeros((5, 2))  # coast straight on
    with scene.open() as world:
        params = dataclasses.replace(world.rollout.params, maneuver_hold_check=hold_check)
        state = RecoveryState(1, params, world.rollout.maneuver_planner())
        state.plans[0], state.backing[0] = plan, len(plan) + 1
        controls = state.override(np.array([0]), car, np.zeros((1, 2)), scene.expert.vehicle,
                                  world.rollout._backing_blocked)
        assert not world.rollout._backing_blocked(car, plan[:1], 1)[0]
        assert world.rollout._backing_blocked(car, plan[:1])[0]
    if cut_short:  # braked to rest, due for a new plan
        assert controls[0, 0] == pytest.approx(-0.25 / params.dt) and state.due[0]
        assert state.plans[0] is None
    else:  # the plan's own step, and the plan goes on
        assert controls[0] == pytest.approx(plan[0]) and not state.due[0]
        assert state.plan_step[0] == 1 and state.backing[0] == len(plan)




def perfect_rmp_agent(world):
    """An rmp head's learned agent whose network predicts the expert's own RMPs for what it
    sees (the labels it was trained on), solved by the head as any prediction is."""
    from neural_rmp.agents.learned import LearnedAgent
    from neural_rmp.rmp.packed import pack_rmp

    teacher = world.expert_agent()

    class Agent(LearnedAgent):
        needs_images = False  # its "network" reads the laser, not the camera

        def reset(self, cars: int) -> None:
            super().reset(cars)
            teacher.reset(cars)

        def predict(self, obs):
            inputs = teacher.inputs(obs)
            decision = teacher.expert.solve_state(obs.state, inputs.obstacles, inputs.waypoint,
                                                  inputs.mask)
            return pack_rmp(decision.accel, decision.metric)

    return Agent(None, "rmp", world.expert, world.laser_params.angles,
                 world.expert.vehicle.laser_mount)


@pytest.mark.parametrize("recovery, reached", [("none", 0), ("maneuver", 3)])
def test_a_learned_agent_with_planned_maneuvers_escapes_the_tight_bend(tmp_path, recovery,
                                                                        reached):
    """The rollout plans the manoeuvre on the map whoever drives: a learned rmp agent (its
    prediction the expert's RMP labels, solved by its head) is stuck at the bend without it and
    takes the bend with it, as the expert does above."""
    scene = _world(tmp_path, f"rollout.recovery={recovery}")
    goal = np.array([4.0, sum(CHANNEL) / 2])
    starts = [(0.8, 1.0, np.pi / 2 - 0.2), (0.9, 1.0, np.pi / 2), (1.0, 1.0, np.pi / 2 + 0.2)]
    specs = [EpisodeSpec(s, tuple(goal), scene.planner.plan(np.array(s[:2]), goal))
             for s in starts]
    with scene.open() as world:
        results = world.rollout.run(perfect_rmp_agent(world), specs)
    outcomes = [r.outcome for r in results]
    assert outcomes.count("reached") == reached, outcomes
    assert "collision" not in outcomes
