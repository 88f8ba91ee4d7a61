"""The gymnasium environments: check_env, the expert through the environment against
evaluate.py on the same episodes, the vector form against the single one, the RMP action
space against the controls it implies, the reward's bookkeeping and the picture."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from omegaconf import open_dict

import neural_rmp.gym  # noqa: F401
from neural_rmp.config import compose
from neural_rmp.eval.closed_loop import evaluate
from neural_rmp.gym import ENV_ID
from neural_rmp.gym.example import drive_episodes
from neural_rmp.rmp.packed import pack_rmp

LIGHT = ["scan", "odometry", "waypoint"]


# gymnasium recommends [-1, 1] action boxes; the controls action is in SI units
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized:UserWarning")
@pytest.mark.parametrize("action", ["controls", "rmp"])
def test_check_env_passes(action):
    env = gym.make(ENV_ID, space="home_01", action=action, render_mode="rgb_array")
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
