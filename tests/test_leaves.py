"""Leaf RMPs: the goal, obstacle and heading formulas (docs/reference.md, "The RMPs and their
combination"), the fast obstacle
sums held to the plain formula, and extra RMPs."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.rmp.leaves import (
    DampingRMP,
    KeepRightRMP,
    LeafInputs,
    ObstacleParams,
    SpeedLimitRMP,
    goal_rmp,
    heading_rmp,
    obstacle_metric_weight,
    obstacle_rmp,
)
from neural_rmp.rmp.obstacle_sums import obstacle_sums_buffered, obstacle_sums_compiled

ALPHA, BETA, EPS = 0.18, 0.2, 0.01
OBSTACLE = ObstacleParams()  # the authors' minirccar values


def test_goal_rmp_terminal_speed_is_alpha_over_beta():
    # A free point mass driven by the goal RMP alone, far from the goal, reaches α/β = 0.9 m/s.
    x, v = np.zeros((1, 2)), np.zeros((1, 2))
    goal = np.array([500.0, 0.0])
    for _ in range(2000):
        accel, _ = goal_rmp(x, v, goal, np.ones(1), ALPHA, BETA, EPS)
        x, v = x + v * 0.05, v + accel * 0.05
    assert np.hypot(*v[0]) == pytest.approx(ALPHA / BETA, rel=1e-3)
    # And the acceleration vanishes exactly at that velocity.
    d = goal - x[0]
    at_terminal = (ALPHA / BETA) * d / (np.hypot(*d) + EPS)
    accel, metric = goal_rmp(x, at_terminal[None], goal, np.ones(1), ALPHA, BETA, EPS)
    np.testing.assert_allclose(accel, 0.0, atol=1e-15)
    np.testing.assert_allclose(metric[0], np.eye(2))


def test_goal_rmp_inactive_points_are_zero():
    accel, metric = goal_rmp(np.ones((3, 2)), np.ones((3, 2)), np.zeros(2),
                             np.array([1.0, 0.0, 1.0]), ALPHA, BETA, EPS)
    assert np.all(accel[1] == 0) and np.all(metric[1] == 0)
    np.testing.assert_allclose(metric[0], np.eye(2))


def test_obstacle_metric_weight_values():
    w = lambda d: obstacle_metric_weight(np.asarray(d), 1 / 16, 9.0, 0.49)  # noqa: E731
    assert w(0.49) == pytest.approx(1 / 16)
    assert w(0.18) == pytest.approx(1.0, rel=0.02)  # a single point weighs as much as the goal
    assert w(0.49 + np.log(2) / 9) == pytest.approx(1 / 32)
    assert w(50.0) < 1e-180
    assert np.all(np.diff(w(np.linspace(0, 3, 50))) < 0)


def brute_force_obstacle(point, velocity, obstacles, gain, k=0.2, eta=0.2, gamma=0.1, eps=0.001):
    """docs/reference.md, "The RMPs and their combination" obstacle RMP written per obstacle,
    combined by a direct loop."""
    force, metric = np.zeros(2), np.zeros((2, 2))
    for o in obstacles:
        d = np.linalg.norm(o - point)
        u = (o - point) / (d + eps)
        a = -k / (d + eps * k) * (gamma + eta * (u @ velocity)) * u * gain
        h = a / np.linalg.norm(a)
        m = (1 / 16) * np.exp(-9.0 * (d - 0.49)) * np.outer(h, h)
        force += m @ a
        metric += m
    return force, metric


def test_obstacle_rmp_matches_per_obstacle_formula(rng):
    points = rng.uniform(-0.2, 0.2, size=(5, 2))
    velocities = rng.normal(size=(5, 2))
    obstacles = rng.uniform(-2, 2, size=(17, 2))
    gains = np.array([25.0, 1.0, 1.0, 3.0, 1.0])
    force, metric = obstacle_rmp(points, velocities, obstacles, gains, None,
                                 OBSTACLE)
    for i in range(5):
        f_ref, m_ref = brute_force_obstacle(points[i], velocities[i], obstacles, gains[i])
        np.testing.assert_allclose(force[i], f_ref, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(metric[i], m_ref, rtol=1e-10, atol=1e-14)


def test_obstacle_rmp_masks_and_direction():
    point = np.zeros((1, 2))
    obstacles = np.array([[[0.3, 0.0], [0.0, 0.3]]])  # ahead and to the left
    force, metric = obstacle_rmp(point, np.zeros((1, 1, 2)), obstacles, np.ones(1),
                                 np.array([[True, False]]), OBSTACLE)
    assert force[0, 0, 0] < 0 and force[0, 0, 1] == 0  # pushed back from the obstacle ahead
    assert metric[0, 0, 1, 1] == 0 and metric[0, 0, 0, 0] > 0  # no cost sideways
    # An obstacle exactly on the point has no direction: zero force and metric, no NaN.
    on, m_on = obstacle_rmp(point, np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1), None,
                            OBSTACLE)
    assert np.all(on == 0) and np.all(m_on == 0)
    # Switching the metric off (a_w = 0) removes the obstacles' say entirely.
    f0, m0 = obstacle_rmp(point, np.zeros((1, 2)), obstacles[0], np.ones(1), None,
                          ObstacleParams(metric_scale=0.0))
    assert np.all(f0 == 0) and np.all(m0 == 0)


def test_heading_rmp_formula():
    accel_y, weight = heading_rmp(np.array([0.5, -0.2]), np.array([0.1, 0.0]),
                                  np.array([1.0, 0.0]), 1.5, 5.0, 0.18)
    assert accel_y[0] == pytest.approx(1.5 * (0.5 - 5.0 * 0.1) * 0.18)
    assert accel_y[1] == 0 and weight.tolist() == [1.0, 0.0]


def _inputs(velocities):
    n = velocities.shape[0]
    return LeafInputs(np.zeros((n, 2)), velocities, np.zeros(2), np.ones(()), np.zeros(()),
                      np.zeros(2))


def test_speed_limit_rmp_brakes_only_above_the_limit():
    leaf = SpeedLimitRMP(points=[0, 1], max_speed=0.5)
    force, metric = leaf(_inputs(np.array([[0.9, 0.0], [0.2, 0.3]])))
    assert force[0, 0] < 0 and metric[0, 0, 0] > 0.99 * leaf.weight
    assert force[1, 0] == 0 and metric[1, 0, 0] < 1e-5 * leaf.weight
    assert np.all(metric[..., 1, 1] == 0)  # steering stays free
    with pytest.raises(ValueError, match="max_speed must be > 0"):
        SpeedLimitRMP(points=[0], max_speed=-1)
    with pytest.raises(ValueError, match="must not repeat"):
        SpeedLimitRMP(points=[0, 0], max_speed=1)


def test_keep_right_and_damping_rmps():
    force, metric = KeepRightRMP(points=[0])(_inputs(np.zeros((1, 2))))
    assert force[0, 1] < 0 and metric[0, 0, 0] == 0
    vel = np.array([[0.3, -0.2]])
    force, metric = DampingRMP(points=[0], gain=2.0, weight=0.5)(_inputs(vel))
    np.testing.assert_allclose(np.linalg.solve(metric[0], force[0]), -2.0 * vel[0])


FAST_FORMS = {"buffered": obstacle_sums_buffered, "compiled": obstacle_sums_compiled}


@pytest.mark.parametrize("form", sorted(FAST_FORMS))
@pytest.mark.parametrize("with_mask", [False, True])
def test_fast_obstacle_sums_equal_the_plain_formula(rng, with_mask, form):
    points = rng.uniform(-0.2, 0.2, size=(9, 2))
    velocities = rng.normal(size=(4, 3, 9, 2))
    obstacles = rng.uniform(-3, 3, size=(4, 3, 50, 2))
    obstacles[0, 0, 0] = points[2]  # exactly on a control point
    mask = rng.uniform(size=(4, 3, 50)) < 0.7 if with_mask else None
    gains = rng.uniform(0.5, 25.0, size=9)
    args = (points, velocities, obstacles, gains, mask, OBSTACLE)
    f_plain, m_plain = obstacle_rmp(*args)
    f_fast, m_fast = FAST_FORMS[form](*args)
    np.testing.assert_allclose(f_fast, f_plain, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(m_fast, m_plain, rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("form", sorted(FAST_FORMS))
def test_closing_factor_weighs_each_obstacle_by_how_fast_the_point_closes_on_it(rng, form):
    """closing_floor s₀ < 1: each obstacle point's metric and force are its distance-alone
    terms times s₀ + (1 − s₀) clip(u·ẋ / v_s, 0, 1), obstacle by obstacle (the sums built here
    one obstacle at a time); a point at rest weighs s₀ of the paper's, one closing at v_s or
    faster the same, one moving away s₀."""
    from dataclasses import replace

    closing = replace(OBSTACLE, closing_floor=0.2, closing_speed=0.3)
    points = rng.uniform(-0.2, 0.2, size=(5, 2))
    velocities = rng.normal(scale=0.3, size=(3, 5, 2))
    obstacles = rng.uniform(-2, 2, size=(3, 30, 2))
    gains = rng.uniform(0.5, 5.0, size=5)
    f_got, m_got = FAST_FORMS[form](points, velocities, obstacles, gains, None, closing)
    f_want, m_want = np.zeros_like(f_got), np.zeros_like(m_got)
    for j in range(obstacles.shape[1]):
        one = obstacles[:, j:j + 1]
        f, m = obstacle_rmp(points, velocities, one, gains, None, OBSTACLE)
        toward = one - points[None]                                   # (3, 5, 2)
        rate = (toward * velocities).sum(-1) / (np.hypot(*toward.transpose(2, 0, 1)) + 1e-3)
        s = 0.2 + 0.8 * np.clip(rate / 0.3, 0.0, 1.0)
        f_want += s[..., None] * f
        m_want += s[..., None, None] * m
    np.testing.assert_allclose(f_got, f_want, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(m_got, m_want, rtol=1e-10, atol=1e-14)
    at_rest = FAST_FORMS[form](points, np.zeros_like(velocities), obstacles, gains, None, closing)
    paper = FAST_FORMS[form](points, np.zeros_like(velocities), obstacles, gains, None, OBSTACLE)
    np.testing.assert_allclose(at_rest[1], 0.2 * paper[1], rtol=1e-12)
    np.testing.assert_allclose(at_rest[0], 0.2 * paper[0], rtol=1e-12)


@pytest.mark.parametrize("form", sorted(FAST_FORMS))
def test_fast_obstacle_sums_with_surface_normals_equal_the_plain_formula(rng, form):
    """Weights for a mask, surface normals on some points (zero on the others), the closing
    metric on: the fast forms equal the plain formula."""
    from dataclasses import replace

    closing = replace(OBSTACLE, closing_floor=0.2, closing_speed=0.3)
    points = rng.uniform(-0.2, 0.2, size=(9, 2))
    velocities = rng.normal(scale=0.5, size=(4, 3, 9, 2))
    obstacles = rng.uniform(-3, 3, size=(4, 3, 50, 2))
    weights = rng.uniform(0.0, 3.0, size=(4, 3, 50))
    angle = rng.uniform(-np.pi, np.pi, size=(4, 3, 50))
    normals = np.stack((np.cos(angle), np.sin(angle)), -1) * (rng.uniform(size=(4, 3, 50, 1)) < 0.7)
    gains = rng.uniform(0.5, 25.0, size=9)
    f_plain, m_plain = obstacle_rmp(points, velocities, obstacles, gains, weights, closing,
                                    normals)
    fast = FAST_FORMS[form]
    f_fast, m_fast = (fast(points, velocities, obstacles, gains, weights, closing, None, normals)
                      if form == "buffered" else
                      fast(points, velocities, obstacles, gains, weights, closing, normals))
    np.testing.assert_allclose(f_fast, f_plain, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(m_fast, m_plain, rtol=1e-11, atol=1e-14)


def test_surface_normal_measures_the_closing_speed(rng):
    """A point whose surface normal is square to a control point's velocity is one it does not
    close on: its terms are those of the control point at rest. A normal along the line to the
    point (either sign) closes as fast as the point itself does."""
    from dataclasses import replace

    closing = replace(OBSTACLE, closing_floor=0.2, closing_speed=0.3, epsilon=1e-12)  # u unit
    points = np.array([[0.1, 0.05]])
    velocities = rng.normal(scale=0.4, size=(20, 1, 2))
    bearing = rng.uniform(-np.pi, np.pi, size=(20, 1))
    obstacles = points + rng.uniform(0.3, 1.0, size=(20, 1, 1)) * np.stack(
        (np.cos(bearing), np.sin(bearing)), -1)
    square = np.stack((-velocities[:, 0, 1], velocities[:, 0, 0]), -1)[:, None, :]
    square /= np.linalg.norm(square, axis=-1, keepdims=True)
    gains = np.array([3.0])
    got = obstacle_rmp(points, velocities, obstacles, gains, None, closing, square)
    rest = obstacle_rmp(points, np.zeros_like(velocities), obstacles, gains, None, closing)
    np.testing.assert_allclose(got[0], rest[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got[1], rest[1], rtol=1e-12, atol=1e-15)
    line = obstacles - points
    line /= -np.linalg.norm(line, axis=-1, keepdims=True)  # pointing away: turned toward it
    got = obstacle_rmp(points, velocities, obstacles, gains, None, closing, line)
    plain = obstacle_rmp(points, velocities, obstacles, gains, None, closing)
    np.testing.assert_allclose(got[0], plain[0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(got[1], plain[1], rtol=1e-9, atol=1e-15)


def test_obstacle_cutoff_leaves_out_exactly_the_far_points(rng):
    from dataclasses import replace

    points = rng.uniform(-0.2, 0.2, size=(6, 2))
    velocities = rng.normal(size=(3, 6, 2))
    obstacles = rng.uniform(-4, 4, size=(3, 40, 2))
    gains = rng.uniform(0.5, 5.0, size=6)
    cut = replace(OBSTACLE, cutoff=2.0)
    for form in (obstacle_rmp, obstacle_sums_buffered, obstacle_sums_compiled):
        f_cut, m_cut = form(points, velocities, obstacles, gains, None, cut)
        # The same sums point by point over only the obstacles within 2 m.
        for i in range(6):
            near = np.hypot(*(obstacles - points[i]).transpose(2, 0, 1)) <= 2.0
            f_near, m_near = obstacle_rmp(points[i:i + 1], velocities[:, i:i + 1], obstacles,
                                          gains[i:i + 1], near, OBSTACLE)
            np.testing.assert_allclose(f_cut[:, i], f_near[:, 0], rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(m_cut[:, i], m_near[:, 0], rtol=1e-12, atol=1e-15)
        f_all, _ = form(points, velocities, obstacles, gains, None, OBSTACLE)
        assert not np.allclose(f_cut, f_all, rtol=1e-14, atol=0)  # something was left out
