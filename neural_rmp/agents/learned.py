"""Learned agents: a network's prediction turned into controls through the expert's own solver
(the three heads share one solver and one rollout, DESIGN.md §1).

- ``rmp``: predicted per-point RMPs (+ the expert config's extra RMPs, if any, added at run
  time) → the expert's pull-back and resolve → [v̇, ψ̇];
- ``depth``: the predicted scan → the expert (its obstacle points), waypoint from the planner;
- ``controls``: the prediction is the command (ψ̇ clipped to the limit).

``MixedAgent`` is DAgger's driver: per car and step the expert's command with probability β
(or when an obstacle is closer than ``takeover_distance``), the learner's otherwise; it keeps
the expert's inputs and command of every step for the labels.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.data.labels import unpack_rmp
from neural_rmp.models.network import NavigationNet
from neural_rmp.rmp.algebra import project_psd
from neural_rmp.rmp.expert import Expert
from neural_rmp.rollout import Observation
from neural_rmp.sim.sensors import beam_end_points

METRIC_MODES = ("raw", "psd")  # the rmp head's predicted metrics: as they are | PSD-projected


def controls_from_prediction(head: str, expert: Expert, predicted: np.ndarray,
                             steering: np.ndarray, yaw_rate: np.ndarray,
                             local_velocity: np.ndarray, waypoint: np.ndarray,
                             laser: tuple[np.ndarray, np.ndarray, np.ndarray],
                             metric: str = "raw") -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) from a head's prediction in label units (B, ...); robot frame
    odometry; ``laser`` = (cos, sin of the beam angles, mount (x, y) m) for the depth head.
    ``metric`` (rmp head): ``raw`` uses the predicted metrics as they are (the paper),
    ``psd`` projects each onto the positive semi-definite cone first.
    The one place where each head's output becomes a command (agents, export parity)."""
    if head == "rmp":
        accel, metrics = unpack_rmp(predicted)
        if metric == "psd":
            metrics = project_psd(metrics)
        accel, metrics = expert.add_extra_rmps(accel, metrics, yaw_rate, local_velocity,
                                               waypoint)
        return expert.controls_from_rmps(accel, metrics, steering, yaw_rate, local_velocity)[0]
    if head == "depth":
        cos, sin, mount = laser
        points = beam_end_points(np.clip(predicted, 0.0, None), cos, sin, mount)
        return expert.solve(steering, yaw_rate, local_velocity, points, waypoint).controls
    limit = expert.vehicle.steering_rate_limit
    controls = np.stack((predicted[:, 0], np.clip(predicted[:, 1], -limit, limit)), -1)
    return expert.limit_controls(controls, local_velocity[..., 0], yaw_rate)


class LearnedAgent:
    """A trained network driving; inference batched over the rollout's cars."""

    needs_images = True

    def __init__(self, net: NavigationNet | None, expert: Expert, laser_angles: np.ndarray,
                 laser_mount, device: str | torch.device = "cpu", predictor=None,
                 head: str | None = None, metric: str = "raw") -> None:
        """``net`` (torch), or ``predictor`` (a callable: numpy batch → predictions in label
        units, e.g. an exported ONNX model) with its ``head``; ``metric``: see
        :func:`controls_from_prediction`."""
        if (net is None) == (predictor is None):
            raise ValueError("give either net or predictor")
        self.net = None if net is None else net.eval()
        self.predictor = predictor
        self.head = net.head if net is not None else str(head)
        self.expert = expert
        self.device = torch.device(device)
        angles = np.asarray(laser_angles, dtype=float)
        self._cos, self._sin = np.cos(angles), np.sin(angles)
        self.mount = np.asarray(laser_mount, dtype=float)
        self.last_prediction: np.ndarray | None = None
        if metric not in METRIC_MODES:
            raise ValueError(f"metric must be one of {METRIC_MODES}, got {metric!r}")
        self.metric = metric

    def reset(self, cars: int) -> None:
        self.last_prediction = None
        if getattr(self, "escape", None) is not None:
            self.escape.reset(cars)

    def predict(self, obs: Observation) -> np.ndarray:
        """The network's prediction in label units, (B, *label_shape)."""
        s = obs.state
        if self.predictor is not None:
            out = np.asarray(self.predictor({
                "image": obs.images, "waypoint": obs.waypoint,
                "local_velocity": s.local_velocity, "yaw_rate": np.asarray(s.yaw_rate, float),
                "steering": np.asarray(s.steering, float)}), dtype=np.float64)
        else:
            batch = {"image": torch.from_numpy(np.ascontiguousarray(
                         obs.images.transpose(0, 3, 1, 2))),
                     "waypoint": torch.from_numpy(obs.waypoint),
                     "local_velocity": torch.from_numpy(s.local_velocity),
                     "yaw_rate": torch.from_numpy(np.asarray(s.yaw_rate, float)),
                     "steering": torch.from_numpy(np.asarray(s.steering, float))}
            with torch.inference_mode():
                batch = {k: v.to(self.device) for k, v in batch.items()}
                out = self.net.physical(self.net(batch)).double().cpu().numpy()
        if not np.all(np.isfinite(out)):
            raise FloatingPointError("the network predicted NaN or infinite values")
        return out

    def controls_from_prediction(self, obs: Observation, predicted: np.ndarray) -> np.ndarray:
        s = obs.state
        return controls_from_prediction(self.head, self.expert, predicted, s.steering,
                                        s.yaw_rate, s.local_velocity, obs.waypoint,
                                        (self._cos, self._sin, self.mount), self.metric)

    def use_escape(self, expert_agent: ExpertAgent) -> LearnedAgent:
        """Give the network the expert's deadlock escape: after standing still
        ``expert.escape_after`` s it is handed the escape waypoint (behind it, away from the
        waypoint) for ``escape_time`` s, as the expert was while its labels were recorded. The
        direction comes from the waypoint only (no laser)."""
        self.escape = expert_agent
        return self

    def act(self, obs: Observation) -> np.ndarray:
        escape = getattr(self, "escape", None)
        if escape is not None:
            obs = replace(obs, waypoint=escape.waypoints(obs, None))
        self.last_prediction = self.predict(obs)  # label units, for pictures and films
        return self.controls_from_prediction(obs, self.last_prediction)


class MixedAgent:
    """DAgger's per-step mixture of the expert (probability ``beta``) and the learner."""

    needs_images = True

    def __init__(self, learner: LearnedAgent, expert: ExpertAgent, beta: float,
                 rng: np.random.Generator, takeover_distance: float | None = None) -> None:
        self.learner, self.expert, self.beta = learner, expert, float(beta)
        self.rng = rng
        self.takeover_distance = takeover_distance
        self.learner_steps = 0
        self.expert_steps = 0

    def reset(self, cars: int) -> None:
        self.expert.reset(cars)
        self.learner.reset(cars)

    @property
    def last(self):
        return self.expert.last

    @property
    def last_controls(self) -> np.ndarray | None:
        return self.expert.last_controls

    def act(self, obs: Observation) -> np.ndarray:
        expert_controls = self.expert.act(obs)
        use_expert = self.rng.random(len(expert_controls)) < self.beta
        if self.takeover_distance is not None:
            use_expert |= obs.ranges.min(axis=1) < self.takeover_distance
        if use_expert.all():
            self.expert_steps += len(use_expert)
            return expert_controls
        learned = self.learner.act(obs)
        self.expert_steps += int(use_expert.sum())
        self.learner_steps += int((~use_expert).sum())
        return np.where(use_expert[:, None], expert_controls, learned)
