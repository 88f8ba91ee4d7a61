"""Failing safe: the brake command, the car's controller under bad predictions, inputs and
timing, and the learned agents' guard in closed loop (counted in the evaluation rows)."""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest
from omegaconf import open_dict

from neural_rmp.agents.failsafe import brake_controls, untrusted_rows
from neural_rmp.agents.learned import LearnedAgent
from neural_rmp.config import compose
from neural_rmp.rmp import CarState, Expert
from neural_rmp.rmp.ackermann import integrate
from neural_rmp.runtime.controller import Command, Controller, Guard
from neural_rmp.runtime.model_file import read_metadata
from neural_rmp.runtime.predictors import OnnxPredictor

SPEED, STEERING, YAW, WAYPOINT = 0.6, 0.1, 0.2, np.array([1.5, 0.3])


def test_brake_slows_to_rest_without_reversing():
    expert = Expert.from_config(compose("evaluate", []))
    state = CarState.at_rest(np.zeros(3), np.zeros(3), np.zeros(3))
    state = CarState(state.x, state.y, state.theta, np.array([0.9, -0.5, 0.03]),
                     np.array([0.2, -0.1, 0.0]), np.zeros(3))
    for _ in range(12):
        before = np.abs(state.speed)
        controls = brake_controls(state.speed, 0.1, 4.0)
        assert np.all(np.abs(controls[:, 0]) <= 4.0 + 1e-12) and np.all(controls[:, 1] == 0)
        state = integrate(state, controls, expert.vehicle, 0.1)
        assert np.all(np.abs(state.speed) <= before + 1e-12)
    assert np.allclose(state.speed, 0.0, atol=1e-12)  # 0.9 m/s at 4 m/s² stops within 0.3 s
    assert np.allclose(state.steering, [0.2, -0.1, 0.0])  # steering held
    assert brake_controls(np.array([np.nan]), 0.1)[0, 0] == 0.0
    assert untrusted_rows(np.array([[1.0, np.inf], [0.0, 1.0]]),
                          np.array([0.0, np.nan])).tolist() == [True, True]


def image_for(ctl: Controller) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, (ctl.camera["height"], ctl.camera["width"], 3), dtype=np.uint8)


def controller(path, predictor=None, **kwargs) -> Controller:
    real = OnnxPredictor(path)
    return Controller(predictor or real, read_metadata(path), rate_hz=kwargs.pop("rate", 10.0),
                      **kwargs)


def test_a_trusted_step_is_the_network_command(exported):
    ctl = controller(exported, guard=Guard(deadline=5.0))
    command = ctl.step(image_for(ctl), SPEED, STEERING, YAW, WAYPOINT)
    assert isinstance(command, Command) and command.reason is None and not command.safe
    speed, steering = command  # unpacks as (speed, steering)
    predicted = ctl.predict_batch(image_for(ctl)[None], SPEED, STEERING, YAW, WAYPOINT)
    accel, rate = ctl.controls(predicted, SPEED, STEERING, YAW, WAYPOINT)[0]
    assert speed == pytest.approx(SPEED + accel * ctl.period)
    limit = ctl.vehicle.steering_rate_limit
    assert steering == pytest.approx(STEERING + np.clip(rate, -limit, limit) * ctl.period)


def nan_predictor(batch):
    return np.full((len(batch["waypoint"]), 12, 5), np.nan)


def raising_predictor(batch):
    raise RuntimeError("CUDA error: an illegal memory access")


def slow_predictor(path):
    real = OnnxPredictor(path)

    def predict(batch):
        time.sleep(0.15)
        return real(batch)
    return predict


@pytest.mark.parametrize("case, kind", [
    ("nan prediction", "not finite"), ("predictor raises", "error"),
    ("speed nan", "input"), ("speed out of range", "input"), ("steering out of range", "input"),
    ("yaw rate inf", "input"), ("waypoint nan", "input"), ("waypoint far", "input"),
    ("no image", "input"), ("image wrong shape", "input"), ("stale frame", "stale frame"),
    ("over deadline", "deadline")])
def test_every_fault_gives_the_safe_command_with_its_reason(exported, case, kind, caplog):
    predictor = {"nan prediction": nan_predictor, "predictor raises": raising_predictor,
                 "over deadline": slow_predictor(exported)}.get(case)
    ctl = controller(exported, predictor, clock=lambda: 100.0)
    speed, steering, yaw, waypoint = SPEED, STEERING, YAW, WAYPOINT
    image, image_time = image_for(ctl), 99.99
    if case == "speed nan":
        speed = float("nan")
    elif case == "speed out of range":
        speed = 40.0
    elif case == "steering out of range":
        steering = 1.2
    elif case == "yaw rate inf":
        yaw = float("inf")
    elif case == "waypoint nan":
        waypoint = np.array([np.nan, 0.0])
    elif case == "waypoint far":
        waypoint = np.array([400.0, 0.0])
    elif case == "no image":
        image = None
    elif case == "image wrong shape":
        image = image[:10]
    elif case == "stale frame":
        image_time = 99.0  # 1 s old, the guard allows 0.2 s
    with caplog.at_level(logging.WARNING, logger="neural_rmp.runtime.controller"):
        command = ctl.step(image, speed, steering, yaw, waypoint, image_time=image_time)
    assert [r.getMessage().split(":")[0] for r in caplog.records] == [
        "safe command (brake, steering held)"]
    assert command.safe and command.reason.split(":")[0] == kind, command.reason
    assert "\n" not in command.reason
    assert ctl.faults[kind] == 1
    if np.isfinite(speed) and abs(speed) < 5:
        # braking at 4 m/s² over the 0.1 s period: 0.6 → 0.2 m/s
        assert command.speed == pytest.approx(SPEED - 0.4)
    else:
        assert command.speed == 0.0
    held = steering if abs(steering) <= ctl.vehicle.steering_limit else 0.0
    assert command.steering == pytest.approx(held)  # the last command (0) when not trusted


def test_a_car_under_a_broken_network_stops_and_stays_stopped(exported, caplog):
    ctl = controller(exported, nan_predictor, warn_every=1000)
    speed, steering = 0.9, -0.2
    with caplog.at_level(logging.WARNING, logger="neural_rmp.runtime.controller"):
        for _ in range(10):
            command = ctl.step(image_for(ctl), speed, steering, 0.0, WAYPOINT)
            assert 0.0 <= command.speed <= speed and command.steering == steering
            speed = command.speed
    assert speed == 0.0 and ctl.faults["not finite"] == 10 and ctl.timing.steps == 10
    assert len(caplog.records) == 1  # one report per 1,000 faults: the first


def test_fresh_frames_pass_and_bad_guards_are_refused(exported):
    ctl = controller(exported, clock=lambda: 100.0, guard=Guard(deadline=5.0))
    command = ctl.step(image_for(ctl), SPEED, STEERING, YAW, WAYPOINT, image_time=99.9)
    assert command.reason is None
    with pytest.raises(ValueError, match="max_frame_age"):
        Guard(max_frame_age=0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        controller(exported, rate=float("nan"))


def test_learned_agent_guards_nan_cars_in_closed_loop(tmp_path):
    """A controls predictor that returns NaN for every second car: those cars brake and never
    move (every step counts as guarded), the others drive away from their starts."""
    from neural_rmp.rollout import Rollout, RolloutParams
    from neural_rmp.sim.planning.episodes import sample_episodes
    from neural_rmp.sim.planning.planner import Planner
    from neural_rmp.sim.spaces import registry
    from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams
    from neural_rmp.sim.world.world import World

    expert = Expert.from_config(compose("evaluate", []))

    def predictor(batch):
        return np.tile([0.5, 0.0], (len(batch["waypoint"]), 1))

    class HalfBroken(LearnedAgent):
        def predict(self, obs):  # cars 1 and 3 (the rollout's car index) get NaN
            out = super().predict(obs)
            out[np.asarray(obs.car_index) % 2 == 1] = np.nan
            return out

    space = registry()["home_h1"]
    planner = Planner(space.floorplan)
    episodes = sample_episodes(space.name, planner, 4, 0, expert.vehicle.radius + 0.05)
    with World.from_space(space) as world:
        laser = Laser(world, expert.vehicle.laser_mount, LaserParams())
        rollout = Rollout(world, planner, expert.vehicle, laser, RolloutParams(max_steps=15),
                          Camera(world, CameraParams(64, 64)))
        agent = HalfBroken(predictor, "controls", expert, laser.params.angles,
                           expert.vehicle.laser_mount)
        results = rollout.run(agent, episodes)
    assert results[1].steps == results[3].steps == 15  # guarded cars neither end nor move
    assert agent.guarded.tolist() == [0, 15, 0, 15]
    assert results[1].travelled == results[3].travelled == 0.0
    assert results[0].travelled > 0.05 and results[2].travelled > 0.05  # they accelerate


def test_evaluation_rows_count_guarded_steps(checkpoints, tmp_path, monkeypatch):
    from neural_rmp.eval import closed_loop

    def broken(self, obs):
        out = np.asarray(self.predictor({"image": obs.images, "waypoint": obs.waypoint,
                                          "local_velocity": obs.state.local_velocity,
                                          "yaw_rate": obs.state.yaw_rate,
                                          "steering": obs.state.steering}))
        out = out.copy()
        out[::2] = np.nan
        return out

    monkeypatch.setattr(LearnedAgent, "predict", broken)
    cfg = compose("evaluate", ["agent=controls", f"ckpt={checkpoints['controls']}",
                               "spaces=[home_h1]", "episodes=2", "rollout.max_steps=20",
                               "plot_episodes=0"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path)
    metrics = closed_loop.evaluate(cfg)
    rows = metrics["spaces"]["home_h1"]["rows"]
    # the first active car is row 0 of every batch: guarded on each of its steps
    assert rows[0]["guarded_steps"] == round(rows[0]["time_s"] / 0.1) > 0
    assert metrics["spaces"]["home_h1"]["guarded_steps"] == sum(r["guarded_steps"] for r in rows)
    assert metrics["mean"]["guarded_steps"] == metrics["spaces"]["home_h1"]["guarded_steps"]
