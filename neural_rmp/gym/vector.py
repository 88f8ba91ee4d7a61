"""``neural_rmp/Navigate-v0`` vectorised over the batched rollout engine: ``num_envs`` cars in
one world (they do not see or touch each other), one batched laser, planner and camera call per
step. Observations, actions and rewards are the single environment's, stacked; an ended car
starts a new episode on the next step (gymnasium's next-step autoreset)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from neural_rmp.gym.env import OBSERVATIONS, ExpertPolicy, Navigation, reward_weights


class NavigateVectorEnv(VectorEnv):
    """``num_envs`` cars of :class:`neural_rmp.gym.env.NavigateEnv` side by side."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"],
                                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, space: str = "home_01",
                 observations: Sequence[str] = OBSERVATIONS, action: str = "controls",
                 reward: dict[str, float] | None = None, overrides: Sequence[str] = (),
                 camera: dict | None = None, max_accel: float = 10.0,
                 start_heading: str = "uniform", min_path_length: float = 3.0,
                 render_mode: str | None = None) -> None:
        self.num_envs = int(num_envs)
        self.nav = Navigation(space, self.num_envs, overrides, observations, action, camera,
                              max_accel, start_heading, min_path_length)
        self.weights = reward_weights(reward)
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
            episode = episodes[k] if episodes else self.nav.draw_episode(self.np_random)
            self.slots.start(int(car), episode)
        for policy in self._policies:
            policy.restart(cars)

    def _observations(self):
        obs = self.slots.observe("image" in self.nav.observations)
        items = [self.nav.observation(obs, i) for i in range(self.num_envs)]
        out = create_empty_array(self.single_observation_space, self.num_envs)
        return concatenate(self.single_observation_space, items, out)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """New episodes in every car; ``options={"episodes": [EpisodeSpec] * num_envs}``
        drives those."""
        super().reset(seed=seed)
        self._start(np.arange(self.num_envs), (options or {}).get("episodes"))
        self._restart[:] = False
        return self._observations(), self._infos(np.array([""] * self.num_envs, object))

    def step(self, actions):
        if self._restart.any():  # next-step autoreset: these cars start new episodes
            self._start(np.flatnonzero(self._restart), None)
        restarted = self._restart.copy()
        controls = self.nav.controls(actions, self.slots.last)
        result = self.slots.advance(controls, hold=restarted)  # a reset step does not move
        rewards = self.nav.rewards(self.weights, result.distance_before,
                                   result.distance_after, result.outcome)
        rewards[restarted] = 0.0
        outcome = result.outcome
        terminated = np.isin(outcome, ("reached", "collision"))
        truncated = np.isin(outcome, ("stuck", "timeout"))
        self._restart = terminated | truncated
        return (self._observations(), rewards.astype(np.float64), terminated, truncated,
                self._infos(outcome))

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
