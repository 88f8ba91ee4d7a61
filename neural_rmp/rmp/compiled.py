"""The obstacle RMP sum as one compiled loop (numba), the expert's hot path.

Same formula as :func:`neural_rmp.rmp.leaves.obstacle_rmp` (its numpy form is the reference and
the tests hold the two equal): per (car, control point) it accumulates over the M obstacle points
the natural force Σ w a and the metric Σ w h hᵀ in registers, instead of ~25 passes over
(cars × points × obstacles) arrays. IEEE arithmetic (no fastmath), compiled on first use and
cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from neural_rmp.rmp.leaves import ObstacleParams

TINY_DIST2 = 1e-300  # m²: an obstacle exactly on a control point has no direction, metric 0


@numba.njit(cache=True, nogil=True, fastmath=False)
def point_obstacle_sums(obstacles, mask, has_mask, b, px, py, vx, vy, numerator, repel_gain,
                        offset, epsilon, decay, cutoff2):  # pragma: no cover - compiled
    """For car b and one control point at (px, py) moving at η·(vx, vy): Σ over the obstacle
    points within the cutoff of the force (fx, fy) and of the metric's (m11, m12, m22) over
    w_const (``numerator`` = −k · w_const · point gain). Shared by the fused expert."""
    fx = 0.0
    fy = 0.0
    m11 = 0.0
    m12 = 0.0
    m22 = 0.0
    for j in range(obstacles.shape[1]):
        dx = obstacles[b, j, 0] - px
        dy = obstacles[b, j, 1] - py
        dist2 = dx * dx + dy * dy
        if dist2 > cutoff2:  # beyond the cutoff: w = 0, no contribution
            continue
        dist = math.sqrt(dist2)
        inv = 1.0 / (dist + epsilon)
        closing = (dx * vx + dy * vy) * inv + offset
        weight = math.exp(-decay * dist)
        if has_mask:
            weight = weight * mask[b, j]
        scale = numerator / (dist + epsilon * repel_gain) * closing * weight * inv
        fx += scale * dx
        fy += scale * dy
        q = weight / max(dist2, TINY_DIST2)
        m11 += q * dx * dx
        m12 += q * dx * dy
        m22 += q * dy * dy
    return fx, fy, m11, m12, m22


@numba.njit(cache=True, nogil=True, fastmath=False)
def _obstacle_sums(points, velocities, obstacles, mask, gain, repel_gain, damping, offset,
                   epsilon, w_const, decay, cutoff2, force, metric):  # pragma: no cover
    for b in range(obstacles.shape[0]):
        for i in range(points.shape[0]):
            fx, fy, m11, m12, m22 = point_obstacle_sums(
                obstacles, mask, True, b, points[i, 0], points[i, 1],
                damping * velocities[b, i, 0], damping * velocities[b, i, 1],
                -repel_gain * w_const * gain[i], repel_gain, offset, epsilon, decay, cutoff2)
            force[b, i, 0] = fx
            force[b, i, 1] = fy
            metric[b, i, 0, 0] = m11 * w_const
            metric[b, i, 0, 1] = m12 * w_const
            metric[b, i, 1, 0] = m12 * w_const
            metric[b, i, 1, 1] = m22 * w_const


def obstacle_sums(
    points: np.ndarray,
    velocities: np.ndarray,
    obstacles: np.ndarray,
    point_gain: np.ndarray,
    obstacle_mask: np.ndarray | None,
    params: ObstacleParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Force (..., K, 2) and metric (..., K, 2, 2); arguments as ``leaves.obstacle_rmp``."""
    batch = obstacles.shape[:-2]
    k, m = points.shape[0], obstacles.shape[-2]
    if velocities.shape[:-2] != batch:
        batch = np.broadcast_shapes(batch, velocities.shape[:-2])
        obstacles = np.broadcast_to(obstacles, (*batch, m, 2))
    cars = int(np.prod(batch, dtype=np.int64))
    if obstacle_mask is None:
        mask = np.ones((cars, m))
    else:
        mask = np.broadcast_to(obstacle_mask, (*batch, m)).reshape(cars, m).astype(np.float64)
    force = np.empty((cars, k, 2))
    metric = np.empty((cars, k, 2, 2))
    _obstacle_sums(points, np.broadcast_to(velocities, (*batch, k, 2)).reshape(cars, k, 2),
                   obstacles.reshape(cars, m, 2), mask, point_gain, float(params.repel_gain),
                   float(params.damping), float(params.offset), float(params.epsilon),
                   params.weight_constant, float(params.metric_decay), float(params.cutoff) ** 2,
                   force, metric)
    return force.reshape(*batch, k, 2), metric.reshape(*batch, k, 2, 2)
