"""expert.obstacle_surface=scan: a scan's end points read as surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import ConfigError
from neural_rmp.geometry2d import Shapes2D
from neural_rmp.rmp import CarState
from neural_rmp.rmp.scan_surfaces import scan_surfaces
from neural_rmp.scripted import Scenario, run_scenario, scan_obstacles
from neural_rmp.sim.world.sensors import LaserParams
from tests.conftest import make_expert

SURFACES = ("expert.obstacle_surface=scan",)
POINTS = ("expert.obstacle_surface=points",)


def test_wall_points_get_their_spacing_as_weight_and_the_wall_normal():
    """Beams from the origin onto the wall y = 0.5: each point weighs the half-way distance to its
    neighbours over the unit length, its normal is the wall's; a point far off is its own
    surface (weight 1, no normal); a masked point weighs 0 and splits the wall."""
    angles = np.deg2rad(np.arange(30.0, 151.0, 10.0))
    wall = np.stack((0.5 / np.tan(angles), np.full(angles.shape, 0.5)), -1)
    points = np.concatenate((wall, [[3.0, -2.0]]))
    weight, normal = scan_surfaces(points, None, jump=0.5, length=0.1)
    gaps = np.abs(np.diff(wall[:, 0]))
    expected = np.concatenate(([gaps[0]], 0.5 * (gaps[:-1] + gaps[1:]), [gaps[-1]])) / 0.1
    np.testing.assert_allclose(weight[:-1], expected, rtol=1e-12)
    np.testing.assert_allclose(np.abs(normal[:-1]), np.tile([0.0, 1.0], (len(wall), 1)),
                               atol=1e-12)
    assert weight[-1] == 1.0 and not normal[-1].any()
    mask = np.ones(len(points), bool)
    mask[6] = False
    weight_m, _ = scan_surfaces(points, mask, jump=0.5, length=0.1)
    assert weight_m[6] == 0.0
    np.testing.assert_allclose(weight_m[5], gaps[4] / 0.1)  # only its left neighbour remains


def test_surfaces_batch_like_single_scans():
    rng = np.random.default_rng(3)
    scans = rng.uniform(-1.0, 1.0, (4, 3, 20, 2))
    mask = rng.random((4, 3, 20)) > 0.2
    weight, normal = scan_surfaces(scans, mask, jump=0.4, length=0.05)
    for i in range(4):
        for j in range(3):
            w1, n1 = scan_surfaces(scans[i, j], mask[i, j], jump=0.4, length=0.05)
            np.testing.assert_array_equal(weight[i, j], w1)
            np.testing.assert_array_equal(normal[i, j], n1)


def _corridor(width: float) -> Shapes2D:
    h = width / 2
    return Shapes2D(Shapes2D.box(-3.0, -h, 8.0, h), np.zeros((0, 3)))


@pytest.mark.parametrize("speed", [0.0, 0.3])
def test_driving_along_walls_closes_on_none_of_them(speed):
    """A car on the axis of a straight 0.4 m corridor, its blind sector cast on the map: read as
    points, the walls push its control points along the corridor (the beams crowd near the
    laser; moving, each point ahead is one it closes on); read as surfaces, no control point's
    push along it is 2 % of the largest of those."""
    state = CarState(np.array(2.0), np.array(0.0), np.array(0.0), np.array(speed),
                     np.array(0.0), np.array(0.0))
    along = {}
    for name, extra in (("points", POINTS), ("scan", SURFACES)):
        expert = make_expert("expert=building", *extra)
        obstacles = scan_obstacles(expert, state, _corridor(0.4), LaserParams())
        force, _ = expert.obstacle_forms(state.yaw_rate, state.local_velocity, obstacles)
        along[name] = np.abs(force[..., 0]).max()
    assert along["points"] > 0.5
    assert along["scan"] < 0.02 * along["points"]


def test_surface_expert_drives_a_narrow_corridor_the_point_expert_creeps_in():
    """10 s into a straight 0.4 m corridor (0.12 m to spare per side) with the goal 6 m ahead: the
    surface-reading expert is out at the goal; the point-reading one has crept under 1 m."""
    scenario = Scenario("corridor", _corridor(0.4), (0.0, 0.0, 0.0), np.array([[6.0, 0.0]]))
    points = run_scenario(make_expert("expert=building", *POINTS), scenario, max_steps=100)
    surfaces = run_scenario(make_expert("expert=building", *SURFACES), scenario, max_steps=300)
    assert points.outcome == "timeout" and points.poses[-1, 0] < 1.0
    assert surfaces.outcome == "reached"


@pytest.mark.parametrize("overrides, message", [
    ((*SURFACES, "expert.rear_sensing=memory"), "beam order"),
    (("expert.obstacle_surface=walls",), "obstacle_surface"),
])
def test_bad_surface_settings_are_one_clear_error(overrides, message):
    with pytest.raises(ConfigError, match=message):
        make_expert("expert=building", *overrides)
