"""Maps of a space drawn the way a SLAM system writes them (nothing downloaded).

A robot drives a tour of the space (planned paths through every room and random free points,
as someone mapping a building walks it all); every
``scan_spacing`` m its 360° laser (``beams`` rays, ``max_range``) casts against the space's
true geometry, and each ray writes what an occupancy mapper writes: free cells along the ray,
an occupied cell where it ended. What no ray reached stays unknown — beyond the outer walls
and in ray shadows behind furniture. On top come the artefacts of real maps:

- ``pass_through``: the fraction of beams that miss their return (glass, dark surfaces) and
  carve a ray of free cells past the obstacle into unknown space, 0.5–3 m long;
- ``wall_dropout``: the fraction of occupied cells lost (thin or broken walls);
- ``specks``: blobs of 1–4 cells in free space, grey (unknown: between map_server's free and
  occupied thresholds) or, one in four, occupied;
- the map frame rotated by ``rotation`` rad from the building's axes, at ``resolution`` m per
  cell, with the origin at ``origin`` (anywhere).

World frame of the result: the map's own (the building rotated and shifted into it), metres.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan, FloorplanError
from neural_rmp.sim.planning.planner import NoPathError, Planner, PlannerParams

OCCUPIED_SHARE = 0.25  # a cell is occupied when at least this share of its rays ended in it


@dataclass(frozen=True)
class SlamStyle:
    """How one SLAM map is drawn (metres, radians)."""

    resolution: float = 0.05
    rotation: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    stops: int = 14               # random points the mapping tour visits besides every room
    scan_spacing: float = 0.4     # m driven between scans
    beams: int = 360
    max_range: float = 8.0
    pass_through: float = 0.003
    wall_dropout: float = 0.02
    specks: int = 150
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.resolution > 0 or not self.max_range > 0 or not self.scan_spacing > 0:
            raise ValueError("resolution, max_range and scan_spacing must be > 0")
        for name in ("pass_through", "wall_dropout"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1)")


def mapping_tour(floorplan: Floorplan, stops: int, spacing: float,
                 rng: np.random.Generator, visit: np.ndarray | None = None) -> np.ndarray:
    """Scan positions (N, 2) m every ``spacing`` m along planned paths that visit ``stops``
    random free points of ``floorplan`` and the free cells nearest to the points ``visit``
    (K, 2) m (e.g. the room centres), all in a random order."""
    planner = Planner(floorplan, PlannerParams())
    free = np.argwhere(np.isfinite(planner.cost))
    if len(free) == 0:
        raise FloorplanError(f"{floorplan.name}: no free cell to drive a mapping tour through")
    points = floorplan.cell_to_world(free[rng.choice(len(free), size=max(stops, 2))])
    if visit is not None and len(visit):
        centres = floorplan.cell_to_world(free)
        near = np.argmin(np.linalg.norm(centres[None] - np.asarray(visit)[:, None], axis=-1),
                         axis=1)
        points = np.concatenate((points, centres[near]))
        points = points[rng.permutation(len(points))]
    legs = []
    for a, b in itertools.pairwise(points):
        try:
            legs.append(planner.plan(a, b))
        except NoPathError:
            continue  # a point in another component: the mapping robot cannot reach it
    if not legs:
        raise FloorplanError(f"{floorplan.name}: the mapping tour found no path")
    path = np.concatenate(legs)
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))))
    at = np.arange(0.0, along[-1] + 1e-9, spacing)
    return np.stack((np.interp(at, along, path[:, 0]), np.interp(at, along, path[:, 1])), -1)


def map_frame(floorplan: Floorplan, style: SlamStyle
              ) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Where the building goes in the map: a building point b (m) is at map point
    ``rotate @ b + shift``; the map grid (rows, cols) covers the rotated building with 1 m
    to spare, its lower-left corner at ``style.origin``."""
    c, s = np.cos(style.rotation), np.sin(style.rotation)
    rotate = np.array([[c, -s], [s, c]])
    x0, x1, y0, y1 = floorplan.extent
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) @ rotate.T
    low = corners.min(axis=0) - 1.0
    shape = tuple(int(v) for v in np.ceil((corners.max(axis=0) + 1.0 - low)
                                          / style.resolution)[::-1])
    return rotate, np.asarray(style.origin, dtype=float) - low, shape


def slam_map(floorplan: Floorplan, ranges: np.ndarray, scan_at: np.ndarray,
             angles: np.ndarray, style: SlamStyle, name: str) -> Floorplan:
    """The SLAM map of scans ``ranges`` (N, beams) m taken at ``scan_at`` (N, 2) (building
    frame) along beam angles ``angles`` (N, beams) rad, drawn in the map frame of ``style``."""
    rng = np.random.default_rng([style.seed, 7])
    rotate, shift, shape = map_frame(floorplan, style)
    res = style.resolution
    origin = np.asarray(style.origin, dtype=float)

    def cells(points: np.ndarray) -> np.ndarray:
        """Flat indices of building points (..., 2) in the map grid (-1 outside)."""
        local = (points @ rotate.T + shift - origin) / res
        col = np.floor(local[..., 0]).astype(np.int64)
        row = np.floor(local[..., 1]).astype(np.int64)
        inside = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
        return np.where(inside, row * shape[1] + col, -1)

    free_hits = np.zeros(shape[0] * shape[1])
    occupied_hits = np.zeros(shape[0] * shape[1])
    step = 0.5 * res
    for origin_b, scan, beam in zip(scan_at, ranges, angles, strict=True):
        direction = np.stack((np.cos(beam), np.sin(beam)), -1)  # (beams, 2)
        hit = scan < style.max_range
        missed = hit & (rng.random(scan.shape) < style.pass_through)
        carve = np.where(missed, scan + rng.uniform(0.5, 3.0, scan.shape), scan)
        samples = np.arange(0.0, float(carve.max()) + step, step)
        along = samples[None, :] < carve[:, None]                    # (beams, K)
        points = origin_b + samples[None, :, None] * direction[:, None, :]
        index = cells(points)[along]
        np.add.at(free_hits, index[index >= 0], 1.0)
        ends = cells(origin_b + scan[hit & ~missed, None] * direction[hit & ~missed])
        np.add.at(occupied_hits, ends[ends >= 0], 1.0)
    grid = np.full(free_hits.shape, UNKNOWN, dtype=np.int8)
    grid[free_hits > 0] = FREE
    total = free_hits + occupied_hits
    grid[(occupied_hits > 0) & (occupied_hits >= OCCUPIED_SHARE * total)] = OCCUPIED
    grid = grid.reshape(shape)
    _drop_wall_cells(grid, style.wall_dropout, rng)
    _add_specks(grid, style.specks, rng)
    return Floorplan(grid, res, (float(origin[0]), float(origin[1]), 0.0), name=name)


def _drop_wall_cells(grid: np.ndarray, share: float, rng: np.random.Generator) -> None:
    """Occupied cells lost to unknown, ``share`` of them (thin or broken walls)."""
    occupied = np.argwhere(grid == OCCUPIED)
    lost = occupied[rng.random(len(occupied)) < share]
    grid[lost[:, 0], lost[:, 1]] = UNKNOWN


SPECK_SHAPES = [np.array(c) for c in ([[0, 0]], [[0, 0], [0, 1]], [[0, 0], [1, 0], [1, 1]],
                                      [[0, 0], [0, 1], [1, 0], [1, 1]])]


def _add_specks(grid: np.ndarray, count: int, rng: np.random.Generator) -> None:
    """``count`` blobs of 1–4 cells in free space: grey (unknown), one in four occupied."""
    free = np.argwhere(grid == FREE)
    if len(free) == 0 or count <= 0:
        return
    for cell in free[rng.choice(len(free), size=count)]:
        shape = SPECK_SHAPES[int(rng.integers(len(SPECK_SHAPES)))]
        rows, cols = (cell + shape).T
        ok = (rows < grid.shape[0]) & (cols < grid.shape[1])
        grid[rows[ok], cols[ok]] = OCCUPIED if rng.random() < 0.25 else UNKNOWN


def draw_slam_map(space, style: SlamStyle, name: str) -> Floorplan:
    """The SLAM map of a space (a :class:`neural_rmp.sim.spaces.Space`) in ``style``: the
    mapping tour on its floorplan, the laser cast against its world's geometry."""
    from neural_rmp.sim.world.world import World

    rng = np.random.default_rng([style.seed, 3])
    truth = space.floorplan
    rooms = None if space.layout is None else np.array(
        [(0.5 * (x0 + x1), 0.5 * (y0 + y1)) for x0, y0, x1, y1 in space.layout.rooms])
    scan_at = mapping_tour(truth, style.stops, style.scan_spacing, rng, rooms)
    angles = np.linspace(-np.pi, np.pi, style.beams, endpoint=False)
    with World.from_space(space) as world:
        headings = rng.uniform(-np.pi, np.pi, len(scan_at))[:, None]
        ranges = world.raycaster.cast(scan_at, headings + angles[None], style.max_range)
    return slam_map(truth, ranges, scan_at, headings + angles[None], style, name)
