"""The obstacle RMP sum, the expert's hot path, in its two fast forms.

Both compute :func:`neural_rmp.rmp.leaves.obstacle_rmp` (the plain formula; tests hold these to
it): :func:`obstacle_sums_buffered` in numpy, writing every (cars × points × obstacles) pass
into reused buffers (allocating fresh ones costs more than the arithmetic), and
:func:`obstacle_sums_compiled`, one numba loop per (car, control point) that accumulates the
natural force Σ w a and the metric Σ w h hᵀ in registers. :func:`point_obstacle_sums` is that
loop's body, shared with the per-car decision (:mod:`neural_rmp.rmp.decision`). IEEE
arithmetic (no fastmath), compiled on first use and cached on disk. Robot frame, metres.
"""

from __future__ import annotations

import math

import numpy as np

from neural_rmp.compiled import njit
from neural_rmp.rmp.leaves import ObstacleParams

TINY_DIST2 = 1e-300  # m²: an obstacle exactly on a control point has no direction, metric 0
NO_NORMALS = np.zeros((1, 1, 2))  # the compiled kernels' placeholder when points have no normals


class Workspace:
    """Reusable scratch arrays for the obstacle kernel (one per Expert; not thread-safe).

    Allocating fresh (cars × points × obstacles) arrays costs more than the arithmetic on them
    (page faults on every call), so the kernel writes into buffers kept here between calls.
    """

    def __init__(self) -> None:
        self._buffers: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        buf = self._buffers.get(name)
        if buf is None or buf.shape != shape:
            buf = self._buffers[name] = np.empty(shape)
        return buf


def obstacle_sums_buffered(
    points: np.ndarray,
    velocities: np.ndarray,
    obstacles: np.ndarray,
    point_gain: np.ndarray,
    obstacle_mask: np.ndarray | None,
    params: ObstacleParams,
    workspace: Workspace | None = None,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`neural_rmp.rmp.leaves.obstacle_rmp` with every (..., K, M) operation writing into
    a reused buffer of ``workspace`` (arguments and results as there; ``expert.backend=numpy``)."""
    repel_gain, damping, offset, epsilon = (params.repel_gain, params.damping, params.offset,
                                            params.epsilon)
    w_const = params.weight_constant  # w(d) = w_const · e^{−c d}: the constant goes last
    ws = workspace or Workspace()
    batch = np.broadcast_shapes(obstacles.shape[:-2], velocities.shape[:-2])
    shape = (*batch, points.shape[0], obstacles.shape[-2])
    diff = ws.get("diff", (*shape[:-1], 2, shape[-1]))  # (..., K, 2, M): o − x
    dx = np.subtract(obstacles[..., None, :, 0], points[:, 0, None], out=diff[..., 0, :])
    dy = np.subtract(obstacles[..., None, :, 1], points[:, 1, None], out=diff[..., 1, :])
    dist2 = np.multiply(dx, dx, out=ws.get("dist2", shape))
    buf = np.multiply(dy, dy, out=ws.get("buf", shape))
    dist2 += buf
    dist = np.sqrt(dist2, out=ws.get("dist", shape))
    inv = np.add(dist, epsilon, out=ws.get("inv", shape))
    np.reciprocal(inv, out=inv)  # 1 / (d + ε)
    damped = damping * velocities  # η ẋ, small
    closing = np.multiply(dy, damped[..., :, 1, None], out=ws.get("closing", shape))
    np.multiply(dx, damped[..., :, 0, None], out=buf)
    closing += buf
    closing *= inv
    along_normal = None
    if normals is not None:  # n̂·ẋ where a point has a surface normal, n̂ turned toward it
        n = normals[..., None, :, :]                                       # (..., 1, M, 2)
        toward = np.sign(dx * n[..., 0] + dy * n[..., 1])
        along_normal = toward * (n[..., 0] * velocities[..., :, 0, None]
                                 + n[..., 1] * velocities[..., :, 1, None])
        has_normal = np.broadcast_to(np.any(normals != 0.0, axis=-1)[..., None, :], shape)
        np.copyto(closing, damping * along_normal, where=has_normal)
    closing += offset  # γ + η u·ẋ
    np.add(dist, epsilon * repel_gain, out=buf)
    np.divide((-repel_gain * w_const * point_gain)[:, None], buf, out=buf)
    buf *= closing  # signed |a| / e^{−c d}
    weight = np.multiply(dist, -params.metric_decay, out=dist)
    np.exp(weight, out=weight)  # w(d) / w_const
    if params.closing_floor != 1.0:  # × s(u·ẋ): (closing − γ) / η is u·ẋ
        approach = np.multiply(dx, velocities[..., :, 0, None], out=ws.get("approach", shape))
        approach += np.multiply(dy, velocities[..., :, 1, None], out=ws.get("approach_y", shape))
        approach *= inv
        if along_normal is not None:
            np.copyto(approach, along_normal, where=has_normal)
        approach *= 1.0 / params.closing_speed  # u·ẋ / v_s
        np.clip(approach, 0.0, 1.0, out=approach)
        approach *= 1.0 - params.closing_floor
        approach += params.closing_floor
        weight *= approach
    if obstacle_mask is not None:
        weight *= obstacle_mask[..., None, :]
    if math.isfinite(params.cutoff):
        weight[dist2 > params.cutoff * params.cutoff] = 0.0
    buf *= weight
    buf *= inv  # w |a| / (d + ε): multiplies (o − x) to give the force
    force = np.einsum("...im,...m->...i", diff, buf)
    np.maximum(dist2, TINY_DIST2, out=dist2)
    np.divide(weight, dist2, out=weight)  # w / d² (over w_const): w h hᵀ = w (o − x)(o − x)ᵀ / d²
    m11 = np.einsum("...m,...m,...m->...", weight, dx, dx)
    m12 = np.einsum("...m,...m,...m->...", weight, dx, dy)
    m22 = np.einsum("...m,...m,...m->...", weight, dy, dy)
    metric = np.stack((np.stack((m11, m12), -1), np.stack((m12, m22), -1)), axis=-2)
    metric *= w_const
    return force, metric


@njit(cache=True, nogil=True, fastmath=False)
def point_obstacle_sums(obstacles, mask, has_mask, normals, has_normals, b, px, py, vx, vy,
                        numerator, repel_gain, offset, epsilon, decay, cutoff2, sx, sy,
                        floor):  # pragma: no cover - compiled
    """For car b and one control point at (px, py) moving at η·(vx, vy) (and at v_s·(sx, sy):
    its velocity over the closing speed): Σ over the obstacle points within the cutoff of the
    force (fx, fy) and of the metric's (m11, m12, m22) over w_const (``numerator`` =
    −k · w_const · point gain; ``floor`` s₀ of the closing factor, 1: none; with
    ``has_normals``, a point's non-zero normal (nx, ny) turned toward it measures the closing
    speed); shared by :mod:`neural_rmp.rmp.decision`."""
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
        damped = (dx * vx + dy * vy) * inv  # η u·ẋ
        rate = (dx * sx + dy * sy) * inv  # u·ẋ / v_s
        if has_normals:
            nx = normals[b, j, 0]
            ny = normals[b, j, 1]
            if nx != 0.0 or ny != 0.0:  # along the surface normal turned toward the point
                side = nx * dx + ny * dy
                toward = 1.0 if side > 0.0 else (-1.0 if side < 0.0 else 0.0)
                damped = toward * (nx * vx + ny * vy)
                rate = toward * (nx * sx + ny * sy)
        closing = damped + offset
        weight = math.exp(-decay * dist)
        if floor != 1.0:
            weight = weight * (floor + (1.0 - floor) * min(max(rate, 0.0), 1.0))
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


@njit(cache=True, nogil=True, fastmath=False)
def _obstacle_sums(points, velocities, obstacles, mask, normals, has_normals, gain, repel_gain,
                   damping, offset, epsilon, w_const, decay, cutoff2, closing_speed, floor, force,
                   metric):  # pragma: no cover
    for b in range(obstacles.shape[0]):
        for i in range(points.shape[0]):
            fx, fy, m11, m12, m22 = point_obstacle_sums(
                obstacles, mask, True, normals, has_normals, b, points[i, 0], points[i, 1],
                damping * velocities[b, i, 0], damping * velocities[b, i, 1],
                -repel_gain * w_const * gain[i], repel_gain, offset, epsilon, decay, cutoff2,
                velocities[b, i, 0] / closing_speed, velocities[b, i, 1] / closing_speed, floor)
            force[b, i, 0] = fx
            force[b, i, 1] = fy
            metric[b, i, 0, 0] = m11 * w_const
            metric[b, i, 0, 1] = m12 * w_const
            metric[b, i, 1, 0] = m12 * w_const
            metric[b, i, 1, 1] = m22 * w_const


def obstacle_sums_compiled(
    points: np.ndarray,
    velocities: np.ndarray,
    obstacles: np.ndarray,
    point_gain: np.ndarray,
    obstacle_mask: np.ndarray | None,
    params: ObstacleParams,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`neural_rmp.rmp.leaves.obstacle_rmp` as one compiled loop (``expert.backend=numba``);
    arguments and results as there."""
    batch = obstacles.shape[:-2]
    k, m = points.shape[0], obstacles.shape[-2]
    if velocities.shape[:-2] != batch:
        batch = np.broadcast_shapes(batch, velocities.shape[:-2])
        obstacles = np.broadcast_to(obstacles, (*batch, m, 2))
    cars = math.prod(batch)
    if obstacle_mask is None:
        mask = np.ones((cars, m))
    else:
        mask = np.broadcast_to(obstacle_mask, (*batch, m)).reshape(cars, m).astype(np.float64)
    normals_flat, has_normals = flat_normals(normals, batch, m)
    force = np.empty((cars, k, 2))
    metric = np.empty((cars, k, 2, 2))
    _obstacle_sums(points, np.broadcast_to(velocities, (*batch, k, 2)).reshape(cars, k, 2),
                   obstacles.reshape(cars, m, 2), mask, normals_flat, has_normals, point_gain,
                   float(params.repel_gain),
                   float(params.damping), float(params.offset), float(params.epsilon),
                   params.weight_constant, float(params.metric_decay), float(params.cutoff) ** 2,
                   float(params.closing_speed), float(params.closing_floor), force, metric)
    return force.reshape(*batch, k, 2), metric.reshape(*batch, k, 2, 2)


def flat_normals(normals: np.ndarray | None, batch: tuple[int, ...], m: int
                 ) -> tuple[np.ndarray, bool]:
    """Surface normals (..., M, 2) broadcast over ``batch`` as contiguous float64 (cars, M, 2),
    and whether there are any (None: a (1, 1, 2) placeholder, False)."""
    if normals is None:
        return NO_NORMALS, False
    if normals.shape != (*batch, m, 2):
        normals = np.broadcast_to(normals, (*batch, m, 2))
    return np.ascontiguousarray(normals.reshape(-1, m, 2), dtype=np.float64), True
