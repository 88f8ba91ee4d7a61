"""``neural_rmp/Navigate-v0``: one car driving to a goal in one indoor space.

    import gymnasium as gym
    import neural_rmp.gym  # registers the environment
    env = gym.make("neural_rmp/Navigate-v0", space="home_01", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Observation (a dict; ``observations`` selects the keys): ``image`` the car's camera (H, W, 3)
uint8 RGB; ``scan`` the laser ranges (beams,) m; ``odometry`` [speed m/s, steering ψ rad, yaw
rate rad/s]; ``waypoint`` the planner's waypoint (2,) m in the robot frame (x forward, y left).

Action: ``action="controls"`` [forward acceleration v̇ m/s², steering rate ψ̇ rad/s] (clipped to
the box), or the name of a registered head (:mod:`neural_rmp.heads`), whose prediction is the
action and whose own solve turns it into [v̇, ψ̇]: ``action="rmp"`` is the expert's RMP action
space, per control point (P, 5) a desired acceleration (ẍ, ÿ) m/s² and its metric's upper
triangle (m11, m12, m22), with the expert config's extra RMPs combined in, pulled back and
solved exactly as the rmp head's prediction is; ``action="depth"`` a scan.

Reward: ``progress`` × the decrease of the distance to the goal along the planned path (m),
``step`` each step, ``collision`` on a collision, ``reached`` on reaching the goal. Terminated
on reached or collision; truncated when stuck (no progress for ``rollout.stuck_time``) or at
``rollout.max_steps``: the rollout's own end rules. ``render_mode="rgb_array"``: a top-down
picture of the map, the path, the goal, the laser end points and the car.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import ExitStack
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces as gspaces

from neural_rmp import heads
from neural_rmp.config import LABELLING_EXPERT, ConfigError, compose
from neural_rmp.gym.render import TopDown
from neural_rmp.gym.slots import CarSlots
from neural_rmp.rollout import Observation
from neural_rmp.scene import Scene
from neural_rmp.sim.episodes import EpisodeSpec
from neural_rmp.sim.sensors import CameraParams
from neural_rmp.sim.spaces import map_conditioning, resolve_spaces

OBSERVATIONS = ("image", "scan", "odometry", "waypoint")
COMMAND = "controls"  # the action that is the command itself; any other names a head
MAX_SPEED, MAX_YAW_RATE, MAX_WAYPOINT = 10.0, 50.0, 100.0  # m/s, rad/s, m: observation bounds
DEFAULT_REWARD = {"progress": 1.0, "step": 0.0, "collision": -10.0, "reached": 10.0}


def reward_weights(reward: dict[str, float] | None) -> dict[str, float]:
    """The reward's weights: the defaults with ``reward``'s entries replaced."""
    weights = dict(DEFAULT_REWARD)
    for key, value in (reward or {}).items():
        if key not in weights:
            raise ConfigError(f"reward key {key!r} is not one of {', '.join(weights)}")
        weights[key] = float(value)
    return weights


class Navigation:
    """What the single and the vector environment share: the space's scene, an open world
    with ``cars`` cars, the spaces of one car's observation and action, and the conversions."""

    def __init__(self, space: str, cars: int, overrides: Sequence[str],
                 observations: Sequence[str], action: str, camera: dict | None,
                 max_accel: float, start_heading: str, min_path_length: float) -> None:
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ConfigError(f"observations must be some of {', '.join(OBSERVATIONS)}; "
                              f"got {list(observations)}")
        if action != COMMAND and action not in heads.names():
            raise ConfigError(f"action must be one of {', '.join([COMMAND, *heads.names()])}; "
                              f"got {action!r}")
        cfg = compose("evaluate", [*LABELLING_EXPERT, *overrides])
        [where] = resolve_spaces([space], map_conditioning(cfg.get("map_conditioning")))
        self.scene = Scene.from_config(cfg, where, record=False)
        self.expert = self.scene.expert
        self.observations = tuple(observations)
        self.action = action
        self.camera_params = CameraParams(**(camera or {}))
        self.start_heading = start_heading
        self.min_path_length = float(min_path_length)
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

    def draw_episode(self, rng: np.random.Generator) -> EpisodeSpec:
        """A start/goal pair of the space from ``rng`` (the protocol's rules)."""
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

    def rewards(self, weights: dict[str, float], before: np.ndarray, after: np.ndarray,
                outcome: np.ndarray) -> np.ndarray:
        return (weights["progress"] * (before - after) + weights["step"]
                + weights["collision"] * (outcome == "collision")
                + weights["reached"] * (outcome == "reached"))

    def close(self) -> None:
        self._stack.close()


class NavigateEnv(gymnasium.Env):
    """One car, one space (see the module's docstring)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, space: str = "home_01", observations: Sequence[str] = OBSERVATIONS,
                 action: str = "controls", reward: dict[str, float] | None = None,
                 overrides: Sequence[str] = (), camera: dict | None = None,
                 max_accel: float = 10.0, start_heading: str = "uniform",
                 min_path_length: float = 3.0, render_mode: str | None = None) -> None:
        """``space``: a space name (conf/spaces.yaml) or a ROS map .yaml; ``overrides``: Hydra
        overrides of the evaluation config (vehicle, expert, planner, rollout, laser), on top of
        the expert that labels the training data (expert=default);
        ``camera``: CameraParams keys; ``max_accel`` m/s² bounds the controls action."""
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.nav = Navigation(space, 1, overrides, observations, action, camera, max_accel,
                              start_heading, min_path_length)
        self.weights = reward_weights(reward)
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
        """A new episode: ``options={"episode": EpisodeSpec}`` drives that one, else a start
        and goal drawn from the environment's generator."""
        super().reset(seed=seed)
        episode = (options or {}).get("episode") or self.nav.draw_episode(self.np_random)
        self.slots.start(0, episode)
        self._ended = False
        for policy in self._policies:
            policy.restart(0)
        obs = self.slots.observe("image" in self.nav.observations)
        return self.nav.observation(obs, 0), self._info("", episode)

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended: call reset()")
        before = self.slots.last
        controls = self.nav.controls(np.asarray(action)[None], before)
        result = self.slots.advance(controls)
        outcome = str(result.outcome[0])
        reward = float(self.nav.rewards(self.weights, result.distance_before,
                                        result.distance_after, result.outcome)[0])
        obs = self.slots.observe("image" in self.nav.observations)
        self._ended = bool(outcome)
        terminated = outcome in ("reached", "collision")
        truncated = outcome in ("stuck", "timeout")
        return (self.nav.observation(obs, 0), reward, terminated, truncated,
                self._info(outcome, self.slots.episodes[0]))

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
