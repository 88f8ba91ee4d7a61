"""``neural_rmp/Navigate-v0``: one car driving to a goal in one indoor space.

    import gymnasium as gym
    import neural_rmp.gym  # registers the environment
    env = gym.make("neural_rmp/Navigate-v0", map="home_01", vehicle="minirccar",
                   camera={"width": 64, "height": 64}, episodes=200, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Construction (plain arguments, all with defaults; :class:`Navigation`): ``map`` a space name
(conf/spaces.yaml) or a ROS map .yaml path; ``vehicle``, ``expert``, ``planner``, ``laser``,
``rollout`` each an object, a mapping of keys over the default or a preset name (``behaviour``:
the expert agent's :class:`ExpertBehaviour`, else read with the expert's preset or mapping)
(:mod:`neural_rmp.gym.parts`; ``parts_from_config(cfg)`` fills them from a Hydra config);
``camera`` CameraParams or its keys; ``episodes`` None (each reset draws a start and goal from
the environment's generator), a count (the evaluation protocol's pairs of the space for
``episode_seed``, as ``evaluate.py`` draws them on a space of its own, walked in order and
round again) or a list of :class:`EpisodeSpec`.

Observation (a dict; ``observations`` selects the keys): ``image`` the car's camera (H, W, 3)
uint8 RGB; ``scan`` the laser ranges (beams,) m; ``odometry`` [speed m/s, steering ψ rad, yaw
rate rad/s]; ``waypoint`` the planner's waypoint (2,) m in the robot frame (x forward, y left).

Action: ``action="controls"`` [forward acceleration v̇ m/s², steering rate ψ̇ rad/s] (clipped to
the box), or the name of a registered head (:mod:`neural_rmp.heads`), whose prediction is the
action and whose own solve turns it into [v̇, ψ̇]: ``action="rmp"`` is the expert's RMP action
space, per control point (P, 5) a desired acceleration (ẍ, ÿ) m/s² and its metric's upper
triangle (m11, m12, m22), with the expert's extra RMPs combined in, pulled back and solved
exactly as the rmp head's prediction is; ``action="depth"`` a scan.

Reward: a weighted sum of named terms (:mod:`neural_rmp.gym.rewards`; by default ``progress``
× the decrease of the distance to the goal along the planned path (m), ``collision`` and
``reached`` on those ends), each step's terms in ``info["reward_terms"]``. Terminated on reached
or collision; truncated when stuck (no progress for ``rollout.stuck_time``) or at
``rollout.max_steps``: the rollout's own end rules. ``render_mode="rgb_array"``: a top-down
picture of the map, the path, the goal, the laser end points and the car.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces as gspaces

from neural_rmp import heads
from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.config import ConfigError
from neural_rmp.gym.parts import build_parts, camera_params
from neural_rmp.gym.render import TopDown
from neural_rmp.gym.rewards import Reward, StepRecord
from neural_rmp.gym.slots import CarSlots, StepOutcome
from neural_rmp.rollout import Observation
from neural_rmp.scene import Scene
from neural_rmp.sim.planning.episodes import EpisodeSpec
from neural_rmp.sim.spaces import Space, resolve_spaces
from neural_rmp.sim.world.sensors import CameraParams

OBSERVATIONS = ("image", "scan", "odometry", "waypoint")
COMMAND = "controls"  # the action that is the command itself; any other names a head
MAX_SPEED, MAX_YAW_RATE, MAX_WAYPOINT = 10.0, 50.0, 100.0  # m/s, rad/s, m: observation bounds


class Navigation:
    """What the single and the vector environment share: the space's scene, an open world
    with ``cars`` cars, the spaces of one car's observation and action, the episodes and the
    conversions. Every argument but ``cars`` is an environment's keyword (module docstring);
    ``space`` is another name for ``map``."""

    def __init__(self, cars: int = 1, map: str | Space = "home_01", vehicle: Any = None,
                 expert: Any = None, planner: Any = None, laser: Any = None,
                 rollout: Any = None, behaviour: ExpertBehaviour | None = None,
                 camera: CameraParams | Mapping | None = None,
                 episodes: int | Sequence[EpisodeSpec] | None = None, episode_seed: int = 0,
                 observations: Sequence[str] = OBSERVATIONS, action: str = COMMAND,
                 max_accel: float = 10.0, start_heading: str = "uniform",
                 min_path_length: float = 3.0, space: str | Space | None = None) -> None:
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ConfigError(f"observations must be some of {', '.join(OBSERVATIONS)}; "
                              f"got {list(observations)}")
        if action != COMMAND and action not in heads.names():
            raise ConfigError(f"action must be one of {', '.join([COMMAND, *heads.names()])}; "
                              f"got {action!r}")
        where = space if space is not None else map
        if not isinstance(where, Space):
            [where] = resolve_spaces([str(where)])
        parts = build_parts(vehicle, expert, planner, laser, rollout, behaviour)
        self.scene = Scene.build(where, parts.expert, parts.planner, parts.laser, parts.rollout,
                                 parts.behaviour)
        self.expert = self.scene.expert
        self.observations = tuple(observations)
        self.action = action
        self.camera_params = camera_params(camera)
        self.start_heading = start_heading
        self.min_path_length = float(min_path_length)
        self.fixed_episodes = self._episodes(episodes, int(episode_seed))
        self._next_episode = 0
        self._stack = ExitStack()
        camera_needed = "image" in self.observations
        self.world = self._stack.enter_context(
            self.scene.open(camera=self.camera_params if camera_needed else None))
        self.slots = CarSlots(self.world.rollout, cars)
        self.dt = self.world.rollout.params.dt
        vehicle = self.expert.vehicle
        laser = self.scene.laser_params
        cam = self.camera_params
        odometry = np.array([MAX_SPEED, vehicle.steering_limit, MAX_YAW_RATE], np.float32)
        far = np.full(2, MAX_WAYPOINT, np.float32)
        boxes = {"image": gspaces.Box(0, 255, cam.image_shape, np.uint8),
                 "scan": gspaces.Box(0.0, laser.max_range, (laser.beams,), np.float32),
                 "odometry": gspaces.Box(-odometry, odometry),
                 "waypoint": gspaces.Box(-far, far)}
        self.observation_space = gspaces.Dict({k: boxes[k] for k in self.observations})
        rate = vehicle.steering_rate_limit
        self.head = None if action == COMMAND else heads.get(action)
        if self.head is None:
            self.action_space = gspaces.Box(np.array([-max_accel, -rate], np.float32),
                                            np.array([max_accel, rate], np.float32))
        else:
            angles = (laser.angles_with_blind_sector(self.expert.params.rear_beams)
                      if self.head.rear_beams else laser.angles)
            self.head_laser = (np.cos(angles), np.sin(angles),
                               np.asarray(vehicle.laser_mount, float))
            shape = self.head.label_shape(vehicle.num_points, len(angles))
            high = (np.tile(np.array([1e3, 1e3, 1e6, 1e6, 1e6], np.float32),
                            (vehicle.num_points, 1)) if self.head.point_rmps
                    else np.full(shape, 1e6, np.float32))
            self.action_space = gspaces.Box(-high, high)
        self.topdown = TopDown(where.floorplan, vehicle)

    def _episodes(self, episodes: int | Sequence[EpisodeSpec] | None, seed: int
                  ) -> list[EpisodeSpec] | None:
        if episodes is None:
            return None
        if isinstance(episodes, (int, np.integer)) and not isinstance(episodes, bool):
            if episodes < 1:
                raise ConfigError(f"episodes must be at least 1, got {episodes}")
            return self.scene.episodes(int(episodes), seed, self.min_path_length,
                                       self.start_heading)
        listed = list(episodes)
        if not listed or not all(isinstance(e, EpisodeSpec) for e in listed):
            raise ConfigError("episodes must be None, a count or a non-empty list of "
                              "EpisodeSpec")
        return listed

    def next_episode(self, rng: np.random.Generator) -> EpisodeSpec:
        """The next of the fixed episodes (round again after the last), or a start/goal pair
        of the space drawn from ``rng`` (the protocol's rules)."""
        if self.fixed_episodes is not None:
            episode = self.fixed_episodes[self._next_episode % len(self.fixed_episodes)]
            self._next_episode += 1
            return episode
        seed = int(rng.integers(2**31 - 1))
        return self.scene.episodes(1, seed, self.min_path_length, self.start_heading)[0]

    def observation(self, obs: Observation, car: int) -> dict[str, np.ndarray]:
        """Car ``car``'s observation dict from the rollout's observation of all cars."""
        state = obs.state
        values = {"scan": lambda: obs.ranges[car],
                  "odometry": lambda: np.array([state.speed[car], state.steering[car],
                                                state.yaw_rate[car]]),
                  "waypoint": lambda: obs.waypoint[car],
                  "image": lambda: obs.images[car]}
        out = {}
        for key in self.observations:
            space = self.observation_space[key]
            value = np.asarray(values[key](), dtype=space.dtype)
            out[key] = value if key == "image" else np.clip(value, space.low, space.high)
        return out

    def controls(self, actions: np.ndarray, obs: Observation) -> np.ndarray:
        """[v̇, ψ̇] (B, 2) for all cars from their actions (B, ...) in this action space."""
        actions = np.clip(np.asarray(actions, dtype=float), self.action_space.low,
                          self.action_space.high)
        if self.head is None:
            return actions
        state = obs.state
        velocity = np.stack((state.speed, np.zeros_like(state.speed)), -1)
        return heads.solve(self.head, self.expert, actions, state.steering, state.yaw_rate,
                           velocity, obs.waypoint, self.head_laser)

    def step(self, actions: np.ndarray, reward: Reward, hold: np.ndarray | None = None
             ) -> tuple[StepOutcome, Observation, np.ndarray, dict[str, np.ndarray]]:
        """Step every running car by its action: the slots' outcome, what the cars sense
        after, their rewards (B,) and each reward term's values."""
        controls = self.controls(actions, self.slots.last)
        result = self.slots.advance(controls, hold=hold)
        obs = self.slots.observe("image" in self.observations)
        rewards, terms = reward(StepRecord(result.distance_before, result.distance_after,
                                           result.outcome, controls, obs))
        return result, obs, rewards, terms

    def close(self) -> None:
        self._stack.close()


class NavigateEnv(gymnasium.Env):
    """One car, one space (see the module's docstring)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, reward: Mapping[str, Any] | None = None,
                 render_mode: str | None = None, **options: Any) -> None:
        """``reward``: term weights (:mod:`neural_rmp.gym.rewards`); ``options``: the
        keywords of :class:`Navigation` (``map``, ``vehicle``, ``expert``, ``planner``,
        ``laser``, ``rollout``, ``camera``, ``episodes``, ``episode_seed``, ``observations``,
        ``action``, ``max_accel`` m/s² bounding the controls action, ``start_heading``,
        ``min_path_length`` m)."""
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.reward = Reward(reward)
        self.nav = Navigation(1, **options)
        self.observation_space = self.nav.observation_space
        self.action_space = self.nav.action_space
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.nav.dt)}
        self._ended = True
        self._policies: list[ExpertPolicy] = []

    @property
    def slots(self) -> CarSlots:
        return self.nav.slots

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new episode: ``options={"episode": EpisodeSpec}`` drives that one, else the next
        of the environment's episodes (or one drawn from its generator)."""
        super().reset(seed=seed)
        episode = (options or {}).get("episode") or self.nav.next_episode(self.np_random)
        self.slots.start(0, episode)
        self._ended = False
        for policy in self._policies:
            policy.restart(0)
        obs = self.slots.observe("image" in self.nav.observations)
        return self.nav.observation(obs, 0), {**self._info("", episode), "reward_terms": {}}

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended: call reset()")
        result, obs, rewards, terms = self.nav.step(np.asarray(action)[None], self.reward)
        outcome = str(result.outcome[0])
        self._ended = bool(outcome)
        terminated = outcome in ("reached", "collision")
        truncated = outcome in ("stuck", "timeout")
        info = {**self._info(outcome, self.slots.episodes[0]),
                "reward_terms": {k: float(v[0]) for k, v in terms.items()}}
        return self.nav.observation(obs, 0), float(rewards[0]), terminated, truncated, info

    def _info(self, outcome: str, episode: EpisodeSpec) -> dict[str, Any]:
        return {"outcome": outcome, "episode_steps": int(self.slots.steps[0]),
                "distance_to_goal": float(self.slots.distance_to_goal()[0]),
                "path_length": float(episode.path_length)}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.nav.topdown.draw(self.slots, self.slots.last)

    def expert_policy(self):
        """The expert as a policy of this environment: ``policy(obs) -> action`` (controls
        action only). It reads the simulator's laser end points (and, with
        ``expert.rear_sensing=map``, the map), not only the observation dict."""
        policy = ExpertPolicy(self.nav)
        self._policies.append(policy)
        return policy

    def close(self) -> None:
        self.nav.close()


class ExpertPolicy:
    """The expert driving the environment's cars (all slots at once for the vector env)."""

    def __init__(self, nav: Navigation) -> None:
        if nav.action != COMMAND:
            raise ConfigError("the expert policy gives controls: make the environment with "
                              "action='controls'")
        self.nav = nav
        self.agent = nav.world.expert_agent()
        self.agent.reset(nav.slots.n)

    def restart(self, cars) -> None:
        """New episodes in ``cars``: forget their escape and memory state."""
        self.agent.reset_cars(np.atleast_1d(cars))

    def __call__(self, _obs=None) -> np.ndarray:
        controls = self.agent.act(self.nav.slots.last).astype(np.float32)
        return controls[0] if self.nav.slots.n == 1 else controls
