"""Global planner and waypoint choice (docs/reference.md, "Episodes, planner and outcomes").

A* on the 8-connected occupancy grid: obstacles are inflated by ``inflation_radius`` (hard:
impassable) and cells within ``soft_radius`` of an obstacle cost more (a step costs its length
× (1 + soft_weight · closeness), closeness falling linearly from 1 at the hard ring to 0 at the
soft radius), so paths keep off walls without refusing narrow doors. Diagonal steps may not cut
a blocked corner. The controller's waypoint is the furthest point on the path, at most
``lookahead`` m of path ahead of the previous choice and never behind it, that the robot sees:
the straight line from the robot to it keeps more than ``visibility_clearance`` m from every
obstacle. With ``clearance_at_robot`` the line need only keep the smaller of that and the
robot's own clearance less one cell: a robot that starts or stands closer to a wall than
``visibility_clearance`` would otherwise see no point at all and keep a waypoint on itself.
With ``visibility_along_path`` the line to a candidate need only keep the smaller of that and
the path's own least clearance up to the candidate, less one cell: where the path squeezes
through a gap narrower than twice ``visibility_clearance`` the waypoint can still pass it,
while in the open the line keeps its full clearance (no corner cutting).
With ``waypoint_stride`` k > 1 the search tests every k-th candidate down from the furthest and
then the k − 1 above the first visible one: the same choice whenever the visible candidates form
one run (measured: 99.7 % of car-steps for k = 4), about 3× fewer line tests. The batch loops
run over cars on ``neural_rmp.threads`` threads (one unless asked).
All positions are world frame, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numba
import numpy as np

from neural_rmp.config import ConfigError
from neural_rmp.sim.maps.floorplan import FREE, Floorplan
from neural_rmp.threads import pick

SQRT2 = math.sqrt(2.0)


class NoPathError(ValueError):
    """No path joins the start and the goal (or one of them is blocked)."""


@dataclass(frozen=True)
class PlannerParams:
    """inflation_radius, soft_radius, visibility_clearance, lookahead: m; soft_weight ≥ 0;
    clearance_at_robot: relax the visibility clearance to the robot's own;
    visibility_along_path: relax it to the path's own over the candidate stretch;
    waypoint_stride ≥ 1 candidates per coarse step of the waypoint search (1: every one;
    module docstring)."""

    inflation_radius: float = 0.15
    soft_radius: float = 0.45
    soft_weight: float = 4.0
    lookahead: float = 5.0
    visibility_clearance: float = 0.05
    clearance_at_robot: bool = False
    visibility_along_path: bool = False
    waypoint_stride: int = 1

    def __post_init__(self) -> None:
        if int(self.waypoint_stride) != self.waypoint_stride or self.waypoint_stride < 1:
            raise ValueError(f"planner.waypoint_stride must be an integer ≥ 1, got "
                             f"{self.waypoint_stride!r}")

    @classmethod
    def from_config(cls, node) -> PlannerParams:
        """From a ``planner`` config node (its ``name`` is a label only); a bad key or value is
        one ConfigError naming the group."""
        values = {k: v for k, v in node.items() if k != "name"}
        try:
            return cls(**values)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"config group planner: {exc}") from None


@numba.njit(cache=True, nogil=True)
def _astar(cost, start_r, start_c, goal_r, goal_c):  # pragma: no cover - compiled
    """A* over cells with finite cost (per-step multiplier ≥ 1); returns the cell path."""
    h, w = cost.shape
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    heap_f = np.empty(8 * n + 16)
    heap_i = np.empty(8 * n + 16, np.int64)
    size = 0
    start = start_r * w + start_c
    goal = goal_r * w + goal_c
    g[start] = 0.0
    dr = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dc = np.array([-1, 0, 1, -1, 1, -1, 0, 1])

    def octile(r, c):
        a = abs(r - goal_r)
        b = abs(c - goal_c)
        return (max(a, b) - min(a, b)) + SQRT2 * min(a, b)

    heap_f[0] = octile(start_r, start_c)
    heap_i[0] = start
    size = 1
    while size > 0:
        # pop the smallest f
        node = heap_i[0]
        size -= 1
        last_f, last_i = heap_f[size], heap_i[size]
        pos = 0
        while True:
            child = 2 * pos + 1
            if child >= size:
                break
            if child + 1 < size and heap_f[child + 1] < heap_f[child]:
                child += 1
            if heap_f[child] >= last_f:
                break
            heap_f[pos], heap_i[pos] = heap_f[child], heap_i[child]
            pos = child
        heap_f[pos], heap_i[pos] = last_f, last_i
        if closed[node]:
            continue
        closed[node] = True
        if node == goal:
            break
        r, c = node // w, node % w
        for k in range(8):
            nr, nc = r + dr[k], c + dc[k]
            if nr < 0 or nr >= h or nc < 0 or nc >= w or not np.isfinite(cost[nr, nc]):
                continue
            diagonal = dr[k] != 0 and dc[k] != 0
            if diagonal and (not np.isfinite(cost[r, nc]) or not np.isfinite(cost[nr, c])):
                continue  # no corner cutting
            step = (SQRT2 if diagonal else 1.0) * cost[nr, nc]
            nxt = nr * w + nc
            cand = g[node] + step
            if cand < g[nxt]:
                g[nxt] = cand
                parent[nxt] = node
                f = cand + octile(nr, nc)
                pos = size
                size += 1
                while pos > 0:
                    up = (pos - 1) // 2
                    if heap_f[up] <= f:
                        break
                    heap_f[pos], heap_i[pos] = heap_f[up], heap_i[up]
                    pos = up
                heap_f[pos], heap_i[pos] = f, nxt
    if not closed[goal]:
        return np.empty((0, 2), np.int64), np.inf
    count = 1
    node = goal
    while node != start:
        node = parent[node]
        count += 1
    path = np.empty((count, 2), np.int64)
    node = goal
    for i in range(count - 1, -1, -1):
        path[i, 0] = node // w
        path[i, 1] = node % w
        node = parent[node]
    return path, g[goal]


@numba.njit(cache=True, nogil=True)
def _segment_clear(clearance, r0, c0, r1, c1, threshold):  # pragma: no cover - compiled
    """Whether the segment (r0, c0) → (r1, c1) (continuous cell units) stays on cells with
    clearance > threshold (clearance and threshold in cells).

    Sphere tracing: the clearance field is 1-Lipschitz, so from a point with clearance c the
    next c − threshold cells of the segment are clear; each step is that minus one cell of
    slack for the cell-centre discretisation, and at least a quarter cell.
    """
    h, w = clearance.shape
    dr = r1 - r0
    dc = c1 - c0
    length = math.sqrt(dr * dr + dc * dc)
    t = 0.0
    while True:
        pos = min(t, length)
        frac = pos / length if length > 0 else 0.0
        r = math.floor(r0 + frac * dr)
        c = math.floor(c0 + frac * dc)
        if r < 0 or r >= h or c < 0 or c >= w:
            return False
        room = clearance[r, c] - threshold
        if room <= 0.0:
            return False
        if pos >= length:
            return True
        t += max(room - 1.0, 0.25)


@numba.njit(cache=True, nogil=True)
def _segments_clear(clearance, origins, targets, threshold):  # pragma: no cover - compiled
    out = np.empty(origins.shape[0], np.bool_)
    for i in range(origins.shape[0]):
        out[i] = _segment_clear(clearance, origins[i, 0], origins[i, 1], targets[i, 0],
                                targets[i, 1], threshold)
    return out


@numba.njit(cache=True, nogil=True)
def _furthest_visible(clearance, origin, path, lo, hi, threshold, stride, along_path
                      ):  # pragma: no cover - compiled
    """Largest j in [lo, hi] with a clear segment origin → path[j]; -1 if none. With stride k
    > 1: every k-th candidate from hi down until one is clear, then the k − 1 above it. With
    ``along_path`` the segment to path[j] need keep at most the path's own least clearance
    over [lo, j] less one cell."""
    limits = np.full(hi - lo + 1 if along_path else 0, threshold)  # none in the default form
    if along_path:
        h, w = clearance.shape
        least = np.inf
        for k in range(lo, hi + 1):
            r = math.floor(path[k, 0])
            c = math.floor(path[k, 1])
            if 0 <= r < h and 0 <= c < w:
                least = min(least, clearance[r, c])
            limits[k - lo] = min(threshold, max(least - 1.0, 0.0))
    above = hi + 1  # the lowest candidate tested and found blocked
    j = hi
    while not _segment_clear(clearance, origin[0], origin[1], path[j, 0], path[j, 1],
                             limits[j - lo] if along_path else threshold):
        if j <= lo:
            return -1
        above = j
        j = max(j - stride, lo)
    for k in range(above - 1, j, -1):
        if _segment_clear(clearance, origin[0], origin[1], path[k, 0], path[k, 1],
                          limits[k - lo] if along_path else threshold):
            return k
    return j


@numba.njit(cache=True, nogil=True)
def _waypoint_one(clearance, origins, points, offsets, cars, previous, lookahead, threshold,
                  at_robot, along_path, stride, out, b):  # pragma: no cover - compiled
    """Robot b (path cars[b] of the packed paths): the furthest visible index in [previous,
    previous + lookahead] of its path into out[b], unchanged when none is visible. With
    ``at_robot`` the threshold is at most the robot's cell clearance less one cell; with
    ``along_path`` at most the path's own (:func:`_furthest_visible`)."""
    h, w = clearance.shape
    start = offsets[cars[b]]
    end = offsets[cars[b] + 1] - 1
    lo = start + previous[b]
    hi = min(lo + lookahead, end)
    limit = threshold
    r = math.floor(origins[b, 0])
    c = math.floor(origins[b, 1])
    if at_robot and 0 <= r < h and 0 <= c < w:
        limit = min(threshold, max(clearance[r, c] - 1.0, 0.0))
    best = _furthest_visible(clearance, origins[b], points, lo, hi, limit, stride, along_path)
    if best >= 0:
        out[b] = best - start


@numba.njit(cache=True, nogil=True)
def _waypoint_serial(clearance, origins, points, offsets, cars, previous, lookahead,
                     threshold, at_robot, along_path, stride, out):  # pragma: no cover
    for b in range(origins.shape[0]):
        _waypoint_one(clearance, origins, points, offsets, cars, previous, lookahead, threshold,
                      at_robot, along_path, stride, out, b)


@numba.njit(cache=True, nogil=True, parallel=True)
def _waypoint_parallel(clearance, origins, points, offsets, cars, previous, lookahead,
                       threshold, at_robot, along_path, stride, out):  # pragma: no cover
    for b in numba.prange(origins.shape[0]):
        _waypoint_one(clearance, origins, points, offsets, cars, previous, lookahead, threshold,
                      at_robot, along_path, stride, out, b)


@dataclass(frozen=True)
class PackedPaths:
    """Many paths in one array: points (N, 2) world m, cells (N, 2) grid units, and the
    offsets (P + 1,) of each path's first point."""

    points: np.ndarray
    cells: np.ndarray
    offsets: np.ndarray

    def point(self, path: np.ndarray, index: np.ndarray) -> np.ndarray:
        """World points (B, 2) at ``index`` along paths ``path`` (B,)."""
        return self.points[self.offsets[path] + index]

    def nearest_ahead(self, path: np.ndarray, here: np.ndarray, start: np.ndarray,
                      ahead: int) -> np.ndarray:
        """(B,) index along ``path`` of the nearest to ``here`` (B, 2; m) of ``ahead`` points."""
        return _nearest_ahead(self.points, self.offsets, path, here, start, ahead)


class Planner:
    """Plans paths on one floorplan and chooses waypoints along them."""

    def __init__(self, floorplan: Floorplan, params: PlannerParams | None = None) -> None:
        self.floorplan = floorplan
        self.params = params or PlannerParams()
        p = self.params
        free = (floorplan.grid == FREE).astype(np.uint8)
        # Clearance of each cell centre from the nearest blocked cell's boundary, m.
        self.clearance = (cv2.distanceTransform(free, cv2.DIST_L2, 5).astype(np.float64)
                          * floorplan.resolution)
        self._clearance_cells = self.clearance / floorplan.resolution
        span = max(p.soft_radius - p.inflation_radius, 1e-9)
        closeness = np.clip((p.soft_radius - self.clearance) / span, 0.0, 1.0)
        self.cost = 1.0 + p.soft_weight * closeness
        self.cost[self.clearance < p.inflation_radius] = np.inf

    def passable(self, xy: np.ndarray) -> np.ndarray:
        """Whether world points (..., 2) lie on cells the planner may use."""
        cells = self.floorplan.world_to_cell(xy)
        ok = self.floorplan.inside(cells)
        rows, cols = np.where(ok, cells[..., 0], 0), np.where(ok, cells[..., 1], 0)
        return ok & np.isfinite(self.cost[rows, cols])

    def plan(self, start: np.ndarray, goal: np.ndarray, cost: np.ndarray | None = None
             ) -> np.ndarray:
        """Path (N, 2) of cell centres from start to goal (world, m) on the planner's cost map
        (or ``cost``, a grid of the same shape); raises NoPathError."""
        cells = self.floorplan.world_to_cell(np.stack([start, goal]))
        for name, xy, cell in (("start", start, cells[0]), ("goal", goal, cells[1])):
            if not self.passable(np.asarray(xy)):
                raise NoPathError(f"{self.floorplan.name}: {name} {np.round(xy, 3).tolist()} "
                                  f"is inside or too close to an obstacle (cell {cell.tolist()})")
        path, _ = _astar(self.cost if cost is None else cost, int(cells[0, 0]),
                         int(cells[0, 1]), int(cells[1, 0]), int(cells[1, 1]))
        if path.shape[0] == 0:
            raise NoPathError(f"{self.floorplan.name}: no path from {np.round(start, 3).tolist()}"
                              f" to {np.round(goal, 3).tolist()}")
        return self.floorplan.cell_to_world(path)

    def path_cost(self, start: np.ndarray, goal: np.ndarray) -> float:
        """A*'s cost of the best path (cell steps × cost), for tests and diagnostics."""
        cells = self.floorplan.world_to_cell(np.stack([start, goal]))
        _, cost = _astar(self.cost, int(cells[0, 0]), int(cells[0, 1]), int(cells[1, 0]),
                         int(cells[1, 1]))
        return float(cost)

    def visible(self, origins: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Whether the segments origins (..., 2) → targets (..., 2) keep more than
        ``visibility_clearance`` from obstacles (sampled every quarter cell)."""
        origins, targets = np.broadcast_arrays(np.asarray(origins, float),
                                               np.asarray(targets, float))
        shape = origins.shape[:-1]
        clear = _segments_clear(self._clearance_cells, self._to_cell_units(origins).reshape(-1, 2),
                                self._to_cell_units(targets).reshape(-1, 2),
                                self.params.visibility_clearance / self.floorplan.resolution)
        return clear.reshape(shape)

    def waypoints(self, positions: np.ndarray, paths: list[np.ndarray],
                  previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Waypoint (B, 2) and its path index (B,) for B robots at ``positions`` (B, 2).

        Candidates are the path points from ``previous`` up to ``lookahead`` m of path further;
        the furthest visible one wins; when none is visible the previous choice stays.
        """
        packed = self.pack(paths)
        cars = np.arange(len(paths))
        return self.waypoints_packed(positions, packed, cars, previous)

    def pack(self, paths: list[np.ndarray]) -> PackedPaths:
        """Paths as one :class:`PackedPaths` for :meth:`waypoints_packed`."""
        offsets = np.zeros(len(paths) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([len(p) for p in paths])
        points = np.concatenate(paths).astype(np.float64) if paths else np.zeros((0, 2))
        return PackedPaths(points, np.ascontiguousarray(self._to_cell_units(points)), offsets)

    def waypoints_packed(self, positions: np.ndarray, packed: PackedPaths, cars: np.ndarray,
                         previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`waypoints` for robots following paths ``cars`` (B,) of ``packed``."""
        lookahead = max(round(self.params.lookahead / self.floorplan.resolution), 1)
        origins = np.ascontiguousarray(self._to_cell_units(np.asarray(positions, dtype=float)))
        previous = np.asarray(previous, dtype=np.int64)
        index = previous.copy()
        pick(_waypoint_serial, _waypoint_parallel)(
            self._clearance_cells, origins, packed.cells, packed.offsets,
            np.asarray(cars, dtype=np.int64), previous, lookahead,
            self.params.visibility_clearance / self.floorplan.resolution,
            bool(self.params.clearance_at_robot), bool(self.params.visibility_along_path),
            int(self.params.waypoint_stride), index)
        return packed.point(np.asarray(cars, dtype=np.int64), index), index

    def _to_cell_units(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) → continuous (row, col) grid coordinates."""
        return self.floorplan._to_local(xy)[..., ::-1] / self.floorplan.resolution


@numba.njit(cache=True, nogil=True)
def _nearest_ahead(points, offsets, cars, here, start, ahead):  # pragma: no cover - compiled
    """Per car: the index along its path of the nearest of the ``ahead`` points from ``start``."""
    out = np.empty(cars.shape[0], np.int64)
    for b in range(cars.shape[0]):
        first = offsets[cars[b]] + start[b]
        last = min(first + ahead, offsets[cars[b] + 1])
        best, best_d = first, np.inf
        for k in range(first, last):
            d = (points[k, 0] - here[b, 0]) ** 2 + (points[k, 1] - here[b, 1]) ** 2
            if d < best_d:
                best, best_d = k, d
        out[b] = best - offsets[cars[b]]
    return out
