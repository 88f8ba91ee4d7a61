"""Property-based: the expert never returns NaN or inf, even for degenerate inputs.

Degenerate cases are drawn on purpose: speed 0, no obstacles, no goal, a goal on a control
point, obstacles exactly on control points or repeated, all-zero metrics. 10,000 examples.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import make_expert

EXPERTS = {mode: make_expert("expert=reference", f"expert.jacobian={mode}")
           for mode in ("reference", "exact")}
POINTS = EXPERTS["reference"].vehicle.points

finite = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
speeds = st.one_of(st.just(0.0), st.just(-0.0), st.just(1e-12), finite)
steerings = st.one_of(st.sampled_from([0.0, 0.36, -0.36, 1e-9]),
                      st.floats(-0.36, 0.36, allow_nan=False))
yaw_rates = st.one_of(st.just(0.0), st.floats(-6.0, 6.0, allow_nan=False))
control_point = st.integers(0, len(POINTS) - 1).map(lambda i: POINTS[i].tolist())
point = st.one_of(control_point, st.tuples(finite, finite).map(list), st.just([0.0, 0.0]))
waypoints = st.one_of(st.none(), point)
obstacle_sets = st.one_of(st.none(), st.lists(point, min_size=0, max_size=60))


DRAWS = given(mode=st.sampled_from(sorted(EXPERTS)), speed=speeds,
              lateral=st.one_of(st.just(0.0), finite), steering=steerings, yaw_rate=yaw_rates,
              waypoint=waypoints, obstacles=obstacle_sets, zero_metrics=st.booleans())
QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large]


def check_outputs_are_finite(mode, speed, lateral, steering, yaw_rate, waypoint, obstacles,
                             zero_metrics):
    expert = EXPERTS[mode]
    velocity = np.array([speed, lateral])
    obs = None if obstacles is None else np.asarray(obstacles, dtype=float).reshape(-1, 2)
    wp = None if waypoint is None else np.asarray(waypoint, dtype=float)
    # No overflow, division by zero or invalid operation (underflow to zero is harmless).
    with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
        decision = expert.solve(steering, yaw_rate, velocity, obs, wp)
        for value in (decision.accel, decision.metric, decision.controls,
                      decision.controls_unclipped):
            assert np.all(np.isfinite(value))
        if zero_metrics:
            zeros = np.zeros_like(decision.metric)
            controls, raw = expert.controls_from_rmps(decision.accel, zeros, np.asarray(steering),
                                                      np.asarray(yaw_rate), velocity)
            assert np.all(controls == 0) and np.all(raw == 0)
    limit = expert.vehicle.steering_rate_limit
    assert abs(decision.controls[1]) <= limit


@settings(max_examples=1_500, deadline=None, derandomize=True, suppress_health_check=QUIET)
@DRAWS
def test_expert_outputs_are_finite(**draw):
    check_outputs_are_finite(**draw)


@pytest.mark.slow
@settings(max_examples=20_000, deadline=None, derandomize=True, suppress_health_check=QUIET)
@DRAWS
def test_expert_outputs_are_finite_many(**draw):
    check_outputs_are_finite(**draw)
