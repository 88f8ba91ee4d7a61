"""Labels that turn round (data.turn_round=maneuver, rollout.turn_round): a car that starts
facing away from its path drives a planned manoeuvre onto it whatever the agent commands, and
the rollout's observers see which steps were planned (or, for DAgger, a plan's command for a
state the agent drives); the recorder stores the command that drove; planned frames are
labelled with it, so the rmp head's pull-back solve and the controls head give back exactly
that command; the augmentation makes no turn-round state it cannot label; a shard made with
another turn_round is refused."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from neural_rmp import heads
from neural_rmp.config import compose
from neural_rmp.data.augment import AugmentParams, augment_batch, hold_turn_rounds
from neural_rmp.data.generate import generate
from neural_rmp.data.labels import Labeller
from neural_rmp.data.shards import ShardError
from neural_rmp.rmp.ackermann import CarState, integrate
from neural_rmp.rollout import Observation, Progress
from neural_rmp.scene import Scene
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.planning.maneuver import wrap_angle
from neural_rmp.sim.planning.recovery import RecoveryState
from tests.conftest import make_expert
from tests.test_recovery import two_ways

START, GOAL = (2.0, 1.0, math.pi), (7.0, 1.0)  # facing west; the way to the goal runs east


class Brake:
    """Commands a stop, always: an agent that never turns round by itself."""

    needs_images = False

    def reset(self, cars: int) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        return np.stack((-obs.state.speed / 0.1, np.zeros(len(obs.state.speed))), -1)


class Watcher:
    """A rollout observer that keeps each step's pose, controls and planned flag."""

    def __init__(self) -> None:
        self.steps: list[tuple[np.ndarray, np.ndarray, bool]] = []

    def step(self, step, obs, controls, planned=None) -> None:
        s = obs.state
        pose = np.array([s.x[0], s.y[0], s.theta[0], s.speed[0], s.steering[0], s.yaw_rate[0]])
        self.steps.append((pose, np.array(controls[0]), bool(planned is not None and planned[0])))

    def finish(self, episodes, outcomes) -> None:
        pass


def _drive(tmp_path, turn_round: str | None, *overrides: str):
    """The braking agent from START toward GOAL in ``two_ways``; ``turn_round`` None leaves
    rollout.turn_round and rollout.recovery to ``overrides``."""
    space = two_ways(tmp_path)
    loop = [] if turn_round is None else [f"rollout.turn_round={turn_round}",
                                          "rollout.recovery=none"]
    cfg = compose("evaluate", ["rollout.max_steps=150", *loop, *overrides])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(START[:2]), np.array(GOAL))
    watcher = Watcher()
    with scene.open() as world:
        [result] = world.rollout.run(Brake(), [EpisodeSpec(START, GOAL, path)], observer=watcher)
    return scene, path, result, watcher


def test_a_car_facing_away_turns_round_onto_its_path_with_a_planned_manoeuvre(tmp_path):
    """turn_round=none: the braking agent never moves. turn_round=maneuver: in its first step
    the car starts a manoeuvre, flagged planned step by step, that ends on the path headed
    along it (within the planner's 10°), and brakes to rest there."""
    _, _, still, watched = _drive(tmp_path, "none")
    assert still.travelled == 0.0 and not any(p for _, _, p in watched.steps)
    scene, path, result, watched = _drive(tmp_path, "maneuver")
    assert result.outcome != "collision"
    flags = [p for _, _, p in watched.steps]
    assert flags[0], "the turn-round starts at once"
    last = flags.index(False)  # the first step the agent drove again
    assert last > 10 and not any(flags[last:last + 20])
    pose = watched.steps[last][0]
    along = np.diff(path[:2], axis=0)[0]
    heading = math.atan2(along[1], along[0])
    assert abs(wrap_angle(pose[2] - heading)) < math.radians(12.0)
    assert abs(pose[3]) < 0.01  # braked to rest by the plan's last step
    for (state, controls, planned), (after, _, _) in zip(watched.steps, watched.steps[1:],
                                                         strict=False):
        if planned:  # the controls the observer saw are the ones the car moved with
            car = CarState(*(np.array([v]) for v in state))
            moved = integrate(car, controls[None], scene.expert.vehicle, 0.1)
            np.testing.assert_allclose([moved.x[0], moved.y[0], moved.theta[0]], after[:3],
                                       atol=1e-9)


def test_a_search_without_the_budget_for_the_turn_round_leaves_the_agent_driving(tmp_path):
    """rollout.maneuver_expansions reaches the search: with 20 poses to expand it finds no
    turn-round, so the braking agent keeps the car where it is, no step planned."""
    _, _, result, watched = _drive(tmp_path, "maneuver", "rollout.maneuver_expansions=20",
                                   "rollout.max_steps=30")
    assert result.travelled == 0.0 and not any(p for _, _, p in watched.steps)


def test_with_turn_round_drive_false_plans_label_the_agents_own_turn_round(tmp_path):
    """turn_round_drive=false (DAgger's dagger.turn_round=label): the braking agent keeps
    driving (the car never moves), and every step it faces away is flagged and carries a
    plan's first command from that state, which moves the car at once, within the limits."""
    scene, _, result, watched = _drive(tmp_path, "maneuver", "rollout.turn_round_drive=false",
                                       "rollout.max_steps=20")
    assert result.travelled == 0.0 and len(watched.steps) == 20
    assert all(planned for _, _, planned in watched.steps)
    v = scene.expert.vehicle
    for state, command, _ in watched.steps:
        assert abs(command[0]) > 0.5 and abs(command[1]) <= v.steering_rate_limit + 1e-12
        car = CarState(*(np.array([x]) for x in state))
        assert abs(integrate(car, command[None], v, 0.1).speed[0]) > 0.05


def test_turn_rounds_and_the_stuck_recovery_compose(tmp_path):
    """``rollout=planned`` (turn_round and recovery both ``maneuver``; the "learned + planned"
    rows): the braking agent is turned round at once, then stays at rest on its path until it
    counts as stuck, and the recovery's manoeuvre takes it on toward the goal: two planned
    stretches apart, a recovery counted, the car nearer the goal after the second."""
    _, _, result, watched = _drive(tmp_path, None, "rollout=planned", "rollout.max_steps=400")
    flags = np.array([p for _, _, p in watched.steps])
    starts = np.flatnonzero(flags[1:] & ~flags[:-1]) + 1
    ends = np.flatnonzero(flags[:-1] & ~flags[1:]) + 1
    assert flags[0] and len(starts) >= 1 and len(ends) >= 2
    assert result.recoveries >= 1 and result.outcome != "collision"
    gap = starts[0] - ends[0]  # the agent drove (at rest) until the stuck test fired
    loop = compose("evaluate", []).rollout
    assert gap >= round(loop.stuck_time / loop.dt) - 1
    goal = np.array(GOAL)
    after_turn = np.hypot(*(watched.steps[ends[0]][0][:2] - goal))
    after_recovery = np.hypot(*(watched.steps[ends[1]][0][:2] - goal))
    assert after_recovery < after_turn - 0.5


@pytest.mark.parametrize("heading", [math.pi, 0.0])
def test_toward_path_turns_round_where_the_waypoint_is_the_cars_own_place(tmp_path, heading):
    """A start whose waypoint is the car's own place (the planner's line of sight finds no
    farther point near a wall) gives no bearing: ``turn_round_toward=waypoint`` never turns it
    round. ``path`` measures the bearing to where the manoeuvre would end, 1 m along the path:
    facing away (west, the path runs east) a manoeuvre starts; facing along it none does."""
    space = two_ways(tmp_path)
    cfg = compose("evaluate", ["rollout.turn_round=maneuver", "rollout.recovery=none"])
    scene = Scene.from_config(cfg, space)
    path = scene.planner.plan(np.array(START[:2]), np.array(GOAL))
    car = CarState(*(np.array([v]) for v in (START[0], START[1], heading, 0.0, 0.0, 0.0)))
    own_place = np.zeros((1, 2))  # the waypoint, robot frame: where the car stands
    started = {}
    with scene.open() as world:
        planner = world.rollout.maneuver_planner()
        for toward in ("waypoint", "path"):
            state = RecoveryState(1, world.rollout.params, planner)
            prog = Progress(np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
            started[toward] = bool(state.turn_round(np.array([0]), car, own_place, [path], prog,
                                                    0, math.radians(90.0), 0.05, 3, toward)[0])
            assert started[toward] == (state.plans[0] is not None)
    assert started == {"waypoint": False, "path": heading == math.pi}


def _batch(rng, n: int, planned: np.ndarray) -> dict[str, np.ndarray]:
    beams = 50
    return {"scan": rng.uniform(0.5, 4.0, (n, beams)), "steering": rng.uniform(-0.3, 0.3, n),
            "yaw_rate": rng.uniform(-0.5, 0.5, n),
            "local_velocity": np.stack((rng.choice([-0.25, 0.25, 0.4], n),
                                        rng.uniform(-0.02, 0.02, n)), -1),
            "waypoint": rng.uniform(-2.0, 2.0, (n, 2)),
            "controls": np.stack((rng.uniform(-1.0, 1.0, n), rng.uniform(-1.5, 1.5, n)), -1),
            "planned": planned}


@pytest.mark.parametrize("jacobian", ["reference", "exact"])
def test_planned_frames_are_labelled_with_the_command_that_drove(rng, jacobian):
    """Planned frames: the controls label is the stored command, and the rmp label solved by
    the rmp head (the pull-back, as the learned agent drives) gives it back; the other frames
    keep the expert's own decision."""
    expert = make_expert("expert=default", f"expert.jacobian={jacobian}")
    angles = np.radians(np.linspace(-120.0, 120.0, 50))
    mount = np.asarray(expert.vehicle.laser_mount, dtype=float)
    labeller = Labeller(expert, angles, mount, extra=("controls",))
    planned = np.arange(12) % 2 == 0
    batch = _batch(rng, 12, planned)
    labels = labeller(batch)
    plain = labeller({k: v for k, v in batch.items() if k != "planned"})
    np.testing.assert_array_equal(labels["controls"][planned], batch["controls"][planned])
    np.testing.assert_array_equal(labels["controls"][~planned], plain["controls"][~planned])
    np.testing.assert_array_equal(labels["rmp"][~planned], plain["rmp"][~planned])
    laser = (np.cos(angles), np.sin(angles), mount)
    solved = heads.solve(heads.get("rmp"), expert, labels["rmp"], batch["steering"],
                         batch["yaw_rate"], batch["local_velocity"], batch["waypoint"], laser)
    want = expert.limit_controls(batch["controls"], batch["local_velocity"][:, 0],
                                 batch["yaw_rate"])
    np.testing.assert_allclose(solved[planned], want[planned], atol=1e-9)
    assert not np.allclose(solved[~planned], batch["controls"][~planned], atol=1e-3)


def test_at_rest_a_planned_label_gives_the_acceleration_and_no_steering_rate(rng):
    """At rest no point moves with the steering rate: the solve of a planned label gives the
    stored acceleration and a steering rate of 0."""
    expert = make_expert("expert=default")
    angles = np.radians(np.linspace(-120.0, 120.0, 50))
    mount = np.asarray(expert.vehicle.laser_mount, dtype=float)
    batch = _batch(rng, 4, np.ones(4, dtype=bool))
    batch["local_velocity"] = np.zeros((4, 2))
    batch["yaw_rate"] = np.zeros(4)
    labels = Labeller(expert, angles, mount)(batch)
    solved = heads.solve(heads.get("rmp"), expert, labels["rmp"], batch["steering"],
                         batch["yaw_rate"], batch["local_velocity"], batch["waypoint"],
                         (np.cos(angles), np.sin(angles), mount))
    np.testing.assert_allclose(solved[:, 0], batch["controls"][:, 0], atol=1e-9)
    np.testing.assert_allclose(solved[:, 1], 0.0, atol=1e-9)


def test_the_augmentation_makes_no_turn_round_state_and_leaves_planned_frames_as_driven():
    """Frame 0 planned, frame 1 rotated by the augmentation to a waypoint behind at a crawl,
    frame 2 rotated but fast, frame 3 rotated to a waypoint still ahead: only 2 and 3 keep
    their augmented waypoint; every image stays augmented."""
    n = 4
    raw = {"images": np.full((n, 4, 4, 3), 100, np.uint8),
           "local_velocity": np.array([[0.02, 0.0], [0.02, 0.0], [0.5, 0.0], [0.02, 0.0]]),
           "waypoint": np.tile([1.0, 0.0], (n, 1)), "planned": np.array([True, False, False,
                                                                           False])}
    raw["speed"] = raw["local_velocity"][:, 0].copy()
    params = AugmentParams(velocity_probability=0.0, waypoint_probability=1.0,
                           image_probability=1.0)
    draws = np.full((n, 8), 0.5)  # waypoint rotated by π: dead behind
    draws[3, 4] = 0.1  # by 0.2π: still ahead
    draws[:, 7] = 0.9  # brighter images
    augmented = augment_batch(raw, params, draws)
    held = hold_turn_rounds(raw, augmented, math.radians(90.0), 0.05)
    np.testing.assert_array_equal(held["waypoint"][:2], raw["waypoint"][:2])
    np.testing.assert_array_equal(held["waypoint"][2:], augmented["waypoint"][2:])
    assert held["waypoint"][2, 0] < 0 < held["waypoint"][3, 0]
    np.testing.assert_array_equal(held["images"], augmented["images"])
    assert not np.array_equal(held["images"], raw["images"])


def test_generated_turn_round_data_replays_and_other_settings_are_refused(tmp_path):
    """data=tiny with turn_round=maneuver: some frames are planned, and every stored command
    (planned or the expert's) moves the stored state to the next frame's pose; the same
    directory asked for with turn_round=none is refused, naming the shard."""
    overrides = ["data=tiny", f"data.dir={tmp_path}", "data.turn_round=maneuver", "data.n_jobs=1"]
    generate(compose("generate", overrides))
    vehicle = make_expert("expert=default").vehicle
    shard = sorted(tmp_path.glob("*.h5"))[0]
    with h5py.File(shard) as f:
        planned, controls = f["planned"][()], f["controls"][()]
        pose, episode = f["pose"][()], f["episode"][()]
        state = [f[k][()] for k in ("speed", "steering", "yaw_rate")]
    assert 0 < planned.sum() < len(planned)
    same = np.flatnonzero(episode[:-1] == episode[1:])
    car = CarState(pose[same, 0], pose[same, 1], pose[same, 2], *(v[same] for v in state))
    moved = integrate(car, controls[same], vehicle, 0.1)
    for name, k in (("x", 0), ("y", 1)):
        np.testing.assert_allclose(getattr(moved, name), pose[same + 1, k], atol=1e-9)
    assert planned[same].any()
    with pytest.raises(ShardError, match=r"_r00_w00of01\.h5: generated with data\.turn_round="
                       r"maneuver, but the config asks for data\.turn_round=none"):
        generate(compose("generate", [*overrides[:2], "data.turn_round=none", "data.n_jobs=1"]))
