"""The expert as the policy of ``neural_rmp/Navigate-v0``, on the episodes ``evaluate.py``
draws for the same space and seed, beside the rollout engine's own run of them:

    python -m neural_rmp.gym.example --space home_h1 --episodes 50 --seed 0

prints both reached rates (they agree: the environment steps the same engine).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
from tqdm import tqdm

import neural_rmp.gym  # noqa: F401  (registers the environment)
from neural_rmp.gym import ENV_ID


def drive_episodes(space: str, episodes: int, seed: int) -> dict[str, list[str]]:
    """Outcomes of the expert on ``episodes`` episodes of ``space`` (evaluate.py's draw for
    ``seed``): through the gymnasium environment, and by the rollout engine directly."""
    env = gym.make(ENV_ID, map=space, observations=["scan", "odometry", "waypoint"],
                   episodes=episodes, episode_seed=seed)
    nav = env.unwrapped.nav
    specs = nav.fixed_episodes
    policy = env.unwrapped.expert_policy()
    through_env = []
    for _ in tqdm(specs, desc=f"{space} (gymnasium)", unit="episode"):
        obs, info = env.reset()
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                through_env.append(info["outcome"])
                break
    env.close()
    with nav.scene.open() as world:
        direct = [r.outcome for r in world.rollout.run(world.expert_agent(), specs)]
    return {"gymnasium": through_env, "rollout": direct}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--space", default="home_h1")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    outcomes = drive_episodes(args.space, args.episodes, args.seed)
    for name, values in outcomes.items():
        reached = 100.0 * values.count("reached") / len(values)
        print(f"{name:<10} reached {reached:5.1f} % of {len(values)} episodes")
    same = sum(a == b for a, b in zip(*outcomes.values(), strict=True))
    print(f"same outcome in {same} of {args.episodes} episodes")


if __name__ == "__main__":
    main()
