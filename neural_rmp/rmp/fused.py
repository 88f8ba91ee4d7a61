"""The whole expert decision as one compiled loop per car (``expert.backend=fused``).

The same formulas as :meth:`neural_rmp.rmp.expert.Expert.solve` with the ``numba`` obstacle sums
(REFERENCE.md §3–4): per car, the control points' velocities, the goal RMP, the obstacle RMP
sums, the heading RMP, the per-point resolve a_i = A_i⁺ f_i × accel gain, the Ackermann
Jacobians (reference or exact, with the exact mode's velocity terms), the pull-back Σ Jᵀ A J,
Σ Jᵀ A ẍ and the configuration-space resolve with the steering-rate clip. The array form does
~100 numpy operations per call, each a pass over (cars × points) arrays from Python; this does
one pass in registers. It agrees with the array form to rounding (transcendental functions and
summation order may differ in the last bits; tests hold them to 1e-10 relative), so closed-loop
episodes are the same in distribution, not bit for bit (measured: the 1,000 holdout and 3,000
train evaluation rows came out identical). Cars run on ``neural_rmp.threads`` threads.
Robot frame, metres, seconds.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from neural_rmp.rmp.algebra import ABS_TINY
from neural_rmp.rmp.compiled import point_obstacle_sums
from neural_rmp.threads import pick


@numba.njit(cache=True, nogil=True, inline="always")
def _solve_sym2(a, q, c, fx, fy, rcond):  # pragma: no cover - compiled
    """M⁺ f for the symmetric 2×2 M = [[a, q], [q, c]], as ``algebra.solve_sym2``."""
    p = 0.5 * (a - c)
    scale = abs(0.5 * (a + c)) + math.sqrt(p * p + q * q)
    inv_scale = 1.0 / scale if scale >= ABS_TINY else 0.0
    an = a * inv_scale
    cn = c * inv_scale
    qn = q * inv_scale
    fx = fx * inv_scale
    fy = fy * inv_scale
    det = an * cn - qn * qn
    if abs(det) > rcond:
        inv_det = 1.0 / det
        return (cn * fx - qn * fy) * inv_det, (an * fy - qn * fx) * inv_det
    return an * fx + qn * fy, qn * fx + cn * fy


@numba.njit(cache=True, nogil=True)
def _expert_one(points, goal_weight, avoid, obstacle_gain, accel_gain, head_index, head_gain,
                head_damping, head_distance, wheelbase, steering_rate_limit, exact, goal_gain,
                goal_damping, goal_epsilon, repel_gain, damping, offset, epsilon, w_const, decay,
                cutoff2, rcond, steering, yaw_rate, velocity, obstacles, mask, has_mask, goal,
                goal_on, accel_out, metric_out, controls, raw, b):  # pragma: no cover
    """Car b: per-point RMPs into accel_out (B, P, 2) and metric_out (B, P, 2, 2), controls
    [v̇, ψ̇] into raw (B, 2) and, with ψ̇ clipped, into controls (B, 2)."""
    w = yaw_rate[b]
    lvx = velocity[b, 0]
    lvy = velocity[b, 1]
    gx = goal[b, 0]
    gy = goal[b, 1]
    on = goal_on[b]
    # Jacobian coefficients: θ̈ = ds v̇ + dk ψ̇ (ackermann.point_jacobians).
    psi = steering[b]
    beta = math.atan(0.5 * math.tan(psi))
    ds = math.sin(2.0 * beta) / wheelbase
    cos_psi = math.cos(psi)
    dk = 4.0 * lvx * math.cos(2.0 * beta) / (wheelbase * (3.0 * cos_psi * cos_psi + 1.0))
    if not exact:
        dk = dk * wheelbase
    f0 = 0.0
    f1 = 0.0
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    for i in range(points.shape[0]):
        px = points[i, 0]
        py = points[i, 1]
        vx = lvx - w * py
        vy = lvy + w * px
        # Goal RMP: a = α (g − x)/(‖g − x‖ + ε) − β ẋ, metric I, on the goal points.
        active = on * goal_weight[i]
        dgx = gx - px
        dgy = gy - py
        dist = math.hypot(dgx, dgy)
        fx = (goal_gain * dgx / (dist + goal_epsilon) - goal_damping * vx) * active
        fy = (goal_gain * dgy / (dist + goal_epsilon) - goal_damping * vy) * active
        a = active
        q = 0.0
        c = active
        if avoid[i]:  # obstacle RMP sums (compiled.point_obstacle_sums)
            sfx, sfy, s11, s12, s22 = point_obstacle_sums(
                obstacles, mask, has_mask, b, px, py, damping * vx, damping * vy,
                -repel_gain * w_const * obstacle_gain[i], repel_gain, offset, epsilon, decay,
                cutoff2)
            fx += sfx
            fy += sfy
            a += s11 * w_const
            q += s12 * w_const
            c += s22 * w_const
        if i == head_index:  # heading RMP: a = G r (g_y − D ω) n̂, metric I
            fy += head_gain * head_distance * (gy - head_damping * w) * on
            a += on
            c += on
        ax, ay = _solve_sym2(a, q, c, fx, fy, rcond)
        ax *= accel_gain[i]
        ay *= accel_gain[i]
        accel_out[b, i, 0] = ax
        accel_out[b, i, 1] = ay
        metric_out[b, i, 0, 0] = a
        metric_out[b, i, 0, 1] = q
        metric_out[b, i, 1, 0] = q
        metric_out[b, i, 1, 1] = c
        if exact:  # solve J u = ẍ − b with b = ω × v − ω² p (ackermann.velocity_bias)
            ax -= -w * lvy - w * w * px
            ay -= w * lvx - w * w * py
        j00 = 1.0 - py * ds
        j01 = -py * dk
        j10 = px * ds
        j11 = px * dk
        aj00 = a * j00 + q * j10
        aj10 = q * j00 + c * j10
        aj01 = a * j01 + q * j11
        aj11 = q * j01 + c * j11
        f0 += aj00 * ax + aj10 * ay
        f1 += aj01 * ax + aj11 * ay
        m00 += j00 * aj00 + j10 * aj10
        m01 += j00 * aj01 + j10 * aj11
        m11 += j01 * aj01 + j11 * aj11
    u0, u1 = _solve_sym2(m00, m01, m11, f0, f1, rcond)
    raw[b, 0] = u0
    raw[b, 1] = u1
    controls[b, 0] = u0
    controls[b, 1] = min(max(u1, -steering_rate_limit), steering_rate_limit)


@numba.njit(cache=True, nogil=True)
def _expert_serial(*args):  # pragma: no cover - compiled
    """_expert_one's arguments without b; steering (args[23]) sets the batch."""
    for b in range(args[23].shape[0]):
        _expert_one(*args, b)


@numba.njit(cache=True, nogil=True, parallel=True)
def _expert_parallel(*args):  # pragma: no cover - compiled
    for b in numba.prange(args[23].shape[0]):
        _expert_one(*args, b)


def solve_fused(expert, steering: np.ndarray, yaw_rate: np.ndarray, local_velocity: np.ndarray,
                obstacles: np.ndarray | None, goal: np.ndarray, goal_on: np.ndarray,
                obstacle_mask: np.ndarray | None):
    """(accel (..., P, 2), metric (..., P, 2, 2), controls (..., 2), raw (..., 2)) of
    ``expert`` (an Expert without extra RMPs) for the batch (...,); goal (..., 2) finite,
    goal_on (...,) in {0, 1} (``expert._goal``)."""
    v, p = expert.vehicle, expert.params
    batch = np.shape(yaw_rate)
    cars = int(np.prod(batch, dtype=np.int64))
    k = v.num_points
    if obstacles is None:
        obstacles = np.zeros((*batch, 0, 2))
    obstacles = np.asarray(obstacles, dtype=np.float64)
    m = obstacles.shape[-2]
    obstacles = np.ascontiguousarray(np.broadcast_to(obstacles, (*batch, m, 2)).reshape(cars, m, 2))
    if obstacle_mask is None:
        mask, has_mask = np.ones((1, 1)), False
    else:
        mask = np.ascontiguousarray(
            np.broadcast_to(obstacle_mask, (*batch, m)).reshape(cars, m), dtype=np.float64)
        has_mask = True
    flat = lambda x, *tail: np.ascontiguousarray(  # noqa: E731
        np.broadcast_to(np.asarray(x, dtype=np.float64), (*batch, *tail)).reshape(cars, *tail))
    accel = np.empty((cars, k, 2))
    metric = np.empty((cars, k, 2, 2))
    controls = np.empty((cars, 2))
    raw = np.empty((cars, 2))
    o = expert._obstacle_params
    solve = pick(_expert_serial, _expert_parallel)
    solve(v.points, expert._goal_weight, expert._avoid, expert._fused_gain,
          v.accel_gain.astype(np.float64), int(v.head_index), float(v.head_gain),
          float(expert._head_damping), float(v.head_distance), float(v.wheelbase),
          float(v.steering_rate_limit), p.jacobian == "exact", float(p.goal_attraction_gain),
          float(p.goal_damping), float(p.goal_epsilon), float(o.repel_gain), float(o.damping),
          float(o.offset), float(o.epsilon), o.weight_constant, float(o.metric_decay),
          float(o.cutoff) ** 2, float(p.rcond), flat(steering), flat(yaw_rate),
          flat(local_velocity, 2), obstacles, mask, has_mask, flat(goal, 2), flat(goal_on), accel,
          metric, controls, raw)
    return (accel.reshape(*batch, k, 2), metric.reshape(*batch, k, 2, 2),
            controls.reshape(*batch, 2), raw.reshape(*batch, 2))
