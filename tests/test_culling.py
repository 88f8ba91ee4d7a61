"""View culling: a camera draws only what a view can see, and the images stay the same."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.rmp import CarState
from neural_rmp.rollout import RolloutParams
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan
from neural_rmp.sim.maps.layout import Box
from neural_rmp.sim.world.culling import CULL_MIN_BODIES, box_groups
from neural_rmp.sim.world.sensors import Camera, CameraParams, Laser, LaserParams
from neural_rmp.sim.world.world import World

TWO_VIEWS = CameraParams(views=("front", "rear"))


def ragged_map(seed: int = 0, size: float = 24.0, resolution: float = 0.1) -> Floorplan:
    """A SLAM-like grid: rooms off a corridor, ragged wall cells, specks and unknown rays."""
    rng = np.random.default_rng(seed)
    n = int(size / resolution)
    grid = np.full((n, n), FREE, dtype=np.int8)
    grid[[0, -1], :] = OCCUPIED
    grid[:, [0, -1]] = OCCUPIED
    for row in (n // 3, 2 * n // 3):  # two long walls with doors
        grid[row, :] = OCCUPIED
        for door in rng.choice(n - 20, size=4, replace=False) + 10:
            grid[row, door:door + 9] = FREE
    for col in range(n // 6, n, n // 6):  # room walls with doors
        grid[:n // 3, col] = OCCUPIED
        grid[2 * n // 3:, col] = OCCUPIED
        grid[n // 6 - 4:n // 6 + 4, col] = FREE
        grid[5 * n // 6 - 4:5 * n // 6 + 4, col] = FREE
    walls = np.argwhere(grid == OCCUPIED)
    ragged = walls[rng.random(len(walls)) < 0.15] + rng.integers(-1, 2, size=(1, 2))
    ragged = ragged.clip(0, n - 1)
    grid[ragged[:, 0], ragged[:, 1]] = OCCUPIED
    specks = rng.integers(2, n - 2, size=(120, 2))
    grid[specks[:, 0], specks[:, 1]] = UNKNOWN
    return Floorplan(grid, resolution, (0.0, 0.0, 0.0), "ragged")


def poses(world: World, count: int, seed: int = 1) -> CarState:
    """Random car poses on free cells, some against walls (the camera 2 cm from a face)."""
    rng = np.random.default_rng(seed)
    cells = np.argwhere(world.floorplan.grid == FREE)
    xy = world.floorplan.cell_to_world(cells[rng.integers(len(cells), size=count)])
    return CarState.at_rest(xy[:, 0], xy[:, 1], rng.uniform(-np.pi, np.pi, count))


@pytest.fixture(scope="module")
def ragged_world():
    with World(ragged_map(), culling="on") as world:
        yield world


def test_culled_views_equal_full_renders_of_a_ragged_map(ragged_world):
    assert len(ragged_world.static_bodies) >= CULL_MIN_BODIES
    state = poses(ragged_world, 80)
    culled = Camera(ragged_world, TWO_VIEWS, culling="on")
    full = Camera(ragged_world, TWO_VIEWS, culling="off")
    before = full.render_batch(state)
    drawn = [int(culled.culler.visible((x, y), t).sum())
             for x, y, t in zip(state.x, state.y, state.theta, strict=True)]
    assert max(drawn) < 0.6 * len(ragged_world.static_bodies)  # culling hides most bodies
    np.testing.assert_array_equal(culled.render_batch(state), before)
    # a camera that does not cull draws every body again after one that did
    np.testing.assert_array_equal(full.render_batch(state), before)


def test_a_wall_hides_what_is_behind_it_and_a_door_shows_it():
    plan = Floorplan(np.full((100, 100), FREE, dtype=np.int8), 0.1, (0.0, 0.0, 0.0), "room")
    wall = Box(5.0, 5.0, 0.1, 4.0, 0.0, 2.5, "wall")              # across the view at x = 5
    behind = Box(7.0, 5.0, 0.4, 0.4, 0.0, 2.5, "wall")            # straight behind it
    beside = Box(7.0, 9.0, 0.4, 0.4, 0.0, 0.75, "furniture")      # past the wall's end
    low = Box(3.0, 5.0, 0.4, 0.4, 0.0, 0.4, "furniture")          # in front, lower than it
    with World(plan, [wall, behind, beside, low], [], culling="on") as world:
        camera = Camera(world, CameraParams(), culling="on")
        seen = camera.culler.visible((1.0, 5.0), 0.0)
        assert seen.tolist() == [True, False, True, True]
        assert camera.culler.visible((1.0, 5.0), np.pi).tolist() == [False] * 4  # behind
        # a low box does not hide what stands behind it
        assert camera.culler.visible((2.0, 5.0), 0.0)[0]
        # from inside the wall box's footprint its own faces do not stop the view
        assert camera.culler.visible((5.0, 5.0), 0.0)[1]


def test_merged_bodies_render_the_same_to_rounding_and_the_laser_still_hits(ragged_world):
    plan = ragged_world.floorplan
    with World(plan, culling="merged") as merged:
        assert len(merged.static_bodies) < len(ragged_world.static_bodies) / 4
        groups = merged.box_groups
        assert sorted(k for g in groups for k in g) == list(range(len(merged.boxes)))
        assert max(len(g) for g in groups) <= 16
        state = poses(merged, 40, seed=2)
        full = Camera(ragged_world, TWO_VIEWS, culling="off").render_batch(state)
        fast = Camera(merged, TWO_VIEWS).render_batch(state)
        differ = np.abs(full.astype(int) - fast).max(-1) > 0
        assert differ.mean() < 1e-3
        exact = Laser(ragged_world, (0.08, 0.0)).ranges(state)
        bullet = Laser(merged, (0.08, 0.0), LaserParams(backend="pybullet")).ranges(state)
        assert (np.abs(bullet - exact) < 0.01).mean() > 0.98


def test_box_groups_keep_neighbours_of_one_kind_together():
    boxes = [Box(0.1 + i * 0.09, 0.5, 0.09, 0.1, 0.0, 2.5, "wall") for i in range(20)]  # 1 tile
    boxes += [Box(0.7, 0.7, 0.3, 0.3, 0.0, 0.7, "furniture"), Box(9.0, 9.0, 1, 1, 0, 2.5, "wall")]
    groups = box_groups(boxes, merge=True)
    assert [len(g) for g in groups] == [16, 4, 1, 1]
    assert groups[2] == [20] and groups[3] == [21]
    assert box_groups(boxes, merge=False) == [[k] for k in range(len(boxes))]


def test_culling_modes_are_checked():
    with pytest.raises(ValueError, match="view_culling"):
        RolloutParams(view_culling="sometimes")
    with pytest.raises(ConfigError, match="rollout"):
        RolloutParams.from_config(compose("evaluate", ["rollout.view_culling=sometimes"]).rollout)
    with pytest.raises(ValueError, match="view_culling"):
        World(ragged_map(), culling="sometimes")
