"""Learned agents: a network's prediction turned into controls through its head's solve
(:func:`neural_rmp.heads.solve`; every head shares the expert's solver and one rollout).

The network is any *predictor*: a callable from a numpy batch (``image`` (B, H, W, 3) uint8 and
the odometry inputs, robot frame) to predictions in label units — a torch network
(:class:`neural_rmp.models.predictor.TorchPredictor`) or an exported file
(:class:`neural_rmp.runtime.predictors.OnnxPredictor`).

With ``brake_guard`` (m/s²) the command's forward speed is capped at what that deceleration
sheds within the free distance ahead in the laser scan, as ``expert.brake_guard`` caps the
expert's (:func:`neural_rmp.rmp.brake_guard.brake_guard_controls`): the car's own sensor, not
the map. With ``obstacle_rmps`` w a per-point RMP head's prediction is combined with the
expert's obstacle RMPs of the points the car senses, scaled by w, before the solve
(:func:`neural_rmp.heads.rmp.with_sensed_obstacles`): the laser's end points, and with a
``sensor`` expert agent the points it adds (``expert.rear_sensing=map``: the blind sector cast
on the map the car plans on).

A prediction (or the command solved from it) that holds a NaN or infinite value is not used:
that car gets the safe command (:mod:`neural_rmp.agents.failsafe`: brake toward rest, steering
held) for the step, and ``guarded`` counts such steps per episode.

``MixedAgent`` is DAgger's driver: per car and step the expert's command with probability β
(or when an obstacle is closer than ``takeover_distance``), the learner's otherwise; it keeps
the expert's inputs and command of every step for the labels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from neural_rmp import heads
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.agents.failsafe import BRAKE_DECEL, brake_controls, untrusted_rows
from neural_rmp.rmp.brake_guard import brake_guard_controls
from neural_rmp.rmp.expert import Expert
from neural_rmp.rollout import Observation

Predictor = Callable[[dict[str, np.ndarray]], np.ndarray]


class LearnedAgent:
    """A trained network driving; inference batched over the rollout's cars."""

    needs_images = True

    def __init__(self, predictor: Predictor, head: heads.HeadSpec | str, expert: Expert,
                 laser_angles: np.ndarray, laser_mount, metric: str = "raw", dt: float = 0.1,
                 brake_decel: float = BRAKE_DECEL, escape: ExpertAgent | None = None,
                 brake_guard: float | None = None, obstacle_rmps: float | None = None,
                 sensor: ExpertAgent | None = None) -> None:
        """``predictor``: numpy batch → predictions of ``head`` (a spec or a registered name)
        in label units; ``laser_angles`` (beams,) rad and ``laser_mount`` (x, y) m: a range
        head's bearings; ``metric``: see :class:`neural_rmp.heads.CommandInputs`; ``dt`` s and
        ``brake_decel`` m/s²: the safe command of a guarded step; ``escape``: the expert agent
        whose deadlock escape the network is given: after standing still
        ``expert.escape_after`` s it is handed the escape waypoint (behind it, away from the
        waypoint) for ``escape_time`` s, as the expert was while its labels were recorded (the
        direction from the waypoint only, no laser); None: the paper's protocol;
        ``brake_guard`` m/s²: the forward speed capped by the scan ahead (None: off);
        ``obstacle_rmps`` w > 0: the sensed obstacles' RMPs combined with the prediction at
        weight w (None: off; heads that ``combines_obstacles``); ``sensor``: the expert agent
        whose obstacle points they are (None: the laser's end points)."""
        self.predictor = predictor
        self.spec = head if isinstance(head, heads.HeadSpec) else heads.get(head)
        self.head = self.spec.name
        self.expert = expert
        angles = np.asarray(laser_angles, dtype=float)
        self._cos, self._sin = np.cos(angles), np.sin(angles)
        self.mount = np.asarray(laser_mount, dtype=float)
        self.last_prediction: np.ndarray | None = None
        if metric not in heads.METRIC_MODES:
            raise ValueError(f"metric must be one of {heads.METRIC_MODES}, got {metric!r}")
        self.metric = metric
        self.dt, self.brake_decel = float(dt), float(brake_decel)
        self.guarded = np.zeros(0, dtype=int)  # per episode: steps given the safe command
        self.escape = escape
        if brake_guard is not None and not brake_guard > 0.0:
            raise ValueError(f"brake_guard must be a deceleration > 0 m/s², got {brake_guard!r}")
        self.brake_guard = None if brake_guard is None else float(brake_guard)
        self.obstacle_rmps = heads.check_obstacle_weight(self.spec, obstacle_rmps)
        self.sensor = sensor

    def reset(self, cars: int) -> None:
        self.last_prediction = None
        self.guarded = np.zeros(cars, dtype=int)
        for helper in (self.escape, self.sensor):
            if helper is not None:
                helper.reset(cars)

    def predict(self, obs: Observation) -> np.ndarray:
        """The network's prediction in label units, (B, *label_shape) (unchecked)."""
        s = obs.state
        return np.asarray(self.predictor({
            "image": obs.images, "waypoint": obs.waypoint,
            "local_velocity": s.local_velocity, "yaw_rate": np.asarray(s.yaw_rate, float),
            "steering": np.asarray(s.steering, float)}), dtype=np.float64)

    def controls_from_prediction(self, obs: Observation, predicted: np.ndarray) -> np.ndarray:
        s = obs.state
        obstacles, mask, weight = None, None, 0.0
        if self.obstacle_rmps is not None:
            weight = self.obstacle_rmps
            obstacles, mask = (self.sensor.obstacles(obs) if self.sensor is not None
                               else (obs.obstacles, None))
        return heads.solve(self.spec, self.expert, predicted, s.steering, s.yaw_rate,
                           s.local_velocity, obs.waypoint, (self._cos, self._sin, self.mount),
                           self.metric, obstacles, mask, weight)

    def act(self, obs: Observation) -> np.ndarray:
        if self.escape is not None:
            obs = replace(obs, waypoint=self.escape.waypoints(obs, None))
        predicted = self.predict(obs)
        self.last_prediction = predicted  # label units, for pictures and films
        bad = untrusted_rows(predicted)
        if bad.any():  # the solve sees zeros there; those cars get the safe command below
            predicted = np.where(bad.reshape((-1,) + (1,) * (predicted.ndim - 1)), 0.0,
                                 predicted)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            controls = np.array(self.controls_from_prediction(obs, predicted), dtype=float)
        bad |= untrusted_rows(controls)
        if self.brake_guard is not None:
            v = self.expert.vehicle
            controls = brake_guard_controls(controls, obs.state.speed, obs.obstacles, None,
                                            v.front, v.half_width, self.brake_guard, self.dt)
        if bad.any():
            controls[bad] = brake_controls(np.asarray(obs.state.speed, float)[bad], self.dt,
                                           self.brake_decel)
            if self.guarded.size:
                np.add.at(self.guarded, obs.car_index[bad], 1)
        return controls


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
