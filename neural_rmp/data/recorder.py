"""Records an expert rollout frame by frame and hands whole kept episodes to a shard writer."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.rollout import Observation
from neural_rmp.sim.planning.episodes import EpisodeSpec

FIELDS = ("images", "scan", "extra_obstacles", "extra_valid", "waypoint", "path_waypoint",
          "speed", "steering", "yaw_rate", "local_velocity", "pose", "controls", "planned")


class EpisodeRecorder:
    """A rollout observer: buffers each car's frames and, when its episode ends, passes the
    frames to ``keep(episode index, frames, outcome)`` unless the episode ended in one of
    ``drop_outcomes`` (expert data: collisions; DAgger keeps them) or is shorter than
    ``min_steps``.

    ``agent`` is the ExpertAgent that drives, or a DAgger mixture of learner and expert: its
    ``last`` expert inputs are what the labels need and ``last_controls`` the expert's command
    (stored as the ``controls`` label, whoever drove); where a planned manoeuvre drove
    (``planned``, from the rollout) the command that drove is stored instead, flagged.
    """

    def __init__(self, agent: ExpertAgent | Any, episodes: list[EpisodeSpec], min_steps: int,
                 drop_outcomes: tuple[str, ...],
                 keep: Callable[[int, dict[str, np.ndarray], str], None]) -> None:
        self.agent = agent
        self.episodes = episodes
        self.min_steps = min_steps
        self.drop_outcomes = tuple(drop_outcomes)
        self.keep = keep
        self.buffers: dict[int, dict[str, list]] = {}
        self.dropped: dict[str, int] = {}
        self.kept = 0

    def step(self, step: int, obs: Observation, controls: np.ndarray,
             planned: np.ndarray | None = None) -> None:
        inputs = self.agent.last
        if inputs is None or obs.images is None:
            raise RuntimeError("EpisodeRecorder needs an ExpertAgent that acted and a camera")
        beams = obs.ranges.shape[1]
        extra = inputs.obstacles[:, beams:]
        valid = (np.ones(extra.shape[:2], bool) if inputs.mask is None
                 else inputs.mask[:, beams:])
        s = obs.state
        values = {"images": obs.images, "scan": obs.ranges, "extra_obstacles": extra,
                  "extra_valid": valid, "waypoint": inputs.waypoint,
                  "path_waypoint": obs.waypoint, "speed": s.speed, "steering": s.steering,
                  "yaw_rate": s.yaw_rate, "local_velocity": s.local_velocity,
                  "pose": np.stack((s.x, s.y, s.theta), -1),
                  "controls": getattr(self.agent, "last_controls", None)}
        if values["controls"] is None:
            values["controls"] = controls
        values["planned"] = (np.zeros(len(obs.car_index), dtype=bool) if planned is None
                             else np.asarray(planned, dtype=bool))
        if values["planned"].any():
            values["controls"] = np.where(values["planned"][:, None], controls,
                                          values["controls"])
        for k, car in enumerate(obs.car_index):
            buffer = self.buffers.setdefault(int(car), {name: [] for name in FIELDS})
            for name in FIELDS:
                buffer[name].append(np.array(values[name][k], copy=True))

    def finish(self, episodes: np.ndarray, outcomes: list[str]) -> None:
        for car, outcome in zip(episodes, outcomes, strict=True):
            buffer = self.buffers.pop(int(car), None)
            frames = 0 if buffer is None else len(buffer["images"])
            if outcome in self.drop_outcomes:
                reason = outcome
            elif frames < self.min_steps:
                reason = "short"
            else:
                self.keep(int(car), {k: np.stack(v) for k, v in buffer.items()}, outcome)
                self.kept += 1
                continue
            self.dropped[reason] = self.dropped.get(reason, 0) + 1
