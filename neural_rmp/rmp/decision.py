"""The expert's whole decision for each car in one compiled loop (``expert.backend=fused``, the
default backend: the code that runs).

One pass per car in registers instead of ~100 numpy passes over (cars × points) arrays, built
from blocks that each compute one formula (docs/reference.md, "The RMPs and their combination"
and "Ackermann kinematics and the Jacobian"), each held by tests/test_decision_blocks.py to the
plain function it stands for:

==========================  =====================================  ==============================
block                       formula                                plain function
==========================  =====================================  ==============================
``_jacobian_coefficients``  θ̈ = ds v̇ + dk ψ̇ (Eq. (5), Fig. 3)       ``ackermann.point_jacobians``
``_point_velocity``         ẋ_p = v + ω × p                         ``ackermann.point_velocities``
``_goal_force``             α (g − x)/(‖g − x‖ + ε) − β ẋ, metric I  ``leaves.goal_rmp``
``_obstacle_forms``         Σ_o w s h hᵀ, Σ_o w s a (obstacle RMP)   ``leaves.obstacle_rmp``
``_heading_force``          G r (g_y − D ω) n̂, metric I              ``leaves.heading_rmp``
``_solve_sym2``             a_i = A_i⁺ f_i (Eq. (1)–(2)), Eq. (4)    ``algebra.solve_sym2``
``_velocity_bias``          b_p = ω × v − ω² p (exact mode)          ``ackermann.velocity_bias``
``_pullback_terms``         Σ Jᵀ A (ẍ − b), Σ Jᵀ A J (Eq. (3))       ``algebra.pullback``
==========================  =====================================  ==============================

:func:`_decide_car` chains them as :meth:`neural_rmp.rmp.expert.Expert.solve`'s array form
does (``backend=numba`` or ``numpy``), then applies the per-point accel gain and the
steering-rate clip; the whole agrees with the array form to rounding (test_expert.py holds
them to 1e-10 relative). Cars run on ``neural_rmp.threads`` threads.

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
    """M⁺ f for the symmetric 2×2 M = [[a, q], [q, c]]: Eq. (1)–(2)'s per-point resolve and
    Eq. (4)'s configuration-space resolve; equals :func:`algebra.solve_sym2`."""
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


@njit(cache=True, nogil=True, inline="always")
def _jacobian_coefficients(psi, speed, wheelbase, exact):  # pragma: no cover - compiled
    """(ds, dk) of θ̈ = ds v̇ + dk ψ̇ (Eq. (5), Fig. 3: β = atan(tan ψ / 2), ds = sin 2β / L,
    dk = 4 s cos 2β / (L (3 cos²ψ + 1)), times L in the reference mode); equals
    :func:`ackermann.yaw_rate_derivatives` as :func:`ackermann.point_jacobians` uses it."""
    beta = math.atan(0.5 * math.tan(psi))
    ds = math.sin(2.0 * beta) / wheelbase
    cos_psi = math.cos(psi)
    dk = 4.0 * speed * math.cos(2.0 * beta) / (wheelbase * (3.0 * cos_psi * cos_psi + 1.0))
    if not exact:
        dk = dk * wheelbase
    return ds, dk


@njit(cache=True, nogil=True, inline="always")
def _point_velocity(px, py, lvx, lvy, w):  # pragma: no cover - compiled
    """ẋ_p = v + ω × p of the point (px, py); equals :func:`ackermann.point_velocities`."""
    return lvx - w * py, lvy + w * px


@njit(cache=True, nogil=True, inline="always")
def _goal_force(px, py, vx, vy, gx, gy, active, gain, damping,
                epsilon):  # pragma: no cover - compiled
    """The goal RMP a = α (g − x)/(‖g − x‖ + ε) − β ẋ with metric ``active`` · I, as its
    force (metric I: the force is a); equals :func:`leaves.goal_rmp`."""
    dgx = gx - px
    dgy = gy - py
    dist = math.hypot(dgx, dgy)
    fx = (gain * dgx / (dist + epsilon) - damping * vx) * active
    fy = (gain * dgy / (dist + epsilon) - damping * vy) * active
    return fx, fy


@njit(cache=True, nogil=True, inline="always")
def _obstacle_forms(obstacles, mask, has_mask, normals, has_normals, b, px, py, vx, vy,
                   point_gain, repel_gain, damping, offset, epsilon, w_const, decay, cutoff2,
                   closing_speed, closing_floor):  # pragma: no cover - compiled
    """The obstacle RMPs of car b's point (px, py) moving at (vx, vy), summed over its
    obstacle points: force (fx, fy) and metric (m11, m12, m22); equals
    :func:`leaves.obstacle_rmp` summed (through :func:`obstacle_sums.point_obstacle_sums`)."""
    fx, fy, s11, s12, s22 = point_obstacle_sums(
        obstacles, mask, has_mask, normals, has_normals, b, px, py, damping * vx, damping * vy,
        -repel_gain * w_const * point_gain, repel_gain, offset, epsilon, decay, cutoff2,
        vx / closing_speed, vy / closing_speed, closing_floor)
    return fx, fy, s11 * w_const, s12 * w_const, s22 * w_const


@njit(cache=True, nogil=True, inline="always")
def _heading_force(gy, w, on, gain, lever, damping):  # pragma: no cover - compiled
    """The heading RMP's lateral force G r (g_y − D ω) with metric ``on`` · I; equals
    :func:`leaves.heading_rmp`."""
    return gain * lever * (gy - damping * w) * on


@njit(cache=True, nogil=True, inline="always")
def _velocity_bias(px, py, lvx, lvy, w):  # pragma: no cover - compiled
    """b_p = ω × v − ω² p (the exact mode solves J u = ẍ − b); equals
    :func:`ackermann.velocity_bias`."""
    return -w * lvy - w * w * px, w * lvx - w * w * py


@njit(cache=True, nogil=True, inline="always")
def _pullback_terms(a, q, c, j00, j01, j10, j11, tx, ty):  # pragma: no cover - compiled
    """One point's share of Eq. (3): Jᵀ A t (2,) and Jᵀ A J's (00, 01, 11) for the metric
    [[a, q], [q, c]], the Jacobian [[j00, j01], [j10, j11]] and target t; summed over the
    points it equals :func:`algebra.pullback`."""
    aj00 = a * j00 + q * j10
    aj10 = q * j00 + c * j10
    aj01 = a * j01 + q * j11
    aj11 = q * j01 + c * j11
    return (aj00 * tx + aj10 * ty, aj01 * tx + aj11 * ty, j00 * aj00 + j10 * aj10,
            j00 * aj01 + j10 * aj11, j01 * aj01 + j11 * aj11)


@njit(cache=True, nogil=True)
def _decide_car(consts, table, steering, yaw_rate, velocity, obstacles, mask, has_mask, normals,
                has_normals, goal, goal_on, accel_out, metric_out, controls, raw,
                b):  # pragma: no cover
    """Car b: per-point RMPs into accel_out (B, P, 2) and metric_out (B, P, 2, 2), controls
    [v̇, ψ̇] into raw (B, 2) and, with ψ̇ clipped, into controls (B, 2)."""
    head_index = int(consts[C_HEAD_INDEX])
    exact = consts[C_EXACT] != 0.0
    rcond = consts[C_RCOND]
    w = yaw_rate[b]
    lvx = velocity[b, 0]
    lvy = velocity[b, 1]
    gx = goal[b, 0]
    gy = goal[b, 1]
    on = goal_on[b]
    ds, dk = _jacobian_coefficients(steering[b], lvx, consts[C_WHEELBASE], exact)
    f0 = 0.0
    f1 = 0.0
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    for i in range(table.shape[0]):
        px = table[i, T_X]
        py = table[i, T_Y]
        vx, vy = _point_velocity(px, py, lvx, lvy, w)
        active = on * table[i, T_GOAL_WEIGHT]
        fx, fy = _goal_force(px, py, vx, vy, gx, gy, active, consts[C_GOAL_GAIN],
                             consts[C_GOAL_DAMPING], consts[C_GOAL_EPSILON])
        a = active
        q = 0.0
        c = active
        if table[i, T_AVOID] != 0.0:
            sfx, sfy, s11, s12, s22 = _obstacle_forms(
                obstacles, mask, has_mask, normals, has_normals, b, px, py, vx, vy,
                table[i, T_OBSTACLE_GAIN], consts[C_REPEL_GAIN], consts[C_DAMPING],
                consts[C_OFFSET], consts[C_EPSILON], consts[C_W_CONST], consts[C_DECAY],
                consts[C_CUTOFF2], consts[C_CLOSING_SPEED], consts[C_CLOSING_FLOOR])
            fx += sfx
            fy += sfy
            a += s11
            q += s12
            c += s22
        if i == head_index:
            fy += _heading_force(gy, w, on, consts[C_HEAD_GAIN], consts[C_HEAD_DISTANCE],
                                 consts[C_HEAD_DAMPING])
            a += on
            c += on
        ax, ay = _solve_sym2(a, q, c, fx, fy, rcond)  # Eq. (1)–(2): a_i = A_i⁺ f_i
        ax *= table[i, T_ACCEL_GAIN]
        ay *= table[i, T_ACCEL_GAIN]
        accel_out[b, i, 0] = ax
        accel_out[b, i, 1] = ay
        metric_out[b, i, 0, 0] = a
        metric_out[b, i, 0, 1] = q
        metric_out[b, i, 1, 0] = q
        metric_out[b, i, 1, 1] = c
        if exact:
            bx, by = _velocity_bias(px, py, lvx, lvy, w)
            ax -= bx
            ay -= by
        df0, df1, dm00, dm01, dm11 = _pullback_terms(a, q, c, 1.0 - py * ds, -py * dk,
                                                     px * ds, px * dk, ax, ay)
        f0 += df0
        f1 += df1
        m00 += dm00
        m01 += dm01
        m11 += dm11
    u0, u1 = _solve_sym2(m00, m01, m11, f0, f1, rcond)  # Eq. (4): u = (Σ Jᵀ A J)⁺ Σ Jᵀ A ẍ
    raw[b, 0] = u0
    raw[b, 1] = u1
    limit = consts[C_STEERING_RATE_LIMIT]
    controls[b, 0] = u0
    controls[b, 1] = min(max(u1, -limit), limit)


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
