"""The realizable-label expert (``expert.rear_sensing=seen``) and the forward turn-round."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.config import LABELLING_EXPERT, compose
from neural_rmp.data.dataset import ShardDataset
from neural_rmp.data.generate import generate
from neural_rmp.rmp import CarState
from neural_rmp.rmp.ackermann import integrate
from neural_rmp.rmp.expert import Expert
from neural_rmp.scene import Scene
from neural_rmp.sim.maps.floorplan import Floorplan
from neural_rmp.sim.spaces import registry
from neural_rmp.sim.world.world import World
from tests.conftest import make_behaviour, make_expert
from tests.test_expert_agent import observe

SEEN = ("expert.rear_sensing=seen", "expert.forward_turn=100")
TOLERANCE = 0.08  # m: a grid cell's diagonal (0.05 m cells) with rounding


def fan_covers(points: np.ndarray, origin: np.ndarray, theta: float, angles: np.ndarray,
               ranges: np.ndarray, reach: float) -> np.ndarray:
    """(K,) bool, brute force: world ``points`` (K, 2) inside the wedge that the in-view beams
    (robot-frame ``angles``, ranges m, from the world ``origin`` of a car heading ``theta``)
    swept, each gap between neighbouring beams up to the shorter of the two, within ``reach``
    m, grown by TOLERANCE."""
    rel = points - origin
    dist = np.hypot(*rel.T)
    bearing = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - theta)))
    slack = TOLERANCE / np.maximum(dist, 1e-6)
    gap = np.clip(np.searchsorted(angles, bearing) - 1, 0, len(angles) - 2)
    limit = np.minimum(np.minimum(ranges[gap], ranges[gap + 1]), reach)
    inside = (bearing >= angles[0] - slack) & (bearing <= angles[-1] + slack)
    return inside & (dist <= limit + TOLERANCE)


def test_the_seen_expert_never_uses_a_point_the_camera_has_not_shown():
    """Drive the seen expert in a train space; at every step each obstacle point it uses is a
    beam inside the camera's field of view, or the end of a ray whose way out lies inside the
    start footprint or in what the in-view beams of this or an earlier step swept (checked
    brute force against every earlier fan, not against the grid)."""
    cfg = compose("evaluate", [*LABELLING_EXPERT, *SEEN])
    scene = Scene.from_config(cfg, registry()["home_01"], max_steps=120)
    expert = scene.expert
    p = expert.params
    behaviour = scene.behaviour
    specs = scene.episodes(2, seed=3)
    with scene.open() as world:
        agent = world.expert_agent()
        angles = np.deg2rad(world.laser_params.fov_min
                            + world.laser_params.fov_step * np.arange(world.laser_params.beams))
        view = np.abs(angles) <= np.deg2rad(p.seen_fov) / 2
        steps: list[tuple] = []

        class Record:
            def step(self, step, obs, controls, planned=None):
                steps.append((obs.car_index.copy(), obs.state, obs.ranges.copy(),
                              agent.last.obstacles.copy(), agent.last.mask.copy()))

            def finish(self, *args):
                pass

        world.rollout.run(agent, specs, observer=Record())
    mount = np.asarray(expert.vehicle.laser_mount)
    beams = len(angles)
    pts = expert.vehicle.points
    checked = 0
    for car in range(len(specs)):
        fans = []
        start = None
        for index, state, ranges, points, mask in steps:
            if car not in index:
                continue
            k = int(np.flatnonzero(index == car)[0])
            one = state.select(np.array([k]))
            origin = one.to_world_frame(mount[None])[0, 0]
            theta = float(one.theta[0])
            if start is None:
                start = one
            fans.append((origin, theta, ranges[k, view]))
            used = mask[k]
            np.testing.assert_array_equal(used[:beams], view)  # beams out of view are dropped
            assert used[beams:].all()
            if len(fans) % 10:
                continue
            ends = points[k, beams:]
            free = np.hypot(*(ends - mount).T)
            t = np.linspace(0.0, 1.0, 12)[:, None, None]
            way = mount + t * (ends - mount) * np.clip(1 - 2 * TOLERANCE / np.maximum(
                free, 1e-6), 0, 1)[None, :, None]
            world_way = one.to_world_frame(way.reshape(-1, 2)[None])[0]
            local0 = start.to_robot_frame(world_way[None])[0]
            margin = behaviour.seen_margin
            lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
            seen = np.all((local0 >= lo - TOLERANCE) & (local0 <= hi + TOLERANCE), axis=1)
            for f_origin, f_theta, f_ranges in fans:
                seen |= fan_covers(world_way, f_origin, f_theta, angles[view], f_ranges,
                                   behaviour.seen_range)
            assert seen.all(), f"car {car} step {len(fans)}: {np.sum(~seen)} unseen points used"
            checked += seen.size
    assert checked > 1000


def open_floor() -> World:
    return World(Floorplan(np.zeros((200, 200)), 0.05, (-5.0, -5.0, 0.0), name="open"), [], [])


def drive(expert: Expert, world: World, goal: np.ndarray, steps: int,
          behaviour: ExpertBehaviour | None = None) -> np.ndarray:
    """Poses (steps, 3) of a car started at the origin facing +x, steering to world ``goal``."""
    agent = ExpertAgent(expert, world, behaviour=behaviour)
    agent.reset(1)
    state = CarState.at_rest(np.zeros(1), np.zeros(1), np.zeros(1))
    poses = []
    for _ in range(steps):
        waypoint = state.to_robot_frame(goal[None, None])[:, 0]
        state = integrate(state, agent.act(observe(world, expert, state, waypoint)),
                          expert.vehicle, 0.1)
        poses.append((state.x[0], state.y[0], state.theta[0]))
    return np.array(poses)


def test_with_its_goal_behind_the_seen_expert_turns_round_forwards_and_the_default_reverses():
    goal = np.array([-3.0, 0.4])
    with open_floor() as world:
        default = drive(make_expert("expert=default"), world, goal, 60,
                        make_behaviour("expert=default"))
        seen_expert = make_expert("expert=default", *SEEN)
        seen_behaviour = make_behaviour("expert=default", *SEEN)
        seen = drive(seen_expert, world, goal, 60, seen_behaviour)
    assert default[:, 0].min() < -0.3  # backs toward the goal
    margin = seen_behaviour.seen_margin
    assert seen[:, 0].min() > -margin  # never further back than the footprint known free
    heading = np.unwrap(seen[:, 2])
    assert abs(heading[-1]) > np.pi / 2  # turned round forwards, toward the goal's side (left)
    assert heading[-1] > 0


def test_turn_round_replaces_only_waypoints_behind_with_little_room_behind():
    expert = make_expert("expert=default", "expert.forward_turn=100",
                         "expert.forward_turn_clearance=1.0")
    waypoint = np.array([[-2.0, 0.5], [-2.0, -0.5], [-2.0, 0.5], [1.0, 1.0]])
    wall = lambda x: np.array([[x, 0.0], [x, 0.05]])  # noqa: E731  (robot frame, behind)
    obstacles = np.stack([wall(-0.5), wall(-0.5), wall(-3.0), wall(-0.5)])
    out = expert.turn_round(waypoint, obstacles, None)
    np.testing.assert_allclose(out[0], [0.8, 0.8])    # behind on the left, wall close behind
    np.testing.assert_allclose(out[1], [0.8, -0.8])   # on the right: the mirror
    np.testing.assert_array_equal(out[2], waypoint[2])  # 2.87 m free behind: reverse as usual
    np.testing.assert_array_equal(out[3], waypoint[3])  # ahead: unchanged
    masked = expert.turn_round(waypoint, obstacles, np.zeros(obstacles.shape[:2], bool))
    np.testing.assert_array_equal(masked, waypoint)   # no valid point behind: room enough


@pytest.fixture(scope="module")
def seen_shards(tmp_path_factory):
    directory = tmp_path_factory.mktemp("seen")
    generate(compose("generate", ["data=tiny", f"data.dir={directory}",
                                  "data.spaces=[home_01]", *SEEN]))
    return directory


def test_labels_of_seen_shards_equal_the_seen_experts_decisions_while_driving(seen_shards):
    """The labeller drops the beams out of view and turns round as the driving expert did:
    the controls it computes at load time are the recorded ones, bit for bit."""
    expert = Expert.from_config(compose("generate", ["data=tiny", *SEEN]))
    dataset = ShardDataset(seen_shards, expert)
    batch = dataset.batch(np.arange(len(dataset)), augment=False)
    stored = np.concatenate([h5py.File(p, "r")["controls"][()] for p in dataset.files])
    np.testing.assert_array_equal(batch["controls"], stored)
    with h5py.File(dataset.files[0], "r") as f:
        extra = f["extra_obstacles"].shape[1]
    assert extra == len(ExpertAgent(expert).out_of_view) == 50
    # the default expert's labels of the same frames differ (it trusts every beam)
    default = ShardDataset(seen_shards, Expert.from_config(compose("generate", ["data=tiny"])))
    assert not np.allclose(default.batch(np.arange(len(default)), augment=False)["controls"],
                           stored)
