"""Occupancy-grid floorplans.

A :class:`Floorplan` is a 2-D grid in the world frame (metres): ``grid[row, col]`` covers
x ∈ [ox + col·res, ox + (col + 1)·res), y ∈ [oy + row·res, oy + (row + 1)·res) when the origin
yaw is 0; row 0 is the *lowest* y (the ROS image's bottom row). Cells are FREE, OCCUPIED or
UNKNOWN; unknown cells count as obstacles for driving and planning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FREE, OCCUPIED, UNKNOWN = 0, 100, -1
"""Cell values, as ROS OccupancyGrid messages use them."""


class FloorplanError(ValueError):
    """A map or floorplan is malformed; the message names the file and the problem."""


@dataclass(frozen=True)
class Floorplan:
    """An occupancy grid with its resolution (m/cell) and origin (x m, y m, yaw rad).

    ``origin`` is the world pose of the lower-left corner of cell (0, 0), as in ROS map_server.
    """

    grid: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "floorplan"
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        grid = np.asarray(self.grid, dtype=np.int8)
        if grid.ndim != 2 or min(grid.shape) < 2:
            raise FloorplanError(f"{self._where()}: grid must be 2-D with at least 2×2 cells, "
                                 f"got shape {grid.shape}")
        bad = ~np.isin(grid, (FREE, OCCUPIED, UNKNOWN))
        if bad.any():
            raise FloorplanError(f"{self._where()}: grid values must be {FREE}, {OCCUPIED} or "
                                 f"{UNKNOWN}; found {np.unique(grid[bad])[:5].tolist()}")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise FloorplanError(f"{self._where()}: resolution must be > 0, "
                                 f"got {self.resolution!r}")
        origin = tuple(float(v) for v in self.origin)
        if len(origin) != 3 or not np.all(np.isfinite(origin)):
            raise FloorplanError(f"{self._where()}: origin must be 3 finite numbers [x, y, yaw], "
                                 f"got {self.origin!r}")
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "resolution", float(self.resolution))

    def _where(self) -> str:
        return self.source or self.name

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape  # type: ignore[return-value]

    @property
    def blocked(self) -> np.ndarray:
        """(H, W) bool: occupied or unknown."""
        return self.grid != FREE

    @property
    def free_area(self) -> float:
        """Free floor area, m²."""
        return float((self.grid == FREE).sum()) * self.resolution**2

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid in the world for yaw 0, m."""
        ox, oy, _ = self.origin
        h, w = self.shape
        return ox, ox + w * self.resolution, oy, oy + h * self.resolution

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) → integer cells (..., 2) as (row, col); may lie outside."""
        local = self._to_local(np.asarray(xy, dtype=float))
        return np.floor(local[..., ::-1] / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Cells (..., 2) as (row, col) → world points (..., 2) of the cell centres."""
        local = (np.asarray(cells, dtype=float)[..., ::-1] + 0.5) * self.resolution
        return self._to_world(local)

    def inside(self, cells: np.ndarray) -> np.ndarray:
        """Whether cells (..., 2) lie on the grid."""
        h, w = self.shape
        return (cells[..., 0] >= 0) & (cells[..., 0] < h) & (cells[..., 1] >= 0) & \
            (cells[..., 1] < w)

    def is_free(self, xy: np.ndarray) -> np.ndarray:
        """Whether world points (..., 2) fall in free cells (outside the grid: not free)."""
        cells = self.world_to_cell(xy)
        ok = self.inside(cells)
        rows = np.where(ok, cells[..., 0], 0)
        cols = np.where(ok, cells[..., 1], 0)
        return ok & (self.grid[rows, cols] == FREE)

    def _to_local(self, xy: np.ndarray) -> np.ndarray:
        ox, oy, yaw = self.origin
        d = xy - np.array([ox, oy])
        if yaw == 0.0:
            return d
        c, s = np.cos(yaw), np.sin(yaw)
        return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), -1)

    def _to_world(self, local: np.ndarray) -> np.ndarray:
        ox, oy, yaw = self.origin
        if yaw != 0.0:
            c, s = np.cos(yaw), np.sin(yaw)
            local = np.stack((c * local[..., 0] - s * local[..., 1],
                              s * local[..., 0] + c * local[..., 1]), -1)
        return local + np.array([ox, oy])
