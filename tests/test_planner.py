"""A* against a brute-force Dijkstra, inflation and soft cost, and the waypoint rules."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan
from neural_rmp.sim.planning.planner import NoPathError, Planner, PlannerParams


def room(h=40, w=60) -> np.ndarray:
    grid = np.full((h, w), FREE)
    grid[[0, -1], :] = OCCUPIED
    grid[:, [0, -1]] = OCCUPIED
    return grid


def brute_force_cost(cost: np.ndarray, start, goal) -> float:
    """Dijkstra on the explicit 8-connected graph with the same step costs and corner rule."""
    h, w = cost.shape
    rows, cols, vals = [], [], []
    for r in range(h):
        for c in range(w):
            if not np.isfinite(cost[r, c]):
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    nr, nc = r + dr, c + dc
                    if (dr, dc) == (0, 0) or not (0 <= nr < h and 0 <= nc < w):
                        continue
                    if not np.isfinite(cost[nr, nc]):
                        continue
                    if dr and dc and not (np.isfinite(cost[r, nc]) and np.isfinite(cost[nr, c])):
                        continue
                    rows.append(r * w + c)
                    cols.append(nr * w + nc)
                    vals.append((np.sqrt(2) if dr and dc else 1.0) * cost[nr, nc])
    graph = coo_matrix((vals, (rows, cols)), shape=(h * w, h * w)).tocsr()
    dist = dijkstra(graph, indices=start[0] * w + start[1])
    return float(dist[goal[0] * w + goal[1]])


def test_astar_cost_equals_brute_force(rng):
    for trial in range(4):
        grid = room(30, 40)
        blobs = rng.integers(1, 29, size=(25, 2))
        for r, c in blobs:
            grid[max(r - 2, 0):r + 2, max(c - 1, 0):c + 3] = OCCUPIED
        plan = Floorplan(grid, 0.05)
        planner = Planner(plan, PlannerParams(inflation_radius=0.06, soft_radius=0.2))
        free = np.argwhere(np.isfinite(planner.cost))
        for _ in range(5):
            a, b = free[rng.integers(len(free), size=2)]
            start, goal = plan.cell_to_world(a), plan.cell_to_world(b)
            expected = brute_force_cost(planner.cost, a, b)
            got = planner.path_cost(start, goal)
            if np.isinf(expected):
                with pytest.raises(NoPathError):
                    planner.plan(start, goal)
            else:
                assert got == pytest.approx(expected, rel=1e-9), trial


def test_path_keeps_off_walls_and_avoids_blocked_cells():
    grid = room()
    grid[:30, 30] = OCCUPIED  # a wall with a gap at the top
    plan = Floorplan(grid, 0.05)
    planner = Planner(plan)
    path = planner.plan(np.array([0.5, 0.5]), np.array([2.5, 0.5]))
    assert np.all(planner.passable(path))
    assert path[:, 1].max() > 30 * 0.05  # goes around through the gap
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert steps.max() <= np.sqrt(2) * 0.05 + 1e-9  # 8-connected
    # The soft cost pulls a path along a wall away from it; without it the path hugs the wall.
    start, goal = np.array([0.3, 0.3]), np.array([1.3, 0.3])
    hard = Planner(plan, PlannerParams(soft_weight=0.0)).plan(start, goal)
    soft = planner.plan(start, goal)

    def mean_clearance(path):
        return planner.clearance[tuple(plan.world_to_cell(path).T)].mean()

    assert mean_clearance(hard) < 0.3 < mean_clearance(soft)


def test_start_inside_a_wall_and_no_path_are_clear_errors():
    grid = room()
    grid[:, 30] = OCCUPIED  # split in two
    planner = Planner(Floorplan(grid, 0.05, name="split"))
    with pytest.raises(NoPathError, match=r"split: start .* inside or too close"):
        planner.plan(np.array([0.01, 0.01]), np.array([0.5, 0.5]))
    with pytest.raises(NoPathError, match="no path"):
        planner.plan(np.array([0.5, 1.0]), np.array([2.5, 1.0]))


def test_waypoint_is_furthest_visible_within_lookahead_never_behind():
    # An L: along the bottom corridor, then up. The corner hides the upper leg.
    grid = np.full((80, 80), OCCUPIED)
    grid[5:20, 5:75] = FREE
    grid[5:75, 60:75] = FREE
    plan = Floorplan(grid, 0.05)
    planner = Planner(plan, PlannerParams(inflation_radius=0.1, soft_radius=0.2, lookahead=5.0))
    path = planner.plan(np.array([0.5, 0.6]), np.array([3.4, 3.5]))
    robot = np.array([[0.5, 0.6]])
    wp, idx = planner.waypoints(robot, [path], np.array([0]))
    assert planner.visible(robot[0], wp[0])
    assert 0 < idx[0] <= 100
    later = path[idx[0] + 1:min(idx[0] + 100, len(path) - 1) + 1]
    assert not planner.visible(np.broadcast_to(robot[0], later.shape), later).any()
    # Moving back does not move the waypoint back.
    _wp2, idx2 = planner.waypoints(np.array([[0.4, 0.6]]), [path], idx)
    assert idx2[0] >= idx[0]
    # A robot whose view is blocked keeps its previous choice.
    _wp3, idx3 = planner.waypoints(np.array([[2.0, 3.5]]), [path], idx)  # inside the wall block
    assert idx3[0] == idx[0]


def test_clearance_at_robot_lets_a_robot_near_a_wall_see_its_path():
    # A long room; the robot stands 0.2 m from the bottom wall, its path runs along it.
    plan = Floorplan(room(40, 120), 0.05)
    strict = Planner(plan, PlannerParams(visibility_clearance=0.3))
    relaxed = Planner(plan, PlannerParams(visibility_clearance=0.3, clearance_at_robot=True))
    near = np.array([0.5, 0.275])  # cell centre; its clearance 0.2 m < 0.3 m
    path = strict.plan(near, np.array([5.0, 1.0]))
    _wp, idx = strict.waypoints(near[None], [path], np.array([0]))
    assert idx[0] == 0  # strict: nothing visible, the waypoint stays on the robot
    wp, idx = relaxed.waypoints(near[None], [path], np.array([0]))
    assert idx[0] > 20 and np.hypot(*(wp[0] - near)) > 1.0
    # The relaxed line still keeps the robot's own clearance less one cell from the wall.
    limit = strict.clearance[tuple(plan.world_to_cell(near[None])[0])] - plan.resolution
    assert Planner(plan, PlannerParams(visibility_clearance=limit)).visible(near, wp[0])
    # Away from walls both rules choose the same waypoint.
    free = np.array([[2.0, 1.0]])
    path2 = strict.plan(free[0], np.array([5.5, 1.2]))
    assert (strict.waypoints(free, [path2], np.array([0]))[1]
            == relaxed.waypoints(free, [path2], np.array([0]))[1]).all()


def test_visibility_along_path_lets_the_waypoint_pass_a_gap_the_path_squeezes_through():
    # A 6 m room split by a wall at x = 3 m with a 0.45 m gap: no line through the gap keeps
    # 0.3 m from its jambs, so the strict waypoint waits before it.
    grid = room(60, 120)
    grid[1:-1, 59:61] = OCCUPIED
    grid[26:35, 59:61] = FREE  # the gap, 0.45 m
    plan = Floorplan(grid, 0.05)
    strict = Planner(plan, PlannerParams(visibility_clearance=0.3, inflation_radius=0.1))
    along = Planner(plan, PlannerParams(visibility_clearance=0.3, inflation_radius=0.1,
                                        visibility_along_path=True))
    robot = np.array([[1.0, 1.5]])
    path = strict.plan(robot[0], np.array([5.0, 1.5]))
    gap_x = 3.0
    _wp, idx = strict.waypoints(robot, [path], np.array([0]))
    assert path[idx[0], 0] < gap_x - 0.2
    wp, idx_along = along.waypoints(robot, [path], np.array([0]))
    assert path[idx_along[0], 0] > gap_x + 0.2  # beyond the gap
    # The line keeps the path's own least clearance up to there, less one cell.
    cells = plan.world_to_cell(path[:idx_along[0] + 1])
    least = strict.clearance[cells[:, 0], cells[:, 1]].min()
    assert Planner(plan, PlannerParams(visibility_clearance=least - 0.05)).visible(robot[0], wp[0])
    # In the open (no narrow stretch) both rules choose the same waypoint.
    open_robot = np.array([[4.0, 1.5]])
    path2 = strict.plan(open_robot[0], np.array([5.5, 2.2]))
    assert (strict.waypoints(open_robot, [path2], np.array([0]))[1]
            == along.waypoints(open_robot, [path2], np.array([0]))[1]).all()


def _stride_rule(visible: np.ndarray, stride: int) -> int:
    """The coarse-to-fine rule on candidate visibilities (lo..hi): offset of its choice or -1."""
    hi = len(visible) - 1
    above, j = hi + 1, hi
    while not visible[j]:
        if j == 0:
            return -1
        above, j = j, max(j - stride, 0)
    finer = [k for k in range(above - 1, j, -1) if visible[k]]
    return finer[0] if finer else j


def test_waypoint_stride_follows_its_rule_and_equals_exact_on_one_visible_run(rng):
    # A room with pillars: from many places the visible part of a path comes in several runs.
    grid = room(60, 100)
    for r, c in rng.integers(8, 52, size=(12, 2)) * [1, 2]:
        grid[r:r + 4, c:c + 4] = OCCUPIED
    plan = Floorplan(grid, 0.05)
    params = dict(inflation_radius=0.1, soft_radius=0.2, lookahead=3.0, visibility_clearance=0.1)
    exact = Planner(plan, PlannerParams(**params))
    free = np.argwhere(exact.clearance > 0.15)
    checked = islands = 0
    while checked < 40:
        a, b = plan.cell_to_world(free[rng.integers(len(free), size=2)])
        try:
            path = exact.plan(a, b)
        except ValueError:
            continue
        robot = plan.cell_to_world(free[rng.integers(len(free))])[None]
        previous = np.array([rng.integers(0, max(len(path) - 5, 1))])
        hi = min(previous[0] + 60, len(path) - 1)
        vis = exact.visible(np.broadcast_to(robot[0], (hi - previous[0] + 1, 2)),
                            path[previous[0]:hi + 1])
        runs = int(np.count_nonzero(np.diff(vis.astype(int)) == 1) + vis[0])
        islands += runs > 1
        for stride in (1, 2, 4, 7):
            coarse = Planner(plan, PlannerParams(**params, waypoint_stride=stride))
            _wp, idx = coarse.waypoints(robot, [path], previous)
            choice = _stride_rule(vis, stride)
            assert idx[0] == (previous[0] if choice < 0 else previous[0] + choice)
            if stride == 1 or runs <= 1:
                assert idx[0] == exact.waypoints(robot, [path], previous)[1][0]
        checked += 1
    assert islands > 0  # the case where the coarse search may differ was exercised


def test_waypoint_stride_must_be_a_positive_integer():
    with pytest.raises(ValueError, match="waypoint_stride"):
        PlannerParams(waypoint_stride=0)
