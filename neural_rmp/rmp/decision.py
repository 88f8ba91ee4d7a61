"""The expert's whole decision for each car in one compiled loop (``expert.backend=fused``).

The same formulas as :meth:`neural_rmp.rmp.expert.Expert.solve` in its array form (docs/
reference.md, "The RMPs and their combination" and "Ackermann kinematics and the Jacobian"): per
car, the control points' velocities, the goal RMP, the obstacle RMP sums,
the heading RMP, the per-point resolve a_i = A_i⁺ f_i × accel gain, the Ackermann Jacobians
(reference or exact, with the exact mode's velocity terms), the pull-back Σ Jᵀ A J, Σ Jᵀ A ẍ and
the configuration-space resolve with the steering-rate clip — one pass in registers instead of
~100 numpy passes over (cars × points) arrays. It agrees with the array form to rounding (tests
hold them to 1e-10 relative). Cars run on ``neural_rmp.threads`` threads.

The kernel takes two packed tables built once per Expert (:func:`pack_decision`): the scalar
constants ``consts`` (indices ``C_*``) and the per-point table ``table`` (P, 6) (columns
``T_*``). Robot frame, metres, seconds.
"""

from __future__ import annotations

import math

import numpy as np

from neural_rmp.compiled import njit, prange
from neural_rmp.rmp.algebra import ABS_TINY
from neural_rmp.rmp.obstacle_sums import flat_normals, point_obstacle_sums
from neural_rmp.threads import pick

# consts: the decision's scalar constants
(C_HEAD_INDEX, C_HEAD_GAIN, C_HEAD_DAMPING, C_HEAD_DISTANCE, C_WHEELBASE, C_STEERING_RATE_LIMIT,
 C_EXACT, C_GOAL_GAIN, C_GOAL_DAMPING, C_GOAL_EPSILON, C_REPEL_GAIN, C_DAMPING, C_OFFSET,
 C_EPSILON, C_W_CONST, C_DECAY, C_CUTOFF2, C_RCOND, C_CLOSING_SPEED, C_CLOSING_FLOOR) = range(20)
N_CONSTS = 20
# table: per control point
T_X, T_Y, T_GOAL_WEIGHT, T_AVOID, T_OBSTACLE_GAIN, T_ACCEL_GAIN = range(6)
N_COLUMNS = 6


@njit(cache=True, nogil=True, inline="always")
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


@njit(cache=True, nogil=True)
def _decide_car(consts, table, steering, yaw_rate, velocity, obstacles, mask, has_mask, normals,
                has_normals, goal, goal_on, accel_out, metric_out, controls, raw,
                b):  # pragma: no cover
    """Car b: per-point RMPs into accel_out (B, P, 2) and metric_out (B, P, 2, 2), controls
    [v̇, ψ̇] into raw (B, 2) and, with ψ̇ clipped, into controls (B, 2)."""
    head_index = int(consts[C_HEAD_INDEX])
    head_gain = consts[C_HEAD_GAIN]
    head_damping = consts[C_HEAD_DAMPING]
    head_distance = consts[C_HEAD_DISTANCE]
    wheelbase = consts[C_WHEELBASE]
    steering_rate_limit = consts[C_STEERING_RATE_LIMIT]
    exact = consts[C_EXACT] != 0.0
    goal_gain = consts[C_GOAL_GAIN]
    goal_damping = consts[C_GOAL_DAMPING]
    goal_epsilon = consts[C_GOAL_EPSILON]
    repel_gain = consts[C_REPEL_GAIN]
    damping = consts[C_DAMPING]
    offset = consts[C_OFFSET]
    epsilon = consts[C_EPSILON]
    w_const = consts[C_W_CONST]
    decay = consts[C_DECAY]
    cutoff2 = consts[C_CUTOFF2]
    rcond = consts[C_RCOND]
    closing_speed = consts[C_CLOSING_SPEED]
    closing_floor = consts[C_CLOSING_FLOOR]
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
    for i in range(table.shape[0]):
        px = table[i, T_X]
        py = table[i, T_Y]
        vx = lvx - w * py
        vy = lvy + w * px
        # Goal RMP: a = α (g − x)/(‖g − x‖ + ε) − β ẋ, metric I, on the goal points.
        active = on * table[i, T_GOAL_WEIGHT]
        dgx = gx - px
        dgy = gy - py
        dist = math.hypot(dgx, dgy)
        fx = (goal_gain * dgx / (dist + goal_epsilon) - goal_damping * vx) * active
        fy = (goal_gain * dgy / (dist + goal_epsilon) - goal_damping * vy) * active
        a = active
        q = 0.0
        c = active
        if table[i, T_AVOID] != 0.0:  # obstacle RMP sums (obstacle_sums.point_obstacle_sums)
            sfx, sfy, s11, s12, s22 = point_obstacle_sums(
                obstacles, mask, has_mask, normals, has_normals, b, px, py, damping * vx,
                damping * vy,
                -repel_gain * w_const * table[i, T_OBSTACLE_GAIN], repel_gain, offset, epsilon,
                decay, cutoff2, vx / closing_speed, vy / closing_speed, closing_floor)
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
        ax *= table[i, T_ACCEL_GAIN]
        ay *= table[i, T_ACCEL_GAIN]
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


@njit(cache=True, nogil=True)
def _decide_serial(consts, table, steering, *rest):  # pragma: no cover - compiled
    for b in range(steering.shape[0]):
        _decide_car(consts, table, steering, *rest, b)


@njit(cache=True, nogil=True, parallel=True)
def _decide_parallel(consts, table, steering, *rest):  # pragma: no cover - compiled
    for b in prange(steering.shape[0]):
        _decide_car(consts, table, steering, *rest, b)


def pack_decision(vehicle, params, obstacle, head_damping: float, goal_weight: np.ndarray,
                  avoid: np.ndarray, obstacle_gain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(consts (N_CONSTS,), table (P, N_COLUMNS)) of an expert: ``vehicle`` (Vehicle),
    ``params`` (ExpertParams), ``obstacle`` (ObstacleParams), the heading damping in use, and
    per point the goal weight, whether it avoids obstacles and its obstacle gain."""
    consts = np.zeros(N_CONSTS)
    consts[C_HEAD_INDEX] = vehicle.head_index
    consts[C_HEAD_GAIN] = vehicle.head_gain
    consts[C_HEAD_DAMPING] = head_damping
    consts[C_HEAD_DISTANCE] = vehicle.head_distance
    consts[C_WHEELBASE] = vehicle.wheelbase
    consts[C_STEERING_RATE_LIMIT] = vehicle.steering_rate_limit
    consts[C_EXACT] = params.jacobian == "exact"
    consts[C_GOAL_GAIN] = params.goal_attraction_gain
    consts[C_GOAL_DAMPING] = params.goal_damping
    consts[C_GOAL_EPSILON] = params.goal_epsilon
    consts[C_REPEL_GAIN] = obstacle.repel_gain
    consts[C_DAMPING] = obstacle.damping
    consts[C_OFFSET] = obstacle.offset
    consts[C_EPSILON] = obstacle.epsilon
    consts[C_W_CONST] = obstacle.weight_constant
    consts[C_DECAY] = obstacle.metric_decay
    consts[C_CUTOFF2] = float(obstacle.cutoff) ** 2
    consts[C_RCOND] = params.rcond
    consts[C_CLOSING_SPEED] = obstacle.closing_speed
    consts[C_CLOSING_FLOOR] = obstacle.closing_floor
    table = np.zeros((vehicle.num_points, N_COLUMNS))
    table[:, T_X:T_Y + 1] = vehicle.points
    table[:, T_GOAL_WEIGHT] = goal_weight
    table[:, T_AVOID] = avoid
    table[:, T_OBSTACLE_GAIN] = obstacle_gain
    table[:, T_ACCEL_GAIN] = vehicle.accel_gain
    return consts, table


def decide(consts: np.ndarray, table: np.ndarray, steering: np.ndarray, yaw_rate: np.ndarray,
           local_velocity: np.ndarray, obstacles: np.ndarray | None, goal: np.ndarray,
           goal_on: np.ndarray, obstacle_mask: np.ndarray | None,
           normals: np.ndarray | None = None):
    """(accel (..., P, 2), metric (..., P, 2, 2), controls (..., 2), raw (..., 2)) of the expert
    packed in (``consts``, ``table``) (:func:`pack_decision`; no extra RMPs) for the batch
    (...,): steering ψ rad, yaw_rate ω rad/s, local_velocity (..., 2) m/s, obstacles
    (..., M, 2) m, goal (..., 2) m finite, goal_on (...,) in {0, 1}, obstacle_mask (..., M)
    (bool or weights), the obstacle points' surface normals (..., M, 2) or None."""
    batch = np.shape(yaw_rate)
    cars = math.prod(batch)
    k = table.shape[0]
    if obstacles is None:
        obstacles = np.zeros((*batch, 0, 2))
    obstacles = np.asarray(obstacles, dtype=np.float64)
    m = obstacles.shape[-2]
    if obstacles.shape != (*batch, m, 2):
        obstacles = np.broadcast_to(obstacles, (*batch, m, 2))
    obstacles = np.ascontiguousarray(obstacles.reshape(cars, m, 2))
    if obstacle_mask is None:
        mask, has_mask = np.ones((1, 1)), False
    else:
        if np.shape(obstacle_mask) != (*batch, m):
            obstacle_mask = np.broadcast_to(obstacle_mask, (*batch, m))
        mask = np.ascontiguousarray(np.reshape(obstacle_mask, (cars, m)), dtype=np.float64)
        has_mask = True
    def flat(x, *tail: int) -> np.ndarray:
        """``x`` broadcast to (*batch, *tail), as contiguous float64 (cars, *tail)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (*batch, *tail):
            x = np.broadcast_to(x, (*batch, *tail))
        return np.ascontiguousarray(x.reshape(cars, *tail))

    accel = np.empty((cars, k, 2))
    metric = np.empty((cars, k, 2, 2))
    controls = np.empty((cars, 2))
    raw = np.empty((cars, 2))
    solve = pick(_decide_serial, _decide_parallel)
    normals_flat, has_normals = flat_normals(normals, batch, m)
    solve(consts, table, flat(steering), flat(yaw_rate), flat(local_velocity, 2), obstacles, mask,
          has_mask, normals_flat, has_normals, flat(goal, 2), flat(goal_on), accel, metric,
          controls, raw)
    return (accel.reshape(*batch, k, 2), metric.reshape(*batch, k, 2, 2),
            controls.reshape(*batch, 2), raw.reshape(*batch, 2))
