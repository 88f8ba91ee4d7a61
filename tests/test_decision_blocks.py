"""Each block of the fused decision kernel (``expert.backend=fused``, the default) against the
plain function it stands for: the Jacobian coefficients, point velocities, the goal, obstacle
and heading RMPs, the velocity bias, the per-point pull-back and the 2×2 resolve. The kernel as
a whole is held to the array form in test_expert.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neural_rmp.rmp import decision
from neural_rmp.rmp.ackermann import point_jacobians, point_velocities, velocity_bias
from neural_rmp.rmp.algebra import pullback, solve_sym2
from neural_rmp.rmp.leaves import ObstacleParams, goal_rmp, heading_rmp, obstacle_rmp

RTOL = 1e-12


@pytest.mark.parametrize("mode", ["reference", "exact"])
def test_jacobian_coefficients_build_the_point_jacobians(rng, mode):
    points = rng.uniform(-0.3, 0.3, (7, 2))
    wheelbase = 0.26
    for speed, steering in rng.uniform(-1.5, 1.5, (20, 2)):
        ds, dk = decision._jacobian_coefficients(steering * 0.4, speed, wheelbase,
                                                 mode == "exact")
        px, py = points[:, 0], points[:, 1]
        built = np.stack((np.stack((1.0 - py * ds, -py * dk), -1),
                          np.stack((px * ds, px * dk), -1)), -2)
        want = point_jacobians(points, np.array(speed), np.array(steering * 0.4), wheelbase, mode)
        np.testing.assert_allclose(built, want, rtol=RTOL, atol=1e-15)


def test_point_velocity_and_velocity_bias_equal_the_array_forms(rng):
    points = rng.uniform(-0.3, 0.3, (9, 2))
    velocity = rng.normal(size=2)
    w = float(rng.normal())
    got_v = np.array([decision._point_velocity(px, py, *velocity, w) for px, py in points])
    got_b = np.array([decision._velocity_bias(px, py, *velocity, w) for px, py in points])
    np.testing.assert_allclose(got_v, point_velocities(points, velocity, np.array(w)),
                               rtol=RTOL)
    np.testing.assert_allclose(got_b, velocity_bias(points, velocity, np.array(w)), rtol=RTOL)


def test_goal_force_is_the_goal_rmp(rng):
    points = rng.uniform(-0.3, 0.3, (9, 2))
    velocities = rng.normal(size=(9, 2))
    goal = rng.uniform(-4, 4, 2)
    active = (rng.random(9) > 0.3).astype(float)
    accel, metric = goal_rmp(points, velocities, goal, active, 0.18, 0.2, 0.01)
    got = np.array([decision._goal_force(*points[i], *velocities[i], *goal, active[i], 0.18,
                                         0.2, 0.01) for i in range(9)])
    np.testing.assert_allclose(got, accel, rtol=RTOL, atol=1e-15)  # metric I: force = accel
    np.testing.assert_array_equal(metric, active[:, None, None] * np.eye(2))


@pytest.mark.parametrize("variant", ["paper", "closing_cutoff_mask", "normals"])
def test_obstacle_forms_are_the_obstacle_rmps_summed(rng, variant):
    params = ObstacleParams(repel_gain=0.2, damping=0.2, offset=0.1, epsilon=0.001)
    mask = np.ones((1, 60))
    normals = np.zeros((1, 60, 2))
    if variant == "closing_cutoff_mask":
        params = ObstacleParams(cutoff=1.5, closing_floor=0.2, closing_speed=0.3)
        mask = (rng.random((1, 60)) > 0.3).astype(float)
    if variant == "normals":
        normals = rng.normal(size=(1, 60, 2))
        normals[0, ::3] = 0.0  # points of no surface keep the direction to them
    points = rng.uniform(-0.3, 0.3, (6, 2))
    velocities = rng.normal(size=(6, 2))
    obstacles = rng.uniform(-2.5, 2.5, (1, 60, 2))
    gains = rng.uniform(0.5, 20.0, 6)
    force, metric = obstacle_rmp(points, velocities[None], obstacles, gains, mask, params,
                                 normals if variant == "normals" else None)
    cutoff2 = math.inf if math.isinf(params.cutoff) else params.cutoff ** 2
    for i in range(6):
        fx, fy, m11, m12, m22 = decision._obstacle_forms(
            obstacles, mask, variant == "closing_cutoff_mask", normals, variant == "normals",
            0, *points[i], *velocities[i], gains[i], params.repel_gain, params.damping,
            params.offset, params.epsilon, params.weight_constant, params.metric_decay,
            cutoff2, params.closing_speed, params.closing_floor)
        np.testing.assert_allclose([fx, fy], force[0, i], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose([[m11, m12], [m12, m22]], metric[0, i], rtol=1e-10,
                                   atol=1e-14)


def test_heading_force_is_the_heading_rmp(rng):
    for gy, w, on in zip(rng.normal(size=10), rng.normal(size=10), [0.0, 1.0] * 5,
                         strict=True):
        lateral, weight = heading_rmp(np.array(gy), np.array(w), np.array(on), 1.4, 0.3, 0.2)
        assert decision._heading_force(gy, w, on, 1.4, 0.2, 0.3) == pytest.approx(
            float(lateral), rel=RTOL, abs=1e-15)
        assert weight == on


def test_pullback_terms_summed_are_the_pullback(rng):
    p = 12
    a = rng.uniform(0.1, 3.0, p)
    q = rng.uniform(-0.5, 0.5, p)
    c = rng.uniform(0.1, 3.0, p)
    metric = np.stack((np.stack((a, q), -1), np.stack((q, c), -1)), -2)
    jac = rng.normal(size=(p, 2, 2))
    target = rng.normal(size=(p, 2))
    force, config_metric = pullback(target, metric, jac)
    terms = np.array([decision._pullback_terms(a[i], q[i], c[i], *jac[i].ravel(), *target[i])
                      for i in range(p)]).sum(axis=0)
    np.testing.assert_allclose(terms[:2], force, rtol=1e-11)
    np.testing.assert_allclose(terms[2:], config_metric[[0, 0, 1], [0, 1, 1]], rtol=1e-11)


def test_solve_sym2_is_the_algebra_resolve_including_singular_metrics(rng):
    cases = [rng.normal(size=(2, 2)) for _ in range(30)]
    cases = [m @ m.T for m in cases]
    cases += [np.outer(v, v) for v in rng.normal(size=(5, 2))]  # rank one: the pseudo-inverse
    cases += [np.zeros((2, 2))]
    for m in cases:
        f = rng.normal(size=2)
        got = decision._solve_sym2(m[0, 0], m[0, 1], m[1, 1], *f, 1e-9)
        np.testing.assert_allclose(got, solve_sym2(m, f, 1e-9), rtol=1e-10, atol=1e-13)
