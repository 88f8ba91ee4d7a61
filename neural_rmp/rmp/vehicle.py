"""Vehicle parameters: geometry, limits, control points and the per-car RMP tuning.

Robot frame: origin at the wheelbase midpoint, x forward, y left, metres, radians.
The numbers come from ``conf/vehicle/*.yaml`` (docs/reference.md, "Vehicles" and "Control points")
and are validated on load.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from neural_rmp.config import Checker, ConfigError, group_file

CONTROL_POINT_COLUMNS = ("x", "y", "obstacle", "goal", "obstacle_gain", "accel_gain")
"""Columns of a ``control_points`` row: position (m), obstacle RMP on/off, goal RMP on/off,
obstacle acceleration gain, combined acceleration gain."""


@dataclass(frozen=True)
class Vehicle:
    """An Ackermann car and the RMP tuning that belongs to it.

    Attributes:
        name: config name.
        wheelbase: L, m.
        steering_limit: |ψ| bound, rad.
        steering_rate_limit: |ψ̇| bound, rad/s.
        speed_cap: |speed| bound, m/s, or None.
        laser_mount: laser origin in the robot frame, m.
        points: control point positions (P, 2), m, robot frame, in outline order.
        obstacle_mask: (P,) bool, points that carry obstacle RMPs.
        goal_mask: (P,) bool, points that carry the goal RMP.
        obstacle_gain: (P,) obstacle acceleration gain per point.
        accel_gain: (P,) combined acceleration gain per point.
        head_index: index of the head point (carries the heading RMP).
        obstacle_repel_gain: k of the obstacle RMP.
        head_gain, head_damping: G and D of the heading RMP.
    """

    name: str
    wheelbase: float
    steering_limit: float
    steering_rate_limit: float
    speed_cap: float | None
    laser_mount: tuple[float, float]
    points: np.ndarray
    obstacle_mask: np.ndarray
    goal_mask: np.ndarray
    obstacle_gain: np.ndarray
    accel_gain: np.ndarray
    head_index: int
    obstacle_repel_gain: float
    head_gain: float
    head_damping: float

    @property
    def num_points(self) -> int:
        return int(self.points.shape[0])

    @cached_property
    def radius(self) -> float:
        """r = largest control point distance from the origin, m (the goal tolerance is 1.5 r)."""
        return float(np.max(np.hypot(self.points[:, 0], self.points[:, 1])))

    @cached_property
    def front(self) -> float:
        """How far the control points reach ahead of the origin, m (robot frame x)."""
        return float(self.points[:, 0].max())

    @cached_property
    def rear(self) -> float:
        """How far the control points reach behind the origin, m (positive)."""
        return float(-self.points[:, 0].min())

    @cached_property
    def half_width(self) -> float:
        """The control points' largest |y|, m."""
        return float(np.abs(self.points[:, 1]).max())

    @cached_property
    def head_distance(self) -> float:
        """Distance of the head point from the origin, m (the r of the heading RMP)."""
        return float(np.hypot(*self.points[self.head_index]))

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], origin: str | None = None) -> Vehicle:
        """Validate a ``vehicle`` config node; errors name the key and the file."""
        name = str(cfg.get("name", "?"))
        check = Checker(cfg, "vehicle", origin or group_file("vehicle", name))
        rows = check.get("control_points")
        table = _control_point_table(rows, check)
        head_index = int(check.number("head_index", nonnegative=True))
        if head_index >= len(table):
            raise check.fail("head_index", f"must index a control point (< {len(table)})")
        gains = Checker(check.get("gains"), "vehicle.gains", check.origin)
        return cls(
            name=name,
            wheelbase=check.number("wheelbase", positive=True),
            steering_limit=check.number("steering_limit", positive=True),
            steering_rate_limit=check.number("steering_rate_limit", positive=True),
            speed_cap=check.optional_number("speed_cap", positive=True),
            laser_mount=check.vector("laser_mount", 2),  # type: ignore[arg-type]
            points=np.ascontiguousarray(table[:, 0:2]),
            obstacle_mask=table[:, 2] > 0.5,
            goal_mask=table[:, 3] > 0.5,
            obstacle_gain=np.ascontiguousarray(table[:, 4]),
            accel_gain=np.ascontiguousarray(table[:, 5]),
            head_index=head_index,
            obstacle_repel_gain=gains.number("obstacle_repel_gain", nonnegative=True),
            head_gain=gains.number("head_gain", nonnegative=True),
            head_damping=gains.number("head_damping", nonnegative=True),
        )


def _control_point_table(rows: Any, check: Checker) -> np.ndarray:
    """The (P, 6) control point table, checked row by row."""
    width = len(CONTROL_POINT_COLUMNS)
    try:
        rows = list(rows)
    except TypeError:
        raise check.fail("control_points", "must be a list of rows") from None
    if len(rows) < 3:
        raise check.fail("control_points", f"needs at least 3 rows, got {len(rows)}")
    table = np.zeros((len(rows), width))
    for i, row in enumerate(rows):
        try:
            values = list(row)
        except TypeError:
            values = [row]
        if len(values) != width:
            raise check.fail(
                f"control_points[{i}]",
                f"must have {width} columns ({', '.join(CONTROL_POINT_COLUMNS)}), "
                f"got {len(values)}",
            )
        for j, value in enumerate(values):
            if isinstance(value, str) or value is None:
                raise check.fail(f"control_points[{i}]", f"column {CONTROL_POINT_COLUMNS[j]} "
                                 f"must be a number or boolean, got {value!r}")
            table[i, j] = float(value)
        if not np.all(np.isfinite(table[i])):
            raise check.fail(f"control_points[{i}]", "must be finite")
        if table[i, 4] < 0 or table[i, 5] < 0:
            raise check.fail(f"control_points[{i}]", "gains must be >= 0")
    return table


__all__ = ["CONTROL_POINT_COLUMNS", "ConfigError", "Vehicle"]
