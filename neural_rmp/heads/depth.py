"""The depth heads: the laser's scan (``depth``, the paper's head, (beams,) m) or the scan
followed by the ranges of the labelling expert's rear beams (``depth_all``: the full circle at
the laser's spacing, the beams an expert with ``rear_sensing=map`` casts into the laser's blind
sector). The predicted ranges become obstacle points for the expert, which decides with the
waypoint from the planner.
"""

from __future__ import annotations

import numpy as np

from neural_rmp.geometry2d import beam_end_points
from neural_rmp.heads.spec import CommandInputs, Component, HeadSpec, LabelInputs

COMPONENTS = (Component("depth", 0, None),)


def label_shape(points: int, beams: int) -> tuple[int, ...]:
    return (beams,)


def branch_sizes(points: int, beams: int) -> tuple[int, int]:
    return beams - beams // 2, beams // 2


def scan_label(inputs: LabelInputs) -> np.ndarray:
    return np.array(inputs.batch["scan"], copy=True)


def full_circle_label(inputs: LabelInputs) -> np.ndarray:
    """The scan (B, beams) then the K rear beams' ranges (m from the laser mount), stored as the
    recording expert's first K extra obstacle points."""
    b = inputs.batch
    rear = b["extra_obstacles"][:, :inputs.rear_beams] - inputs.mount
    return np.concatenate((b["scan"], np.hypot(rear[..., 0], rear[..., 1])), 1)


def command(inputs: CommandInputs, predicted: np.ndarray) -> np.ndarray:
    cos, sin, mount = inputs.laser
    points = beam_end_points(np.clip(predicted, 0.0, None), cos, sin, mount)
    return inputs.expert.solve(inputs.steering, inputs.yaw_rate, inputs.local_velocity, points,
                               inputs.waypoint).controls


DEPTH = HeadSpec(
    name="depth", agent="depth", label_shape=label_shape, branch_sizes=branch_sizes,
    make_label=scan_label, command=command, components=COMPONENTS, figure="ranges",
    uses_laser=True, description="the laser's scan (the paper's head)")

DEPTH_ALL = HeadSpec(
    name="depth_all", agent="depth", label_shape=label_shape, branch_sizes=branch_sizes,
    make_label=full_circle_label, command=command, components=COMPONENTS, figure="ranges",
    uses_laser=True, rear_beams=True,
    description="the scan and the expert's rear beams: the full circle")
