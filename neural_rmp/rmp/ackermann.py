"""Ackermann (kinematic bicycle) model: slip angle, yaw rate, control-point Jacobians, integration.

Robot frame: origin at the wheelbase midpoint, x forward, y left; metres, radians, seconds.
Controls u = [v̇, ψ̇]: forward acceleration (m/s²) and steering rate (rad/s).
Model (docs/reference.md, "Ackermann kinematics and the Jacobian"): β = atan(tan ψ / 2), ω = s·sin
2β / L with s the signed speed along
the heading; the reference point moves along the heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from neural_rmp.geometry2d import pairs
from neural_rmp.rmp.vehicle import Vehicle

JacobianMode = Literal["reference", "exact"]
JACOBIAN_MODES: tuple[str, ...] = ("reference", "exact")


def slip_angle(steering: np.ndarray) -> np.ndarray:
    """β = atan(tan ψ / 2), rad."""
    return np.arctan(0.5 * np.tan(steering))


def yaw_rate(speed: np.ndarray, steering: np.ndarray, wheelbase: float) -> np.ndarray:
    """ω = s·sin 2β(ψ) / L, rad/s."""
    return speed * np.sin(2.0 * slip_angle(steering)) / wheelbase


def yaw_rate_derivatives(
    speed: np.ndarray, steering: np.ndarray, wheelbase: float
) -> tuple[np.ndarray, np.ndarray]:
    """∂ω/∂s = sin 2β / L and ∂ω/∂ψ = 4 s cos 2β / (L (3 cos²ψ + 1)), the exact θ̈ coefficients."""
    beta = slip_angle(steering)
    d_speed = np.sin(2.0 * beta) / wheelbase
    d_steer = 4.0 * speed * np.cos(2.0 * beta) / (wheelbase * (3.0 * np.cos(steering) ** 2 + 1.0))
    return d_speed, d_steer


def point_jacobians(
    points: np.ndarray,
    speed: np.ndarray,
    steering: np.ndarray,
    wheelbase: float,
    mode: JacobianMode = "reference",
) -> np.ndarray:
    """∂ẍ_p/∂u for control points (P, 2): (..., P, 2, 2), robot frame.

    J_p = [[1, 0, −p_y], [0, 1, p_x]] · T with T mapping [v̇, ψ̇] to body [a_x, a_y, θ̈]:
    a_x = v̇, a_y = 0, θ̈ = (sin 2β / L) v̇ + k ψ̇. ``exact``: k = ∂ω/∂ψ. ``reference``: the
    authors' k = 4 s cos 2β / (3 cos²ψ + 1), i.e. without the 1/L (their gains were tuned with it).
    """
    d_speed, d_steer = yaw_rate_derivatives(speed, steering, wheelbase)
    if mode == "reference":
        d_steer = d_steer * wheelbase
    elif mode != "exact":
        raise ValueError(f"unknown Jacobian mode {mode!r}; expected one of {JACOBIAN_MODES}")
    px = points[:, 0]
    py = points[:, 1]
    ds = d_speed[..., None]
    dk = d_steer[..., None]
    jac = np.empty((*np.shape(speed), points.shape[0], 2, 2))
    jac[..., 0, 0] = 1.0 - py * ds
    jac[..., 0, 1] = -py * dk
    jac[..., 1, 0] = px * ds
    jac[..., 1, 1] = px * dk
    return jac


def point_velocities(
    points: np.ndarray, local_velocity: np.ndarray, yaw_rate_: np.ndarray
) -> np.ndarray:
    """ẋ_p = v + ω × p = v + ω (−p_y, p_x) for points (P, 2): (..., P, 2), robot frame, m/s."""
    w = yaw_rate_[..., None]
    vx = local_velocity[..., 0:1] - w * points[:, 1]
    vy = local_velocity[..., 1:2] + w * points[:, 0]
    return np.stack((vx, vy), axis=-1)


def velocity_bias(
    points: np.ndarray, local_velocity: np.ndarray, yaw_rate_: np.ndarray
) -> np.ndarray:
    """Velocity-product terms b_p of ẍ_p = J_p u + b_p: (..., P, 2), robot frame, m/s².

    From differentiating p_world = P + R(θ) p: b_p = ω × v − ω² p (the paper's (v²/L) sin 2β
    term plus the centripetal term of points off the origin). The ``exact`` mode folds it into
    the desired accelerations (solves J u = ẍ − b).
    """
    w = yaw_rate_[..., None]
    w2 = w * w
    bx = -w * local_velocity[..., 1:2] - w2 * points[:, 0]
    by = w * local_velocity[..., 0:1] - w2 * points[:, 1]
    return np.stack((bx, by), axis=-1)


@dataclass(frozen=True)
class CarState:
    """State of a batch of cars; every field has the same batch shape (...,).

    x, y: position of the wheelbase midpoint in the world, m. theta: heading, rad.
    speed: signed speed along the heading, m/s. steering: steering angle ψ, rad.
    yaw_rate: ω, rad/s (a state of its own: the authors' integrator updates it one step late).
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    speed: np.ndarray
    steering: np.ndarray
    yaw_rate: np.ndarray

    @classmethod
    def at_rest(
        cls, x: float | np.ndarray = 0.0, y: float | np.ndarray = 0.0,
        theta: float | np.ndarray = 0.0,
    ) -> CarState:
        """Cars standing still with straight wheels at the given poses."""
        x, y, theta = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, theta)))
        zero = np.zeros_like(x)
        return cls(x.copy(), y.copy(), theta.copy(), zero, zero.copy(), zero.copy())

    @property
    def local_velocity(self) -> np.ndarray:
        """Velocity of the reference point in the robot frame, (..., 2), m/s."""
        return pairs(self.speed, 0.0)

    @property
    def position(self) -> np.ndarray:
        """(..., 2) world position, m."""
        return pairs(self.x, self.y)

    def to_robot_frame(self, world_points: np.ndarray) -> np.ndarray:
        """World points (..., M, 2) → robot frame (..., M, 2)."""
        c = np.cos(self.theta)[..., None]
        s = np.sin(self.theta)[..., None]
        dx = world_points[..., 0] - self.x[..., None]
        dy = world_points[..., 1] - self.y[..., None]
        return pairs(c * dx + s * dy, -s * dx + c * dy)

    def to_world_frame(self, robot_points: np.ndarray) -> np.ndarray:
        """Robot-frame points (..., M, 2) → world (..., M, 2)."""
        c = np.cos(self.theta)[..., None]
        s = np.sin(self.theta)[..., None]
        px = robot_points[..., 0]
        py = robot_points[..., 1]
        return pairs(self.x[..., None] + c * px - s * py, self.y[..., None] + s * px + c * py)

    def select(self, index: np.ndarray | slice | int) -> CarState:
        """The cars at ``index`` of the batch."""
        return CarState(*(np.asarray(getattr(self, f))[index] for f in _FIELDS))

    def scatter(self, index: np.ndarray | slice | int, part: CarState) -> CarState:
        """A copy of the batch with the cars at ``index`` replaced by ``part``."""
        fields = []
        for name in _FIELDS:
            values = np.array(getattr(self, name), dtype=float, copy=True)
            values[index] = getattr(part, name)
            fields.append(values)
        return CarState(*fields)


_FIELDS = ("x", "y", "theta", "speed", "steering", "yaw_rate")


def integrate(state: CarState, controls: np.ndarray, vehicle: Vehicle, dt: float) -> CarState:
    """Advance the cars one step of ``dt`` seconds with controls (..., 2) = [v̇, ψ̇].

    The authors' order (docs/reference.md, "Integration"): position += velocity·dt and heading +=
    ω·dt with the
    old values; s = old velocity projected on the new heading; speed ← s + v̇·dt (then the
    optional speed cap); ω ← s·sin 2β(ψ_old)/L; ψ ← clip(ψ + clip(ψ̇)·dt, ±limit).
    """
    accel = controls[..., 0]
    rate_limit = vehicle.steering_rate_limit
    steer_rate = np.minimum(np.maximum(controls[..., 1], -rate_limit), rate_limit)
    x = state.x + state.speed * np.cos(state.theta) * dt
    y = state.y + state.speed * np.sin(state.theta) * dt
    turn = state.yaw_rate * dt
    theta = state.theta + turn
    projected = state.speed * np.cos(turn)
    speed = projected + accel * dt
    if vehicle.speed_cap is not None:
        speed = np.clip(speed, -vehicle.speed_cap, vehicle.speed_cap)
    omega = yaw_rate(projected, state.steering, vehicle.wheelbase)
    limit = vehicle.steering_limit
    steering = np.minimum(np.maximum(state.steering + steer_rate * dt, -limit), limit)
    return CarState(x, y, theta, speed, steering, omega)
