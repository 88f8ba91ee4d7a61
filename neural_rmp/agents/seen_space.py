"""What each car's camera has seen: a grid of cells seen free, one per car, world frame.

The realizable-label expert (``expert.rear_sensing=seen``) decides only from what the camera
could have shown: the laser beams inside the camera's horizontal field of view, now, and for
every other bearing the distance to the first cell that no such beam has swept free since the
episode began — an obstacle seen earlier, or space never seen, both treated as an obstacle.

Each car's grid is anchored at its start position (``half_size`` m each way, ``cell`` m cells);
cells off the grid count as unseen. A beam marks the cells it crosses up to ``clearance`` m
short of its end point (so no marked cell reaches into the obstacle it hit) and at most
``max_range`` m from its origin. Cars are the rollout's episode indices; an index that does not
appear in a step's batch has finished and its grid is reused.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _walk(seen, slots, ox, oy, angles, limits, x0, y0, cell, mark, out):  # pragma: no cover
    """Along each ray, in half-cell steps up to its limit (m): mark the cells it crosses seen
    (``mark``), or stop at the first cell not seen; ``out``: the distance walked."""
    ny, nx = seen.shape[1], seen.shape[2]
    step = 0.5 * cell
    for i in range(ox.shape[0]):
        s = slots[i]
        for j in range(angles.shape[1]):
            dx = math.cos(angles[i, j])
            dy = math.sin(angles[i, j])
            limit = limits[i, j]
            t = 0.0
            while True:
                here = min(t, limit)
                col = math.floor((ox[i] + here * dx - x0[i]) / cell)
                row = math.floor((oy[i] + here * dy - y0[i]) / cell)
                inside = 0 <= col < nx and 0 <= row < ny
                if mark:
                    if inside:
                        seen[s, row, col] = True
                elif not inside or not seen[s, row, col]:
                    break
                if t >= limit:
                    break
                t += step
            out[i, j] = min(t, limit)


class SeenSpace:
    """Per-car grids of the cells seen free (world frame, m)."""

    def __init__(self, cell: float = 0.05, half_size: float = 20.0, max_range: float = 4.0,
                 clearance: float = 0.075) -> None:
        self.cell = float(cell)
        self.half_size = float(half_size)
        self.max_range = float(max_range)
        self.clearance = float(clearance)
        self.n = math.ceil(2 * half_size / cell)
        self.grids = np.zeros((0, self.n, self.n), dtype=bool)
        self.corner = np.zeros((0, 2))  # world (x, y) of each slot's cell (0, 0)
        self.slot_of: dict[int, int] = {}

    def forget(self, cars: np.ndarray) -> None:
        """Free the grids of cars ``cars`` (their episodes ended)."""
        for car in np.atleast_1d(cars):
            self.slot_of.pop(int(car), None)

    def slots(self, cars: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each car's grid slot (B,), and which of them are new (B,) bool: a car not seen
        before gets a cleared grid anchored at its ``positions`` (B, 2) world m. Cars holding a
        slot that are absent from ``cars`` are forgotten first."""
        cars = np.asarray(cars, dtype=int)
        present = set(cars.tolist())
        self.forget(np.array([c for c in self.slot_of if c not in present], dtype=int))
        used = set(self.slot_of.values())
        free = (s for s in range(len(self.grids) + len(cars)) if s not in used)
        new = np.zeros(len(cars), dtype=bool)
        for k, car in enumerate(cars.tolist()):
            if car in self.slot_of:
                continue
            slot = next(free)
            if slot >= len(self.grids):
                grow = slot + 1 - len(self.grids)
                self.grids = np.concatenate(
                    (self.grids, np.zeros((grow, self.n, self.n), dtype=bool)))
                self.corner = np.concatenate((self.corner, np.zeros((grow, 2))))
            self.grids[slot] = False
            self.corner[slot] = positions[k] - self.half_size
            self.slot_of[car] = slot
            new[k] = True
        return np.array([self.slot_of[c] for c in cars.tolist()], dtype=np.int64), new

    def mark(self, slots: np.ndarray, origins: np.ndarray, angles: np.ndarray,
             ranges: np.ndarray) -> None:
        """Mark free the cells swept by rays from ``origins`` (B, 2) at world ``angles``
        (B, R) rad that ended after ``ranges`` (B, R) m."""
        ox, oy, angles = self._rays(origins, angles)
        reach = np.clip(np.asarray(ranges, float) - self.clearance, 0.0, self.max_range)
        _walk(self.grids, slots, ox, oy, angles, np.ascontiguousarray(reach),
              self.corner[slots, 0], self.corner[slots, 1], self.cell, True,
              np.empty(angles.shape))

    def mark_points(self, slots: np.ndarray, points: np.ndarray) -> None:
        """Mark free the cells holding world ``points`` (B, K, 2) (the car's own footprint)."""
        car, row, col, inside = self._cells(slots, points)
        self.grids[car[inside], row[inside], col[inside]] = True

    def free_range(self, slots: np.ndarray, origins: np.ndarray, angles: np.ndarray,
                   limit: float) -> np.ndarray:
        """(B, R) m: along each ray, the distance to the first cell not seen free (at most
        ``limit``)."""
        ox, oy, angles = self._rays(origins, angles)
        out = np.empty(angles.shape)
        _walk(self.grids, slots, ox, oy, angles, np.full(angles.shape, float(limit)),
              self.corner[slots, 0], self.corner[slots, 1], self.cell, False, out)
        return out

    def is_seen(self, slots: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(B, K) bool: whether world ``points`` (B, K, 2) lie in cells seen free."""
        car, row, col, inside = self._cells(slots, points)
        out = np.zeros(col.shape, dtype=bool)
        out[inside] = self.grids[car[inside], row[inside], col[inside]]
        return out

    def _cells(self, slots: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """Slot, row and column (B, K) of world ``points`` (B, K, 2), and which are on the grid."""
        col = np.floor((points[..., 0] - self.corner[slots, None, 0]) / self.cell).astype(int)
        row = np.floor((points[..., 1] - self.corner[slots, None, 1]) / self.cell).astype(int)
        inside = (col >= 0) & (col < self.n) & (row >= 0) & (row < self.n)
        return np.broadcast_to(slots[:, None], col.shape), row, col, inside

    @staticmethod
    def _rays(origins: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, ...]:
        origins = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
        angles = np.ascontiguousarray(
            np.broadcast_to(angles, (origins.shape[0], np.shape(angles)[-1])), dtype=np.float64)
        return origins[:, 0].copy(), origins[:, 1].copy(), angles
