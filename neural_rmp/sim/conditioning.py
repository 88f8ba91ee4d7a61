"""Conditioning a real (or SLAM-style) map on load, so that neither the planner nor the laser
sees passages that are not there, nor loses ones that are. Sizes in metres, whatever the
resolution:

1. **grey specks**: connected unknown blobs of at most ``speck_area`` m² whose every neighbour
   is free become free (noise of the mapper, not obstacles; a speck in a doorway would close
   it). **Occupied specks**: occupied blobs of at most ``occupied_speck_area`` m² (0: none)
   with nothing else blocked within ``occupied_speck_isolation`` m become free too (a
   person's legs or the mapper's noise in a doorway; a fragment of a broken wall has wall
   within that distance and stays). A real table leg goes with them: on a car the laser still
   sees it and the obstacle RMPs avoid it, but in simulation the world is the conditioned map,
   so it is gone from both. With ``speck_clusters``, specks (grey or occupied) that touch or lie
   within ``occupied_speck_isolation`` of one another count as one cluster, cleared when it is
   at most ``speck_area`` m² in all and ``occupied_speck_area`` occupied, isolated as above
   (specks side by side in a doorway would otherwise guard each other).
2. **small obstacles**: connected occupied blobs (those left after 1) smaller than
   ``min_obstacle`` m across are grown to that size (a square around the blob's centre, into
   free cells): a chair leg or a pole the map holds as a cell or two is drawn as large as the
   laser (beams 4.8° apart) must see it to brake in time. Walls and furniture, larger than
   that, are left alone.
3. **gaps and ray artefacts**: free cells in a gap at most ``close_gaps`` m wide between
   blocked cells along a row or a column (a wall cell lost to a missed return, a
   ray carved through unknown space) become occupied. Passages a car can drive through are
   wider than any such gap.
4. unknown cells stay not drivable (the planner and the collision check treat every cell that
   is not free as an obstacle).
5. ``min_passage``: the planner plans through no gap narrower than this many metres (its
   inflation radius becomes at least half of it; :meth:`MapConditioning.planner_params`) —
   a SLAM map's clutter leaves gaps the footprint fits through but no controller drives.
6. ``path_visibility``: the waypoint's line of sight need keep no more clearance than the path
   itself has (the planner's ``visibility_along_path``), so that the waypoint passes a gap
   between clutter and a wall instead of waiting before it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan
from neural_rmp.sim.planning.planner import PlannerParams


@dataclass(frozen=True)
class MapConditioning:
    """``enabled``; ``speck_area``, ``occupied_speck_area`` m² (0: off);
    ``occupied_speck_isolation`` m; ``speck_clusters``: specks near one another cleared
    as one cluster; ``min_obstacle``, ``close_gaps`` m (0: off);
    ``min_passage`` m (None: the planner as configured); ``path_visibility``: the planner's
    ``visibility_along_path`` on maps."""

    enabled: bool = True
    speck_area: float = 0.08
    occupied_speck_area: float = 0.04
    occupied_speck_isolation: float = 0.15
    speck_clusters: bool = True
    min_obstacle: float = 0.0
    close_gaps: float = 0.12
    min_passage: float | None = None
    path_visibility: bool = True

    def __post_init__(self) -> None:
        if min(self.speck_area, self.close_gaps, self.min_obstacle, self.occupied_speck_area,
               self.occupied_speck_isolation) < 0:
            raise ValueError("speck_area, occupied_speck_area, occupied_speck_isolation, "
                             "min_obstacle and close_gaps must be >= 0")
        if self.min_passage is not None and not self.min_passage > 0:
            raise ValueError("min_passage must be > 0 or null")

    def planner_params(self, params: PlannerParams) -> PlannerParams:
        """``params`` for planning on a conditioned map: the inflation radius at least half
        of ``min_passage``; with ``path_visibility`` the waypoint's line of sight relaxed to
        the path's own clearance."""
        if not self.enabled:
            return params
        if self.path_visibility:
            params = replace(params, visibility_along_path=True)
        if self.min_passage is None:
            return params
        return replace(params, inflation_radius=max(params.inflation_radius,
                                                    0.5 * self.min_passage),
                       soft_radius=max(params.soft_radius, 0.5 * self.min_passage))


@dataclass(frozen=True)
class ConditioningReport:
    """What conditioning changed, in cells."""

    specks_cleared: int
    gap_cells_closed: int
    obstacle_cells_grown: int = 0
    occupied_specks_cleared: int = 0


def clear_specks(grid: np.ndarray, value: int, max_cells: int, ring_cells: int = 1
                 ) -> tuple[np.ndarray, int]:
    """Blobs (8-connected) of cells equal to ``value`` of at most ``max_cells`` cells whose
    every cell within ``ring_cells`` (a square ring) is free → free; returns the grid and the
    cells cleared. Blobs touching the grid's edge stay."""
    same = (grid == value).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(same, connectivity=8)
    out = grid.copy()
    cleared = 0
    ring = np.ones((2 * ring_cells + 1, 2 * ring_cells + 1), np.uint8)
    for label in range(1, count):
        x, y, w, h, area = stats[label]
        if area > max_cells:
            continue
        touches_edge = (y < ring_cells or x < ring_cells or y + h + ring_cells > grid.shape[0]
                        or x + w + ring_cells > grid.shape[1])
        if touches_edge:
            continue
        r0, r1 = y - ring_cells, y + h + ring_cells
        c0, c1 = x - ring_cells, x + w + ring_cells
        window = grid[r0:r1, c0:c1]
        blob = labels[r0:r1, c0:c1] == label
        border = cv2.dilate(blob.astype(np.uint8), ring).astype(bool) & ~blob
        if np.all(window[border] == FREE):
            out[r0:r1, c0:c1][blob] = FREE
            cleared += int(area)
    return out, cleared


def clear_speck_clusters(grid: np.ndarray, max_cells: int, max_occupied: int, ring_cells: int
                         ) -> tuple[np.ndarray, int]:
    """Clusters of small blocked blobs → free: blobs (8-connected cells that are not free, at
    most ``max_cells`` each, off the grid's edge) closer than ``ring_cells`` to one another form
    a cluster; a cluster of at most ``max_cells`` cells, ``max_occupied`` of them occupied,
    whose every other cell within ``ring_cells`` is free is cleared. (Specks that touch or lie
    side by side in a doorway guard each other from :func:`clear_specks`; a wall's fragments
    have the wall beside them and stay.) Returns the grid and the cells cleared."""
    blocked = (grid != FREE).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(blocked, connectivity=8)
    h, w = grid.shape
    x, y, bw, bh, area = (stats[1:, i] for i in range(5))
    small_label = np.zeros(count, dtype=bool)
    small_label[1:] = ((area <= max_cells) & (x >= ring_cells) & (y >= ring_cells)
                       & (x + bw + ring_cells <= w) & (y + bh + ring_cells <= h))
    small = small_label[labels].astype(np.uint8)
    half = max(1, (ring_cells + 1) // 2)
    joined = cv2.dilate(small, np.ones((2 * half + 1, 2 * half + 1), np.uint8))
    _, group_of = cv2.connectedComponents(joined, connectivity=8)
    cells = np.flatnonzero(small)  # the member cells, grouped by cluster
    order = np.argsort(group_of.flat[cells], kind="stable")
    cells, groups = cells[order], group_of.flat[cells[order]]
    starts = np.flatnonzero(np.diff(groups, prepend=-1))
    ring = np.ones((2 * ring_cells + 1, 2 * ring_cells + 1), np.uint8)
    out = grid.copy()
    cleared = 0
    for members_of in np.split(cells, starts[1:]):
        if len(members_of) == 0 or len(members_of) > max_cells:
            continue
        rows, cols = np.divmod(members_of, w)
        r0, r1 = rows.min() - ring_cells, rows.max() + ring_cells + 1
        c0, c1 = cols.min() - ring_cells, cols.max() + ring_cells + 1
        if r0 < 0 or c0 < 0 or r1 > h or c1 > w:
            continue
        window = grid[r0:r1, c0:c1]
        members = np.zeros(window.shape, dtype=bool)
        members[rows - r0, cols - c0] = True
        if int((window[members] == OCCUPIED).sum()) > max_occupied:
            continue
        border = cv2.dilate(members.astype(np.uint8), ring).astype(bool) & ~members
        if np.all(window[border] == FREE):
            out[r0:r1, c0:c1][members] = FREE
            cleared += len(rows)
    return out, cleared


def clear_grey_specks(grid: np.ndarray, max_cells: int) -> tuple[np.ndarray, int]:
    """Unknown blobs of at most ``max_cells`` cells surrounded by free cells → free."""
    return clear_specks(grid, UNKNOWN, max_cells)


def grow_small_obstacles(grid: np.ndarray, size: float, resolution: float
                         ) -> tuple[np.ndarray, int]:
    """Occupied blobs (8-connected) less than ``size`` m across in both directions → a square
    of ``size`` m (rounded up to whole cells) around the blob's centre, over free cells only."""
    side = int(np.ceil(size / resolution - 1e-9))
    out = grid.copy()
    if side <= 1:
        return out, 0
    occupied = (grid == OCCUPIED).astype(np.uint8)
    count, _, stats, _ = cv2.connectedComponentsWithStats(occupied, connectivity=8)
    grown = 0
    for label in range(1, count):
        x, y, w, h, _ = stats[label]
        if w >= side or h >= side:
            continue
        r0 = max(int(y + (h - side) // 2), 0)
        c0 = max(int(x + (w - side) // 2), 0)
        block = out[r0:r0 + side, c0:c0 + side]
        grown += int((block == FREE).sum())
        block[block == FREE] = OCCUPIED
    return out, grown


def _shifted(mask: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``mask`` moved so that out[r, c] = mask[r + dr, c + dc] (False off the grid)."""
    out = np.zeros_like(mask)
    h, w = mask.shape
    rs, re = max(0, -dr), min(h, h - dr)
    cs, ce = max(0, -dc), min(w, w - dc)
    if rs < re and cs < ce:
        out[rs:re, cs:ce] = mask[rs + dr:re + dr, cs + dc:ce + dc]
    return out


def close_gaps(grid: np.ndarray, width: float, resolution: float) -> tuple[np.ndarray, int]:
    """Free cells in a gap at most ``width`` m wide — blocked cells on both sides along a row
    or a column — become occupied. (Diagonals are left alone: there the inside corner of every
    room would count as a gap.)"""
    blocked = grid != FREE
    gap = np.zeros_like(blocked)
    span = int(np.floor(width / resolution + 1e-9))  # free cells a gap may hold
    for dr, dc in ((0, 1), (1, 0)):
        for a in range(1, span + 1):
            before = _shifted(blocked, -a * dr, -a * dc)
            for b in range(1, span + 2 - a):
                gap |= before & _shifted(blocked, b * dr, b * dc)
    filled = gap & ~blocked
    out = grid.copy()
    out[filled] = OCCUPIED
    return out, int(filled.sum())


def condition(plan: Floorplan, params: MapConditioning) -> tuple[Floorplan, ConditioningReport]:
    """The conditioned map and what changed (the map itself when ``params.enabled`` is off)."""
    if not params.enabled:
        return plan, ConditioningReport(0, 0)
    res = plan.resolution
    grid, cleared = clear_grey_specks(plan.grid, int(params.speck_area / res**2))
    occupied_cleared = 0
    if params.occupied_speck_area > 0:
        occupied_cells = int(params.occupied_speck_area / res**2 + 1e-9)
        isolation = max(1, int(np.ceil(params.occupied_speck_isolation / res - 1e-9)))
        grid, occupied_cleared = clear_specks(grid, OCCUPIED, occupied_cells, isolation)
        if params.speck_clusters:
            grid, clustered = clear_speck_clusters(grid, int(params.speck_area / res**2),
                                                   occupied_cells, isolation)
            occupied_cleared += clustered
    grid, grown = grow_small_obstacles(grid, params.min_obstacle, res)
    grid, closed = close_gaps(grid, params.close_gaps, res)
    return replace(plan, grid=grid), ConditioningReport(cleared, closed, grown,
                                                        occupied_cleared)
