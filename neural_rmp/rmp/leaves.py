"""Leaf RMPs on the car's control points, in natural form (force f = M a, metric M).

All inputs are in the robot frame (x forward, y left, metres, seconds). Points (P, 2) are the
control point positions, velocities (..., P, 2) their velocities; outputs are per point:
force (..., P, 2) in m/s² × metric and metric (..., P, 2, 2). Formulas: docs/reference.md, "The
RMPs and their combination".

The three leaves of the paper (goal, obstacle, heading) are functions, each its formula in plain
numpy; extra leaves that a user adds from YAML (``expert.extra_rmps``) are classes deriving from
:class:`ExtraRMP`. The fast forms the expert runs live beside them
(:mod:`neural_rmp.rmp.obstacle_sums`, :mod:`neural_rmp.rmp.decision`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def _diag_metric(weight: np.ndarray, wx: float = 1.0, wy: float = 1.0) -> np.ndarray:
    """weight (...,) → diag(wx, wy)·weight as (..., 2, 2)."""
    metric = np.zeros((*weight.shape, 2, 2))
    metric[..., 0, 0] = weight * wx
    metric[..., 1, 1] = weight * wy
    return metric


def goal_rmp(
    points: np.ndarray,
    velocities: np.ndarray,
    goal: np.ndarray,
    active: np.ndarray,
    attraction_gain: float,
    damping: float,
    epsilon: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Goal RMP a = α (g − x)/(‖g − x‖ + ε) − β ẋ with metric I.

    goal (..., 2); active (..., P) weights in {0, 1} (goal points of cars that have a goal).
    The terminal speed of a free point is α/β.
    """
    delta = goal[..., None, :] - points
    dist = np.hypot(delta[..., 0], delta[..., 1])
    accel = attraction_gain * delta / (dist + epsilon)[..., None] - damping * velocities
    return accel * active[..., None], _diag_metric(active)


def obstacle_metric_weight(
    distance: np.ndarray, scale: float, decay: float, offset: float
) -> np.ndarray:
    """w(d) = a_w · exp(−c (d − b)), the obstacle metric's distance weighting."""
    return scale * np.exp(-decay * (distance - offset))


@dataclass(frozen=True)
class ObstacleParams:
    """Obstacle RMP constants: k = repel_gain, η = damping (s/m), γ = offset, ε = epsilon (m),
    w(d) = metric_scale · exp(−metric_decay (d − metric_offset)) with decay in 1/m, offset in m;
    obstacle points further than ``cutoff`` m from a control point are left out (w = 0);
    the metric is scaled by s = closing_floor + (1 − closing_floor) · clip(u·ẋ / closing_speed,
    0, 1), u·ẋ the point's speed toward the obstacle point (m/s; closing_floor 1: s = 1, the
    paper's metric of distance alone)."""

    repel_gain: float = 0.2
    damping: float = 0.2
    offset: float = 0.1
    epsilon: float = 0.001
    metric_scale: float = 1.0 / 16.0
    metric_decay: float = 9.0
    metric_offset: float = 0.49
    cutoff: float = math.inf
    closing_floor: float = 1.0
    closing_speed: float = 0.3

    @property
    def weight_constant(self) -> float:
        """a_w e^{c b}, so that w(d) = weight_constant · e^{−c d}."""
        return self.metric_scale * float(np.exp(self.metric_decay * self.metric_offset))


TINY_DISTANCE = 1e-150  # m: an obstacle exactly on a control point has no direction, metric 0


def obstacle_rmp(
    points: np.ndarray,
    velocities: np.ndarray,
    obstacles: np.ndarray,
    point_gain: np.ndarray,
    obstacle_mask: np.ndarray | None,
    params: ObstacleParams,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sum over obstacle points o of the obstacle RMP on each of K control points.

    d = ‖o − x‖, u = (o − x)/(d + ε), a = −k/(d + ε k) (γ + η u·ẋ) u · gain_p, metric
    w(d) s(u·ẋ) h hᵀ with h the unit direction of a (±(o − x)/d; zero when d = 0), w = 0 beyond
    the cutoff or for masked points; s = s₀ + (1 − s₀) clip(u·ẋ / v_s, 0, 1) weighs a point by
    how fast it closes on the obstacle (RMPflow's velocity-dependent collision metric; s₀ =
    ``closing_floor``, v_s = ``closing_speed``; s₀ = 1: s = 1). points (K, 2) carry obstacle
    RMPs, velocities (..., K, 2) theirs, point_gain (K,) the per-point obstacle acceleration
    gain; obstacles (..., M, 2); obstacle_mask (..., M) marks valid points (None: all) or, as
    floats, weighs them. ``normals`` (..., M, 2) (``expert.obstacle_surface=scan``,
    :mod:`neural_rmp.rmp.scan_surfaces`): where a point's is non-zero, u·ẋ in the closing term
    and in s becomes n̂·ẋ, n̂ its unit normal turned toward the obstacle (the speed at which the
    control point closes on the surface there). Since h ∥ u, the natural force is M a = w s a.
    Returns force (..., K, 2) and metric (..., K, 2, 2).

    The plain statement of the formula; the expert runs the equal fast forms of
    :mod:`neural_rmp.rmp.obstacle_sums`.
    """
    p = params
    delta = obstacles[..., None, :, :] - points[:, None, :]                # (..., K, M, 2)
    d = np.hypot(delta[..., 0], delta[..., 1])                               # (..., K, M)
    u = delta / (d + p.epsilon)[..., None]
    approach = np.einsum("...kmj,...kj->...km", u, velocities)               # u·ẋ, m/s
    if normals is not None:
        n = np.broadcast_to(normals[..., None, :, :], delta.shape)           # (..., K, M, 2)
        toward = np.sign(np.einsum("...kmj,...kmj->...km", n, delta))       # n̂ = ± n
        along_normal = toward * np.einsum("...kmj,...kj->...km", n, velocities)
        approach = np.where(np.any(n != 0.0, axis=-1), along_normal, approach)
    closing = p.offset + p.damping * approach
    a = (-p.repel_gain / (d + p.epsilon * p.repel_gain) * closing
         * point_gain[:, None])[..., None] * u                               # (..., K, M, 2)
    w = obstacle_metric_weight(d, p.metric_scale, p.metric_decay, p.metric_offset)
    if p.closing_floor != 1.0:
        w = w * (p.closing_floor + (1.0 - p.closing_floor)
                 * np.clip(approach / p.closing_speed, 0.0, 1.0))
    if obstacle_mask is not None:
        w = w * obstacle_mask[..., None, :]
    w = np.where(d > p.cutoff, 0.0, w)
    h = delta / np.maximum(d, TINY_DISTANCE)[..., None]
    force = np.einsum("...km,...kmj->...kj", w, a)
    metric = np.einsum("...km,...kmi,...kmj->...kij", w, h, h)
    return force, metric


def heading_rmp(
    lateral_offset: np.ndarray,
    yaw_rate: np.ndarray,
    active: np.ndarray,
    gain: float,
    damping: float,
    lever: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Heading (head) RMP on one point: a = G (g_y − D ω) r n̂, n̂ = (0, 1), metric I.

    lateral_offset g_y (...,) is the waypoint's y in the robot frame (m), yaw_rate ω (...,)
    rad/s, lever r the head point's distance from the origin (m); active (...,) in {0, 1}.
    Returns the lateral acceleration a_y (...,) m/s² and the metric weight (...,): the RMP is
    (a = (0, a_y), M = weight · I).
    """
    return gain * lever * (lateral_offset - damping * yaw_rate) * active, active


@dataclass(frozen=True)
class LeafInputs:
    """What an extra leaf RMP sees, robot frame.

    points (P, 2) m; velocities (..., P, 2) m/s; waypoint (..., 2) m; has_goal (...,) bool;
    yaw_rate (...,) rad/s; local_velocity (..., 2) m/s of the reference point.
    """

    points: np.ndarray
    velocities: np.ndarray
    waypoint: np.ndarray
    has_goal: np.ndarray
    yaw_rate: np.ndarray
    local_velocity: np.ndarray


class ExtraRMP:
    """A leaf RMP added from config on chosen control points.

    Subclasses implement :meth:`natural_form` for the selected points; ``points`` are indices
    into the vehicle's control point table. Added in YAML under ``expert.extra_rmps.NAME`` with
    ``_target_`` naming the class, e.g. ``neural_rmp.rmp.leaves.SpeedLimitRMP``.
    """

    def __init__(self, points: Sequence[int]) -> None:
        self.points = np.asarray(list(points), dtype=int)
        if self.points.ndim != 1 or self.points.size == 0:
            raise ValueError("points must be a non-empty list of control point indices")
        if len(set(self.points.tolist())) != self.points.size:
            raise ValueError("points must not repeat")

    def natural_form(
        self, inputs: LeafInputs, positions: np.ndarray, velocities: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Force (..., K, 2) and metric (..., K, 2, 2) on the K selected points."""
        raise NotImplementedError

    def __call__(self, inputs: LeafInputs) -> tuple[np.ndarray, np.ndarray]:
        positions = inputs.points[self.points]
        velocities = inputs.velocities[..., self.points, :]
        return self.natural_form(inputs, positions, velocities)


def _require_positive(**values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise ValueError(f"{name} must be > 0, got {value!r}")


class SpeedLimitRMP(ExtraRMP):
    """Brakes a point whose forward speed |ẋ_x| exceeds ``max_speed`` (m/s).

    a = (−gain (ẋ_x − clip(ẋ_x, ±v_max)), 0) in 1/s × m/s; metric weight · σ((|ẋ_x| − v_max)/
    softness) · e_x e_xᵀ, so it switches on smoothly around the limit and leaves steering free.
    """

    def __init__(self, points: Sequence[int], max_speed: float, gain: float = 4.0,
                 weight: float = 10.0, softness: float = 0.02) -> None:
        super().__init__(points)
        _require_positive(max_speed=max_speed, gain=gain, weight=weight, softness=softness)
        self.max_speed, self.gain, self.weight, self.softness = max_speed, gain, weight, softness

    def natural_form(self, inputs, positions, velocities):
        vx = velocities[..., 0]
        excess = vx - np.clip(vx, -self.max_speed, self.max_speed)
        activation = 0.5 * (1.0 + np.tanh(0.5 * (np.abs(vx) - self.max_speed) / self.softness))
        w = self.weight * activation
        force = np.stack((-self.gain * excess * w, np.zeros_like(w)), axis=-1)
        return force, _diag_metric(w, 1.0, 0.0)


class KeepRightRMP(ExtraRMP):
    """A steady push to the right (−y) of ``accel`` m/s² with metric weight · e_y e_yᵀ.

    Balanced by the obstacle RMPs of the right side, it keeps the car to the right of corridors.
    """

    def __init__(self, points: Sequence[int], accel: float = 0.3, weight: float = 0.5) -> None:
        super().__init__(points)
        _require_positive(accel=accel, weight=weight)
        self.accel, self.weight = accel, weight

    def natural_form(self, inputs, positions, velocities):
        shape = velocities.shape[:-1]
        w = np.full(shape, self.weight)
        force = np.stack((np.zeros(shape), -self.accel * w), axis=-1)
        return force, _diag_metric(w, 0.0, 1.0)


class DampingRMP(ExtraRMP):
    """Velocity damping a = −gain ẋ (1/s) with metric weight · I."""

    def __init__(self, points: Sequence[int], gain: float = 1.0, weight: float = 1.0) -> None:
        super().__init__(points)
        _require_positive(gain=gain, weight=weight)
        self.gain, self.weight = gain, weight

    def natural_form(self, inputs, positions, velocities):
        w = np.full(velocities.shape[:-1], self.weight)
        return -self.gain * velocities * w[..., None], _diag_metric(w)
