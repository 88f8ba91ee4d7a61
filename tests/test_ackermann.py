"""Ackermann model: Jacobians against finite differences of the kinematics, integration limits."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.rmp.ackermann import (
    CarState,
    integrate,
    point_jacobians,
    point_velocities,
    slip_angle,
    velocity_bias,
    yaw_rate,
    yaw_rate_derivatives,
)

# (speed m/s, steering rad, heading rad): forward, reversing, straight, full lock, at rest.
STATES = [(0.7, 0.2, 0.3), (-0.45, -0.3, 2.0), (1.2, 0.0, -1.0), (0.3, 0.36, 4.0),
          (-1.0, 0.36, -2.5), (0.0, -0.1, 0.0), (2.0, -0.36, 1.0)]


def world_point_velocity(theta, speed, steering, point, wheelbase):
    """d/dt of p_world = P + R(θ) p for the kinematic model (ω = s sin 2β / L), world frame."""
    w = yaw_rate(speed, steering, wheelbase)
    c, s = np.cos(theta), np.sin(theta)
    px, py = point
    return np.array([speed * c + w * (-s * px - c * py), speed * s + w * (c * px - s * py)])


def finite_difference_accel(theta, speed, steering, point, wheelbase, controls, h=1e-6):
    """Robot-frame acceleration of a body point along the flow θ̇ = ω, ṡ = v̇, ψ̇ = u₁."""
    rates = np.array([yaw_rate(speed, steering, wheelbase), controls[0], controls[1]])
    q = np.array([theta, speed, steering])
    accel = np.zeros(2)
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        plus = world_point_velocity(*(q + dq), point, wheelbase)
        minus = world_point_velocity(*(q - dq), point, wheelbase)
        accel += (plus - minus) / (2 * h) * rates[k]
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * accel[0] + s * accel[1], -s * accel[0] + c * accel[1]])


@pytest.mark.parametrize("speed,steering,theta", STATES)
def test_exact_jacobian_and_bias_equal_finite_differences(reference_expert, speed, steering,
                                                          theta):
    vehicle = reference_expert.vehicle
    L = vehicle.wheelbase
    points = vehicle.points
    jac = point_jacobians(points, np.array(speed), np.array(steering), L, "exact")
    omega = np.array(yaw_rate(speed, steering, L))
    v_local = np.array([speed, 0.0])
    bias = velocity_bias(points, v_local, omega)
    for i, point in enumerate(points):
        at_zero = finite_difference_accel(theta, speed, steering, point, L, np.zeros(2))
        np.testing.assert_allclose(bias[i], at_zero, atol=1e-7)
        for k in range(2):
            u = np.eye(2)[k]
            column = finite_difference_accel(theta, speed, steering, point, L, u) - at_zero
            np.testing.assert_allclose(jac[i, :, k], column, atol=1e-6)
        rng_u = np.array([0.37, -1.3])
        np.testing.assert_allclose(
            jac[i] @ rng_u + bias[i],
            finite_difference_accel(theta, speed, steering, point, L, rng_u), atol=1e-6)


def test_reference_jacobian_is_the_authors_form(reference_expert):
    vehicle = reference_expert.vehicle
    speed = np.array([0.8, -0.4, 0.0])
    steering = np.array([0.25, -0.3, 0.1])
    exact = point_jacobians(vehicle.points, speed, steering, vehicle.wheelbase, "exact")
    ref = point_jacobians(vehicle.points, speed, steering, vehicle.wheelbase, "reference")
    np.testing.assert_allclose(ref[..., 0], exact[..., 0])
    np.testing.assert_allclose(ref[..., 1], exact[..., 1] * vehicle.wheelbase)  # no 1/L
    # At rest the steering column vanishes: the car cannot steer before it moves.
    assert np.all(ref[2, :, :, 1] == 0.0) and np.all(exact[2, :, :, 1] == 0.0)
    with pytest.raises(ValueError, match="unknown Jacobian mode"):
        point_jacobians(vehicle.points, speed, steering, vehicle.wheelbase, "nope")


def test_yaw_rate_derivatives_equal_finite_differences():
    L, h = 0.16, 1e-7
    for speed, steering, _ in STATES:
        d_s, d_psi = yaw_rate_derivatives(np.array(speed), np.array(steering), L)
        fd_s = (yaw_rate(speed + h, steering, L) - yaw_rate(speed - h, steering, L)) / (2 * h)
        fd_psi = (yaw_rate(speed, steering + h, L) - yaw_rate(speed, steering - h, L)) / (2 * h)
        assert d_s == pytest.approx(fd_s, rel=1e-6, abs=1e-8)
        assert d_psi == pytest.approx(fd_psi, rel=1e-6, abs=1e-8)
    assert slip_angle(np.array(0.36)) == pytest.approx(np.arctan(np.tan(0.36) / 2))


def test_point_velocities_rigid_body():
    points = np.array([[0.18, 0.0], [0.0, 0.08], [-0.13, -0.08]])
    vel = point_velocities(points, np.array([0.5, 0.0]), np.array(2.0))
    np.testing.assert_allclose(vel, [[0.5, 0.36], [0.5 - 0.16, 0.0], [0.5 + 0.16, -0.26]])


def test_integration_order_and_limits(reference_expert):
    vehicle = reference_expert.vehicle
    state = CarState(*(np.array(v) for v in (1.0, 2.0, 0.5, 0.8, 0.3, 0.4)))
    dt = 0.1
    nxt = integrate(state, np.array([0.5, 10.0]), vehicle, dt)
    # Position and heading advance with the old velocity and yaw rate.
    assert nxt.x == pytest.approx(1.0 + 0.8 * np.cos(0.5) * dt)
    assert nxt.y == pytest.approx(2.0 + 0.8 * np.sin(0.5) * dt)
    assert nxt.theta == pytest.approx(0.5 + 0.4 * dt)
    projected = 0.8 * np.cos(0.4 * dt)
    assert nxt.speed == pytest.approx(projected + 0.5 * dt)
    # The yaw rate uses the old steering angle (one step late, as the authors' code).
    assert nxt.yaw_rate == pytest.approx(yaw_rate(projected, 0.3, vehicle.wheelbase))
    # Steering rate clipped to 3.2 rad/s, angle to ±0.36 rad.
    assert nxt.steering == pytest.approx(min(0.3 + 3.2 * dt, 0.36))
    back = integrate(nxt, np.array([0.0, -100.0]), vehicle, dt)
    assert back.steering == pytest.approx(nxt.steering - 3.2 * dt)


def test_speed_cap():
    from dataclasses import replace

    from tests.conftest import make_expert

    vehicle = make_expert("vehicle.speed_cap=0.5").vehicle
    assert vehicle.speed_cap == 0.5
    state = CarState.at_rest(np.zeros(2))
    for _ in range(50):
        state = integrate(state, np.array([[3.0, 0.0], [-3.0, 0.0]]), vehicle, 0.1)
    np.testing.assert_allclose(state.speed, [0.5, -0.5])
    assert replace(vehicle, speed_cap=None).speed_cap is None


def test_frame_transforms_round_trip(rng):
    state = CarState(*(rng.normal(size=5) for _ in range(6)))
    world = rng.normal(size=(5, 7, 2))
    np.testing.assert_allclose(state.to_world_frame(state.to_robot_frame(world)), world)
    # A point one metre ahead of a car facing +y lies at (x, y + 1).
    car = CarState.at_rest(1.0, 2.0, np.pi / 2)
    np.testing.assert_allclose(car.to_world_frame(np.array([[1.0, 0.0]])), [[1.0, 3.0]],
                               atol=1e-12)


def test_scatter_replaces_the_chosen_cars_and_leaves_the_batch_alone():
    batch = CarState.at_rest(np.arange(5.0), np.zeros(5), np.zeros(5))
    part = CarState(np.array([10.0, 11.0]), np.array([1.0, 2.0]), np.array([0.1, 0.2]),
                    np.array([0.5, 0.6]), np.array([0.01, 0.02]), np.array([0.3, 0.4]))
    out = batch.scatter(np.array([1, 3]), part)
    chosen = out.select(np.array([1, 3]))
    for name in ("x", "y", "theta", "speed", "steering", "yaw_rate"):
        np.testing.assert_array_equal(getattr(chosen, name), getattr(part, name))
        np.testing.assert_array_equal(getattr(out.select(np.array([0, 2, 4])), name),
                                      getattr(batch.select(np.array([0, 2, 4])), name))
    assert batch.x[1] == 1.0  # the batch itself is unchanged
