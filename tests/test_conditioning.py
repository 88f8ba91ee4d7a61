"""Map conditioning: for each SLAM-style artefact, the conditioned map keeps a known passage
open and a known wall closed, at every resolution (sizes are metres)."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.sim.conditioning import MapConditioning, condition
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan
from neural_rmp.sim.planning.planner import NoPathError, Planner

ON = MapConditioning()
KEEP_OCCUPIED = MapConditioning(occupied_speck_area=0.0)
LEFT, RIGHT, OUTSIDE = (1.0, 1.0), (5.0, 1.0), (3.0, 5.2)


def two_rooms(res: float, door: float = 0.8) -> np.ndarray:
    """A 6 m × 4 m building (walls 0.1 m) at ``res`` m/cell: two rooms joined by a door of
    ``door`` m in the middle wall (x = 3 m, door centred at y = 2 m); unknown beyond an
    outer margin of 1 m above the building (y 4–5.5 m)."""
    n = lambda metres: round(metres / res)  # noqa: E731
    grid = np.full((n(5.5), n(6.0)), UNKNOWN, np.int8)
    grid[:n(4.0), :] = OCCUPIED
    grid[n(0.1):n(3.9), n(0.1):n(5.9)] = FREE
    grid[:n(4.0), n(2.95):n(2.95) + max(1, n(0.1))] = OCCUPIED  # the middle wall
    grid[n(2.0 - door / 2):n(2.0 + door / 2), n(2.9):n(3.1)] = FREE  # its door
    grid[n(4.0) + 2:n(5.5) - 1, n(1.0):n(5.0)] = FREE  # a free pocket outside, behind the wall
    return grid


def passable(grid: np.ndarray, res: float, a, b) -> bool:
    try:
        Planner(Floorplan(grid, res)).plan(np.array(a), np.array(b))
        return True
    except NoPathError:
        return False


def cell(res: float, x: float, y: float) -> tuple[int, int]:
    return int(y / res), int(x / res)


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_a_one_cell_gap_in_a_wall_closes_and_the_door_stays_open(res):
    grid = two_rooms(res)
    r, c = cell(res, 3.0, 0.6)
    grid[r, c - 2:c + 3] = FREE  # the middle wall lost one cell's height (a missed return)
    conditioned, report = condition(Floorplan(grid, res), ON)
    assert report.gap_cells_closed > 0
    assert conditioned.grid[r, c] != FREE  # the laser no longer sees through the wall
    assert passable(conditioned.grid, res, LEFT, RIGHT)  # the door stays a passage


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_a_broken_wall_is_closed_but_a_real_narrow_opening_is_kept(res):
    grid = two_rooms(res, door=0.8)
    # a 0.1 m crack in the outer wall towards the outside pocket, and a 0.3 m opening
    r = cell(res, 0, 3.95)[0]
    crack = slice(*sorted((cell(res, 2.0, 0)[1], cell(res, 2.1, 0)[1])))
    opening = slice(cell(res, 4.0, 0)[1], cell(res, 4.3, 0)[1])
    top = round(4.0 / res)
    grid[r - 2:top + 3, crack] = FREE
    grid[r - 2:top + 3, opening] = FREE
    out = condition(Floorplan(grid, res), ON)[0].grid
    wall = slice(round(3.9 / res), top)
    assert np.all(out[wall, crack] != FREE)  # the crack is wall again
    assert np.any(np.all(out[wall, opening] == FREE, axis=0))  # the opening is kept


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_a_ray_carved_through_the_outer_wall_is_closed(res):
    grid = two_rooms(res)
    col = cell(res, 4.5, 0)[1]
    top = round(4.0 / res)
    grid[top - 5:top + 4, col] = FREE  # one ray's line of free cells through the wall
    out = condition(Floorplan(grid, res), ON)[0].grid
    assert np.all(out[round(3.9 / res):top, col] != FREE)  # the wall is whole again
    # the room and the outside pocket are not joined through the wall
    assert not passable(np.where(out == FREE, FREE, OCCUPIED).astype(np.int8), res,
                        RIGHT, OUTSIDE)
    assert passable(out, res, LEFT, RIGHT)


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_grey_specks_in_a_doorway_are_cleared_and_occupied_ones_kept_when_asked(res):
    grid = two_rooms(res, door=0.4)
    assert passable(grid, res, LEFT, RIGHT)
    r = cell(res, 0, 2.0)[0]
    k = max(1, round(0.06 / res))  # a speck about 6 cm across, across the wall's depth
    wall = round(2.95 / res)
    grid[r - k // 2:r - k // 2 + k, wall:wall + max(1, round(0.1 / res))] = UNKNOWN
    assert not passable(grid, res, LEFT, RIGHT)  # as written, the doorway is closed
    leg = cell(res, 1.5, 3.0)
    grid[leg] = OCCUPIED  # a table leg
    conditioned, report = condition(Floorplan(grid, res), KEEP_OCCUPIED)
    assert report.specks_cleared > 0 and passable(conditioned.grid, res, LEFT, RIGHT)
    assert conditioned.grid[leg] == OCCUPIED
    assert condition(Floorplan(grid, res), ON)[0].grid[leg] == FREE  # the default clears it
    # a large unknown region (the outside) is not a speck: it stays unknown
    assert conditioned.grid[-1, 0] == UNKNOWN


def test_conditioning_off_leaves_the_map_as_written():
    grid = two_rooms(0.05)
    grid[cell(0.05, 3.0, 0.6)] = FREE
    plan = Floorplan(grid, 0.05)
    same, report = condition(plan, MapConditioning(enabled=False))
    assert same is plan and report.gap_cells_closed == 0


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_min_passage_keeps_the_planner_out_of_gaps_no_controller_drives(res):
    from neural_rmp.sim.planning.planner import PlannerParams

    narrow, wide = two_rooms(res, door=0.4), two_rooms(res, door=0.8)
    params = MapConditioning(min_passage=0.5).planner_params(PlannerParams())
    assert params.inflation_radius == pytest.approx(0.25)

    def plans(grid, p):
        try:
            Planner(Floorplan(grid, res), p).plan(np.array(LEFT), np.array(RIGHT))
            return True
        except NoPathError:
            return False

    assert plans(narrow, PlannerParams())       # the footprint fits a 0.4 m door ...
    assert not plans(narrow, params)            # ... but the planner no longer uses it
    assert plans(wide, params)                  # a 0.8 m door stays a passage
    assert MapConditioning(enabled=False, min_passage=0.5).planner_params(PlannerParams()) \
        == PlannerParams()


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_a_small_occupied_speck_is_grown_to_min_obstacle_and_walls_are_not(res):
    grid = two_rooms(res)
    r, c = cell(res, 1.5, 1.0)
    grid[r, c] = OCCUPIED  # a chair leg, one cell
    params = MapConditioning(min_obstacle=0.1, occupied_speck_area=0.0)
    conditioned, report = condition(Floorplan(grid, res), params)
    blob = np.argwhere((conditioned.grid == OCCUPIED) & (grid == FREE))
    side = int(np.ceil(0.1 / res - 1e-9))
    if side <= 1:  # at 0.10 m a cell is already as large
        assert report.obstacle_cells_grown == 0 and blob.size == 0
    else:
        assert report.obstacle_cells_grown == side * side - 1
        extent = (blob.max(axis=0) - blob.min(axis=0) + 1) * res
        assert np.all(extent >= 0.1 - 1e-9) and np.all(extent < 0.1 + res + 1e-9)
        assert np.all(np.abs(blob.mean(axis=0) - (r, c)) <= 1.0)  # around the speck
    walls = (grid == OCCUPIED)
    assert np.array_equal(conditioned.grid[walls], grid[walls])
    assert passable(conditioned.grid, res, LEFT, RIGHT)


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_an_occupied_speck_in_a_doorway_is_cleared_a_wall_fragment_kept(res):
    """occupied_speck_area: an isolated occupied blob (a person's legs in a doorway while
    mapping) opens again; a piece of a broken wall, with wall within the isolation distance,
    stays, and the wall stays closed."""
    grid = two_rooms(res, door=0.8)
    k = max(1, round(0.1 / res))
    r, c = cell(res, 3.0, 2.0)
    grid[r - k // 2:r - k // 2 + k, c - k // 2:c - k // 2 + k] = OCCUPIED  # in the doorway
    assert door_clearance(grid, res) <= 0.22  # as written: two gaps of 0.35 m
    wall = round(2.95 / res)
    lost = slice(*(cell(res, 0, y)[0] for y in (0.5, 0.62)))
    fragment = cell(res, 0, 0.62)[0]
    grid[lost, wall] = FREE  # the middle wall lost cells ...
    grid[fragment + 1:fragment + 1 + max(1, round(0.05 / res)), wall] = FREE  # ... either side
    assert grid[fragment, wall] == OCCUPIED
    out, report = condition(Floorplan(grid, res), ON)
    assert report.occupied_specks_cleared >= k * k
    assert door_clearance(out.grid, res) > 0.3  # the whole door again
    assert out.grid[fragment, wall] == OCCUPIED  # the wall's fragment stays
    assert np.all(out.grid[lost, wall] != FREE)  # and the gaps beside it are closed again
    kept, _ = condition(Floorplan(grid, res), KEEP_OCCUPIED)  # switched off: it stays
    assert door_clearance(kept.grid, res) <= 0.22


def door_clearance(grid: np.ndarray, res: float) -> float:
    """The least clearance (m) along the planned path from the left room to the right one."""
    planner = Planner(Floorplan(grid, res))
    path = planner.plan(np.array(LEFT), np.array(RIGHT))
    cells = planner.floorplan.world_to_cell(path)
    return float(planner.clearance[cells[:, 0], cells[:, 1]].min())


@pytest.mark.parametrize("res", [0.03, 0.05, 0.10])
def test_specks_side_by_side_in_a_doorway_clear_as_a_cluster_a_box_and_walls_kept(res):
    """speck_clusters: an occupied speck touching a grey one and another occupied speck 0.1 m
    beside them split a doorway; they guard each other from the single-speck rule and open as
    one cluster with the switch on (the default; only then); a 0.4 m box beside a grey speck,
    a broken wall's fragment, the walls and the unknown outside stay."""
    grid = two_rooms(res, door=0.8)
    k = max(1, round(0.1 / res))
    r, c = cell(res, 3.0, 2.0)
    specks = np.zeros(grid.shape, bool)
    specks[r:r + k, c:c + 2 * k] = True
    grid[r:r + k, c + k:c + 2 * k] = UNKNOWN  # a grey speck ...
    grid[r:r + k, c:c + k] = OCCUPIED  # ... touching an occupied one
    r2 = r - k - round(0.1 / res)
    specks[r2:r2 + k, c:c + k] = True
    grid[r2:r2 + k, c:c + k] = OCCUPIED  # another, 0.1 m away
    br, bc = cell(res, 1.5, 1.0)
    b = round(0.4 / res)
    grid[br:br + b, bc + b:bc + b + k] = UNKNOWN  # a grey speck beside ...
    grid[br:br + b, bc:bc + b] = OCCUPIED  # ... a box in the left room
    wall = round(2.95 / res)
    fragment = cell(res, 0, 0.62)[0]
    grid[cell(res, 0, 0.5)[0]:fragment, wall] = FREE  # the middle wall lost cells either side
    grid[fragment + 1:fragment + 1 + max(1, round(0.05 / res)), wall] = FREE  # of a fragment
    kept = (grid == OCCUPIED) & ~specks  # the box, the fragment and every wall
    outside = (grid == UNKNOWN) & ~specks  # the grey beside the box and the unknown outside
    single, _ = condition(Floorplan(grid, res), MapConditioning(speck_clusters=False))
    assert door_clearance(single.grid, res) <= 0.22  # the single-speck rule leaves them
    out, report = condition(Floorplan(grid, res), ON)  # speck_clusters: the default
    assert report.occupied_specks_cleared >= 3 * k * k
    assert door_clearance(out.grid, res) > 0.3  # the whole door again
    assert np.all(out.grid[specks] == FREE)
    assert np.all(out.grid[kept] == OCCUPIED)
    assert np.all(out.grid[outside] == UNKNOWN)
    assert out.grid[fragment, wall] == OCCUPIED
    assert not passable(out.grid, res, LEFT, OUTSIDE)
