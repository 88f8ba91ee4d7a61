"""The expert controller: the authors' speed profile, the paper's behaviours, batching, labels."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.rmp import CarState, Expert, integrate
from tests.conftest import make_expert

# docs/reference.md, "Integration"
REFERENCE_SPEEDS = {10: 0.253, 20: 0.435, 50: 0.727, 100: 0.867, 200: 0.898}


def drive(expert, goal, steps=2000, start=(0.0, 0.0, 0.0), obstacles=None):
    """Integrate the expert alone (no simulator) toward a world goal; returns per-step logs."""
    state = CarState.at_rest(*start)
    goal = np.asarray(goal, dtype=float)
    log = {"speed": [], "steering": [], "accel": [], "reached": None}
    for step in range(steps):
        if np.hypot(*(state.position - goal)) < 1.5 * expert.vehicle.radius:
            log["reached"] = step
            break
        waypoint = state.to_robot_frame(goal[None])[0]
        decision = expert.solve_state(state, obstacles, waypoint)
        log["accel"].append(float(decision.controls[0]))
        state = integrate(state, decision.controls, expert.vehicle, 0.1)
        log["speed"].append(float(state.speed))
        log["steering"].append(float(state.steering))
    return {k: (np.array(v) if isinstance(v, list) else v) for k, v in log.items()}


def test_reference_speed_profile_from_rest(reference_expert):
    log = drive(reference_expert, (30.0, 0.0), steps=200)
    assert log["accel"][0] == pytest.approx(0.292, rel=0.01)
    for step, speed in REFERENCE_SPEEDS.items():
        assert log["speed"][step - 1] == pytest.approx(speed, rel=0.02), f"after {step} steps"


@pytest.mark.parametrize("mode", ["reference", "exact"])
def test_goal_behind_reverses_first_then_reaches(mode):
    expert = make_expert("expert=reference", f"expert.jacobian={mode}")
    log = drive(expert, (-3.0, 0.5))
    assert log["accel"][0] < 0  # backs up first
    assert log["speed"].min() < -0.25  # reverses (authors: to about -0.45 m/s)
    first_forward = np.argmax(log["speed"] > 0.05)
    assert first_forward > np.argmin(log["speed"]) > 0  # reverse, then forward
    assert log["reached"] is not None


@pytest.mark.parametrize("mode", ["reference", "exact"])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_goal_to_the_side_saturates_steering_then_decays(mode, side):
    expert = make_expert("expert=reference", f"expert.jacobian={mode}")
    limit = expert.vehicle.steering_limit
    log = drive(expert, (0.5, 3.0 * side))
    assert log["reached"] is not None
    toward = np.flatnonzero(np.isclose(log["steering"], side * limit))
    assert toward.size > 5  # saturated at its limit, turning toward the goal
    assert abs(log["steering"][-1]) < 0.5 * limit  # and then decayed
    assert np.all(np.abs(log["steering"]) <= limit + 1e-12)


def test_no_goal_and_no_obstacles_means_no_motion(reference_expert):
    decision = reference_expert.solve(0.0, 0.0, np.zeros(2), None, None)
    assert np.all(decision.controls == 0) and np.all(decision.accel == 0)
    decision = reference_expert.solve(0.0, 0.0, np.zeros(2), None, np.array([np.nan, 1.0]))
    assert np.all(decision.controls == 0)


def test_labels_rear_points_are_empty_and_metrics_psd(reference_expert, rng):
    obstacles = rng.uniform(-3, 3, size=(8, 50, 2))
    decision = reference_expert.solve(rng.uniform(-0.36, 0.36, 8), rng.normal(size=8),
                                      np.stack((rng.normal(size=8), np.zeros(8)), -1),
                                      obstacles, rng.normal(size=(8, 2)) * 3)
    assert decision.accel.shape == (8, 12, 2) and decision.metric.shape == (8, 12, 2, 2)
    rear = ~reference_expert.vehicle.obstacle_mask & ~reference_expert.vehicle.goal_mask
    assert np.all(decision.metric[:, rear] == 0) and np.all(decision.accel[:, rear] == 0)
    assert np.all(np.linalg.eigvalsh(decision.metric) > -1e-12)
    assert np.all(np.abs(decision.controls[:, 1]) <= reference_expert.vehicle.steering_rate_limit)


@pytest.mark.parametrize("mode", ["reference", "exact"])
def test_batched_solve_equals_one_car_at_a_time(mode, rng):
    expert = make_expert(f"expert.jacobian={mode}")
    n = 16
    steering = rng.uniform(-0.36, 0.36, n)
    yaw = rng.normal(size=n)
    vel = np.stack((rng.normal(size=n), 0.1 * rng.normal(size=n)), -1)
    obstacles = rng.uniform(-2, 2, size=(n, 50, 2))
    mask = rng.uniform(size=(n, 50)) < 0.8
    waypoint = rng.normal(size=(n, 2)) * 2
    has_goal = rng.uniform(size=n) < 0.8
    batch = expert.solve(steering, yaw, vel, obstacles, waypoint, mask, has_goal)
    for i in range(n):
        one = expert.solve(steering[i], yaw[i], vel[i], obstacles[i], waypoint[i], mask[i],
                           has_goal[i])
        np.testing.assert_allclose(batch.controls[i], one.controls, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(batch.accel[i], one.accel, rtol=1e-9, atol=1e-12)
    # A masked-out obstacle point is the same as an absent one.
    i = 0
    dropped = expert.solve(steering[i], yaw[i], vel[i], obstacles[i][mask[i]], waypoint[i],
                           None, has_goal[i])
    np.testing.assert_allclose(batch.controls[i], dropped.controls, rtol=1e-9, atol=1e-12)


def test_obstacle_ahead_brakes(reference_expert):
    # Driving at 0.8 m/s toward a wall 0.4 m ahead: the expert brakes instead of accelerating.
    wall = np.stack((np.full(21, 0.6), np.linspace(-1, 1, 21)), -1)
    free = reference_expert.solve(0.0, 0.0, np.array([0.8, 0.0]), None, np.array([5.0, 0.0]))
    blocked = reference_expert.solve(0.0, 0.0, np.array([0.8, 0.0]), wall, np.array([5.0, 0.0]))
    assert free.controls[0] > 0 > blocked.controls[0] + 0.1


def test_extra_speed_limit_rmp_from_config_slows_the_car():
    spec = "{_target_:neural_rmp.rmp.leaves.SpeedLimitRMP,points:[0,1,11],max_speed:0.5}"
    limited = make_expert(f"+expert.extra_rmps.slow={spec}")
    assert [name for name, _ in limited.params.extra_rmps] == ["slow"]
    free = drive(make_expert(), (30.0, 0.0), steps=200)
    slow = drive(limited, (30.0, 0.0), steps=200)
    assert free["speed"][-1] > 0.85
    assert slow["speed"][-1] < 0.56


def test_extra_keep_right_rmp_moves_the_car_right():
    spec = "{_target_:neural_rmp.rmp.leaves.KeepRightRMP,points:[0],accel:0.3}"
    expert = make_expert(f"+expert.extra_rmps.right={spec}")
    state = CarState.at_rest()
    ys = []
    for _ in range(60):
        waypoint = state.to_robot_frame(np.array([[20.0, 0.0]]))[0]
        state = integrate(state, expert.solve_state(state, None, waypoint).controls,
                          expert.vehicle, 0.1)
        ys.append(float(state.y))
    assert min(ys) < -0.05  # drifts right of the straight line


@pytest.mark.parametrize("overrides", [
    ("expert=reference", "vehicle=minirccar"),
    ("expert=default", "vehicle=minirccar"),
    ("expert=default", "vehicle=rccar", "expert.jacobian=exact"),
    ("expert=reference", "vehicle=minirccar", "expert.jacobian=exact"),
    ("expert=default", "vehicle=minirccar", "expert.obstacle_closing_floor=0.2"),
    ("expert=building", "expert.obstacle_surface=scan", "expert.obstacle_surface_jump=2.0"),
])
def test_fused_backend_equals_the_array_form(overrides, rng):
    arrays = make_expert(*overrides, "expert.backend=numba")
    fused = make_expert(*overrides, "expert.backend=fused")
    batch = (5, 7)
    steering = rng.uniform(-0.4, 0.4, batch)
    yaw_rate = rng.normal(0.0, 0.5, batch)
    velocity = np.stack((rng.uniform(-0.8, 1.0, batch), rng.normal(0.0, 0.05, batch)), -1)
    obstacles = rng.uniform(-4, 4, (*batch, 75, 2))
    obstacles[0, 0, 0] = arrays.vehicle.points[3]  # exactly on a control point
    waypoint = rng.uniform(-5, 5, (*batch, 2))
    waypoint[1, 2] = np.nan  # a car without a waypoint: no goal or heading RMP
    has_goal = rng.uniform(size=batch) < 0.8
    for mask in (None, rng.uniform(size=(*batch, 75)) < 0.7):
        for obs in (obstacles, None):
            args = (steering, yaw_rate, velocity, obs, waypoint, None if obs is None else mask,
                    has_goal)
            want, got = arrays.solve(*args), fused.solve(*args)
            for name in ("accel", "metric", "controls", "controls_unclipped"):
                a, b = getattr(want, name), getattr(got, name)
                assert a.shape == b.shape
                np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-12 * np.abs(a).max())
    # Unbatched call, one car.
    one = (steering[0, 0], yaw_rate[0, 0], velocity[0, 0], obstacles[0, 0], waypoint[0, 0])
    np.testing.assert_allclose(fused.solve(*one).controls, arrays.solve(*one).controls,
                               rtol=1e-10)


def test_fused_backend_applies_extra_rmps_as_their_behaviour_says(rng):
    """With a speed-limit leaf on the front points (0.3 m/s), the fused backend (which hands
    extra RMPs to the array form) brakes cars driving at 0.8 m/s harder than the plain expert,
    and leaves cars at 0.1 m/s (below the limit, the leaf switched off) as they were."""
    extra = ("+expert.extra_rmps.slow._target_=neural_rmp.rmp.leaves.SpeedLimitRMP",
             "+expert.extra_rmps.slow.points=[0,1,11]", "+expert.extra_rmps.slow.max_speed=0.3")
    limited = make_expert("expert.backend=fused", *extra)
    plain = make_expert("expert.backend=fused")
    n = 8
    steering, yaw_rate = rng.uniform(-0.2, 0.2, n), rng.normal(0, 0.2, n)
    obstacles, waypoint = rng.uniform(2, 4, (n, 50, 2)), rng.uniform(1, 4, (n, 2))
    for speed in (0.8, 0.1):
        velocity = np.stack((np.full(n, speed), np.zeros(n)), -1)
        args = (steering, yaw_rate, velocity, obstacles, waypoint)
        with_leaf, without = limited.solve(*args).controls, plain.solve(*args).controls
        if speed > 0.3:
            assert np.all(with_leaf[:, 0] < without[:, 0] - 0.05), (with_leaf, without)
        else:
            np.testing.assert_allclose(with_leaf, without, rtol=2e-3)  # sigmoid tail: 1e-4


def test_fused_backend_obstacle_cutoff_equals_the_array_form(rng):
    arrays = make_expert("expert=default", "expert.backend=numba", "expert.obstacle_cutoff=1.5")
    fused = make_expert("expert=default", "expert.backend=fused", "expert.obstacle_cutoff=1.5")
    args = (rng.uniform(-0.3, 0.3, 20), rng.normal(0, 0.3, 20),
            np.stack((rng.uniform(-0.5, 0.9, 20), np.zeros(20)), -1),
            rng.uniform(-3, 3, (20, 75, 2)), rng.uniform(-4, 4, (20, 2)))
    want, got = arrays.solve(*args), fused.solve(*args)
    np.testing.assert_allclose(got.controls, want.controls, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(got.metric, want.metric, rtol=1e-10, atol=1e-13)
    uncut = make_expert("expert=default").solve(*args)
    assert not np.allclose(uncut.metric, got.metric, rtol=1e-12, atol=0)


def test_reverse_speed_limit_brakes_exactly_where_needed(rng):
    from neural_rmp.rmp.expert import limit_reverse_speed

    vehicle = make_expert().vehicle
    n = 200
    state = CarState(rng.normal(size=n), rng.normal(size=n), rng.uniform(-3, 3, n),
                     rng.uniform(-0.8, 0.8, n), rng.uniform(-0.3, 0.3, n), rng.normal(0, 1, n))
    controls = np.stack((rng.normal(0, 1.5, n), rng.normal(0, 1, n)), -1)
    limited = limit_reverse_speed(controls, state.speed, state.yaw_rate, 0.3, 0.1)
    free = integrate(state, controls, vehicle, 0.1).speed
    capped = integrate(state, limited, vehicle, 0.1).speed
    binding = free < -0.3
    assert binding.any() and (~binding).any()
    np.testing.assert_allclose(capped[binding], -0.3, atol=1e-12)  # brakes to the limit ...
    np.testing.assert_array_equal(limited[~binding], controls[~binding])  # ... and only there
    np.testing.assert_array_equal(limited[:, 1], controls[:, 1])  # steering untouched


@pytest.mark.parametrize("backend", ["fused", "numba"])
def test_reverse_speed_limit_is_in_the_experts_command(backend, rng):
    limited = make_expert("expert=default", f"expert.backend={backend}")
    free = make_expert("expert=default", f"expert.backend={backend}",
                       "expert.reverse_speed_limit=null")
    n = 50
    args = (rng.uniform(-0.3, 0.3, n), rng.normal(0, 0.3, n),
            np.stack((rng.uniform(-0.6, 0.2, n), np.zeros(n)), -1),
            rng.uniform(-3, 3, (n, 75, 2)), rng.uniform(-4, 4, (n, 2)) * [[-1, 1]])
    a, b = limited.solve(*args), free.solve(*args)
    speed, yaw = args[2][:, 0], args[1]
    after = lambda u: speed * np.cos(yaw * 0.1) + 0.1 * u[:, 0]  # noqa: E731
    assert (after(b.controls) < -0.3).any()  # some would reverse faster ...
    assert (after(a.controls) >= -0.3 - 1e-12).all()  # ... none does
    np.testing.assert_array_equal(a.accel, b.accel)  # the RMPs (rmp labels) are untouched
    with pytest.raises(Exception, match="reverse_speed_limit"):
        make_expert("expert.reverse_speed_limit=-0.2")


@pytest.mark.parametrize("overrides", [("expert=default", "expert.backend=fused"),
                                       ("expert=default", "expert.backend=numba"),
                                       ("expert=reference", "expert.jacobian=exact")])
def test_structured_solve_fed_the_experts_obstacle_rmps_is_the_expert(rng, overrides):
    """The task RMPs (goal, heading) computed in closed form plus the expert's own obstacle
    RMPs (resolved form, as a network would predict them) give the expert's controls."""
    expert = make_expert(*overrides)
    n = 64
    steering, yaw_rate = rng.uniform(-0.3, 0.3, n), rng.normal(0, 0.4, n)
    velocity = np.stack((rng.uniform(-0.4, 1.0, n), np.zeros(n)), -1)
    obstacles = rng.uniform(-2.5, 2.5, (n, 75, 2))
    mask = rng.uniform(size=(n, 75)) < 0.8
    waypoint = rng.uniform(-3, 3, (n, 2))
    want = expert.solve(steering, yaw_rate, velocity, obstacles, waypoint, mask).controls
    accel, metric = expert.obstacle_rmps(yaw_rate, velocity, obstacles, mask)
    assert np.abs(metric).max() > 1.0  # the obstacles are felt
    got = expert.controls_from_obstacle_rmps(accel, metric, steering, yaw_rate, velocity,
                                             waypoint)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    task_only = expert.controls_from_obstacle_rmps(np.zeros_like(accel), np.zeros_like(metric),
                                                   steering, yaw_rate, velocity, waypoint)
    assert not np.allclose(task_only, want)  # the obstacle part matters


def test_labeller_obstacle_rmps_reproduce_the_labelled_controls(rng):
    from neural_rmp.data.labels import Labeller
    from neural_rmp.rmp.packed import unpack_rmp
    from neural_rmp.sim.world.sensors import LaserParams

    expert = make_expert("expert=default")
    n, angles = 32, LaserParams().angles
    batch = {"scan": rng.uniform(0.3, 4.0, (n, len(angles))),
             "steering": rng.uniform(-0.3, 0.3, n), "yaw_rate": rng.normal(0, 0.4, n),
             "local_velocity": np.stack((rng.uniform(-0.3, 0.9, n), np.zeros(n)), -1),
             "waypoint": rng.uniform(-3, 3, (n, 2))}
    labels = Labeller(expert, angles, expert.vehicle.laser_mount, ("rmp_obstacle",))(batch)
    accel, metric = unpack_rmp(labels["rmp_obstacle"])
    got = expert.controls_from_obstacle_rmps(accel, metric, batch["steering"],
                                             batch["yaw_rate"], batch["local_velocity"],
                                             batch["waypoint"])
    np.testing.assert_allclose(got, labels["controls"], rtol=1e-9, atol=1e-12)
    assert "rmp_obstacle" not in Labeller(expert, angles, expert.vehicle.laser_mount)(batch)


def test_full_circle_depth_fed_the_labels_drives_as_the_labelling_expert(rng):
    """The depth_all head: its label (the scan and the ranges of the rear beams
    an expert with rear_sensing=map recorded) handed to the depth head's expert at the bearings
    of depth_angles gives the labelling expert's controls; the scan alone does not."""
    from neural_rmp import heads
    from neural_rmp.agents.expert_agent import ExpertAgent
    from neural_rmp.config import compose
    from neural_rmp.data.labels import Labeller
    from neural_rmp.models.build import depth_angles
    from neural_rmp.sim.world.sensors import LaserParams

    cfg = compose("train", ["model=depth", "model.net.depth_sector=all"])
    expert = Expert.from_config(cfg)
    laser = LaserParams(**cfg.laser)
    recorder = ExpertAgent(expert, world=object(), beams=laser.beams, fov_min=laser.fov_min,
                           fov_step=laser.fov_step)  # its rear beams' bearings
    mount = np.asarray(expert.vehicle.laser_mount, float)
    n = 64
    rear = rng.uniform(0.35, 1.5, (n, len(recorder.rear_angles)))  # close behind: it matters
    extra = mount + rear[..., None] * np.stack((np.cos(recorder.rear_angles),
                                                np.sin(recorder.rear_angles)), -1)
    batch = {"scan": rng.uniform(0.5, 4.0, (n, laser.beams)),
             "extra_obstacles": extra, "extra_valid": np.ones((n, extra.shape[1]), bool),
             "steering": rng.uniform(-0.3, 0.3, n), "yaw_rate": rng.normal(0, 0.4, n),
             "local_velocity": np.stack((rng.uniform(-0.6, 0.2, n), np.zeros(n)), -1),
             "waypoint": rng.uniform(-3, 3, (n, 2)) * [[-1, 1]]}  # goals behind: reversing
    labels = Labeller(expert, laser.angles, mount, ("depth_all",),
                      rear_beams=cfg.expert.rear_beams)(batch)
    assert labels["depth_all"].shape == (n, 360 / laser.fov_step)  # the full circle
    np.testing.assert_allclose(labels["depth_all"][:, laser.beams:], rear, rtol=1e-12)
    odometry = (batch["steering"], batch["yaw_rate"], batch["local_velocity"], batch["waypoint"])

    def drive(prediction, angles):
        return heads.solve(heads.get("depth_all"), expert, prediction, *odometry,
                           (np.cos(angles), np.sin(angles), mount))

    full = drive(labels["depth_all"], depth_angles(cfg))
    np.testing.assert_allclose(full, labels["controls"], rtol=1e-9, atol=1e-12)
    scan_only = drive(labels["depth"], laser.angles)
    assert np.abs(scan_only - labels["controls"]).max() > 1e-2  # the rear beams matter
