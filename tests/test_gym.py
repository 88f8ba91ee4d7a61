"""The gymnasium environments: check_env, the expert through the environment against
evaluate.py on the same episodes, the vector form against the single one, the RMP action
space against the controls it implies, the reward's bookkeeping, its pluggable terms and the
picture, and the simulator from plain arguments against the Hydra config."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from omegaconf import open_dict

import neural_rmp.gym
import neural_rmp.gym.parts
from neural_rmp.config import LABELLING_EXPERT, ConfigError, compose, config_dir
from neural_rmp.eval.closed_loop import evaluate, evaluation_episodes
from neural_rmp.gym import ENV_ID
from neural_rmp.gym.example import drive_episodes
from neural_rmp.gym.parts import build_parts, parts_from_config
from neural_rmp.gym.rewards import TERMS, Reward, register_term
from neural_rmp.rmp.packed import pack_rmp
from neural_rmp.scene import Scene
from neural_rmp.sim.spaces import resolve_spaces

LIGHT = ["scan", "odometry", "waypoint"]


# gymnasium recommends [-1, 1] action boxes; the controls action is in SI units
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized:UserWarning")
@pytest.mark.parametrize("action", ["controls", "rmp"])
def test_check_env_passes(action):
    env = gym.make(ENV_ID, map="home_01", action=action, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.close()


def test_the_expert_through_the_environment_matches_evaluate(tmp_path):
    episodes, seed = 12, 0
    outcomes = drive_episodes("home_h1", episodes, seed)
    assert outcomes["gymnasium"] == outcomes["rollout"]  # the same engine, episode by episode
    cfg = compose("evaluate", ["spaces=[home_h1]", f"episodes={episodes}", f"seed={seed}",
                               "plot_episodes=0"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path)
    reached = 100 * evaluate(cfg)["mean"]["reached"]
    through_env = 100 * outcomes["gymnasium"].count("reached") / episodes
    assert abs(through_env - reached) <= 2.0


def test_vector_env_drives_the_same_episodes_as_single_envs_and_autoresets():
    single = gym.make(ENV_ID, space="home_01", observations=LIGHT)
    nav = single.unwrapped.nav
    specs = nav.scene.episodes(3, 5, nav.min_path_length, nav.start_heading)
    policy = single.unwrapped.expert_policy()
    alone = []
    for spec in specs:
        obs, _ = single.reset(options={"episode": spec})
        done = False
        while not done:
            obs, _, terminated, truncated, info = single.step(policy(obs))
            done = terminated or truncated
        alone.append((info["outcome"], info["episode_steps"]))
    single.close()

    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        space="home_01", observations=LIGHT)
    assert envs.observation_space["scan"].shape == (3, 50)
    policy = envs.expert_policy()
    obs, _ = envs.reset(seed=0, options={"episodes": specs})
    first: dict[int, tuple[str, int]] = {}
    ended_at: dict[int, int] = {}
    for step in range(3000):
        obs, rewards, terminated, truncated, info = envs.step(policy(obs))
        for car in range(3):
            if car in ended_at and ended_at[car] == step - 1:  # next-step autoreset
                assert rewards[car] == 0 and info["episode_steps"][car] == 0
                assert not (terminated[car] or truncated[car])
            if (terminated[car] or truncated[car]) and car not in first:
                first[car] = (str(info["outcome"][car]), int(info["episode_steps"][car]))
                ended_at[car] = step
        if len(first) == 3 and step > max(ended_at.values()) + 1:
            break
    assert [first[c] for c in range(3)] == alone
    envs.close()


def test_rmp_action_of_the_experts_own_rmps_drives_as_its_controls():
    kwargs = {"space": "home_01", "observations": LIGHT}
    by_controls = gym.make(ENV_ID, **kwargs)
    by_rmps = gym.make(ENV_ID, action="rmp", **kwargs)
    nav = by_controls.unwrapped.nav
    [spec] = nav.scene.episodes(1, 11, nav.min_path_length, nav.start_heading)
    by_controls.reset(options={"episode": spec})
    by_rmps.reset(options={"episode": spec})
    expert = nav.expert
    for _ in range(40):
        seen = by_rmps.unwrapped.slots.last
        state = seen.state
        velocity = np.stack((state.speed, np.zeros_like(state.speed)), -1)
        out = expert.solve(state.steering, state.yaw_rate, velocity, seen.obstacles,
                           seen.waypoint)
        rmp_action = pack_rmp(out.accel, out.metric)[0].astype(np.float32)
        controls = expert.controls_from_rmps(out.accel, out.metric, state.steering,
                                             state.yaw_rate, velocity)[0][0]
        a = by_rmps.step(rmp_action)
        b = by_controls.step(controls.astype(np.float32))
        np.testing.assert_allclose(a[0]["odometry"], b[0]["odometry"], rtol=1e-4, atol=1e-5)
        if a[2] or a[3]:
            break
    by_controls.close()
    by_rmps.close()


def test_reward_is_progress_along_the_path_plus_the_end_bonus():
    weights = {"progress": 2.0, "step": -0.01, "collision": -7.0, "reached": 5.0}
    env = gym.make(ENV_ID, space="home_01", observations=LIGHT, reward=weights,
                   render_mode="rgb_array")
    obs, info = env.reset(seed=3)
    start_distance = info["distance_to_goal"]
    policy = env.unwrapped.expert_policy()
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        done = terminated or truncated
    bonus = {"reached": 5.0, "collision": -7.0}.get(info["outcome"], 0.0)
    expected = 2.0 * (start_distance - info["distance_to_goal"]) - 0.01 * steps + bonus
    assert total == pytest.approx(expected, rel=1e-6, abs=1e-6)
    assert info["outcome"] == "reached" and terminated
    picture = env.render()
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.std() > 10
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(policy(obs))
    env.close()


def test_plain_defaults_are_evaluate_s_labelling_expert_and_episodes_its_draw():
    cfg = compose("evaluate", [*LABELLING_EXPERT, "spaces=[home_h1]", "episodes=6", "seed=3"])
    hydra = build_parts(**parts_from_config(cfg))
    plain = build_parts()
    assert plain.expert.params == hydra.expert.params
    assert (plain.planner, plain.laser, plain.rollout) == (hydra.planner, hydra.laser,
                                                           hydra.rollout)
    for field in ("name", "wheelbase", "steering_limit", "laser_mount", "points",
                  "obstacle_mask", "goal_mask", "obstacle_gain", "head_index"):
        np.testing.assert_array_equal(getattr(plain.expert.vehicle, field),
                                      getattr(hydra.expert.vehicle, field))
    env = gym.make(ENV_ID, map="home_h1", observations=LIGHT, episodes=6, episode_seed=3)
    nav = env.unwrapped.nav
    [space] = resolve_spaces(["home_h1"])
    protocol = [spec for spec, _ in
                evaluation_episodes(cfg, space, Scene.from_config(cfg, space))]
    starts = [(e.start, e.goal) for e in nav.fixed_episodes]
    assert starts == [(e.start, e.goal) for e in protocol]
    seen = [env.reset()[1]["path_length"] for _ in range(7)]  # round again after the last
    assert seen == pytest.approx([e.path_length for e in protocol + protocol[:1]])
    env.close()


def test_parts_given_as_objects_need_no_config_and_drive_as_the_presets(monkeypatch):
    kwargs = parts_from_config(compose("evaluate", list(LABELLING_EXPERT)))
    [space] = resolve_spaces(["home_01"])
    by_name = gym.make(ENV_ID, map="home_01", observations=LIGHT)
    nav = by_name.unwrapped.nav
    [spec] = nav.scene.episodes(1, 4, nav.min_path_length, nav.start_heading)

    def no_compose(*_args, **_kwargs):
        raise AssertionError("composed a config")

    monkeypatch.setattr(neural_rmp.gym.parts, "compose", no_compose)
    by_object = gym.make(ENV_ID, map=space, observations=LIGHT, **kwargs)
    policies = [e.unwrapped.expert_policy() for e in (by_name, by_object)]
    obs = [e.reset(options={"episode": spec})[0] for e in (by_name, by_object)]
    for _ in range(60):
        steps = [e.step(p(o)) for e, p, o in zip((by_name, by_object), policies, obs,
                                                 strict=True)]
        obs = [s[0] for s in steps]
        for key in LIGHT:
            np.testing.assert_array_equal(obs[0][key], obs[1][key])
        if steps[0][2] or steps[0][3]:
            break
    with pytest.raises(ConfigError, match="expert must be"):
        gym.make(ENV_ID, map=space, expert=3.5, **{k: v for k, v in kwargs.items()
                                                   if k != "expert"})
    by_name.close()
    by_object.close()


def test_mappings_lie_over_the_preset_and_a_vehicle_file_is_read(tmp_path):
    env = gym.make(ENV_ID, map="home_01", observations=LIGHT,
                   expert={"brake_guard": 1.0}, rollout={"max_steps": 5},
                   camera={"width": 32, "height": 24})
    nav = env.unwrapped.nav
    default = build_parts()
    assert nav.scene.behaviour.brake_guard == 1.0
    assert replace(nav.scene.behaviour, brake_guard=None) == default.behaviour
    assert nav.expert.params == default.expert.params
    assert nav.camera_params.width == 32 and nav.camera_params.height == 24
    env.reset(seed=0)
    ends = [env.step(np.zeros(2, np.float32))[2:5] for _ in range(5)]
    assert [truncated for _, truncated, _ in ends] == [False] * 4 + [True]
    assert not ends[-1][0] and ends[-1][2]["outcome"] == "timeout"
    env.close()
    with pytest.raises(ConfigError, match="unknown keys brake_gard"):
        build_parts(expert={"brake_gard": 1.0})
    with pytest.raises(ConfigError, match="camera: unknown keys fov"):
        gym.make(ENV_ID, map="home_01", camera={"fov": 90})
    car = tmp_path / "my_car.yaml"
    car.write_text((config_dir() / "vehicle" / "rccar.yaml").read_text())
    parts = build_parts(vehicle=str(car))
    assert parts.expert.vehicle.name == "rccar"
    assert parts.expert.vehicle.wheelbase == build_parts(vehicle="rccar").expert.vehicle.wheelbase
    with pytest.raises(ConfigError, match="does not exist"):
        build_parts(vehicle=str(tmp_path / "none.yaml"))


def test_reward_terms_are_named_measures_and_pluggable():
    def speed(record):
        return record.observation.state.speed

    weights = {"progress": 1.0, "clearance": 0.5, "speed": (2.0, speed)}
    env = gym.make(ENV_ID, map="home_01", observations=LIGHT, reward=weights)
    policy = env.unwrapped.expert_policy()
    obs, info = env.reset(seed=2)
    distance = info["distance_to_goal"]
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        terms = info["reward_terms"]
        assert set(terms) == {"progress", "clearance", "speed", "collision", "reached"}
        assert terms["speed"] == pytest.approx(obs["odometry"][0], abs=1e-6)
        assert terms["clearance"] == pytest.approx(obs["scan"].min(), rel=1e-6)
        assert terms["progress"] == pytest.approx(distance - info["distance_to_goal"])
        distance = info["distance_to_goal"]
        total = (terms["progress"] + 0.5 * terms["clearance"] + 2.0 * terms["speed"]
                 - 10.0 * terms["collision"] + 10.0 * terms["reached"])
        assert reward == pytest.approx(total)
        if terminated or truncated:
            break
    env.close()
    with pytest.raises(ConfigError, match="reward term 'spead' is not one of"):
        Reward({"spead": 1.0})
    register_term("test_speed", speed)
    try:
        assert Reward({"test_speed": 3.0}).weights["test_speed"] == 3.0
        with pytest.raises(ConfigError, match="already registered"):
            register_term("test_speed", speed)
    finally:
        TERMS.pop("test_speed")
