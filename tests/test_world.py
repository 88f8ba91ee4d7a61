"""The pybullet world, the laser (both backends, against analytic distances), the camera and
the footprint collision test."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from neural_rmp.geometry2d import Shapes2D, cast_rays
from neural_rmp.rmp import CarState
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan
from neural_rmp.sim.maps.layout import Box, Cylinder
from neural_rmp.sim.planning.planner import Planner
from neural_rmp.sim.spaces import registry
from neural_rmp.sim.world.collision import FootprintChecker
from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams
from neural_rmp.sim.world.world import World, rectangles_from_grid

MINI_OUTLINE = np.array([[0.18, 0], [0.13, 0.08], [0.065, 0.08], [0, 0.08], [-0.065, 0.08],
                         [-0.13, 0.08], [-0.13, 0], [-0.13, -0.08], [-0.065, -0.08], [0, -0.08],
                         [0.065, -0.08], [0.13, -0.08]])


def box_room() -> World:
    """A 4 m × 3 m room (inner faces at x = 0, 4 and y = 0, 3) with a pillar and a bin."""
    walls = [Box(2.0, -0.05, 4.2, 0.1), Box(2.0, 3.05, 4.2, 0.1), Box(-0.05, 1.5, 0.1, 3.2),
             Box(4.05, 1.5, 0.1, 3.2), Box(3.0, 2.0, 0.4, 0.4, 0.0, 1.0, "furniture")]
    plan = Floorplan(np.zeros((70, 90)), 0.05, (-0.25, -0.25, 0.0), name="box_room")
    return World(plan, walls, [Cylinder(1.0, 2.0, 0.2, 0.6)])


def test_world_client_lifecycle():
    world = box_room()
    client = world.client
    assert pb.isConnected(client)
    assert pb.getNumBodies(physicsClientId=client) == 1 + 5 + 1  # floor, boxes, cylinder
    world.close()
    assert not pb.isConnected(client)
    world.close()  # idempotent
    with box_room() as w:
        c2 = w.client
    assert not pb.isConnected(c2)


@pytest.mark.parametrize("backend", ["analytic", "pybullet"])
def test_laser_against_analytic_distances(backend):
    with box_room() as world:
        laser = Laser(world, (0.08, 0.0), LaserParams(backend=backend))
        state = CarState.at_rest(np.array([0.92]), np.array([1.0]), np.array([0.0]))
        ranges = laser.ranges(state)[0]
        angles = laser.params.angles
        # From the laser at (1.0, 1.0): the right wall 3 m ahead, the floor wall 1 m to the right.
        ahead = np.argmin(np.abs(angles))
        assert ranges[ahead] == pytest.approx(3.0, abs=1e-3)
        right = np.argmin(np.abs(angles + np.pi / 2))
        assert ranges[right] == pytest.approx(1.0 / np.cos(angles[right] + np.pi / 2), abs=1e-3)
        # The bin (radius 0.2 at (1, 2)) straight to the left: 1 m − 0.2 m.
        left = np.argmin(np.abs(angles - np.pi / 2))
        expected_left = 0.8 if abs(angles[left] - np.pi / 2) < 1e-9 else None
        if expected_left is not None:
            assert ranges[left] == pytest.approx(expected_left, abs=5e-3)
        points = laser.points(ranges[None])[0]
        np.testing.assert_allclose(np.hypot(*(points - [0.08, 0.0]).T), ranges)


def test_laser_backends_agree_in_a_real_space():
    space = registry()["office_h1"]
    with World.from_space(space) as world:
        planner = Planner(space.floorplan)
        rng = np.random.default_rng(3)
        cells = np.argwhere(planner.clearance > 0.3)
        xy = space.floorplan.cell_to_world(cells[rng.integers(len(cells), size=64)])
        state = CarState.at_rest(xy[:, 0], xy[:, 1], rng.uniform(0, 2 * np.pi, 64))
        fast = Laser(world, (0.08, 0.0)).ranges(state)
        bullet = Laser(world, (0.08, 0.0), LaserParams(backend="pybullet")).ranges(state)
        c, s = np.cos(state.theta), np.sin(state.theta)
        exact = cast_rays(np.stack((state.x + 0.08 * c, state.y + 0.08 * s), -1),
                          state.theta[:, None] + LaserParams().angles, world.shapes, 50.0)
        np.testing.assert_allclose(fast, exact, atol=1e-9)
        agree = np.abs(bullet - exact) < 0.01
        assert agree.mean() > 0.98  # the rest graze corners and seams between boxes


def test_laser_noise_and_dropout():
    with box_room() as world:
        state = CarState.at_rest(np.full(200, 1.5), np.full(200, 1.5), np.zeros(200))
        clean = Laser(world, (0.08, 0.0)).ranges(state)
        noisy = Laser(world, (0.08, 0.0), LaserParams(noise_std=0.02, dropout=0.1),
                      np.random.default_rng(0)).ranges(state)
        dropped = noisy == 50.0
        assert 0.07 < dropped.mean() < 0.13
        assert np.std((noisy - clean)[~dropped]) == pytest.approx(0.02, rel=0.1)
    with pytest.raises(ValueError, match="laser backend"):
        LaserParams(backend="gpu")


@pytest.mark.parametrize("size", [64, 224])
def test_camera_renders_uint8_and_sees_the_wall(size):
    with box_room() as world:
        camera = Camera(world, CameraParams(size, size))
        near = camera.render(3.5, 1.0, 0.0)  # facing the wall 0.4 m ahead
        far = camera.render(0.3, 1.0, 0.0)
        assert near.shape == (size, size, 3) and near.dtype == np.uint8
        assert not np.array_equal(near, far)
        # Close to a uniform wall the centre of the image is almost one colour.
        centre = near[size // 3:2 * size // 3, size // 3:2 * size // 3].reshape(-1, 3)
        assert centre.std(axis=0).max() < 12
        batch = camera.render_batch(CarState.at_rest(np.array([0.3, 3.5]), np.array([1.0, 1.0])))
        np.testing.assert_array_equal(batch[0], far)
    with pytest.raises(ValueError, match="camera size"):
        CameraParams(8, 8)


def test_footprint_collision_hand_made_cases():
    shapes = Shapes2D(np.array([[[1.0, -1.0], [1.0, 1.0]]]), np.array([[0.0, 2.0, 0.1]]))
    checker = FootprintChecker(shapes, MINI_OUTLINE, margin=0.0)
    # Head 1 cm short of the wall, touching it, 1 cm into it; far away; the disc beside.
    xs = np.array([1.0 - 0.19, 1.0 - 0.18, 1.0 - 0.17, -3.0, 0.0])
    ys = np.array([0.0, 0.0, 0.0, 0.0, 2.0 - 0.1 - 0.085])
    state = CarState.at_rest(xs, ys, np.zeros(5))
    np.testing.assert_array_equal(checker.collides(state), [False, True, True, False, False])
    strict = FootprintChecker(shapes, MINI_OUTLINE, margin=0.02)
    np.testing.assert_array_equal(strict.collides(state), [True, True, True, False, True])
    # Rotated: facing the wall sideways, the side at 0.08 m.
    side = CarState.at_rest(np.array([1.0 - 0.075, 1.0 - 0.085]), np.zeros(2),
                            np.full(2, np.pi / 2))
    np.testing.assert_array_equal(checker.collides(side), [True, False])
    with pytest.raises(ValueError, match="margin"):
        FootprintChecker(shapes, MINI_OUTLINE, margin=-1)


def test_grid_maps_become_boxes_that_cover_the_occupied_cells(rng):
    grid = (rng.uniform(size=(30, 40)) < 0.3)
    rects = rectangles_from_grid(grid)
    cover = np.zeros_like(grid, dtype=int)
    for r0, c0, r1, c1 in rects:
        cover[r0:r1, c0:c1] += 1
    np.testing.assert_array_equal(cover, grid.astype(int))  # exact, no overlaps
    plan = Floorplan(np.where(grid, OCCUPIED, FREE), 0.1, (1.0, 2.0, 0.0), name="m")
    with World(plan) as world:
        assert len(world.boxes) == len(rects)
        (r, c) = np.argwhere(grid)[0]
        centre = plan.cell_to_world(np.array([r, c]))
        checker = FootprintChecker(world.shapes, MINI_OUTLINE * 0.1, floorplan=plan)
        assert checker.collides(CarState.at_rest(centre[0], centre[1]))[0]


def test_spaces_differ_in_look_and_textures_are_deterministic():
    from neural_rmp.sim.world.world import FLOOR_TEXTURES, Look, texture_image

    looks = [Look.for_space(name) for name in registry()]
    assert len({(lk.floor, lk.wall) for lk in looks}) == len(looks)
    assert {lk.floor_texture for lk in looks} == set(FLOOR_TEXTURES)
    a = texture_image("planks", (0.5, 0.4, 0.3), 7)
    np.testing.assert_array_equal(a, texture_image("planks", (0.5, 0.4, 0.3), 7))
    assert a.dtype == np.uint8 and a.shape == (256, 256, 3) and a.std() > 3


def test_grid_ray_caster_equals_the_brute_force_cast(rng):
    from neural_rmp.sim.world.raycast import GridRayCaster, cast_rays_fast

    space = registry()["office_01"]
    with World.from_space(space) as world:
        cells = np.argwhere(Planner(space.floorplan).clearance > 0.05)
        origins = space.floorplan.cell_to_world(cells[rng.integers(len(cells), size=128)])
        origins = np.concatenate([origins, [[-50.0, -50.0]]])  # one outside the grid
        angles = rng.uniform(0, 2 * np.pi, (129, 1)) + np.linspace(0, 2 * np.pi, 90)
        for cell in (0.25, 0.5, 2.0):
            grid = GridRayCaster(world.shapes, cell).cast(origins, angles, 50.0)
            np.testing.assert_array_equal(grid, cast_rays_fast(origins, angles, world.shapes,
                                                               50.0))


def test_collision_prefilter_on_the_grid_changes_no_answer(rng):
    space = registry()["home_h2"]
    with World.from_space(space) as world:
        cells = np.argwhere(space.floorplan.grid == FREE)
        xy = space.floorplan.cell_to_world(cells[rng.integers(len(cells), size=3000)])
        state = CarState.at_rest(xy[:, 0], xy[:, 1], rng.uniform(0, 2 * np.pi, 3000))
        exact = FootprintChecker(world.shapes, MINI_OUTLINE, 0.02).collides(state)
        fast = FootprintChecker(world.shapes, MINI_OUTLINE, 0.02, space.floorplan)
        np.testing.assert_array_equal(fast.collides(state), exact)
        assert 0.05 < exact.mean() < 0.95  # both outcomes occur


@pytest.mark.parametrize("name", ["home_h2", "hall_h1"])
def test_compiled_footprint_test_equals_the_array_form(name, rng):
    space = registry()[name]
    with World.from_space(space) as world:
        assert len(world.shapes.discs) or name != "hall_h1"  # hall_h1 has round furniture
        x0, x1, y0, y1 = space.floorplan.extent
        n = 4000  # anywhere on the map: inside walls, touching them, clear of them
        state = CarState.at_rest(rng.uniform(x0, x1, n), rng.uniform(y0, y1, n),
                                 rng.uniform(0, 2 * np.pi, n))
        checker = FootprintChecker(world.shapes, MINI_OUTLINE, 0.0, space.floorplan)
        arrays = checker.collides_arrays(state)
        np.testing.assert_array_equal(checker.collides(state), arrays)
        assert 0.1 < arrays.mean() < 0.9


def test_camera_projection_matches_the_rendered_image():
    """A red pillar rendered ahead-left lands in the column the pinhole projection gives."""
    from neural_rmp.sim.world.sensors import Camera, CameraParams

    grid = np.full((80, 80), FREE, dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = OCCUPIED
    params = CameraParams(96, 96)
    with World(Floorplan(grid, 0.1, (0.0, 0.0, 0.0))) as world:
        target = np.array([2.0, 0.5])  # robot frame, the car at (1, 4) facing +x
        body = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_CYLINDER, radius=0.05,
                                                             height=0.4,
                                                             physicsClientId=world.client),
                                  pb.createVisualShape(pb.GEOM_CYLINDER, radius=0.05, length=0.4,
                                                       rgbaColor=[1, 0, 0, 1],
                                                       physicsClientId=world.client),
                                  [1.0 + target[0], 4.0 + target[1], 0.2],
                                  physicsClientId=world.client)
        assert body >= 0
        image = Camera(world, params).render(1.0, 4.0, 0.0).astype(int)
    red = (image[..., 0] > 150) & (image[..., 1] < 80) & (image[..., 2] < 80)
    columns = np.flatnonzero(red.any(axis=0))
    assert columns.size
    (column, _), ahead = params.project(target, z=params.mount_z)
    assert ahead and abs(columns.mean() - column) < 2.0  # pixels
    foot, _ = params.project(target, z=0.0)  # the pillar's foot: the lowest red row
    assert abs(np.flatnonzero(red.any(axis=1)).max() - foot[1]) < 2.5
