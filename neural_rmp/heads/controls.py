"""The controls head: the expert's command [v̇ m/s², ψ̇ rad/s] (2,) predicted directly; the
prediction is the command (ψ̇ clipped to the steering-rate limit, then the vehicle's limits)."""

from __future__ import annotations

import numpy as np

from neural_rmp.heads.spec import CommandInputs, Component, HeadSpec, LabelInputs

COMPONENTS = (Component("accel", 0, 1), Component("steering_rate", 1, 2))


def label_shape(points: int, beams: int) -> tuple[int, ...]:
    return (2,)


def branch_sizes(points: int, beams: int) -> tuple[int, int]:
    return 1, 1


def label(inputs: LabelInputs) -> np.ndarray:
    return inputs.decision.controls


def command(inputs: CommandInputs, predicted: np.ndarray) -> np.ndarray:
    limit = inputs.expert.vehicle.steering_rate_limit
    controls = np.stack((predicted[:, 0], np.clip(predicted[:, 1], -limit, limit)), -1)
    return inputs.expert.limit_controls(controls, inputs.local_velocity[..., 0], inputs.yaw_rate)


CONTROLS = HeadSpec(
    name="controls", agent="controls", label_shape=label_shape, branch_sizes=branch_sizes,
    make_label=label, command=command, components=COMPONENTS, figure="bars",
    fit_names=("accel", "steering_rate"), description="the command itself")
