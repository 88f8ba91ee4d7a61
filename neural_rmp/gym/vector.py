"""``neural_rmp/Navigate-v0`` vectorised over the batched rollout engine: ``num_envs`` cars in
one world (they do not see or touch each other), one batched laser, planner and camera call per
step. Observations, actions and rewards are the single environment's, stacked; an ended car
starts a new episode on the next step (gymnasium's next-step autoreset)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from neural_rmp.gym.env import ExpertPolicy, Navigation
from neural_rmp.gym.rewards import Reward


class NavigateVectorEnv(VectorEnv):
    """``num_envs`` cars of :class:`neural_rmp.gym.env.NavigateEnv` side by side."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"],
                                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, reward: Mapping[str, Any] | None = None,
                 render_mode: str | None = None, **options: Any) -> None:
        """``options``: the single environment's keywords (:class:`Navigation`); with fixed
        ``episodes`` the cars take them in turn as they start."""
        self.num_envs = int(num_envs)
        self.nav = Navigation(self.num_envs, **options)
        self.reward = Reward(reward)
        self.single_observation_space = self.nav.observation_space
        self.single_action_space = self.nav.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._restart = np.zeros(self.num_envs, dtype=bool)
        self._policies: list[ExpertPolicy] = []

    @property
    def slots(self):
        return self.nav.slots

    def _start(self, cars: np.ndarray, episodes: list | None) -> None:
        for k, car in enumerate(cars):
            episode = episodes[k] if episodes else self.nav.next_episode(self.np_random)
            self.slots.start(int(car), episode)
        for policy in self._policies:
            policy.restart(cars)

    def _observations(self, obs):
        items = [self.nav.observation(obs, i) for i in range(self.num_envs)]
        out = create_empty_array(self.single_observation_space, self.num_envs)
        return concatenate(self.single_observation_space, items, out)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """New episodes in every car; ``options={"episodes": [EpisodeSpec] * num_envs}``
        drives those."""
        super().reset(seed=seed)
        self._start(np.arange(self.num_envs), (options or {}).get("episodes"))
        self._restart[:] = False
        obs = self.slots.observe("image" in self.nav.observations)
        return self._observations(obs), self._infos(np.array([""] * self.num_envs, object))

    def step(self, actions):
        if self._restart.any():  # next-step autoreset: these cars start new episodes
            self._start(np.flatnonzero(self._restart), None)
        restarted = self._restart.copy()
        result, obs, rewards, terms = self.nav.step(actions, self.reward, hold=restarted)
        rewards[restarted] = 0.0  # a reset step does not move
        outcome = result.outcome
        terminated = np.isin(outcome, ("reached", "collision"))
        truncated = np.isin(outcome, ("stuck", "timeout"))
        self._restart = terminated | truncated
        info = self._infos(outcome)
        info["reward_terms"] = {k: np.where(restarted, 0.0, v) for k, v in terms.items()}
        return self._observations(obs), rewards.astype(np.float64), terminated, truncated, info

    def _infos(self, outcome: np.ndarray) -> dict[str, Any]:
        return {"outcome": outcome.astype(str), "episode_steps": self.slots.steps.copy(),
                "distance_to_goal": self.slots.distance_to_goal()}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.nav.topdown.draw(self.slots, self.slots.last)

    def expert_policy(self) -> ExpertPolicy:
        """The expert driving all cars: ``policy(obs) -> actions`` (num_envs, 2)."""
        policy = ExpertPolicy(self.nav)
        self._policies.append(policy)
        return policy

    def close_extras(self, **kwargs) -> None:
        self.nav.close()
